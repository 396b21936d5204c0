"""`python -m swarmlab [group=option ...] [key=value ...]` -- run one experiment (or a sweep with -m)."""
from __future__ import annotations

import sys
from pathlib import Path

from swarmlab.errors import ConfigError


def fail(message: str, code: int = 2) -> None:
    print(f"swarmlab: error: {message}", file=sys.stderr)
    sys.exit(code)


def yaml_options(group: str) -> set[str]:
    from swarmlab.paths import conf_dir
    from swarmlab.plugins import plugin_conf_dirs

    names = set()
    for root in [conf_dir(), *plugin_conf_dirs()]:
        d = root / group
        if d.is_dir():
            names |= {p.stem for p in d.glob("*.yaml")}
    return names


def check_choices(argv: list[str]) -> None:
    """Fail in one line on an unknown component name, before Hydra composes anything."""
    from swarmlab import registry

    groups = set(registry.GROUPS) | {"experiment"}
    for arg in argv:
        if arg.startswith("-") or "=" not in arg:
            continue
        key, value = arg.split("=", 1)
        key = key.lstrip("+~")
        if key not in groups or any(ch in value for ch in "()[]*$"):
            continue
        if key == "experiment":
            available = yaml_options("experiment")
        else:
            available = {n for n in registry.REGISTRIES[key].names()} | yaml_options(key)
            available -= {n for n in available if n.startswith("base_")}
        for choice in value.split(","):
            if choice and choice != "null" and choice not in available:
                raise ConfigError(f"{key}={choice}: unknown {key}; available: {', '.join(sorted(available))}")


def _first_of_sweep(arg: str) -> str:
    key, _, value = arg.partition("=")
    if "," in value and not any(ch in value for ch in "[]{}()"):
        value = value.split(",", 1)[0]
    return f"{key}={value}"


def one_line(exc: Exception) -> str:
    """Hydra / OmegaConf errors span several lines; keep the message and the key it names."""
    if exc.__cause__ is not None and "full_key" in str(exc.__cause__):
        exc = exc.__cause__
    lines = [ln.strip() for ln in str(exc).strip().splitlines() if ln.strip()]
    if not lines:
        return type(exc).__name__
    for i, ln in enumerate(lines):
        if ln.startswith("full_key:") and i > 0:
            return f"{ln.split(':', 1)[1].strip()}: {lines[i - 1]}"
    return lines[0]


def check_writable(key: str, directory: Path) -> None:
    """The run's output directory must be creatable: fail before Hydra writes anything.
    Nothing is created (probe directories made and removed again race with parallel runs)."""
    from swarmlab.validate import check_creatable

    check_creatable(key, directory, "output directory")


def precompose(argv: list[str]) -> None:
    """Compose and validate once before Hydra starts, so bad input fails in one line
    before any output directory or compute exists."""
    from hydra import compose, initialize_config_dir

    from swarmlab.assembly import check_compatible, component_configs
    from swarmlab.paths import conf_dir

    multirun = any(a in ("-m", "--multirun") for a in argv)
    overrides = [_first_of_sweep(a) for a in argv
                 if "=" in a and not a.startswith("-")]
    try:
        with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
            cfg = compose("config", overrides=overrides, return_hydra_config=True)
            key = "hydra.sweep.dir" if multirun else "hydra.run.dir"
            check_writable(key, Path(str(cfg.hydra.sweep.dir if multirun else cfg.hydra.run.dir)))
    except ConfigError:
        raise
    except Exception as exc:
        raise ConfigError(one_line(exc)) from None
    try:
        check_compatible(component_configs(cfg))
    except ConfigError:
        raise
    except Exception as exc:
        raise ConfigError(one_line(exc)) from None


def _task(cfg) -> None:
    from hydra.core.hydra_config import HydraConfig

    from swarmlab import experiment

    run_dir = Path(HydraConfig.get().runtime.output_dir)
    try:
        summary = experiment.run(cfg, run_dir)
    except ConfigError as exc:
        fail(str(exc))
    print(
        f"best {summary['components']['fitness']} {summary['best_fitness']:.4f} after {summary['epochs']} epochs "
        f"({summary['stop_reason']}, {summary['wall_seconds']:.1f} s) -> {run_dir}"
    )


def main(argv: list[str] | None = None) -> None:
    import hydra

    argv = sys.argv[1:] if argv is None else argv
    try:
        from swarmlab.paths import conf_dir
        from swarmlab.registry import load_components

        load_components()
        check_choices(argv)
        precompose(argv)
    except ConfigError as exc:
        fail(str(exc))
    sys.argv = [sys.argv[0], *argv]
    hydra.main(config_path=str(conf_dir()), config_name="config", version_base="1.3")(_task)()


if __name__ == "__main__":
    main()
