"""A misbehaving fitness plugin for the bad-input corpus (tests/test_bad_inputs_corpus.py)."""
from dataclasses import dataclass

import numpy as np
from numba import njit

from swarmlab.core.contracts import Fitness
from swarmlab.core.registry import fitnesses


@dataclass
class Config:
    name: str = "no_features"
    window: int = 30


@fitnesses.register("no_features", Config)
class Bad(Fitness):
    kernel_module = __name__
    n_features = 0
    feature_names = ("f",)

    def __init__(self, cfg, world=None, **_):
        self.cfg = cfg

    def kernel_params(self):
        return np.zeros(1)

    def reduce(self, series):
        return series[..., -1, 0]


@njit(cache=True)
def tick(p, x, y, hx, hy, n, out):
    out[0] = x[0]
