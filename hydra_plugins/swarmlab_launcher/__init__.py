"""A submitit launcher whose jobs carry only their overrides: thousands of jobs in one sbatch.

hydra-submitit-launcher pickles, for every job, the launcher itself (the composed config,
Hydra's config loader and its callbacks) and a deep copy of Hydra's global state
(`Singleton.get_state()`: the ConfigStore with every schema, the plugin registry, the
resolvers). That is ~0.3 s a job, so a 10,000-job array spends almost an hour before its one
`sbatch`. Here the sweep's shared part is written once, as YAML, beside the jobs
(`<submitit_folder>/sweep-<first job>.yaml`: the config name, Hydra's own overrides, the
config search path, the task function's import name and the values of the cached resolvers
such as `now`); each job is a `SweepJob` of a few hundred bytes: that file's path, the job's
overrides and number. On the node the job composes its config from them, as Hydra's
`load_sweep_config` does in the existing launcher, and runs it with Hydra's `run_job`: the
same job directory, `.hydra/` files, callbacks, MLflow child run and return value.

Everything else is submitit's: the job array (`submit_array`, one `sbatch`), the array's
parallelism, requeue on a time limit or preemption (`SweepJob.checkpoint`: the same job is
submitted again, up to `max_num_timeout` times, and the run resumes from its checkpoint in
the same directory, since `now` is read from the sweep file), and the results sent back.

Selected by `hydra/launcher=slurm` (conf/hydra/launcher/slurm.yaml) and, for one machine,
`hydra/launcher=slurm_local` (submitit's local executor, the same jobs). The config schema is
hydra-submitit-launcher's, so every `hydra.launcher.*` setting works unchanged.
"""
from __future__ import annotations

import logging
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hydra.core.utils import JobReturn, filter_overrides
from hydra.plugins.launcher import Launcher
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig, OmegaConf

log = logging.getLogger(__name__)

# hydra-submitit-launcher's BaseQueueConf fields: passed to submitit without the executor prefix
BASE_PARAMS = {"submitit_folder", "timeout_min", "cpus_per_task", "gpus_per_node", "tasks_per_node", "mem_gb",
               "nodes", "name", "stderr_to_stdout"}
SCALARS = (str, int, float, bool)


def task_name(task_function: TaskFunction) -> str:
    """`module:qualname` of the task function, importable on the node. `python -m swarmlab`
    runs swarmlab/__main__.py as `__main__`: its spec names the real module."""
    module = task_function.__module__
    if module == "__main__":
        spec = getattr(sys.modules["__main__"], "__spec__", None)
        if spec is None or not spec.name:
            raise RuntimeError(f"the task function {task_function.__qualname__} lives in a script run by path; "
                               f"run it as a module (python -m ...) so the jobs can import it")
        module = spec.name
    return f"{module}:{task_function.__qualname__}"


def import_task(name: str) -> TaskFunction:
    import importlib

    module, _, qualname = name.partition(":")
    obj: Any = importlib.import_module(module)
    for part in qualname.split("."):
        obj = getattr(obj, part)
    return obj


def resolver_cache(config: DictConfig) -> list[list[Any]]:
    """The cached resolvers' values (`now`, ...) as [resolver, args, value] rows: the jobs must see
    the sweep's own timestamp, also when a requeued job starts days later."""
    rows = []
    for resolver, entries in OmegaConf.get_cache(config).items():
        for args, value in entries.items():
            if isinstance(value, SCALARS) and all(isinstance(a, str) for a in args):
                rows.append([resolver, list(args), value])
    return rows


def numba_cache_is_automatic() -> bool:
    """Whether NUMBA_CACHE_DIR is the folder swarmlab picked for this machine's CPU (not the
    user's own): a job inherits the login node's environment, and must pick its node's."""
    import swarmlab

    auto = swarmlab.cache_root() / "numba" / swarmlab.source_key() / swarmlab.cpu_key()
    return os.environ.get("NUMBA_CACHE_DIR") == str(auto)


def write_sweep_state(path: Path, config: DictConfig, loader, task_function: TaskFunction) -> None:
    from hydra.core.utils import JobRuntime

    state = {
        "config_name": config.hydra.job.config_name,
        "hydra_overrides": list(OmegaConf.to_container(config.hydra.overrides.hydra)),
        "search_path": [[e.provider, e.path] for e in loader.get_search_path().get_path()],
        "task_function": task_name(task_function),
        "task_name": JobRuntime.instance().get("name"),
        "resolver_cache": resolver_cache(config),
        "numba_cache_automatic": numba_cache_is_automatic(),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    OmegaConf.save(OmegaConf.create(state), tmp)
    os.replace(tmp, path)  # whole or absent: a job never reads half of it


class SweepJob:
    """One job of a sweep: the shared sweep file, this job's overrides and number. Small, so
    submitting 10,000 of them is writing 10,000 small files."""

    def __init__(self, state_path: str, overrides: list[str], job_num: int) -> None:
        self.state_path = state_path
        self.overrides = overrides
        self.job_num = job_num

    def __call__(self) -> JobReturn:
        import submitit
        from hydra._internal.callbacks import Callbacks
        from hydra._internal.config_loader_impl import ConfigLoaderImpl
        from hydra._internal.config_search_path_impl import ConfigSearchPathImpl
        from hydra.core.utils import JobRuntime, run_job, setup_globals
        from hydra.types import RunMode
        from omegaconf import open_dict

        state = OmegaConf.to_container(OmegaConf.load(self.state_path))
        if state["numba_cache_automatic"] and "swarmlab" not in sys.modules:
            os.environ.pop("NUMBA_CACHE_DIR", None)  # the login node's CPU folder: swarmlab picks this node's
        setup_globals()  # Hydra's resolvers (now, hydra, ...)
        task_function = import_task(state["task_function"])  # swarmlab.__main__: its resolvers
        from swarmlab.core.registry import load_components
        from swarmlab.run.sweep import warm_on_node

        load_components()  # the built-ins and plugins, and their schemas in Hydra's ConfigStore
        JobRuntime.instance().set("name", state["task_name"])
        search_path = ConfigSearchPathImpl()
        for provider, path in state["search_path"]:
            search_path.append(provider, path)
        loader = ConfigLoaderImpl(config_search_path=search_path)
        config = loader.load_configuration(config_name=state["config_name"],
                                           overrides=[*state["hydra_overrides"], *self.overrides],
                                           run_mode=RunMode.RUN)
        cache = OmegaConf.get_cache(config)
        for resolver, args, value in state["resolver_cache"]:  # the sweep's `now`, not the node's
            cache.setdefault(resolver, {})[tuple(args)] = value
        with open_dict(config.hydra.job) as job:
            job.id = submitit.JobEnvironment().job_id
            job.num = self.job_num
        warm_on_node(config)  # the first job per CPU model compiles the kernel, the others wait and load it
        return run_job(hydra_context=HydraContext(config_loader=loader, callbacks=Callbacks(config)),
                       task_function=task_function, config=config, job_dir_key="hydra.sweep.dir",
                       job_subdir_key="hydra.sweep.subdir")

    def checkpoint(self) -> Any:
        """Submitit's requeue on a time limit or preemption: the same job again. The run finds its
        directory (the sweep's `now`) with a checkpoint and resumes from it."""
        import submitit

        return submitit.helpers.DelayedSubmission(SweepJob(self.state_path, self.overrides, self.job_num))


class _SweepLauncher(Launcher):
    EXECUTOR = "abstract"

    def __init__(self, **params: Any) -> None:
        self.params = {k: OmegaConf.to_container(v, resolve=True) if OmegaConf.is_config(v) else v
                       for k, v in params.items()}
        self.config: DictConfig | None = None
        self.hydra_context: HydraContext | None = None
        self.task_function: TaskFunction | None = None

    def setup(self, *, hydra_context: HydraContext, task_function: TaskFunction, config: DictConfig) -> None:
        self.config, self.hydra_context, self.task_function = config, hydra_context, task_function

    def executor(self):
        """submitit's executor with the launcher's settings, as hydra-submitit-launcher builds it."""
        import submitit

        init = {"folder": self.params["submitit_folder"]}
        if "max_num_timeout" in self.params:
            init[f"{self.EXECUTOR}_max_num_timeout"] = self.params["max_num_timeout"]
        executor = submitit.AutoExecutor(cluster=self.EXECUTOR, **init)
        params = {k: v for k, v in self.params.items() if k not in ("submitit_folder", "max_num_timeout")}
        executor.update_parameters(**{k if k in BASE_PARAMS else f"{self.EXECUTOR}_{k}": v for k, v in params.items()})
        return executor

    def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> Sequence[JobReturn]:
        assert self.config is not None and self.hydra_context is not None and self.task_function is not None
        executor = self.executor()
        sweep_dir = Path(str(self.config.hydra.sweep.dir))  # resolves (and caches) `now` first
        sweep_dir.mkdir(parents=True, exist_ok=True)
        if "mode" in self.config.hydra.sweep:
            os.chmod(sweep_dir, mode=int(str(self.config.hydra.sweep.mode), 8))
        log.info(f"Submitit '{self.EXECUTOR}' sweep output dir : {sweep_dir}")
        folder = Path(str(self.params["submitit_folder"]))  # ${hydra.sweep.dir}/.submitit/%j
        while "%" in folder.name:
            folder = folder.parent
        state = (folder / f"sweep-{initial_job_idx}.yaml").resolve()
        write_sweep_state(state, self.config, self.hydra_context.config_loader, self.task_function)
        jobs = []
        for k, overrides in enumerate(job_overrides):
            log.info(f"\t#{initial_job_idx + k} : {' '.join(filter_overrides(overrides))}")
            jobs.append(SweepJob(str(state), list(overrides), initial_job_idx + k))
        submitted = executor.submit_array(jobs)  # one sbatch for the whole array
        return [j.results()[0] for j in submitted]


class SlurmLauncher(_SweepLauncher):
    EXECUTOR = "slurm"


class LocalLauncher(_SweepLauncher):
    EXECUTOR = "local"
    # what submitit's local executor reads (its AutoExecutor front takes timeout_min and setup only)
    LOCAL_PARAMS = ("timeout_min", "gpus_per_node", "tasks_per_node", "nodes", "signal_delay_s", "stderr_to_stdout",
                    "setup")

    def executor(self):
        import submitit

        executor = submitit.LocalExecutor(folder=self.params["submitit_folder"],
                                          max_num_timeout=int(self.params.get("max_num_timeout", 3)))
        executor.update_parameters(**{k: self.params[k] for k in self.LOCAL_PARAMS
                                      if self.params.get(k) is not None})
        return executor
