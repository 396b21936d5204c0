"""Fitness metrics.

A fitness has a compiled per-tick part, `tick(params, x, y, hx, hy, n, out)`, that
writes `n_features` numbers for the tick into `out` (the episode keeps the whole
per-tick series, for plots), and a numpy `reduce(series) -> scores` over the
series of every episode. Higher is better.

Circliness (Taylor et al., as in the paper): with mu the mean position and r_i the
distances to it, fatness phi = 1 - r_min^2 / r_max^2 and tangentness
tau = mean_i |cos(theta_i - angle(p_i - mu))|; lambda = 1 - max(mean phi, mean tau)
over the last T_window ticks. A thin ring has phi = 0, so a perfect mill has
phi = tau = 0 and lambda = 1 (the paper's sentence calling phi = 1 a circle
contradicts its own formula; we follow the formula, as RSSim does).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from swarmlab.core.borrow import NOALIAS
from swarmlab.core.contracts import Fitness
from swarmlab.core.errors import check
from swarmlab.core.registry import fitnesses

FATNESS, TANGENTNESS = 0, 1


@dataclass
class CirclinessConfig:
    name: str = "circliness"
    window: int = 450  # T_window: ticks averaged at the end of the episode

    def __post_init__(self) -> None:
        check(self.window >= 1, "fitness.window", "a positive number of ticks", self.window)
        check(not isinstance(self.window, bool), "fitness.window", "a number of ticks", self.window)


@fitnesses.register("circliness", CirclinessConfig)
class Circliness(Fitness):
    kernel_module = "swarmlab.components.fitness"
    n_features = 2
    feature_names = ("fatness", "tangentness")
    feature_units = ("", "")  # both fractions in [0, 1]
    thresholds = (0.95, 0.98)  # near-perfect mills: the report gives the epochs to reach them

    def __init__(self, cfg: CirclinessConfig, world=None, **_):
        if world is not None:
            check(cfg.window <= world.ticks, "fitness.window", f"at most world.ticks = {world.ticks}", cfg.window)
        self.cfg = cfg

    def kernel_params(self) -> np.ndarray:
        return np.zeros(1)

    def reduce(self, series: np.ndarray) -> np.ndarray:
        """series [..., T, 2] -> circliness [...]"""
        tail = series[..., -self.cfg.window:, :].mean(axis=-2)
        return 1.0 - np.maximum(tail[..., FATNESS], tail[..., TANGENTNESS])

    def first_tick(self, ticks: int) -> int:
        return max(0, ticks - self.cfg.window)  # only the last T_window ticks are averaged


@njit(cache=True, **NOALIAS)
def tick(p, x, y, hx, hy, n, out):
    mx = 0.0
    my = 0.0
    for i in range(n):
        mx += x[i]
        my += y[i]
    mx /= n
    my /= n
    r2_min = np.inf
    r2_max = 0.0
    tangent = 0.0
    for i in range(n):
        dx = x[i] - mx
        dy = y[i] - my
        r2 = dx * dx + dy * dy
        r2_min = min(r2_min, r2)
        r2_max = max(r2_max, r2)
        if r2 > 0.0:
            # |cos(theta - angle(d))| = |h . d| / |d|
            tangent += abs(hx[i] * dx + hy[i] * dy) / math.sqrt(r2)
    out[FATNESS] = 1.0 - r2_min / r2_max if r2_max > 0.0 else 1.0
    out[TANGENTNESS] = tangent / n
