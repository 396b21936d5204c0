"""Example plugin: a behaviour descriptor, the swarm's polarisation (how much its robots face one
way: |mean heading vector|, 1 for a flock, near 0 for a mill or a random swarm), and its
turning (the mean |w| / w_max). Registered exactly like the built-in `descriptor=swarm`; its
per-tick part is compiled into the episode kernel beside the fitness's.

    python -m swarmlab descriptor=polarisation optimizer=map_elites +reporter=archive
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from swarmlab.core.contracts import Descriptor
from swarmlab.core.errors import check
from swarmlab.core.registry import descriptors


@dataclass
class PolarisationConfig:
    name: str = "polarisation"
    window: int = 450  # the last ticks averaged

    def __post_init__(self) -> None:
        check(not isinstance(self.window, bool) and self.window >= 1, "descriptor.window",
              "a positive number of ticks", self.window)


@descriptors.register("polarisation", PolarisationConfig)
class Polarisation(Descriptor):
    kernel_module = __name__
    n_features = 2
    names = ("polarisation", "turning")
    ranges = ((0.0, 1.0), (0.0, 1.0))

    def __init__(self, cfg: PolarisationConfig, world=None, dynamics=None, **_):
        if world is not None:
            check(cfg.window <= world.ticks, "descriptor.window", f"at most world.ticks = {world.ticks}", cfg.window)
        self.cfg = cfg
        self.w_max = float(dynamics.w_max) if dynamics is not None else 1.0

    def kernel_params(self) -> np.ndarray:
        return np.array([self.w_max])

    def reduce(self, series: np.ndarray) -> np.ndarray:
        return series[..., -self.cfg.window:, :].mean(axis=-2)

    def first_tick(self, ticks: int) -> int:
        return max(0, ticks - self.cfg.window)


@njit(cache=True)
def tick(p, x, y, hx, hy, v, w, n, out):
    sx = 0.0
    sy = 0.0
    turn = 0.0
    for i in range(n):
        sx += hx[i]
        sy += hy[i]
        turn += abs(w[i])
    out[0] = math.sqrt(sx * sx + sy * sy) / n
    out[1] = turn / (n * p[0])
