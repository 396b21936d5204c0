"""Test plugin (fitness): the mean distance of the robots from the origin."""
from dataclasses import dataclass

import numpy as np
from numba import njit

from swarmlab.core.contracts import Fitness
from swarmlab.core.registry import fitnesses


@dataclass
class MeanRadiusConfig:
    name: str = "mean_radius"
    window: int = 30


@fitnesses.register("mean_radius", MeanRadiusConfig)
class MeanRadius(Fitness):
    kernel_module = __name__
    n_features = 1

    def reduce(self, series):
        return series[..., -self.cfg.window:, 0].mean(axis=-1)


@njit(cache=True)
def tick(p, x, y, hx, hy, n, out):
    out[0] = np.sqrt(x * x + y * y).mean()
