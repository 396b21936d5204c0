"""Misbehaving fitness plugins for the bad-input corpus (tests/test_bad_inputs_corpus.py): each
reduction goes wrong in its own way. They share one compiled tick (this module's), so the
episode kernel compiles once for all of them."""
from dataclasses import make_dataclass

import numpy as np
from numba import njit

from swarmlab.core.contracts import Fitness
from swarmlab.core.registry import fitnesses


def _fitness(name: str, reduce):
    config = make_dataclass(f"{name}_config", [("name", str, name), ("window", int, 30)])

    class Bad(Fitness):
        kernel_module = __name__
        n_features = 1
        feature_names = ("f",)

        def __init__(self, cfg, world=None, **_):
            self.cfg = cfg

        def kernel_params(self):
            return np.zeros(1)

    Bad.reduce = reduce
    Bad.__name__ = Bad.__qualname__ = name.title().replace("_", "")
    fitnesses.register(name, config)(Bad)


def _raise(self, series):
    raise RuntimeError("reduce failed")


_fitness("nan_fitness", lambda self, series: np.full(series.shape[:-2], np.nan))
_fitness("inf_fitness", lambda self, series: np.full(series.shape[:-2], np.inf))
_fitness("reduce_raises", _raise)
_fitness("wrong_shape", lambda self, series: np.zeros(3))


@njit(cache=True)
def tick(p, x, y, hx, hy, n, out):
    out[0] = x[0]
