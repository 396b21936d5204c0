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


def _task(cfg) -> None:
    from hydra.core.hydra_config import HydraConfig

    from swarmlab import experiment

    run_dir = Path(HydraConfig.get().runtime.output_dir)
    try:
        summary = experiment.run(cfg, run_dir)
    except ConfigError as exc:
        fail(str(exc))
    print(
        f"best circliness {summary['best_fitness']:.4f} after {summary['epochs']} epochs "
        f"({summary['stop_reason']}, {summary['wall_seconds']:.1f} s) -> {run_dir}"
    )


def main(argv: list[str] | None = None) -> None:
    import hydra

    argv = sys.argv[1:] if argv is None else argv
    try:
        import swarmlab.components  # noqa: F401  built-ins register themselves
        from swarmlab.paths import conf_dir
        from swarmlab.plugins import load_plugins, plugin_conf_dirs

        load_plugins()
        check_choices(argv)
    except ConfigError as exc:
        fail(str(exc))
    extra = [f"hydra.searchpath=[{','.join('file://' + str(d) for d in plugin_conf_dirs())}]"] if plugin_conf_dirs() else []
    sys.argv = [sys.argv[0], *argv, *extra]
    hydra.main(config_path=str(conf_dir()), config_name="config", version_base="1.3")(_task)()


if __name__ == "__main__":
    main()
