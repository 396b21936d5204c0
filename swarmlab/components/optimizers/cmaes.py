"""CMA-ES through pycma's ask / tell.

It speaks the optimiser contract (`swarmlab.core.contracts.Optimizer`), so the experiment
loop does not know which optimiser it drives. pycma minimises, so it is told -fitness.
"""
from __future__ import annotations

import pickle
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from swarmlab.core.contracts import Optimizer
from swarmlab.core.errors import check, check_finite
from swarmlab.core.registry import optimizers


# pycma's stop conditions in plain words (cma.CMAOptions() has them all)
STOP_MEANINGS = {
    "tolfunhist": "the best fitness of the recent epochs stopped changing",
    "tolfun": "the recent best and the whole population stopped changing",
    "tolflatfitness": "every candidate of the population scored the same",
    "tolstagnation": "the median fitness stopped improving",
    "tolx": "every step size fell below its tolerance",
    "tolconditioncov": "the search distribution became ill-conditioned",
    "maxiter": "pycma's own iteration limit",
    "maxfevals": "pycma's own evaluation limit",
}

@dataclass
class CMAESConfig:
    name: str = "cmaes"
    x0: float = 0.5  # initial mean, every gene
    sigma0: float = 0.2
    lower: float = 0.0
    upper: float = 1.0
    popsize: int = 100  # P
    log_files: bool = True  # pycma's outcmaes/ logs, kept in the run's output directory

    def __post_init__(self) -> None:
        check_finite("optimizer.lower", self.lower, "a finite bound", None)
        check_finite("optimizer.upper", self.upper, "a finite bound", None)
        check(self.lower < self.upper, "optimizer.lower", f"less than optimizer.upper = {self.upper}", self.lower)
        check_finite("optimizer.x0", self.x0, f"an initial mean in [optimizer.lower, optimizer.upper] = "
                     f"[{self.lower}, {self.upper}]", self.lower, self.upper)
        check_finite("optimizer.sigma0", self.sigma0, f"a positive finite step size, at most optimizer.upper - "
                     f"optimizer.lower = {self.upper - self.lower}", 0, self.upper - self.lower, low_open=True)
        check(self.popsize >= 2, "optimizer.popsize", "an integer >= 2", self.popsize)


def pycma_seed(seed: int) -> int:
    """pycma treats seed 0 (and None) as 'seed from the clock'; derive a non-zero seed instead."""
    return int(np.random.SeedSequence(seed).generate_state(1)[0] % (2**31 - 2)) + 1


def import_cma():
    """pycma, without two imports it makes at import time for parts swarmlab never uses:
    scipy.stats (a surrogate model's rank correlation, for which pycma has its own
    fallback) and matplotlib.pyplot (the interactive shortcuts of `cma.s`). They are most
    of the seconds `import cma` takes; later imports of either in this process are not
    affected."""
    if "cma" in sys.modules:
        return sys.modules["cma"]
    blocked = [m for m in ("scipy.stats", "matplotlib") if m not in sys.modules]
    for m in blocked:
        sys.modules[m] = None  # an ImportError, which pycma catches
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # cma.s: "Could not import matplotlib.pyplot"
            import cma
    finally:
        for m in blocked:
            if m in sys.modules and sys.modules[m] is None:
                del sys.modules[m]
    return cma


@optimizers.register("cmaes", CMAESConfig)
class CMAES(Optimizer):
    genome_kind = "vector"

    def __init__(self, cfg: CMAESConfig, controller, seed: int, output_dir: Path | None = None, **_):
        cma = import_cma()  # only when used

        self.cfg = cfg
        self.n_genes = controller.n_genes
        prefix = str(Path(output_dir) / "outcmaes") + "/" if (output_dir and cfg.log_files) else None
        opts = {
            "bounds": [cfg.lower, cfg.upper],
            "popsize": cfg.popsize,
            "seed": pycma_seed(seed),
            "verbose": -3 if prefix else -9,  # -3: no printing, but the log files are written
            "maxiter": np.inf,  # the experiment loop owns the epoch budget
        }
        if prefix:
            Path(prefix).mkdir(parents=True, exist_ok=True)
            opts["verb_filenameprefix"] = prefix
        else:
            opts["verb_log"] = 0
        self.es = cma.CMAEvolutionStrategy([cfg.x0] * self.n_genes, cfg.sigma0, opts)
        self._best: tuple[np.ndarray, float] | None = None

    def ask(self) -> list[np.ndarray]:
        return [np.asarray(x) for x in self.es.ask()]

    def tell(self, genomes, fitness) -> None:
        fitness = np.asarray(fitness, dtype=float)
        self.es.tell(genomes, list(-fitness))
        if self.cfg.log_files:
            self.es.logger.add()
        i = int(np.argmax(fitness))
        if self._best is None or fitness[i] > self._best[1]:
            self._best = (np.array(genomes[i]), float(fitness[i]))

    def stop(self) -> str | None:
        reasons = self.es.stop()
        return ",".join(sorted(reasons)) if reasons else None

    @classmethod
    def explain_stop(cls, reason: str) -> str:
        return "; ".join(f"{r}: {STOP_MEANINGS[r]}" for r in reason.split(",") if r in STOP_MEANINGS)

    @property
    def best(self) -> tuple[np.ndarray, float]:
        return self._best

    # pycma samples through numpy's global generator, so an exact resume restores it too
    def state(self) -> dict:
        return {"es": pickle.dumps(self.es), "best": self._best, "np_global": np.random.get_state()}

    def restore(self, state: dict) -> None:
        self.es = pickle.loads(state["es"])
        self._best = state["best"]
        np.random.set_state(state["np_global"])
