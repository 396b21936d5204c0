"""Evaluators: where the compiled batches run.

- local: one compiled call on this machine's cores (numba threads);
- joblib: the population split into chunks over a process pool;
- dask: the same chunks through joblib's dask backend, on a `dask.distributed`
  scheduler given by address, or on a LocalCluster started for the run.
Every (candidate, spawn) episode is independent and deterministic, so all three give
the same fitnesses to the bit.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmlab.core.contracts import Evaluator
from swarmlab.core.episode import EpisodeResult
from swarmlab.core.errors import check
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


def _run_chunk(spec, genomes, spawn_seeds, record, threads):
    from swarmlab.core.assembly import episode_from_spec

    _set_threads(threads)
    return episode_from_spec(spec).run(genomes, spawn_seeds, record=record)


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


@dataclass
class DaskConfig:
    name: str = "dask"
    address: str | None = None  # scheduler address; None starts a LocalCluster for the run
    n_workers: int = 2  # LocalCluster only
    threads_per_job: int = 1
    chunks: int = 0  # 0: one chunk per worker

    def __post_init__(self) -> None:
        check(self.n_workers >= 1, "evaluator.n_workers", "a positive integer", self.n_workers)
        check(self.threads_per_job >= 1, "evaluator.threads_per_job", "a positive integer", self.threads_per_job)
        check(self.chunks >= 0, "evaluator.chunks", "a non-negative integer (0 = one per worker)", self.chunks)


@evaluators.register("dask", DaskConfig)
class DaskEvaluator(JoblibEvaluator):
    def __init__(self, cfg: DaskConfig, **_):
        self.cfg = cfg
        try:
            from distributed import Client, LocalCluster
        except ImportError as exc:
            raise ImportError("evaluator=dask needs `pip install 'swarmlab[dask]'` (dask.distributed)") from exc
        if cfg.address:
            self.cluster = None
            self.client = Client(cfg.address)
        else:
            self.cluster = LocalCluster(n_workers=cfg.n_workers, threads_per_worker=1, processes=True,
                                        host="127.0.0.1", dashboard_address=None)
            self.client = Client(self.cluster)

    def _backend(self):
        import joblib

        return joblib.parallel_config(backend="dask")

    def _n_chunks(self) -> int:
        return self.cfg.chunks or max(1, len(self.client.scheduler_info()["workers"]))

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()
