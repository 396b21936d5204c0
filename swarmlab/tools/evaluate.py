"""Score a saved controller over many spawn seeds.

    swarmlab-evaluate genome=PATH [spawns=test] [output=PATH] [overrides ...]

PATH is a `best_genome.json` of a run (its run's `.hydra/config.yaml` supplies the
settings it was trained with) or a TENNlab network JSON (scored with controller=snn at
the default settings). Further `key=value` overrides apply on top, e.g.
`controller.pre=5` or `world.n_agents=20`. `spawns` names the set it is scored on: one of the
run's sets (`test`, the default: spawns 1..100 unless the run set `spawns.test`; `validation`;
`train`) or spawns of your own (`spawns=200..299`, `spawns=[3,5,8]`), which the output calls
`custom`. Writes {"set": "test", "seeds": [...], "scores": [...], "mean": ..., "median": ...,
"std": ...} to `output`.

Default output name: `evaluation_<genome>_<set>[_<first>-<last>][_<hash of the
overrides>].json`, so evaluating `best_network.json` beside `best_genome.json`, on another
set or with other settings, never overwrites another evaluation. It goes next to the genome
when the genome sits in a run directory, else under `outputs/evaluations/` (a data folder is
never written into). A genome of a run tracked in MLflow also logs the statistics to that
run, as `eval/<set>/<name>/mean`, `std`, `median`, `min`, `max`, with the file as an artifact.
"""
from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

from swarmlab.core.errors import ConfigError
from swarmlab.core.paths import genome_path as genome_path_of
from swarmlab.tools import cli, inputs

PROG = "swarmlab-evaluate"
USAGE = f"usage: {PROG} genome=PATH [spawns=test|validation|train|FIRST..LAST|[a,b,...]] [output=PATH] [overrides ...]"
KEYS = (cli.Key("genome", required=True), cli.Key("spawns", default="test"), cli.Key("output"))
SET_NAMES = ("test", "validation", "train")


def parse(argv: list[str]) -> tuple[dict, list[str]]:
    """The tool's own keys (typed, defaults filled in) and the config overrides."""
    args = cli.parse(argv, KEYS, USAGE, __doc__)
    return args.own, args.overrides


def load_genome_file(path: Path) -> dict:
    if not path.is_file():
        raise ConfigError(f"genome={path}: file not found")
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"genome={path}: not valid JSON ({exc})") from None
    except RecursionError:
        raise ConfigError(f"genome={path}: not a genome (JSON nested too deeply)") from None
    if not isinstance(data, dict):
        raise ConfigError(f"genome={path}: expected a JSON object (a genome or a TENNlab network)")
    return data


def compose_config(genome_path: Path, data: dict, overrides: list[str]):
    """The run's own config when the genome sits in a run directory, else the defaults
    with the controller that claims the file's format (`Controller.claims_file`: a TENNlab
    network is the SNN's); `key=value` / `group=option` overrides on top."""
    from swarmlab.core import registry
    from swarmlab.core.assembly import compose, run_config

    run_dir = genome_path.parent
    if (run_dir / ".hydra" / "config.yaml").is_file():
        from omegaconf import OmegaConf

        cfg = run_config(run_dir)
        for o in overrides:
            key, _, value = o.lstrip("+").partition("=")
            if key in registry.GROUPS and "." not in key:
                # a group choice replaces the whole group config with that option's defaults
                cfg[key] = compose([f"{key}={value}"])[key]
            else:
                cfg = OmegaConf.merge(cfg, OmegaConf.from_dotlist([f"{key}={value}"]))
        return cfg
    if not any(o.startswith("controller=") for o in overrides):
        claimed = claiming_controller(data)
        if claimed is not None:
            overrides = [f"controller={claimed}", *overrides]
    return compose(overrides)


def claiming_controller(data: dict) -> str | None:
    """The first registered controller whose own file format `data` is, or None."""
    from swarmlab.core import registry

    for entry in registry.controllers.entries():
        claims = getattr(entry.cls, "claims_file", None)
        if claims is not None and claims(data):
            return entry.name
    return None


def spawn_set_of(cfg, spawns: str) -> tuple[str, list[int]]:
    """(the set's name, its spawn seeds): a set of the run's config by name, else spawns given here."""
    from swarmlab.core import assembly
    from swarmlab.run.spawns import spawn_set

    if spawns in SET_NAMES:
        seeds = assembly.spawns_of(cfg).seeds(spawns)
        if not seeds:
            raise ConfigError(f"spawns={spawns}: the run's spawns.{spawns} is empty; name spawns of your own "
                              f"(spawns=FIRST..LAST)")
        return spawns, seeds
    text = spawns.strip()
    if text.startswith("[") and text.endswith("]"):
        items = [t.strip() for t in text[1:-1].split(",") if t.strip()]
        if not all(t.isdigit() for t in items):
            raise ConfigError(f"spawns={spawns}: expected {', '.join(SET_NAMES)}, FIRST..LAST or [a,b,...] "
                              f"(non-negative integers)")
        seeds = spawn_set([int(t) for t in items], "spawns")
    else:
        if ".." not in text:
            raise ConfigError(f"spawns={spawns}: expected {', '.join(SET_NAMES)}, FIRST..LAST or [a,b,...]")
        seeds = spawn_set(text, "spawns")
    if not seeds:
        raise ConfigError(f"spawns={spawns}: expected at least one spawn")
    return "custom", seeds


def checked_genome(episode, data: dict, genome_path: Path):
    """The genome of a saved controller's file, after the controller's own checks of it (declared
    ranges, before any clipping): what every tool that loads one runs (evaluate, animate, viewer)."""
    check = getattr(episode.controller, "check_genome_data", None)
    if check is not None:
        check(data, str(genome_path))
    return episode.controller.genome_from_json(data, source=str(genome_path))


def evaluate(genome_path: Path, spawns: str, overrides: list[str]) -> dict:
    from swarmlab.core import assembly, registry

    data = load_genome_file(genome_path)
    cfg = compose_config(genome_path, data, overrides)
    set_name, seeds = spawn_set_of(cfg, spawns)
    configs = assembly.component_configs(cfg)
    episode = assembly.build_episode(configs)
    genome = checked_genome(episode, data, genome_path)
    evaluator = registry.evaluators.build(configs["evaluator"])
    t0 = time.perf_counter()
    try:
        result = evaluator.evaluate(episode, [genome], spawn_seeds=seeds)
    finally:
        evaluator.close()
    from swarmlab.run.heldout import score_stats

    scores = result.scores[0]
    if not all(math.isfinite(float(s)) for s in scores):  # as a run refuses them: no mean of NaN is reported
        origin = registry.fitnesses.entry(configs["fitness"].name).origin
        where = "" if origin.startswith("swarmlab") else f" (plugin {origin})"
        raise ConfigError(f"fitness={configs['fitness'].name}{where}: a non-finite score on the {set_name} spawns; "
                          f"a fitness's reduce must give finite numbers")
    return {
        "genome": str(genome_path),
        "set": set_name,
        "controller": configs["controller"].name,
        "fitness": episode.fitness.label,
        "seeds": seeds,
        "scores": [float(s) for s in scores],
        **score_stats(scores),
        "wall_seconds": round(time.perf_counter() - t0, 3),
    }


def is_run_dir(directory: Path) -> bool:
    return (Path(directory) / ".hydra" / "config.yaml").is_file()


def default_output(genome_path: Path, set_name: str, seeds: list[int], overrides: list[str]) -> Path:
    """A name that says what was evaluated, on which set and with which settings; in the run
    directory when the genome belongs to one, else under outputs/evaluations/."""
    import hashlib

    name = f"evaluation_{genome_path.stem}_{set_name}_{seeds[0]}-{seeds[-1]}"
    if len(seeds) != seeds[-1] - seeds[0] + 1:
        name += "_" + hashlib.sha1(",".join(map(str, seeds)).encode()).hexdigest()[:6]
    if overrides:
        name += "_" + hashlib.sha1("\n".join(sorted(overrides)).encode()).hexdigest()[:6]
    directory = genome_path.parent if is_run_dir(genome_path.parent) else Path("outputs") / "evaluations"
    return directory / f"{name}.json"


def _store_candidates(uri: str, run_dir: Path) -> list[str]:
    """A relative SQLite store is relative to where the run started: try the working
    directory, then the run directory's ancestors."""
    if not uri.startswith("sqlite:///") or Path(uri[len("sqlite:///"):]).is_absolute():
        return [uri]
    rel = Path(uri[len("sqlite:///"):])
    dbs = [rel] + [parent / rel for parent in Path(run_dir).resolve().parents]
    return [f"sqlite:///{db.resolve()}" for db in dbs if db.is_file()]


def tracked_run(run_dir: Path):
    """(client, run id) of the MLflow run that produced a run directory, or None."""
    from omegaconf import OmegaConf

    from swarmlab.core.assembly import run_config
    from swarmlab.run import checkpoints
    from swarmlab.run.tracking import MlflowConfig, resolve_uri

    run_dir = Path(run_dir)
    checkpoint = run_dir / checkpoints.NAME
    if not is_run_dir(run_dir) or not checkpoint.is_file():
        return None
    try:
        state = checkpoints.load(checkpoint)  # written by this run itself
        run_id = (state.get("reporters") or {}).get("mlflow", {}).get("run_id") or state.get("run_id")
        cfg = run_config(run_dir)
    except Exception:
        return None
    node = (cfg.get("reporter") or {}).get("mlflow") or cfg.get("logger")  # logger: runs from before reporters
    if not run_id or node is None or node.get("name") != "mlflow":
        return None
    logger_cfg = MlflowConfig(**OmegaConf.to_container(node, resolve=True))
    from mlflow.tracking import MlflowClient

    for uri in _store_candidates(resolve_uri(logger_cfg), run_dir):
        try:
            client = MlflowClient(tracking_uri=uri)
            client.get_run(run_id)
            return client, run_id
        except Exception:
            continue
    return None


def log_to_run(genome_path: Path, metrics: dict | None = None, files=()) -> str | None:
    """Log numbers and files to the MLflow run of the genome's run directory, if it has one;
    returns the run id (None when there is none or the store does not answer)."""
    found = tracked_run(Path(genome_path).parent)
    if found is None:
        return None
    client, run_id = found
    try:
        if metrics:
            from mlflow.entities import Metric

            ts = int(time.time() * 1000)
            client.log_batch(run_id, metrics=[Metric(k, float(v), ts, 0) for k, v in metrics.items()])
        for f in files:
            if Path(f).is_file():
                client.log_artifact(run_id, str(f))
    except Exception as exc:
        print(f"note: not logged to MLflow run {run_id} ({type(exc).__name__})", file=sys.stderr)
        return None
    return run_id


def main(argv: list[str] | None = None) -> None:
    from swarmlab.core.files import atomic_write_json

    argv = sys.argv[1:] if argv is None else argv
    with cli.errors(PROG):
        own, overrides = parse(argv)
        genome_path = genome_path_of(own["genome"])  # a file, or a shipped network's name
        if own["output"]:
            inputs.check_out_file("output", Path(own["output"]))
        if is_run_dir(genome_path.parent):
            inputs.check_run_config(genome_path.parent)
        report = evaluate(genome_path, own["spawns"], overrides)
        seeds = report["seeds"]
        out = Path(own["output"] or default_output(genome_path, report["set"], seeds, overrides))
        inputs.check_out_file("output", out)
        out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_json(out, report)
    key = f"eval/{report['set']}/{genome_path.stem}"
    run_id = log_to_run(genome_path, {f"{key}/{k}": report[k] for k in ("mean", "std", "median", "min", "max")},
                        files=[out])
    what = f"{seeds[0]}..{seeds[-1]}" if seeds == list(range(seeds[0], seeds[-1] + 1)) else f"{len(seeds)} spawns"
    print(f"{report['fitness']} on the {report['set']} spawns ({what}): mean {report['mean']:.4f}, "
          f"median {report['median']:.4f} -> {out}" + (f" (MLflow run {run_id})" if run_id else ""))


if __name__ == "__main__":
    main()
