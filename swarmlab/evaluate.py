"""Score a saved controller over many spawn seeds.

    python -m swarmlab.evaluate genome=PATH [seeds=100] [first_seed=1] [output=PATH] [overrides ...]

PATH is a `best_genome.json` of a run (its run's `.hydra/config.yaml` supplies the
settings it was trained with) or a TENNlab network JSON (scored with controller=snn at
the default settings). Further `key=value` overrides apply on top, e.g.
`controller.pre=5` or `world.n_agents=20`. Spawn seeds are first_seed .. first_seed+seeds-1
(the default first_seed = 1 keeps the training spawn 0 out). Writes
{"seeds": [...], "circliness": [...], "mean": ..., "median": ...} to `output`
(default: next to the genome, `evaluation_<seeds>.json`).
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from swarmlab.errors import ConfigError
from swarmlab.paths import genome_path as genome_path_of
from swarmlab.validate import check_genome_data

USAGE = "usage: python -m swarmlab.evaluate genome=PATH [seeds=100] [first_seed=1] [output=PATH] [overrides ...]"
OWN_KEYS = ("genome", "seeds", "first_seed", "output")


def parse(argv: list[str]) -> tuple[dict, list[str]]:
    own, overrides = {}, []
    for arg in argv:
        if arg in ("-h", "--help"):
            print(__doc__)
            sys.exit(0)
        if "=" not in arg:
            raise ConfigError(f"argument {arg!r}: expected key=value; {USAGE}")
        key, value = arg.split("=", 1)
        (own.__setitem__(key, value) if key in OWN_KEYS else overrides.append(arg))
    if "genome" not in own:
        raise ConfigError(f"genome: missing; {USAGE}")
    for key, default in (("seeds", "100"), ("first_seed", "1")):
        value = own.get(key, default)
        if not value.isdigit() or (key == "seeds" and int(value) < 1):
            raise ConfigError(f"{key}: expected a {'positive' if key == 'seeds' else 'non-negative'} integer, got {value!r}")
        own[key] = int(value)
    return own, overrides


def load_genome_file(path: Path) -> dict:
    if not path.is_file():
        raise ConfigError(f"genome={path}: file not found")
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"genome={path}: not valid JSON ({exc})") from None
    if not isinstance(data, dict):
        raise ConfigError(f"genome={path}: expected a JSON object (a genome or a TENNlab network)")
    return data


def compose_config(genome_path: Path, data: dict, overrides: list[str]):
    """The run's own config when the genome sits in a run directory, else the defaults
    (controller=snn for a TENNlab network); `key=value` / `group=option` overrides on top."""
    from swarmlab.assembly import compose, run_config

    run_dir = genome_path.parent
    if (run_dir / ".hydra" / "config.yaml").is_file():
        from omegaconf import OmegaConf

        cfg = run_config(run_dir)
        for o in overrides:
            key, _, value = o.lstrip("+").partition("=")
            if key in registry_groups() and "." not in key:
                # a group choice replaces the whole group config with that option's defaults
                cfg[key] = compose([f"{key}={value}"])[key]
            else:
                cfg = OmegaConf.merge(cfg, OmegaConf.from_dotlist([f"{key}={value}"]))
        return cfg
    if "Nodes" in data and not any(o.startswith("controller=") for o in overrides):
        overrides = ["controller=snn", *overrides]
    return compose(overrides)


def registry_groups() -> tuple[str, ...]:
    from swarmlab.registry import GROUPS

    return GROUPS


def evaluate(genome_path: Path, seeds: list[int], overrides: list[str]) -> dict:
    from swarmlab import assembly, registry

    data = load_genome_file(genome_path)
    cfg = compose_config(genome_path, data, overrides)
    configs = assembly.component_configs(cfg)
    episode = assembly.build_episode(configs)
    check_genome_data(configs["controller"].name, data, str(genome_path))  # declared ranges, before any clipping
    genome = episode.controller.genome_from_json(data, source=str(genome_path))
    evaluator = registry.evaluators.build(configs["evaluator"])
    t0 = time.perf_counter()
    try:
        result = evaluator.evaluate(episode, [genome], spawn_seeds=seeds)
    finally:
        evaluator.close()
    scores = result.scores[0]
    return {
        "genome": str(genome_path),
        "controller": configs["controller"].name,
        "fitness": episode.fitness.label,
        "seeds": seeds,
        "scores": [float(s) for s in scores],
        "mean": float(np.mean(scores)),
        "median": float(np.median(scores)),
        "std": float(np.std(scores)),
        "min": float(np.min(scores)),
        "max": float(np.max(scores)),
        "wall_seconds": round(time.perf_counter() - t0, 3),
    }


def main(argv: list[str] | None = None) -> None:
    from swarmlab.files import atomic_write_json

    argv = sys.argv[1:] if argv is None else argv
    try:
        own, overrides = parse(argv)
        genome_path = genome_path_of(own["genome"])  # a file, or a shipped network's name
        seeds = list(range(own["first_seed"], own["first_seed"] + own["seeds"]))
        out = Path(own.get("output") or genome_path.with_name(f"evaluation_{own['seeds']}.json"))
        report = evaluate(genome_path, seeds, overrides)
        out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_json(out, report)
    except ConfigError as exc:
        print(f"swarmlab.evaluate: error: {exc}", file=sys.stderr)
        sys.exit(2)
    except Exception as exc:  # Hydra override errors and the like: one line, non-zero
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        print(f"swarmlab.evaluate: error: {msg}", file=sys.stderr)
        sys.exit(2)
    print(f"{report['fitness']} over {len(seeds)} spawn seeds: mean {report['mean']:.4f}, "
          f"median {report['median']:.4f} -> {out}")


if __name__ == "__main__":
    main()
