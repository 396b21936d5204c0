"""Test plugin (world): spawn on a ring of radius 2, tangent headings; collide projects every
body onto the unit circle."""
from dataclasses import dataclass

import numpy as np
from numba import njit

from swarmlab.core.contracts import World
from swarmlab.core.registry import worlds


@dataclass
class RingConfig:
    name: str = "ring"
    n_agents: int = 8
    ticks: int = 60


@worlds.register("ring", RingConfig)
class Ring(World):
    kernel_module = __name__

    def __init__(self, cfg, **_):
        self.cfg = cfg
        self.n_agents, self.ticks, self.radius = cfg.n_agents, cfg.ticks, 0.075

    def spawn(self, seeds):
        phi = np.linspace(0, 2 * np.pi, self.n_agents, endpoint=False)
        pos = np.stack([2 * np.cos(phi), 2 * np.sin(phi)], axis=-1)
        return np.repeat(pos[None], len(seeds), 0), np.repeat((phi + np.pi / 2)[None], len(seeds), 0)


@njit(cache=True)
def collide(p, x, y, n, sx, sy):
    for i in range(n):
        r = np.sqrt(x[i] * x[i] + y[i] * y[i])
        x[i] /= r
        y[i] /= r
