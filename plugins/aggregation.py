"""Aggregation (Gauci et al., "Self-organized aggregation without computation", 2014): the
swarm gathers into one tight cluster.

Per tick the swarm's second moment about its centroid, in body diameters squared,
    u(t) = 1 / (4 r^2) * sum_i |p_i - centroid|^2,
is recorded; the score is u_pack / mean u over the last `window` ticks, clipped to [0, 1],
where u_pack is the second moment of the N most central points of a hexagonal packing of
touching bodies: about the tightest cluster N bodies can form, so a packed swarm scores
about 1 and a spread-out one tends to 0. Higher is better, as for every swarmlab fitness.

    python -m swarmlab fitness=aggregation                      # symbolic + CMA-ES
    python -m swarmlab experiment=aggregation_snn               # SNN + EONS (plugins/conf/experiment)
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
class AggregationConfig:
    name: str = "aggregation"
    window: int = 450  # ticks averaged at the end of the episode

    def __post_init__(self) -> None:
        check(self.window >= 1, "fitness.window", "a positive number of ticks", self.window)


def packed_second_moment(n: int) -> float:
    """u of the n points of a unit-spacing hexagonal lattice nearest its centre (in diameters^2)."""
    k = int(math.ceil(math.sqrt(n))) + 2
    pts = np.array([(i + 0.5 * j, j * math.sqrt(3) / 2) for i in range(-k, k + 1) for j in range(-k, k + 1)])
    best = math.inf
    for centre in (np.zeros(2), np.array([0.5, 0.0]), np.array([0.5, math.sqrt(3) / 6])):  # site, edge, hollow
        d = pts - centre
        near = pts[np.argsort((d * d).sum(axis=1), kind="stable")[:n]]
        best = min(best, float(((near - near.mean(axis=0)) ** 2).sum()))
    return best


@fitnesses.register("aggregation", AggregationConfig)
class Aggregation(Fitness):
    kernel_module = __name__
    n_features = 1
    feature_names = ("second_moment",)
    feature_units = ("diameters^2",)  # about 100 for a spread-out swarm: an axis of its own in the figure
    thresholds = (0.95, 0.98)

    def __init__(self, cfg: AggregationConfig, world=None, **_):
        if world is not None:
            check(cfg.window <= world.ticks, "fitness.window", f"at most world.ticks = {world.ticks}", cfg.window)
        self.cfg = cfg
        self.radius = world.radius if world is not None else 0.075
        self.u_pack = packed_second_moment(world.n_agents if world is not None else 10)

    def kernel_params(self) -> np.ndarray:
        return np.array([self.radius])

    def reduce(self, series: np.ndarray) -> np.ndarray:
        u = series[..., -self.cfg.window:, 0].mean(axis=-1)
        return np.clip(self.u_pack / np.maximum(u, 1e-12), 0.0, 1.0)

    def first_tick(self, ticks: int) -> int:
        return max(0, ticks - self.cfg.window)  # reduce reads the last `window` ticks


@njit(cache=True)
def tick(p, x, y, hx, hy, n, out):
    mx = 0.0
    my = 0.0
    for i in range(n):
        mx += x[i]
        my += y[i]
    mx /= n
    my /= n
    total = 0.0
    for i in range(n):
        total += (x[i] - mx) ** 2 + (y[i] - my) ** 2
    out[0] = total / (4.0 * p[0] * p[0])
