"""Whole-config checks, run once per job before any directory or compute exists.

`preflight(cfg)` takes a composed config (one job of a sweep) and raises a one-line
`ConfigError` naming the field or file at the first problem:

- keys: a `+key` that no schema has (top level or inside a group) is a typo, not a new option;
- values: every group's dataclass validation (finite floats, ranges, bounds), the
  optimiser / controller pair, and the checks that need two groups at once (fitness
  window within the episode, agents that fit in the spawn square, positions that stay
  representable);
- evaluator: its own quick checks (a dask scheduler that answers);
- resources: the memory and time an epoch needs, from agents x ticks x population x spawn
  seeds (linear in the agents: `AGENT_TICK_SECONDS`, and the controller's own cost), against
  where the work runs: a cluster's workers (`evaluator=dask evaluator.address=...`, a
  SLURM-backed cluster), the launcher's node (`hydra/launcher=slurm`), else this machine;
  `check_resources=false` skips this check;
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

from omegaconf import DictConfig, OmegaConf

from swarmlab.core.errors import ConfigError, one_line
from swarmlab.core.files import check_creatable, filesystem_type  # noqa: F401  (filesystem_type: also read here)

# what a sane single epoch may take on this machine before it is refused (it would look like a hang)
MAX_EPOCH_SECONDS = 24 * 3600.0
# the compiled episode's cost on one core, per agent and tick, for the symbolic controller (a
# network controller adds its own: `cost`); linear in the agents from 36 on (the cell-list grid),
# measured by bench/bench_cost_model.py (bench/RESULTS.md) and rounded up
AGENT_TICK_SECONDS = 1.0e-6
# a network optimiser's own work per epoch (EONS: starting_nodes, starting_edges, num_mutations of
# each of the population's networks): bytes per neuron or synapse held, seconds per one drawn or
# mutated (a lower bound: Python-level operators take microseconds each)
NETWORK_ITEM_BYTES = 64
NETWORK_ITEM_SECONDS = 1.0e-6
NETWORK_SIZES = ("starting_nodes", "starting_edges", "num_mutations")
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


def check_run_values(cfg: DictConfig):
    """The top-level settings (no groups) as a checked `SwarmlabConfig`."""
    from swarmlab.core.config import SwarmlabConfig

    kwargs = {k: cfg.get(k) for k in ("seed", "epochs", "checkpoint_every", "progress", "figures", "resume",
                                      "patience", "objective", "max_episodes")
              if k in cfg}
    spawns = cfg.get("spawns")  # cfg: a composed config, or a sweep job's top-level values (a dict)
    if spawns is not None:
        kwargs["spawns"] = OmegaConf.to_container(spawns, resolve=True) if OmegaConf.is_config(spawns) else spawns
    try:
        run = SwarmlabConfig(**kwargs)
    except ConfigError:
        raise
    except Exception as exc:
        raise ConfigError(one_line(exc)) from None
    for key in ("progress", "figures", "spawns.race", "check_resources"):
        value = cfg
        for part in key.split("."):  # a config or a plain dict of values alike
            value = value.get(part, False) if hasattr(value, "get") else False
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: expected true or false, got {value!r}")
    return run


def check_consistency(configs: dict[str, Any], train: list[int] = (0,)) -> None:
    """Checks that need two groups at once."""
    from swarmlab.core import registry

    world = registry.worlds.build(configs["world"])  # any world: its contract's sizes
    n, ticks = world.n_agents, world.ticks
    window = getattr(configs.get("fitness"), "window", None)
    if window is not None and window > ticks:
        raise ConfigError(f"fitness.window: expected at most world.ticks = {ticks}, got {window}")
    if hasattr(world, "preflight"):
        world.preflight()  # the world's own checks of its sizes (agents that fit in the spawn region)
    if n * len(train) <= 20000:  # the real spawn is cheap at these sizes: run it
        world.spawn(list(train[:8]))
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


def check_budget(run, configs: dict[str, Any]) -> None:
    """`max_episodes` must allow one epoch: the loop stops before an epoch that could pass it,
    so a smaller budget ends the run before it starts (exit 0, nothing learnt)."""
    from swarmlab.run.spawns import max_epoch_episodes

    if not run.max_episodes:
        return
    key, pop = population_of(configs["optimizer"])
    need = max_epoch_episodes(run.spawns, pop)
    if run.max_episodes < need:
        raise ConfigError(f"max_episodes: expected at least one epoch's {need} episodes ({key} = {pop} x the "
                          f"training spawns, validation included), got {run.max_episodes}")


def population_of(opt: Any) -> tuple[str, int]:
    for key in ("popsize", "population_size", "batch_size"):
        if hasattr(opt, key):
            return f"optimizer.{key}", int(getattr(opt, key))
    return "optimizer", 1


def estimate(configs: dict[str, Any], cores: int | None = None, spawns: int = 1) -> dict[str, Any]:
    """Memory (bytes) and compiled work of one epoch, from the run's sizes. `host_memory` is
    what the process that runs the loop holds (every episode's fitness series, the genomes, the
    recorded episode); `task_memory` what one episode task holds where it runs; `core_seconds`
    the compiled work on one core, linear in agents x ticks (the cell-list grid from 36 agents:
    `AGENT_TICK_SECONDS`, plus the controller's own part); `spawns`: the training spawns every
    candidate is scored on in an epoch."""
    from swarmlab.core import registry

    world = registry.worlds.build(configs["world"])
    n, ticks = world.n_agents, world.ticks
    pop_key, pop = population_of(configs["optimizer"])
    fitness_cls = registry.fitnesses.entry(configs["fitness"].name).cls
    features = int(getattr(fitness_cls, "n_features", 2) or 2)
    jobs = pop * spawns
    series = jobs * ticks * features * 8  # the per-tick fitness series of every episode
    reduce_tmp = series  # the fitness reduction and the result copies
    trajectory = ticks * n * 4 * 8  # the recorded episode of the figure
    genomes = pop * 2048  # a genome, its history entry and the optimiser's bookkeeping
    cores = cores or os.cpu_count() or 1
    per_job = n * 100 * 8  # an episode's arrays, the sensor's grid and the collisions' neighbour list
    controller_cls = registry.controllers.entry(configs["controller"].name).cls
    cost = getattr(controller_cls, "cost", None)  # the controller's own part (a network's processor state)
    cost = cost(configs, n) if cost is not None else {}
    per_job += int(cost.get("task_bytes", 0))
    genomes += pop * int(cost.get("genome_bytes", 0))
    opt = configs["optimizer"]
    sizes = {f"optimizer.{k}": int(getattr(opt, k)) for k in NETWORK_SIZES
             if isinstance(getattr(opt, k, None), int) and not isinstance(getattr(opt, k), bool)}
    networks = pop * (sizes.get("optimizer.starting_nodes", 0) + sizes.get("optimizer.starting_edges", 0))
    genomes += networks * NETWORK_ITEM_BYTES
    breeding = (networks + pop * sizes.get("optimizer.num_mutations", 0)) * NETWORK_ITEM_SECONDS  # one process
    host = series + reduce_tmp + trajectory + genomes
    work = jobs * ticks * n * (AGENT_TICK_SECONDS + float(cost.get("agent_tick_seconds", 0.0)))
    return {"memory": host + per_job * cores, "host_memory": host, "task_memory": per_job, "core_seconds": work,
            "seconds": work / cores, "population_key": pop_key, "population": pop, "agents": n, "ticks": ticks,
            "spawns": spawns, "network_sizes": sizes, "network_bytes": networks * NETWORK_ITEM_BYTES,
            "breeding_seconds": breeding}


def _size(b: float) -> str:
    for unit in ("B", "KB", "MB", "GB", "TB", "PB"):
        if b < 1000 or unit == "PB":
            return f"{b:.3g} {unit}"
        b /= 1000
    return f"{b:.3g} PB"


def launcher_node(cfg: DictConfig | None) -> dict[str, Any] | None:
    """The node a batch launcher runs each job on (hydra-submitit's SLURM launcher: its
    cpus_per_task and mem_gb), or None when jobs run on this machine."""
    try:
        launcher = cfg.hydra.launcher if cfg is not None and "hydra" in cfg else None
        target = str(launcher.get("_target_", "")) if launcher is not None else ""
    except Exception:
        return None
    if "SlurmLauncher" not in target:
        return None
    cores = int(launcher.get("cpus_per_task") or 1) * int(launcher.get("tasks_per_node") or 1)
    mem_gb = launcher.get("mem_gb")
    return {"cores": cores, "memory": None if mem_gb is None else float(mem_gb) * 1e9, "task_memory": None,
            "where": f"a SLURM node of hydra.launcher.cpus_per_task = {launcher.get('cpus_per_task')}"}


def capacity(configs: dict[str, Any], cfg: DictConfig | None = None) -> dict[str, Any]:
    """Where the epoch's episodes run: cores, the memory of the process that runs the loop, and
    the memory of one worker (`task_memory`, None: the same machine). The evaluator says
    (`capacity` of its class: a dask cluster's workers, the jobs of a SLURM-backed cluster),
    else the launcher's node, else this machine."""
    from swarmlab.core import registry

    ev = configs["evaluator"]
    node = launcher_node(cfg)
    host = node or {"cores": os.cpu_count() or 1, "memory": available_memory(), "task_memory": None,
                    "where": "this machine"}
    own = getattr(registry.evaluators.entry(ev.name).cls, "capacity", None)
    place = own(ev) if own is not None else None
    if not place:
        return dict(host)
    out = dict(host)
    out.update({k: v for k, v in place.items() if v is not None or k == "task_memory"})
    if place.get("on_host"):  # a pool on the node that runs the loop: its cores, the node's memory
        out["where"] = f"{place['where']} on {host['where']}"
    return out


def check_resources(configs: dict[str, Any], cfg: DictConfig | None = None, spawns: int = 1) -> None:
    place = capacity(configs, cfg)
    cores = place.get("cores")
    est = estimate(configs, cores, spawns)
    sizes = (f"{est['population_key']} = {est['population']} x training spawns (spawns.train, spawns.per_epoch): "
             f"{est['spawns']} x "
             f"world.ticks = {est['ticks']} x world.n_agents = {est['agents']}")
    # name the biggest factor first: that is what the user will want to lower
    factors = {est["population_key"]: est["population"] * est["spawns"], "world.ticks": est["ticks"],
               "world.n_agents": est["agents"]}
    field = max(factors, key=factors.get)
    skip = "; check_resources=false runs it anyway"
    net = est["network_sizes"]
    if net and (est["breeding_seconds"] > MAX_EPOCH_SECONDS or est["network_bytes"] > 0.8 * available_memory()):
        big = max(net, key=net.get)  # the optimiser's own sizes: the one that is out of bounds
        of = ", ".join(f"{k.split('.')[1]} = {v}" for k, v in net.items())
        raise ConfigError(f"{big}: {est['population_key']} = {est['population']} networks of {of} would take about "
                          f"{_size(est['network_bytes'])} and {est['breeding_seconds'] / 3600:.3g} h of breeding "
                          f"an epoch (at most {MAX_EPOCH_SECONDS / 3600:g} h and the memory here){skip}")
    if net and max(net.values()) * est["population"] * NETWORK_ITEM_BYTES > est["host_memory"] / 2:
        field = max(net, key=net.get)  # the networks dominate the loop's memory: name their size
    if place.get("task_memory") is None:  # the episodes run beside the loop: one budget for both
        need, have = est["memory"], place.get("memory")
    else:
        need, have = est["host_memory"], available_memory()  # the loop's process here; each task on a worker
        if est["task_memory"] > 0.8 * place["task_memory"]:
            raise ConfigError(f"world.n_agents: one episode of {est['agents']} agents needs about "
                              f"{_size(est['task_memory'])}; a worker of {place['where']} has "
                              f"{_size(place['task_memory'])}{skip}")
    if have is not None and need > 0.8 * have:
        raise ConfigError(f"{field}: an epoch of {sizes} needs about {_size(need)} of memory; "
                          f"{place['where']} has {_size(have)} available{skip}")
    if cores and est["seconds"] > MAX_EPOCH_SECONDS:
        raise ConfigError(f"{field}: an epoch of {sizes} would take about {est['seconds'] / 3600:.3g} h on "
                          f"{cores} cores of {place['where']} (at most {MAX_EPOCH_SECONDS / 3600:g} h){skip}")


# ---------------------------------------------------------------------------------------------- launcher
JOBLIB_BACKENDS = ("loky", "multiprocessing", "threading", "sequential", "dask")  # joblib's own and distributed's
JOBLIB_PREFER = ("processes", "threads")


def _positive_int(launcher, key: str, optional: bool = False, low: int = 1) -> None:
    value = launcher.get(key)
    if optional and value is None:
        return
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ConfigError(f"hydra.launcher.{key}: expected an integer >= {low}{' (or null)' if optional else ''}, "
                          f"got {value!r}")


def check_launcher(launcher, choice: str | None = None) -> None:
    """The launcher's own settings (joblib's, submitit's), before any job starts: Hydra hands them
    to the launcher unchecked, which ignores some (an unknown backend) and fails on others only
    after the sweep began. A SLURM launcher needs SLURM here (`sbatch` on PATH)."""
    import re
    import shutil

    if launcher is None:
        return
    target = str(launcher.get("_target_", ""))
    if "JoblibLauncher" in target:
        n_jobs = launcher.get("n_jobs")
        if n_jobs is not None and (isinstance(n_jobs, bool) or not isinstance(n_jobs, int) or n_jobs == 0):
            raise ConfigError(f"hydra.launcher.n_jobs: expected a non-zero integer (-1: every core), got {n_jobs!r}")
        backend = launcher.get("backend")
        if backend is not None and backend not in JOBLIB_BACKENDS:
            raise ConfigError(f"hydra.launcher.backend: expected one of {', '.join(JOBLIB_BACKENDS)} (or null), "
                              f"got {backend!r}")
        prefer = launcher.get("prefer")
        if prefer is not None and prefer not in JOBLIB_PREFER:
            raise ConfigError(f"hydra.launcher.prefer: expected processes or threads (or null), got {prefer!r}")
        if launcher.get("require") not in (None, "sharedmem"):
            raise ConfigError(f"hydra.launcher.require: expected sharedmem (or null), got {launcher.get('require')!r}")
        pre = str(launcher.get("pre_dispatch"))
        if not (pre == "all" or re.fullmatch(r"\s*(\d+\s*\*\s*)?n_jobs\s*", pre) or (pre.isdigit() and int(pre) >= 1)):
            raise ConfigError(f"hydra.launcher.pre_dispatch: expected all, a positive integer or an expression "
                              f"such as 2*n_jobs, got {pre!r}")
        batch = str(launcher.get("batch_size"))
        if not (batch == "auto" or (batch.isdigit() and int(batch) >= 1)):
            raise ConfigError(f"hydra.launcher.batch_size: expected auto or a positive integer, got {batch!r}")
    if target.endswith(("SlurmLauncher", "LocalLauncher")) and "timeout_min" in launcher:  # submitit's queues
        _positive_int(launcher, "timeout_min")
        _positive_int(launcher, "cpus_per_task", optional=True)
        _positive_int(launcher, "tasks_per_node")
        _positive_int(launcher, "nodes")
        _positive_int(launcher, "gpus_per_node", optional=True, low=0)
        mem = launcher.get("mem_gb")
        if mem is not None and (isinstance(mem, bool) or not isinstance(mem, (int, float)) or not mem > 0):
            raise ConfigError(f"hydra.launcher.mem_gb: expected a positive number of GB (or null), got {mem!r}")
        if "array_parallelism" in launcher:
            _positive_int(launcher, "array_parallelism")
        if "max_num_timeout" in launcher:
            _positive_int(launcher, "max_num_timeout", low=0)
    if target.endswith("SlurmLauncher") and shutil.which("sbatch") is None:
        raise ConfigError(f"hydra/launcher={choice or 'slurm'}: no SLURM here (sbatch is not on PATH); submit from "
                          f"the cluster's login node, or run the sweep here with hydra/launcher=joblib")


# ---------------------------------------------------------------------------------------------- store
# filesystems whose file locking SQLite cannot rely on (https://www.sqlite.org/faq.html#q5)
NETWORK_FILESYSTEMS = ("nfs", "nfs4", "cifs", "smb3", "smbfs", "lustre", "gpfs", "beegfs", "ceph", "glusterfs",
                       "fuse.sshfs", "fuse.glusterfs", "fuse.ceph", "9p", "afs", "panfs", "wekafs")
_WARNED: set[str] = set()


def warn_network_store(reporter: Any) -> None:
    """One line on stderr when the MLflow store is a SQLite file on a network filesystem: its
    locking is not safe there for runs on several machines; a tracking server is."""
    import sys

    from swarmlab.run import tracking

    db = tracking._sqlite_path(tracking.resolve_uri(reporter))
    if db is None:
        return
    kind = filesystem_type(db.parent if db.parent.exists() else Path.cwd())
    if kind in NETWORK_FILESYSTEMS and str(db) not in _WARNED:
        _WARNED.add(str(db))
        print(f"swarmlab: warning: reporter.mlflow: the SQLite store {db} is on a network filesystem ({kind}), where "
              f"SQLite's locking is unsafe for runs on several machines; use a tracking server "
              f"(reporter.mlflow.tracking_uri=http://HOST:5000, docs/running-at-scale.md)", file=sys.stderr)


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
    run = check_run_values(cfg)
    spawns = run.spawns
    configs = component_configs(cfg)
    check_consistency(configs, spawns.seeds("train"))
    check_budget(run, configs)
    ev_check = getattr(registry.evaluators.entry(configs["evaluator"].name).cls, "check", None)  # optional
    if ev_check is not None:
        ev_check(configs["evaluator"])  # a cluster's scheduler answers
    if cfg.get("check_resources", True):
        check_resources(configs, cfg, len(spawns.seeds("train")) + spawns.per_epoch)
    for reporter in (configs.get("reporter") or {}).values():  # each reporter's own quick checks (a store)
        check = getattr(registry.reporters.entry(reporter.name).cls, "check", None)  # optional (contract)
        if check is not None:
            check(reporter)
        if reporter.name == "mlflow":
            warn_network_store(reporter)
    check_resume(cfg)
    check_run_dir(cfg)
    return configs
