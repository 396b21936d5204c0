"""Example plugin: a dispersion fitness (agents spread out, each at `target` m from its
nearest neighbour). Registered exactly like the built-ins; its per-tick part is compiled
into the episode kernel.

    python -m swarmlab fitness=dispersion fitness.target=0.5
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from swarmlab.core.contracts import Fitness
from swarmlab.core.errors import check
from swarmlab.core.registry import fitnesses


@dataclass
class DispersionConfig:
    name: str = "dispersion"
    target: float = 0.5  # desired nearest-neighbour distance, m
    window: int = 450

    def __post_init__(self) -> None:
        check(self.target > 0, "fitness.target", "a positive distance in m", self.target)
        check(self.window >= 1, "fitness.window", "a positive number of ticks", self.window)


@fitnesses.register("dispersion", DispersionConfig)
class Dispersion(Fitness):
    kernel_module = __name__
    n_features = 1
    feature_names = ("nearest_error",)
    feature_units = ("",)  # |d - target| / target: relative
    thresholds = (0.95, 0.98)

    def __init__(self, cfg: DispersionConfig, world=None, **_):
        if world is not None:
            check(cfg.window <= world.ticks, "fitness.window", f"at most world.ticks = {world.ticks}", cfg.window)
        self.cfg = cfg

    def kernel_params(self) -> np.ndarray:
        return np.array([self.cfg.target])

    def reduce(self, series: np.ndarray) -> np.ndarray:
        err = series[..., -self.cfg.window:, 0].mean(axis=-1)
        return 1.0 / (1.0 + err)

    def first_tick(self, ticks: int) -> int:
        return max(0, ticks - self.cfg.window)  # reduce reads the last `window` ticks


@njit(cache=True)
def tick(p, x, y, hx, hy, n, out):
    total = 0.0
    for i in range(n):
        best = np.inf
        for j in range(n):
            if i != j:
                best = min(best, (x[i] - x[j]) ** 2 + (y[i] - y[j]) ** 2)
        total += abs(math.sqrt(best) - p[0]) / p[0] if n > 1 else 0.0
    out[0] = total / n
