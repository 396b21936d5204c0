"""Evaluators: where the compiled batches run.

- local: one compiled call on this machine's cores (numba threads);
- joblib: the population split into chunks over a process pool;
- dask: the same chunks through joblib's dask backend, on a `dask.distributed`
  scheduler given by address, or on a LocalCluster started for the run.
Every (candidate, spawn) episode is independent and deterministic, so all three give
the same fitnesses to the bit.
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field

import numpy as np

from swarmlab.core.contracts import Evaluator
from swarmlab.core.episode import EpisodeResult
from swarmlab.core.errors import ConfigError, check, check_finite, one_line
from swarmlab.core.registry import evaluators


def _set_threads(threads: int) -> None:
    import numba

    numba.set_num_threads(threads if threads > 0 else numba.config.NUMBA_NUM_THREADS)


@dataclass
class LocalConfig:
    name: str = "local"
    threads: int = 0  # 0: every core

    def __post_init__(self) -> None:
        check(self.threads >= 0, "evaluator.threads", "a non-negative integer (0 = all cores)", self.threads)


@evaluators.register("local", LocalConfig)
class LocalEvaluator(Evaluator):
    def __init__(self, cfg: LocalConfig, **_):
        self.cfg = cfg
        _set_threads(cfg.threads)

    @classmethod
    def capacity(cls, cfg: LocalConfig) -> dict | None:
        """The cores the preflight estimate counts (`swarmlab.run.validate.capacity`)."""
        return {"cores": cfg.threads, "on_host": True, "where": f"evaluator.threads = {cfg.threads}"} \
            if cfg.threads else None

    def evaluate(self, episode, genomes, spawn_seeds=None, record=False) -> EpisodeResult:
        return episode.run(genomes, spawn_seeds, record=record)

def _concat(results: list[EpisodeResult]) -> EpisodeResult:
    traj = [r.trajectory for r in results]
    desc = [r.descriptors for r in results]
    return EpisodeResult(
        np.concatenate([r.scores for r in results]),
        np.concatenate([r.series for r in results]),
        None if any(t is None for t in traj) else np.concatenate(traj),
        None if any(d is None for d in desc) else np.concatenate(desc),
    )


# numba's workqueue threading layer (the fallback without OpenMP or TBB) aborts the process when
# two threads launch parallel kernels at once; a dask worker runs one chunk per thread
_WORKQUEUE = threading.Lock()


def _run_chunk(spec, genomes, spawn_seeds, record, threads):
    import contextlib

    import numba

    from swarmlab.core.assembly import episode_from_spec

    _set_threads(threads)
    episode = episode_from_spec(spec)
    try:
        safe = numba.threading_layer() != "workqueue"
    except ValueError:  # no numba parallel loop has run in this process (the episode kernel has none:
        safe = True  # its threads are Python's, swarmlab.core.episode.run_threads), so none can abort
    with contextlib.nullcontext() if safe else _WORKQUEUE:
        return episode.run(genomes, spawn_seeds, record=record)


@dataclass
class JoblibConfig:
    name: str = "joblib"
    n_jobs: int = 2
    threads_per_job: int = 1
    backend: str = "loky"

    def __post_init__(self) -> None:
        check(self.n_jobs >= 1, "evaluator.n_jobs", "a positive integer", self.n_jobs)
        check(self.backend in ("loky", "multiprocessing", "threading", "sequential", "dask"), "evaluator.backend",
              "one of loky, multiprocessing, threading, sequential, dask", self.backend)
        check(self.threads_per_job >= 1, "evaluator.threads_per_job", "a positive integer", self.threads_per_job)


@evaluators.register("joblib", JoblibConfig)
class JoblibEvaluator(Evaluator):
    def __init__(self, cfg: JoblibConfig, **_):
        self.cfg = cfg

    @classmethod
    def capacity(cls, cfg: JoblibConfig) -> dict:
        return {"cores": cfg.n_jobs * cfg.threads_per_job, "on_host": True,
                "where": f"evaluator.n_jobs = {cfg.n_jobs} x threads_per_job = {cfg.threads_per_job}"}

    def _backend(self):
        import joblib

        return joblib.parallel_config(backend=self.cfg.backend)

    def _n_chunks(self) -> int:
        return self.cfg.n_jobs

    def evaluate(self, episode, genomes, spawn_seeds=None, record=False) -> EpisodeResult:
        import joblib

        chunks = [list(c) for c in np.array_split(np.arange(len(genomes)), self._n_chunks()) if len(c)]
        with self._backend():
            results = joblib.Parallel(n_jobs=len(chunks))(
                joblib.delayed(_run_chunk)(episode.spec, [genomes[i] for i in c], spawn_seeds, record,
                                           self.cfg.threads_per_job)
                for c in chunks
            )
        return _concat(results)


# ------------------------------------------------------------------------------------------------ dask
CLUSTERS = ("local", "slurm", "jobqueue_local")
JOB_MEMORY = "4GB"  # a dask-jobqueue job's memory unless evaluator.jobqueue.memory says


@dataclass
class DaskConfig:
    name: str = "dask"
    address: str | None = None  # a running scheduler (tcp://host:8786); None starts `cluster` for the run
    cluster: str = "local"  # without address: local (a LocalCluster), slurm (dask-jobqueue), jobqueue_local
    n_workers: int = 2  # workers of the cluster started for the run (SLURM: one job each)
    threads_per_job: int = 1  # numba threads of one chunk
    chunks: int = 0  # 0: one chunk per threads_per_job worker threads, over every worker
    timeout: float = 30.0  # seconds to reach the scheduler, and to wait for a first worker or a lost one's return
    jobqueue: dict = field(default_factory=dict)  # slurm / jobqueue_local: keyword arguments of the cluster
    cache_dir: str | None = None  # slurm / jobqueue_local: a shared numba cache root, one folder per CPU model

    def __post_init__(self) -> None:
        check(self.n_workers >= 1, "evaluator.n_workers", "a positive integer", self.n_workers)
        check(self.threads_per_job >= 1, "evaluator.threads_per_job", "a positive integer", self.threads_per_job)
        check(self.chunks >= 0, "evaluator.chunks", "a non-negative integer (0 = every worker thread)", self.chunks)
        check_finite("evaluator.timeout", self.timeout, "a positive number of seconds", 0, None, low_open=True)
        check(self.cluster in CLUSTERS, "evaluator.cluster", f"one of {', '.join(CLUSTERS)}", self.cluster)
        check(self.address is None or isinstance(self.address, str) and ":" in self.address,
              "evaluator.address", "a scheduler address such as tcp://host:8786", self.address)
        check(isinstance(self.jobqueue, dict) or hasattr(self.jobqueue, "items"), "evaluator.jobqueue",
              "a mapping of dask-jobqueue cluster arguments", self.jobqueue)


class ClusterError(ConfigError):
    """The dask cluster cannot run the population (unreachable, no workers, lost them all)."""


def scheduler_reachable(address: str, timeout: float) -> None:
    """A TCP connection to the scheduler's port within `timeout`, without a dask handshake:
    cheap enough for every job of a sweep, and it fails before any run directory exists."""
    import socket

    scheme, _, rest = address.rpartition("://")
    if scheme not in ("", "tcp", "tls"):
        return  # inproc, ucx, ...: the client's own connection says
    host, _, port = rest.rpartition(":")
    host = host.strip("[]")
    if not host or not port.isdigit():
        raise ConfigError(f"evaluator.address: expected a scheduler address such as tcp://host:8786, got {address!r}")
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as exc:
        reason = "timed out" if isinstance(exc, TimeoutError) else (exc.strerror or type(exc).__name__)
        raise ClusterError(f"evaluator.address: no dask scheduler answers at {address} within "
                           f"evaluator.timeout = {timeout:g} s ({reason}); start one (`dask scheduler`) or fix "
                           f"the address") from None


def plugin_bundle() -> dict[str, bytes]:
    """The plugin directories' Python sources (`swarmlab.core.plugins.plugin_dirs`), by path
    relative to their directory: what a worker that was started elsewhere needs to import them."""
    from swarmlab.core.plugins import plugin_dirs

    files: dict[str, bytes] = {}
    for d in plugin_dirs():
        for path in sorted(d.rglob("*.py")):
            rel = path.relative_to(d)
            if any(part.startswith((".", "_")) and part != "__init__.py" for part in rel.parts) or "conf" in rel.parts:
                continue
            files.setdefault(rel.as_posix(), path.read_bytes())  # the first directory wins, as on import
    return files


_CAPACITY: dict = {}  # address -> what its scheduler listed: once per process (a sweep's jobs share it)


def _cluster_capacity(address: str, timeout: float, threads_per_job: int) -> dict:
    key = (address, threads_per_job)
    if key not in _CAPACITY:
        import distributed

        scheduler_reachable(address, timeout)
        try:
            with distributed.Client(address, timeout=timeout) as client:
                workers = list(client.scheduler_info(n_workers=-1).get("workers", {}).values())
        except Exception as exc:
            raise ClusterError(f"evaluator.address: cannot connect to the dask scheduler at {address} within "
                               f"evaluator.timeout = {timeout:g} s ({type(exc).__name__})") from None
        slots = [max(1, int(w.get("nthreads", 1)) // threads_per_job) for w in workers]
        memory = [(w.get("memory_limit") or float("inf")) / s for w, s in zip(workers, slots)]
        _CAPACITY[key] = {
            "cores": sum(int(w.get("nthreads", 1)) for w in workers) or None,  # none yet: may join later
            "task_memory": min(memory, default=float("inf")),
            "where": f"the dask cluster at {address} ({len(workers)} workers)"}
    return _CAPACITY[key]


def _worker_threads(info: dict) -> list[int]:
    return [int(w.get("nthreads", 1) or 1) for w in info.get("workers", {}).values()]


@evaluators.register("dask", DaskConfig)
class DaskEvaluator(Evaluator):
    """Chunks of the population as dask futures. A worker lost mid-epoch is survived (the
    scheduler runs its chunks again elsewhere); a cluster left with no worker for
    `evaluator.timeout` seconds ends the run in one line instead of waiting for ever."""

    def __init__(self, cfg: DaskConfig, **_):
        self.cfg = cfg
        self.cluster = self.client = None
        try:
            import distributed
        except ImportError:
            raise ConfigError("evaluator=dask: needs `pip install 'swarmlab[dask]'` (dask.distributed)") from None
        if cfg.address:
            scheduler_reachable(cfg.address, cfg.timeout)
            where = cfg.address
            try:
                self.client = distributed.Client(cfg.address, timeout=cfg.timeout)
            except Exception as exc:  # a refused or garbled handshake: whatever answers is no scheduler
                raise ClusterError(f"evaluator.address: cannot connect to the dask scheduler at {cfg.address} "
                                   f"within evaluator.timeout = {cfg.timeout:g} s ({type(exc).__name__})") from None
        else:
            self.cluster = self._start_cluster()
            where = f"the {cfg.cluster} cluster started for the run"
            self.client = distributed.Client(self.cluster)
        try:
            self.client.wait_for_workers(1, timeout=cfg.timeout)
        except (TimeoutError, OSError):
            self.close()
            raise ClusterError(f"evaluator.address: {where} has no worker after evaluator.timeout = "
                               f"{cfg.timeout:g} s; start workers (`dask worker {cfg.address or 'ADDRESS'}`)") from None
        files = plugin_bundle()
        if files:
            from swarmlab.components.dask_workers import ShipPlugins  # distributed only when dask is used

            try:
                self.client.register_plugin(ShipPlugins(files))
            except ConfigError as exc:
                self.close()
                raise ClusterError(f"evaluator: a dask worker refused the plugins: {exc}") from None

    @classmethod
    def check(cls, cfg: DaskConfig) -> None:
        """Before any run directory exists: the scheduler answers within evaluator.timeout."""
        if cfg.address:
            scheduler_reachable(cfg.address, cfg.timeout)

    @classmethod
    def capacity(cls, cfg: DaskConfig) -> dict:
        """The cores and per-chunk memory of where the chunks run: a running cluster's workers
        as its scheduler lists them now, the SLURM jobs of a cluster started for the run, or the
        LocalCluster's workers on the node that runs the loop."""
        if cfg.address:
            return _cluster_capacity(cfg.address, cfg.timeout, cfg.threads_per_job)
        cores = cfg.n_workers * cfg.threads_per_job
        if cfg.cluster == "local":
            return {"cores": cores, "on_host": True,
                    "where": f"a LocalCluster of evaluator.n_workers = {cfg.n_workers} x threads_per_job = "
                             f"{cfg.threads_per_job}"}
        from dask.utils import parse_bytes

        job_cores = int((cfg.jobqueue or {}).get("cores", cfg.threads_per_job))
        memory = parse_bytes(str((cfg.jobqueue or {}).get("memory", JOB_MEMORY)))
        slots = max(1, job_cores // cfg.threads_per_job)
        return {"cores": cfg.n_workers * job_cores, "task_memory": memory / slots,
                "where": f"evaluator.n_workers = {cfg.n_workers} {cfg.cluster} jobs of {job_cores} cores"}

    def _start_cluster(self):
        cfg = self.cfg
        if cfg.cluster == "local":
            # The scheduler's HTTP server (health, metrics; the dashboard when bokeh is installed)
            # always starts: dashboard_address=None means *the default port*, 8787, on every
            # interface of `host`. Pin it to loopback on a free port and serve no routes.
            import dask
            from distributed import LocalCluster

            with dask.config.set({"distributed.scheduler.http.routes": [], "distributed.worker.http.routes": []}):
                return LocalCluster(n_workers=cfg.n_workers, threads_per_worker=cfg.threads_per_job, processes=True,
                                    host="127.0.0.1", dashboard_address="127.0.0.1:0")
        return jobqueue_cluster(cfg)

    def _n_chunks(self) -> int:
        if self.cfg.chunks:
            return self.cfg.chunks
        threads = _worker_threads(self.client.scheduler_info(n_workers=-1))
        return max(1, sum(max(1, t // self.cfg.threads_per_job) for t in threads))

    def evaluate(self, episode, genomes, spawn_seeds=None, record=False) -> EpisodeResult:
        from distributed import wait

        chunks = [list(c) for c in np.array_split(np.arange(len(genomes)), self._n_chunks()) if len(c)]
        futures = [self.client.submit(_run_chunk, episode.spec, [genomes[i] for i in c], spawn_seeds, record,
                                      self.cfg.threads_per_job, pure=False) for c in chunks]
        alone_since = None  # when the cluster last had no worker
        while True:
            try:
                wait(futures, timeout=min(1.0, self.cfg.timeout))
                break
            except TimeoutError:  # not all finished yet: is anyone left to finish them?
                pass
            if self.client.scheduler_info().get("workers"):
                alone_since = None
                continue
            now = time.monotonic()
            alone_since = alone_since or now
            if now - alone_since > self.cfg.timeout:
                unfinished = sum(not f.done() for f in futures)  # counted before cancelling marks them done
                self.client.cancel(futures)
                raise ClusterError(f"evaluator.address: the dask cluster ({self._where()}) lost all its workers "
                                   f"and none came back within evaluator.timeout = {self.cfg.timeout:g} s; "
                                   f"{unfinished} of {len(futures)} chunks unfinished")
        try:
            return _concat(self.client.gather(futures))
        except ConfigError:
            raise
        except Exception as exc:  # a chunk that failed on every worker it was tried on (KilledWorker, ...)
            raise ClusterError(f"evaluator: a chunk failed on the dask cluster ({self._where()}): "
                               f"{type(exc).__name__}: {one_line(exc)}") from None

    def _where(self) -> str:
        return self.cfg.address or f"the {self.cfg.cluster} cluster started for the run"

    def close(self) -> None:
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def jobqueue_kwargs(cfg: DaskConfig) -> dict:
    """The dask-jobqueue cluster's arguments: `evaluator.jobqueue` (cores, memory, walltime,
    queue, account, job_extra_directives, ...) over swarmlab's defaults. A job's environment is
    in its script, explicitly, not inherited from the login node: this Python, numba's thread
    count, and (with `evaluator.cache_dir` on a shared filesystem) the numba cache root, which
    every process keys by its CPU model (`swarmlab.cache_key`)."""
    import shlex
    import sys

    kwargs = dict(cfg.jobqueue or {})
    kwargs.setdefault("cores", cfg.threads_per_job)
    kwargs.setdefault("processes", 1)
    kwargs.setdefault("memory", JOB_MEMORY)
    kwargs.setdefault("python", sys.executable)
    # the scheduler runs here; its HTTP server on a free port (never a fixed 8787 for each run)
    kwargs.setdefault("scheduler_options", {"dashboard_address": ":0"})
    if cfg.cluster == "slurm":
        prologue = list(kwargs.pop("job_script_prologue", []) or [])
        threads = max(1, int(kwargs["cores"]) // int(kwargs["processes"]))
        prologue.append(f"export NUMBA_NUM_THREADS={threads}")
        if cfg.cache_dir:
            prologue.append(f"export SWARMLAB_CACHE_DIR={shlex.quote(str(cfg.cache_dir))}")
        kwargs["job_script_prologue"] = prologue
    else:  # dask-jobqueue's local jobs run the script's last line without a shell: they inherit this environment
        kwargs["scheduler_options"] = {"dashboard_address": "127.0.0.1:0", "host": "127.0.0.1",
                                       **kwargs["scheduler_options"]} if "host" not in kwargs["scheduler_options"] \
            else kwargs["scheduler_options"]
    return kwargs


def jobqueue_cluster(cfg: DaskConfig):
    """A dask-jobqueue cluster for the run's population: `evaluator.cluster=slurm` submits
    `evaluator.n_workers` SLURM jobs of one worker each (`jobqueue_kwargs`); `jobqueue_local`
    runs the same job machinery as local processes (dask-jobqueue's LocalCluster)."""
    try:
        import dask_jobqueue
        import dask_jobqueue.local
    except ImportError:
        raise ConfigError(f"evaluator.cluster={cfg.cluster}: needs `pip install 'swarmlab[slurm]'` "
                          f"(dask-jobqueue)") from None
    cls = dask_jobqueue.SLURMCluster if cfg.cluster == "slurm" else dask_jobqueue.local.LocalCluster
    try:
        cluster = cls(**jobqueue_kwargs(cfg))
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"evaluator.jobqueue: {one_line(exc)}") from None
    cluster.scale(jobs=cfg.n_workers)
    return cluster
