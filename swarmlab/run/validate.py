"""Whole-config checks, run once per job before any directory or compute exists.

`preflight(cfg)` takes a composed config (one job of a sweep) and raises a one-line
`ConfigError` naming the field or file at the first problem:

- keys: a `+key` that no schema has (top level or inside a group) is a typo, not a new option;
- values: every group's dataclass validation (finite floats, ranges, bounds), the
  optimiser / controller pair, and the checks that need two groups at once (fitness
  window within the episode, agents that fit in the spawn square, positions that stay
  representable);
- resources: the memory an epoch needs, from agents x ticks x population x spawn seeds
  (and the compiled work per tick), against this machine's available memory;
- store: the tracking URI's scheme, a SQLite file that is a directory, not a database or
  under a file, and an artifact location under a file, all without contacting MLflow;
- resume / run directory: `resume=` names a readable checkpoint, a finished run
  directory is not reused (see `swarmlab.run.rundir`).

The same checks back the run itself (`swarmlab.run.experiment.run`), so the Python API is held
to them too.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from swarmlab.core.errors import ConfigError, one_line
from swarmlab.core.files import check_creatable

# what a sane single epoch may take on this machine before it is refused (it would look like a hang)
MAX_EPOCH_SECONDS = 24 * 3600.0
# rough cost of the compiled episode: seconds per agent pair per tick (the controller adds its own: `cost`)
PAIR_TICK_SECONDS = 1.5e-8
REQUIRED_GROUPS = ("world", "dynamics", "sensor", "controller", "fitness", "optimizer", "evaluator")


# ---------------------------------------------------------------------------------------------- keys
def check_keys(cfg: DictConfig) -> None:
    """Struct mode for `+key`: every key must be a field of the top-level schema or of its group's dataclass."""
    import dataclasses

    from swarmlab.core import registry
    from swarmlab.core.config import SwarmlabConfig

    top = {f.name for f in dataclasses.fields(SwarmlabConfig)} | {"hydra"}
    for key in cfg.keys():
        if key not in top:
            raise ConfigError(f"{key}: unknown key; the top level has {', '.join(sorted(top - {'hydra'}))}")
    for group in registry.GROUPS:
        node = cfg.get(group)
        if group in registry.LIST_GROUPS:  # name -> option, each checked as a group of its own
            for key, option in (node or {}).items():
                _check_option_keys(registry, f"{group}.{key}", group, option)
            continue
        if node is None:
            if group in REQUIRED_GROUPS:
                raise ConfigError(f"{group}: a run needs a {group}; pick one with {group}=NAME "
                                  f"(available: {', '.join(registry.REGISTRIES[group].names())})")
            continue
        _check_option_keys(registry, group, group, node)


def _check_option_keys(registry, where: str, group: str, node) -> None:
    import dataclasses

    if not isinstance(node, DictConfig):
        raise ConfigError(f"{where}: expected a {group} option (group={group}_name), got {node!r}")
    name = node.get("name")
    entry = registry.REGISTRIES[group].entry(str(name))
    fields = {f.name for f in dataclasses.fields(entry.config)}
    for key in node.keys():
        if key not in fields:
            raise ConfigError(f"{where}.{key}: unknown key; {group}={name} has {', '.join(sorted(fields))}")


# -------------------------------------------------------------------------------------------- values
def component_configs(cfg: DictConfig) -> dict[str, Any]:
    from swarmlab.core import assembly

    try:
        configs = assembly.component_configs(cfg)
        assembly.check_compatible(configs)
    except ConfigError:
        raise
    except Exception as exc:
        raise ConfigError(one_line(exc)) from None
    return configs


def check_run_values(cfg: DictConfig) -> None:
    from swarmlab.core.config import SwarmlabConfig

    kwargs = {k: cfg.get(k) for k in ("seed", "epochs", "checkpoint_every", "progress", "figures", "resume",
                                      "spawns_per_epoch", "race_top", "race_spawns", "race_min", "eval_seeds",
                                      "max_episodes")
              if k in cfg}
    try:
        SwarmlabConfig(**kwargs)
    except ConfigError:
        raise
    except Exception as exc:
        raise ConfigError(one_line(exc)) from None
    for key in ("progress", "figures", "race_fixed"):
        if key in cfg and not isinstance(cfg.get(key), bool):
            raise ConfigError(f"{key}: expected true or false, got {cfg.get(key)!r}")


def check_consistency(configs: dict[str, Any]) -> None:
    """Checks that need two groups at once."""
    from swarmlab.core import registry

    world = registry.worlds.build(configs["world"])  # any world: its contract's sizes
    n, ticks = world.n_agents, world.ticks
    window = getattr(configs.get("fitness"), "window", None)
    if window is not None and window > ticks:
        raise ConfigError(f"fitness.window: expected at most world.ticks = {ticks}, got {window}")
    if hasattr(world, "preflight"):
        world.preflight()  # the world's own checks of its sizes (agents that fit in the spawn region)
    if n * len(world.spawn_seeds) <= 20000:  # the real spawn is cheap at these sizes: run it
        world.spawn(world.spawn_seeds[:8])
    dyn = configs.get("dynamics")
    v_max, dt = getattr(dyn, "v_max", None), getattr(dyn, "dt", None)
    if v_max is not None and dt is not None:
        reach = float(getattr(world, "extent", 0.0) or 0.0) + v_max * dt * ticks
        if not reach < 1e100:
            raise ConfigError(f"dynamics.dt: agents can travel {reach:.3g} m in world.ticks = {ticks} ticks "
                              f"(v_max * dt * ticks); positions would overflow, expected a far shorter tick")


# ---------------------------------------------------------------------------------------------- resources
def available_memory() -> int:
    """Bytes this process may still allocate: MemAvailable, capped by a cgroup limit when there is one."""
    avail = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                avail = int(line.split()[1]) * 1024
    except OSError:
        pass
    if avail is None:
        try:
            avail = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_AVPHYS_PAGES")
        except (ValueError, OSError, AttributeError):
            avail = 2**40
    for limit_file in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            text = Path(limit_file).read_text().strip()
            if text.isdigit() and int(text) < avail:
                avail = int(text)
        except OSError:
            pass
    return avail


def population_of(opt: Any) -> tuple[str, int]:
    for key in ("popsize", "population_size"):
        if hasattr(opt, key):
            return f"optimizer.{key}", int(getattr(opt, key))
    return "optimizer", 1


def estimate(configs: dict[str, Any]) -> dict[str, Any]:
    """Memory (bytes) and compiled work (seconds on all cores) of one epoch, from the run's sizes."""
    from swarmlab.core import registry

    world = registry.worlds.build(configs["world"])
    n, ticks, spawns = world.n_agents, world.ticks, len(world.spawn_seeds)
    pop_key, pop = population_of(configs["optimizer"])
    fitness_cls = registry.fitnesses.entry(configs["fitness"].name).cls
    features = int(getattr(fitness_cls, "n_features", 2) or 2)
    jobs = pop * spawns
    series = jobs * ticks * features * 8  # the per-tick fitness series of every episode
    reduce_tmp = series  # the fitness reduction and the result copies
    trajectory = ticks * n * 4 * 8  # the recorded episode of the figure
    genomes = pop * 2048  # a genome, its history entry and the optimiser's bookkeeping
    cores = os.cpu_count() or 1
    per_job = n * 100 * 8  # an episode's arrays, the sensor's grid and the collisions' neighbour list
    controller_cls = registry.controllers.entry(configs["controller"].name).cls
    cost = getattr(controller_cls, "cost", None)  # the controller's own part (a network's processor state)
    cost = cost(configs, n) if cost is not None else {}
    per_job += int(cost.get("task_bytes", 0))
    genomes += pop * int(cost.get("genome_bytes", 0))
    memory = series + reduce_tmp + trajectory + genomes + per_job * cores
    work = jobs * ticks * (PAIR_TICK_SECONDS * n * n + n * float(cost.get("agent_tick_seconds", 0.0)))
    return {"memory": memory, "seconds": work / cores, "population_key": pop_key, "population": pop,
            "agents": n, "ticks": ticks, "spawns": spawns}


def _size(b: float) -> str:
    for unit in ("B", "KB", "MB", "GB", "TB", "PB"):
        if b < 1000 or unit == "PB":
            return f"{b:.3g} {unit}"
        b /= 1000
    return f"{b:.3g} PB"


def check_resources(configs: dict[str, Any]) -> None:
    est = estimate(configs)
    sizes = (f"{est['population_key']} = {est['population']} x world.spawn_seeds: {est['spawns']} x "
             f"world.ticks = {est['ticks']} x world.n_agents = {est['agents']}")
    # name the biggest factor first: that is what the user will want to lower
    factors = {est["population_key"]: est["population"] * est["spawns"], "world.ticks": est["ticks"],
               "world.n_agents": est["agents"] ** 2}
    field = max(factors, key=factors.get)
    avail = available_memory()
    if est["memory"] > 0.8 * avail:
        raise ConfigError(f"{field}: an epoch of {sizes} needs about {_size(est['memory'])} of memory; "
                          f"this machine has {_size(avail)} available")
    if est["seconds"] > MAX_EPOCH_SECONDS:
        raise ConfigError(f"{field}: an epoch of {sizes} would take about {est['seconds'] / 3600:.3g} h on "
                          f"{os.cpu_count()} cores (at most {MAX_EPOCH_SECONDS / 3600:g} h)")


# ---------------------------------------------------------------------------------------------- store
def check_resume(cfg: DictConfig) -> None:
    resume = cfg.get("resume")
    if resume is None:
        return
    from swarmlab.run import checkpoints, rundir

    ckpt = rundir.checkpoint_path(resume)
    if ckpt.parent.is_dir():
        rundir.check_reusable(ckpt.parent, "resume")  # a finished run is not continued
    checkpoints.load(ckpt)


def check_run_dir(cfg: DictConfig) -> None:
    """A plain run whose directory is known now (hydra.run.dir) must not land in a finished run."""
    if "hydra" not in cfg:
        return
    try:
        mode = str(cfg.hydra.mode) if cfg.hydra.get("mode") is not None else "RUN"
        key = "hydra.sweep.dir" if "MULTIRUN" in mode else "hydra.run.dir"
        directory = Path(str(cfg.hydra.sweep.dir if "MULTIRUN" in mode else cfg.hydra.run.dir))
    except Exception:
        return  # an unresolvable directory (interpolations of the runtime): checked by the run itself
    check_creatable(key, directory, "output directory")
    if key == "hydra.run.dir":
        from swarmlab.run import rundir

        if cfg.get("resume") is None:
            rundir.check_reusable(directory)
        rundir.check_before_writing(cfg, directory)  # a refusal must not let Hydra rewrite .hydra/ first


# ---------------------------------------------------------------------------------------------- entry
def preflight(cfg: DictConfig) -> dict[str, Any]:
    """Every check a composed config must pass before Hydra makes a directory; one-line ConfigError.
    Returns the typed group configs it checked (`assembly.component_configs`, built once)."""
    from swarmlab.core import registry
    from swarmlab.core.registry import load_components

    if not isinstance(cfg, DictConfig):
        raise ConfigError(f"config: expected a mapping, got {type(cfg).__name__}")
    load_components()
    check_keys(cfg)
    check_run_values(cfg)
    configs = component_configs(cfg)
    check_consistency(configs)
    check_resources(configs)
    for reporter in (configs.get("reporter") or {}).values():  # each reporter's own quick checks (a store)
        check = getattr(registry.reporters.entry(reporter.name).cls, "check", None)  # optional (contract)
        if check is not None:
            check(reporter)
    check_resume(cfg)
    check_run_dir(cfg)
    return configs
