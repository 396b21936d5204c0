"""`python -m swarmlab [group=option ...] [key=value ...]` -- run one experiment (or a sweep with -m).

Before Hydra starts (and so before any output directory or compute exists) the command
line is parsed with Hydra's own override parser, a sweep is expanded into its jobs
exactly as Hydra's basic sweeper will expand it, and every job's config is composed and
validated. Bad input in any job ends in one line naming that job's overrides, exit 2.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

from omegaconf import OmegaConf

from swarmlab.core.errors import ConfigError, one_line
from swarmlab.run.terminal import register_resolvers

register_resolvers()  # at import too: a launcher's worker resolves its job's folder after importing the task

# Hydra's own flags that take no overrides to validate (help, completion, info)
PASS_THROUGH = ("--help", "-h", "--hydra-help", "--version", "--info", "-i", "--shell-completion", "-sc")
# Hydra flags followed by a value argument
VALUE_FLAGS = ("--cfg", "-c", "--package", "-p", "--config-path", "-cp", "--config-name", "-cn",
               "--config-dir", "-cd", "--experimental-rerun")
MAX_JOBS_CHECKED = 10_000
SWEEP_ENV = "SWARMLAB_SWEEP_JOB"  # set for the jobs of a sweep (-m)
REQUIRED_GROUPS = ("world", "dynamics", "sensor", "controller", "fitness", "optimizer", "evaluator")  # as validate's
# a single run's directory that did not exist before this command: the folder above it that did
# (a run refused before its first checkpoint takes back what it made there)
FRESH_RUN: dict[str, Path] = {}


def fail(message: str, code: int = 2) -> None:
    from swarmlab.run.spawns import MOVED

    key = message.split(":", 1)[0].lstrip("+~")
    if key in MOVED:  # a setting of an earlier version: say where it lives now
        message += f" (now {MOVED[key]})"
    print(f"swarmlab: error: {message}", file=sys.stderr)
    sys.exit(code)


def split_argv(argv: list[str]) -> tuple[list[str], bool, bool]:
    """(overrides, multirun, pass_through) of a command line."""
    overrides, multirun, skip = [], False, False
    take_value = False
    for arg in argv:
        if take_value:
            take_value = False
            continue
        if arg in ("-m", "--multirun"):
            multirun = True
        elif arg.split("=", 1)[0] in PASS_THROUGH:
            skip = True
        elif arg in VALUE_FLAGS:
            take_value = True
        elif not arg.startswith("-"):
            overrides.append(arg)
    return overrides, multirun, skip


def check_flags(argv: list[str]) -> list[str]:
    """Hydra's own flags, checked with Hydra's own argument parser, in one line (its argparse
    prints a usage block and exits); the config it would read must exist. Returns the command
    line with the flags first: Hydra's parser takes overrides only before the first flag, so
    `experiment=smoke -m seed=1,2` works as `-m experiment=smoke seed=1,2` does."""
    from hydra._internal.utils import get_args_parser

    from swarmlab.core.paths import conf_dir

    if "--version" in argv:
        return argv  # argparse prints the version and exits: nothing to check
    parser = get_args_parser()

    def error(message: str) -> None:
        raise ConfigError(f"{message} (python -m swarmlab --help lists the flags)")

    parser.error = error  # type: ignore[method-assign]
    args = parser.parse_intermixed_args(argv)
    if args.experimental_rerun is not None:  # Hydra unpickles the file it names: a file someone hands you runs code
        raise ConfigError(f"--experimental-rerun {args.experimental_rerun}: not supported (it unpickles a file); "
                          f"continue a run with resume=DIR or repeat it with the overrides in its "
                          f".hydra/overrides.yaml")
    for flag, value in (("--config-path", args.config_path), ("--config-dir", args.config_dir)):
        if value is not None and not Path(value).is_dir():
            raise ConfigError(f"{flag} {value}: expected a directory of YAML configs, "
                              f"{'got a file' if Path(value).exists() else 'no such directory'}")
    if args.config_name is not None:
        name = args.config_name.removesuffix(".yaml")
        where = [Path(p) for p in (args.config_path,) if p] or [conf_dir()]
        if not any((d / f"{name}.yaml").is_file() for d in where):
            available = sorted(p.stem for d in where for p in d.glob("*.yaml"))
            raise ConfigError(f"--config-name {args.config_name}: no such config in {where[0]} "
                              f"(available: {', '.join(available) or 'none'})")
    overrides = list(args.overrides)
    for i, o in enumerate(overrides):
        check_override_text(o, overrides[i - 1] if i else None)
    flags = list(argv)
    for o in overrides:  # the overrides in order, each taken out of the flags once
        flags.remove(o)
    return [*flags, *overrides]


def check_override_text(o: str, before: str | None) -> None:
    """What the shell made of the command line: a word that is no override (a value with a space
    the shell split), a key missing before `=`, a character Hydra's grammar takes only quoted."""
    key, eq, value = o.partition("=")
    if not eq and not o.startswith("~"):
        if before is not None and "=" in before:
            raise ConfigError(f"{before.partition('=')[0]}: {o!r} after it is not an override (the shell split a "
                              f"value with a space); quote the whole override: '{before} {o}'")
        raise ConfigError(f"{o!r}: expected key=value (or group=option, ~key)")
    if eq and not key.strip():
        raise ConfigError(f"{o!r}: an override needs a key before '='")
    odd = next((c for c in value if ord(c) > 127), None)
    if odd is not None and not (value[:1] in "'\"" and value[-1:] == value[:1]):
        raise ConfigError(f"{key}: Hydra reads {odd!r} only in a quoted value; quote it: {key}='{value}'")


def check_writable(key: str, directory: Path) -> None:
    """The run's output directory must be creatable: fail before Hydra writes anything.
    Nothing is created (probe directories made and removed again race with parallel runs)."""
    from swarmlab.run.validate import check_creatable

    check_creatable(key, directory, "output directory")


def _choices_error(group: str, value: str, loader) -> ConfigError | None:
    """An unknown option of a config group, named in one line with what is available."""
    from swarmlab.core import registry

    options = set(loader.get_group_options(group))
    if group in registry.REGISTRIES:
        options |= set(registry.REGISTRIES[group].names())
    options = {o for o in options if not o.startswith("base_")}
    if value not in options and value != "null":
        return ConfigError(f"{group}={value}: unknown {group}; available: {', '.join(sorted(options))}")
    return None


def parse(overrides: list[str], loader) -> list:
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parser = OverridesParser.create(config_loader=loader)
    try:
        return parser.parse_overrides(overrides)
    except Exception as exc:
        for o in overrides:  # name the override at fault (Hydra's message quotes only the text near the error)
            try:
                parser.parse_overrides([o])
            except Exception as one:
                raise ConfigError(f"{o.partition('=')[0].lstrip('+~')}: {one_line(one)} (in {o})") from None
        raise ConfigError(one_line(exc)) from None


def check_group_choices(parsed: list, loader) -> None:
    """Unknown options of a config group, before composing (clearer than Hydra's message)."""
    groups = set(loader.list_groups(""))
    for o in parsed:
        if o.key_or_group not in groups or o.is_delete():
            continue
        if o.is_discrete_sweep():
            values = list(o.sweep_string_iterator())
        elif o.is_sweep_override():
            continue
        elif isinstance(o.value(), list):  # a list-valued group: reporter=[history,checkpoint]
            values = [str(v) for v in o.value()]
        else:
            values = [o.get_value_element_as_str()]
        if o.value() is None and o.key_or_group in REQUIRED_GROUPS:
            raise ConfigError(f"{o.input_line}: a run needs a {o.key_or_group}; pick one with {o.key_or_group}=NAME")
        for v in values:
            err = _choices_error(o.key_or_group, v, loader)
            if err:
                raise err


def expand_jobs(parsed: list, basic: bool) -> list[list[str]]:
    """The overrides of every job a sweep runs. A sampling sweeper (Optuna, ...) picks its
    jobs itself: then one job per end of every swept range is checked instead."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper

    swept = {id(o): sweep_values(o) for o in parsed if o.is_discrete_sweep()}
    if not basic:
        # every value of a choice() (each with the other parameters at their first value) and
        # both ends of an interval(): the values a sampling sweeper can pick
        options: list[tuple[str, list[str]]] = []
        for o in parsed:
            key = o.get_key_element()
            if o.is_discrete_sweep():
                values = swept[id(o)]
            elif o.is_sweep_override():  # interval(a, b)
                values = [str(o.value().start), str(o.value().end)]
                if o.value().start > o.value().end:
                    raise ConfigError(f"{o.input_line}: expected interval(low, high) with low <= high")
            else:
                values = [o.get_value_element_as_str()]
            options.append((key, values))
        first = [f"{key}={values[0]}" for key, values in options]
        jobs: list[list[str]] = [first]
        for i, (key, values) in enumerate(options):
            for v in values[1:]:
                jobs.append([*first[:i], f"{key}={v}", *first[i + 1:]])
        return jobs
    for o in parsed:
        if o.is_sweep_override() and not o.is_discrete_sweep():
            raise ConfigError(f"{o.input_line}: {o.value_type.name.split('_')[0].lower()} sweeps need a sweeper that "
                              f"samples them (e.g. hydra/sweeper=optuna); the basic sweeper takes lists, range() "
                              f"and glob()")
    try:
        jobs = BasicSweeper.split_arguments(parsed, None)[0]
    except Exception as exc:
        raise ConfigError(one_line(exc)) from None
    if len(jobs) > MAX_JOBS_CHECKED:
        raise ConfigError(f"the sweep has {len(jobs)} jobs; at most {MAX_JOBS_CHECKED} are supported in one command")
    return jobs


DIRECTIONS = ("maximize", "minimize")


def sweep_values(o) -> list[str]:
    """The values of a list, range() or glob() sweep; none is an error (Hydra launches 0 jobs)."""
    from hydra.core.override_parser.types import Glob

    try:
        values = list(o.sweep_string_iterator())
    except Exception as exc:
        raise ConfigError(f"{o.input_line}: {one_line(exc)}") from None
    if not values:
        why = (f"glob() matches no option of {o.key_or_group}" if isinstance(o.value(), Glob)
               else "the range is empty")
        raise ConfigError(f"{o.input_line}: the sweep has no values ({why})")
    return values


JOB_KEYS = ("hydra.job.num", "hydra.job.id", "hydra.job.override_dirname")


def check_subdir(base, swept: list) -> None:
    """Every job of a sweep needs a folder of its own: `hydra.sweep.subdir` must depend on the job."""
    import re

    raw = OmegaConf.to_container(base.hydra.sweep, resolve=False).get("subdir")
    text = "" if raw is None else str(raw)
    named = set(re.findall(r"\$\{\s*([A-Za-z0-9_.]+)\s*\}", text))
    keys = {o.get_key_element().lstrip("+~") for o in swept if o.is_sweep_override()}
    if not any(k in text for k in JOB_KEYS) and not named & keys:
        raise ConfigError(f"hydra.sweep.subdir: {text!r} is the same for every job, which would write into one "
                          f"folder; include ${{hydra.job.num}} (the default is "
                          f"${{hydra.job.num}}_${{swarmlab_dirname:${{hydra.job.override_dirname}}}})")


def check_sweeper(sweeper) -> None:
    """A sampling sweeper's own settings (Optuna's n_trials, n_jobs, direction), before any trial runs."""
    target = str(sweeper.get("_target_", ""))
    if "optuna" not in target.lower():
        return
    for key in ("n_trials", "n_jobs"):
        value = sweeper.get(key)
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ConfigError(f"hydra.sweeper.{key}: expected a positive integer, got {value!r}")
    direction = sweeper.get("direction")
    directions = list(direction) if OmegaConf.is_list(direction) or isinstance(direction, (list, tuple)) \
        else [direction]
    names = [str(getattr(d, "name", d)).lower() for d in directions]  # optuna's own default is an enum
    if not directions or any(n not in DIRECTIONS for n in names):
        raise ConfigError(f"hydra.sweeper.direction: expected maximize or minimize (or a list of them), "
                          f"got {direction!r}")


def validate_job(cfg) -> None:
    """Everything about one job's composed config that can be checked without compute."""
    from swarmlab.core import assembly
    from swarmlab.run import validate

    assembly.check_episode(validate.preflight(cfg))  # the typed configs, converted once


def check_choices(argv: list[str]) -> None:
    """Unknown group options in a command line, in one line, before composing anything."""
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from swarmlab.core.paths import conf_dir

    overrides, _, _ = split_argv(argv)
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        loader = GlobalHydra.instance().config_loader()
        check_group_choices(parse(overrides, loader), loader)


def precompose(argv: list[str]) -> None:
    """Compose and validate every job once before Hydra starts, so bad input fails in one
    line before any output directory or compute exists."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from swarmlab.core.paths import conf_dir

    overrides, multirun, skip = split_argv(argv)
    if skip:
        return
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        loader = GlobalHydra.instance().config_loader()
        parsed = parse(overrides, loader)
        sweeps = [o for o in parsed if o.is_sweep_override()]
        if sweeps and not multirun:
            raise ConfigError(f"{sweeps[0].input_line}: a sweep needs -m / --multirun")
        check_group_choices(parsed, loader)
        try:  # the fixed part of the command: the sweeper and its own swept params come from it
            base = compose("config", overrides=[o.input_line for o in parsed if not o.is_sweep_override()],
                           return_hydra_config=True)
        except Exception as exc:
            raise ConfigError(one_line(exc)) from None
        key = "hydra.sweep.dir" if multirun else "hydra.run.dir"
        try:
            directory = Path(str(base.hydra.sweep.dir if multirun else base.hydra.run.dir))
        except Exception as exc:
            raise ConfigError(one_line(exc)) from None
        check_writable(key, directory)
        if not multirun and not directory.exists() and not directory.is_symlink():
            above = directory.absolute()
            while not above.exists() and above != above.parent:
                above = above.parent
            FRESH_RUN["above"] = above
        from swarmlab.run.validate import check_launcher

        choice = next((o.get_value_element_as_str() for o in parsed if o.key_or_group == "hydra/launcher"), None)
        check_launcher(base.hydra.get("launcher"), choice)
        for o in parsed:  # `+` adds a key no launcher has (Hydra passes it on, and the launcher never starts)
            if o.is_add() and str(o.key_or_group).startswith("hydra.launcher."):
                known = sorted(k for k in base.hydra.launcher if f"hydra.launcher.{k}" != o.key_or_group)
                raise ConfigError(f"{o.key_or_group}: unknown key; hydra/launcher={choice or 'basic'} has "
                                  f"{', '.join(known)}")
        if not multirun:
            jobs = [None]  # the one job is the config composed above: no second composition
        else:
            check_sweeper(base.hydra.sweeper)
            basic = "BasicSweeper" in str(base.hydra.sweeper.get("_target_", ""))
            params = [f"{k}={v}" for k, v in (base.hydra.sweeper.get("params") or {}).items()]
            swept = parse([*params, *overrides], loader)
            jobs = expand_jobs(swept, basic)
            if len(jobs) > 1 or not basic:
                check_subdir(base, swept)
        if jobs == [None]:
            _validate_one(base, "")
        else:
            SweepValidator(swept, loader, compose).validate(jobs)


def _validate_one(cfg, where: str) -> None:
    try:
        validate_job(cfg)
    except ConfigError as exc:
        raise ConfigError(f"{where}{exc}") from None
    except Exception as exc:
        raise ConfigError(f"{where}{one_line(exc)}") from None


class SweepValidator:
    """Every job of a sweep, validated without composing each one (Hydra's compose is the cost:
    ~0.2 s a job, minutes for thousands). A job's overrides split in two:

    - plain `key=value` of a top-level run setting (`seed`, `epochs`, ...; not `resume`, not one
      that a group's config interpolates): checked per job against the top-level values of the
      job's class, converted by the top-level schema as compose converts them, with the
      top-level checks (`validate.check_run_values`);
    - everything else (groups, group values, `+`/`~`/`++`, `hydra.*`): the job's class. Each
      class is composed and validated in full once (its first job), so a 10,000-seed sweep
      composes one config.
    The first bad job is named with its overrides, as when every job was composed."""

    def __init__(self, swept: list, loader, compose):
        import dataclasses

        from omegaconf import OmegaConf

        from swarmlab.core.config import SwarmlabConfig

        self.compose = compose
        self.groups = set(loader.list_groups("")) | {"hydra"}
        from swarmlab.core import registry

        # the run settings: the schema's fields less the groups (controller=snn is a group choice)
        self.top_fields = ({f.name for f in dataclasses.fields(SwarmlabConfig)} - {"resume", "reporter", "tags"}
                           - set(registry.GROUPS) - self.groups)
        self.schema = OmegaConf.structured(SwarmlabConfig)  # the top level's types, for a job's values
        self.by_element: dict[str, object] = {}  # "key=value" of a job -> (override, typed value)
        for o in swept:
            key = o.get_key_element()
            if o.is_discrete_sweep():
                for text, value in zip(o.sweep_string_iterator(), o.sweep_iterator()):
                    self.by_element[f"{key}={text}"] = (o, value)
            elif not o.is_sweep_override():
                self.by_element[f"{key}={o.get_value_element_as_str()}"] = (o, o.value())

    def is_top(self, element: str) -> bool:
        found = self.by_element.get(element)
        if found is None:
            return False
        o = found[0]
        return (not (o.is_delete() or o.is_add() or o.is_force_add()) and o.package is None and o.key_or_group in self.top_fields
                and not isinstance(found[1], (dict, list)))

    def validate(self, jobs: list[list[str]]) -> None:
        classes: dict[tuple, list[int]] = {}
        for k, job in enumerate(jobs):
            classes.setdefault(tuple(e for e in job if not self.is_top(e)), []).append(k)
        for members in classes.values():
            first = jobs[members[0]]
            cfg = self._full(first, members[0], len(jobs))
            referenced = _interpolated_keys(cfg)
            values = {key: cfg.get(key) for key in self.top_fields if key in cfg}  # once: a plain dict is fast
            for k in members[1:]:
                job = jobs[k]
                tops = [e for e in job if self.is_top(e)]
                if any(self.by_element[e][0].key_or_group in referenced for e in tops):
                    self._full(job, k, len(jobs))  # a group reads this setting: the whole config
                else:
                    self._top(values, tops, job, k)

    def _where(self, job: list[str], k: int) -> str:
        return f"job {k} ({' '.join(job)}): "

    def _full(self, job: list[str], k: int, n: int):
        try:
            cfg = self.compose("config", overrides=job, return_hydra_config=True)
        except ConfigError as exc:
            raise ConfigError(f"{self._where(job, k)}{exc}") from None
        except Exception as exc:
            raise ConfigError(f"{self._where(job, k)}{one_line(exc)}") from None
        _validate_one(cfg, self._where(job, k))
        return cfg

    def _top(self, values: dict, tops: list[str], job: list[str], k: int) -> None:
        from swarmlab.run import validate

        job_values = dict(values)
        try:
            for e in tops:
                o, value = self.by_element[e]
                self.schema[o.key_or_group] = value  # OmegaConf's typed schema converts and checks, as compose does
                job_values[o.key_or_group] = self.schema[o.key_or_group]
            validate.check_run_values(job_values)
        except ConfigError as exc:
            raise ConfigError(f"{self._where(job, k)}{exc}") from None
        except Exception as exc:
            raise ConfigError(f"{self._where(job, k)}{one_line(exc)}") from None


def _interpolated_keys(cfg) -> set[str]:
    """Top-level names that an interpolation inside a group's config (or its dataclass's
    defaults) mentions: a job that changes one of them is validated in full."""
    import dataclasses
    import re

    from omegaconf import OmegaConf

    from swarmlab.core import registry

    texts: list[str] = []

    def walk(node):
        if isinstance(node, dict):
            for v in node.values():
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)
        elif isinstance(node, str) and "${" in node:
            texts.append(node)

    for group in registry.GROUPS:
        node = cfg.get(group)
        if node is None:
            continue
        walk(OmegaConf.to_container(node, resolve=False))
        options = node.values() if group in registry.LIST_GROUPS else [node]
        for option in options:
            try:
                entry = registry.REGISTRIES[group].entry(str(option.get("name")))
            except Exception:
                continue
            walk([f.default for f in dataclasses.fields(entry.config) if isinstance(f.default, str)])
    return {name for t in texts for name in re.findall(r"[A-Za-z_][A-Za-z0-9_]*", t)}


def with_resume(argv: list[str]) -> list[str]:
    """`resume=DIR` alone continues that run: its own overrides are replayed (the command's
    own overrides win, e.g. a larger `epochs`) and Hydra writes into DIR, not a new directory."""
    overrides, _, skip = split_argv(argv)
    resume = [o.split("=", 1)[1] for o in overrides if o.split("=", 1)[0] == "resume"]
    if skip or not resume or not resume[-1]:
        return argv
    target = Path(resume[-1])
    run_dir = target if target.is_dir() else target.parent
    saved = run_dir / ".hydra" / "overrides.yaml"
    if not saved.is_file():
        return argv  # the run loop refuses what is not a run directory, in one line
    from omegaconf import OmegaConf

    try:
        loaded = OmegaConf.load(saved)
        if not OmegaConf.is_list(loaded):
            raise ValueError("not a list")
        old = [str(o) for o in loaded]
    except Exception:
        raise ConfigError(f"resume: {saved} is not a readable override list") from None
    key = lambda o: o.split("=", 1)[0].lstrip("+~")  # noqa: E731
    given = {key(o) for o in overrides}
    keep = [o for o in old if key(o) not in given and key(o) not in ("resume", "hydra.run.dir")]
    return [*keep, *argv, f"hydra.run.dir={run_dir}"]


def _task(cfg) -> float:
    from hydra.core.hydra_config import HydraConfig

    from swarmlab.run import experiment

    run_dir = Path(HydraConfig.get().runtime.output_dir)
    try:
        summary = experiment.run(cfg, run_dir)
    except ConfigError as exc:
        take_back(run_dir, cfg)
        fail(str(exc))
    from swarmlab.core import registry

    reason = summary["stop_reason"]
    meaning = registry.optimizers.entry(summary["components"]["optimizer"]).cls.explain_stop(reason)
    best = summary["best"]
    scores = [f"{name} {best[name]:.4f}" for name in ("train", "validation") if best.get(name) is not None]
    if best.get("test"):
        scores.append(f"test {best['test']['mean']:.4f}")
    print(
        f"best {summary['components']['fitness']}: {', '.join(scores)} (selected on {best['selected_on']}) after "
        f"{summary['epochs']} epochs ({meaning or reason}, {summary['wall_seconds']:.1f} s) -> {run_dir}"
    )
    # what a Hydra sweeper (Optuna) optimises: `objective` (never the test score)
    return float(summary["objective"]["value"])


def take_back(run_dir: Path, cfg) -> None:
    """A run refused before its first checkpoint, in a directory this command made, leaves
    nothing: the directory goes, and each folder above it this command made that is empty now.
    A run with a checkpoint, a resume or a directory that was there before keeps everything."""
    import shutil

    from swarmlab.run import checkpoints

    above = FRESH_RUN.get("above")
    run_dir = run_dir.absolute()
    if above is None or cfg.get("resume") or checkpoints.exists(run_dir) or not run_dir.is_relative_to(above):
        return
    shutil.rmtree(run_dir, ignore_errors=True)
    for folder in run_dir.parents:
        if folder == above or not folder.is_relative_to(above):
            break
        try:
            folder.rmdir()  # only when empty: a folder another run uses stays
        except OSError:
            break


def main(argv: list[str] | None = None) -> None:
    import hydra

    argv = sys.argv[1:] if argv is None else argv
    register_resolvers()  # the --help template's list of groups, sweep jobs' folder names
    try:
        from swarmlab.core.paths import conf_dir
        from swarmlab.core.registry import load_components

        argv = check_flags(argv)
        if split_argv(argv)[2]:  # --help, --version, completion: no component is built, so no plugin runs
            import swarmlab.components  # noqa: F401  (the built-ins' options, which the help composes)
            from swarmlab.core.plugins import register_search_path

            register_search_path()  # the plugins' YAML options (conf/) still appear in the help
        else:
            load_components()
        argv = with_resume(argv)
        precompose(argv)
    except ConfigError as exc:
        fail(str(exc))
    sys.argv = [sys.argv[0], *argv]
    overrides, multirun, _ = split_argv(argv)
    if not multirun:
        hydra.main(config_path=str(conf_dir()), config_name="config", version_base="1.3")(_task)()
        return
    os.environ[SWEEP_ENV] = "1"  # the jobs, here or in a launcher's workers, know they are a sweep's
    # workers stopped by Ctrl-C leave their semaphores to multiprocessing's resource tracker, which
    # removes them and says so on stderr; the sweep's own line is the one that matters (the
    # tracker process takes its warning filters from these options when it starts)
    sys.warnoptions.append("ignore:resource_tracker:UserWarning")
    try:
        hydra.main(config_path=str(conf_dir()), config_name="config", version_base="1.3")(_task)()
    except KeyboardInterrupt:  # Ctrl-C: the jobs stop (each at its last checkpoint); one line for the sweep
        from swarmlab.run import tracking

        tracking.INTERRUPTED = True
        print("swarmlab: the sweep was interrupted; each job keeps its last checkpoint (resume=JOB_DIR continues "
              "one)", file=sys.stderr)
        sys.exit(130)  # the normal exit: joblib's workers and their semaphores are cleaned up, nothing leaks


def exit_fast(code: int = 0) -> None:
    """Exit without tearing the interpreter down module by module (with MLflow, pandas and numba
    loaded that takes about a second): atexit handlers still run and the standard streams are
    flushed; every output file is closed and every store write committed by now. Threads other
    than daemons get the normal exit, which waits for them."""
    import atexit
    import os
    import threading

    if any(t is not threading.main_thread() and not t.daemon and t.is_alive() for t in threading.enumerate()):
        sys.exit(code)
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


if __name__ == "__main__":
    main()
    exit_fast(0)
