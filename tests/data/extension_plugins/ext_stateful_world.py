"""Test plugin (stateful world): a ring of radius 2 at spawn; collide counts the ticks of its
episode in its own state and projects every body onto the circle of radius 1 + 1 / t."""
from dataclasses import dataclass

import numpy as np
from numba import njit

from swarmlab.core.contracts import World
from swarmlab.core.registry import worlds


@dataclass
class CountingRingConfig:
    name: str = "counting_ring"
    n_agents: int = 8
    ticks: int = 60


@worlds.register("counting_ring", CountingRingConfig)
class CountingRing(World):
    kernel_module = __name__
    stateful = True

    def __init__(self, cfg, **_):
        self.cfg = cfg
        self.n_agents, self.ticks, self.radius = cfg.n_agents, cfg.ticks, 0.075

    def spawn(self, seeds):
        phi = np.linspace(0, 2 * np.pi, self.n_agents, endpoint=False) + 0.1 * np.arange(len(seeds))[:, None]
        return np.stack([2 * np.cos(phi), 2 * np.sin(phi)], axis=-1), phi + np.pi / 2


@njit(cache=True)
def init(p, n):
    return np.zeros(1, np.int64)  # the ticks this episode has had


@njit(cache=True)
def collide(p, x, y, n, sx, sy, ticks):
    ticks[0] += 1
    ring = 1.0 + 1.0 / ticks[0]
    for i in range(n):
        r = np.sqrt(x[i] * x[i] + y[i] * y[i])
        x[i] *= ring / r
        y[i] *= ring / r
