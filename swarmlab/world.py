"""The world: agent bodies, spawning and collisions.

Choices where the paper is silent (see docs in README "Simulator semantics"):
- Spawn: positions uniform in the W x W square centred on the origin, headings
  uniform in [0, 2 pi); an agent overlapping an earlier one (distance <= 2r) is
  redrawn, so the result depends only on the spawn seed.
- Collisions: inelastic; every overlapping pair is pushed apart symmetrically (each
  disc by half the overlap) along the line of centres, no velocity change. All pairs
  are resolved from the same positions (a Jacobi pass, independent of agent order),
  repeated up to `collision_passes` times while overlaps remain.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from swarmlab.contracts import World
from swarmlab.errors import ConfigError, check, check_finite, is_number
from swarmlab.registry import worlds


@dataclass
class WorldConfig:
    name: str = "plane"
    n_agents: int = 10
    arena_size: float = 1.2  # W: side of the spawn square, m
    agent_radius: float = 0.075  # RSSim flockbot body radius, m
    ticks: int = 1000  # T
    spawn_seeds: list[int] = field(default_factory=lambda: [0])  # training spawns (fixed)
    collision_passes: int = 3
    spawn_max_tries: int = 10000

    def __post_init__(self) -> None:
        # circliness and every interaction need a swarm: one agent has nothing to sense or circle
        check(self.n_agents >= 2, "world.n_agents", "an integer >= 2 (a swarm)", self.n_agents)
        check_finite("world.arena_size", self.arena_size, "a positive finite length in m", 0, low_open=True)
        check_finite("world.agent_radius", self.agent_radius, "a non-negative finite length in m", 0)
        check(self.agent_radius < self.arena_size, "world.agent_radius",
              f"less than world.arena_size = {self.arena_size} m", self.agent_radius)
        check(self.ticks >= 1, "world.ticks", "a positive integer", self.ticks)
        check(len(self.spawn_seeds) >= 1, "world.spawn_seeds", "at least one seed", list(self.spawn_seeds))
        check(all(is_number(s) and s == int(s) and 0 <= s < 2**63 for s in self.spawn_seeds), "world.spawn_seeds",
              "integers in [0, 2**63)", list(self.spawn_seeds))
        check(self.collision_passes >= 0, "world.collision_passes", "a non-negative integer", self.collision_passes)
        check(self.spawn_max_tries >= 1, "world.spawn_max_tries", "a positive integer", self.spawn_max_tries)


@worlds.register("plane", WorldConfig)
class PlaneWorld(World):
    """An unbounded plane; agents spawn in a W x W square; bodies collide inelastically."""

    kernel_module = "swarmlab.world"

    def __init__(self, cfg: WorldConfig, **_):
        self.cfg = cfg
        self.n_agents = cfg.n_agents
        self.ticks = cfg.ticks
        self.radius = cfg.agent_radius
        self.spawn_seeds = list(cfg.spawn_seeds)

    def kernel_params(self) -> np.ndarray:
        return np.array([self.cfg.agent_radius, float(self.cfg.collision_passes)])

    def spawn(self, seeds) -> tuple[np.ndarray, np.ndarray]:
        """Start poses for each spawn seed: positions [S, N, 2] and headings [S, N]."""
        seeds = [int(s) for s in seeds]
        n = self.cfg.n_agents
        pos = np.empty((len(seeds), n, 2))
        heading = np.empty((len(seeds), n))
        for k, seed in enumerate(seeds):
            pos[k], heading[k] = spawn_square(seed, n, self.cfg.arena_size, self.cfg.agent_radius, self.cfg.spawn_max_tries)
        return pos, heading


def spawn_square(seed: int, n: int, side: float, radius: float, max_tries: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    pos = np.empty((n, 2))
    min_d2 = (2.0 * radius) ** 2
    for i in range(n):
        for _ in range(max_tries):
            p = rng.uniform(-side / 2, side / 2, size=2)
            if i == 0 or np.min(np.sum((pos[:i] - p) ** 2, axis=1)) > min_d2:
                pos[i] = p
                break
        else:
            raise ConfigError(
                f"world.arena_size: {n} agents of radius {radius} m do not fit without overlap in a {side} m square"
            )
    heading = rng.uniform(0.0, 2.0 * math.pi, size=n)
    return pos, heading


@njit(cache=True, fastmath=False)
def resolve_collisions(x, y, n, radius, passes, dx, dy):
    """Push overlapping discs apart symmetrically; dx, dy are scratch arrays of length n."""
    min_d = 2.0 * radius
    min_d2 = min_d * min_d
    for _ in range(passes):
        any_overlap = False
        for i in range(n):
            dx[i] = 0.0
            dy[i] = 0.0
        for i in range(n):
            for j in range(i + 1, n):
                ex = x[j] - x[i]
                ey = y[j] - y[i]
                d2 = ex * ex + ey * ey
                if d2 < min_d2:
                    any_overlap = True
                    d = math.sqrt(d2)
                    if d > 0.0:
                        ux = ex / d
                        uy = ey / d
                    else:  # coincident centres: separate along x, deterministically
                        ux = 1.0
                        uy = 0.0
                    half = 0.5 * (min_d - d)
                    dx[i] -= half * ux
                    dy[i] -= half * uy
                    dx[j] += half * ux
                    dy[j] += half * uy
        if not any_overlap:
            return
        for i in range(n):
            x[i] += dx[i]
            y[i] += dy[i]


@njit(cache=True)
def collide(p, x, y, n, sx, sy):
    resolve_collisions(x, y, n, p[0], int(p[1]), sx, sy)
