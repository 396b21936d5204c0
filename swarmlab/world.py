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
from swarmlab.grid import GRID_MIN_AGENTS, build, cell_size, new_grid, row_slices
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
        return np.array([self.cfg.agent_radius, float(self.cfg.collision_passes), cell_size(2.0 * self.cfg.agent_radius)])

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
    """Push overlapping discs apart symmetrically; dx, dy are scratch arrays of length n.

    Every pair is tested (the reference, and the faster path for small swarms)."""
    min_d = 2.0 * radius
    min_d2 = min_d * min_d
    for _ in range(passes):
        any_overlap = False
        for i in range(n):
            dx[i] = 0.0
            dy[i] = 0.0
        for i in range(n):
            xi = x[i]
            yi = y[i]
            for j in range(i + 1, n):
                ex = x[j] - xi
                ey = y[j] - yi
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


@njit(cache=True, fastmath=False)
def resolve_collisions_grid(x, y, n, radius, passes, dx, dy, grid, active, mark, keys):
    """`resolve_collisions` through cell lists, with bit-identical results.

    The pairs are the same: an overlapping pair lies in adjacent cells of side >= 2r, and
    from the second pass on it has a member that was pushed in the pass before (two bodies
    that were not pushed kept their distance), so the search starts only from those. The
    pushes are summed in the all-pairs loop's order, pairs (i < j) ascending, which gives
    every agent its partners in ascending index.
    Scratch: `grid` (`swarmlab.grid.new_grid(n, cell_size(2r))`), `active` (int64[n]),
    `mark` (uint8[n], zero), `keys` (int64, grown when a pass finds more pairs). Returns keys."""
    min_d = 2.0 * radius
    min_d2 = min_d * min_d
    order, gx, gy, gcx, gcy, acx, acy = grid[3:]
    n_active = n
    for i in range(n):
        active[i] = i
        dx[i] = 0.0
        dy[i] = 0.0
    for _ in range(passes):
        build(grid, x, y, n)
        for q in range(n_active):
            mark[active[q]] = 1
        n_pairs = 0
        for q in range(n_active):
            k = active[q]
            xk = x[k]
            yk = y[k]
            ck = acx[k]
            rk = acy[k]
            for ty in range(rk - 1, rk + 2):
                a0, a1, b0, b1 = row_slices(grid, ck - 1, ck + 1, ty)
                for seg in range(2):
                    lo, hi = (a0, a1) if seg == 0 else (b0, b1)
                    for pos in range(lo, hi):
                        cx = gcx[pos]
                        if gcy[pos] != ty or cx < ck - 1 or cx > ck + 1:
                            continue
                        m = order[pos]
                        if m == k or (m < k and mark[m] == 1):  # two searched agents: found from the lower
                            continue
                        ex = gx[pos] - xk
                        ey = gy[pos] - yk
                        if ex * ex + ey * ey < min_d2:  # the all-pairs test (sign-symmetric)
                            if n_pairs == keys.shape[0]:
                                grown = np.empty(2 * n_pairs + 16, np.int64)
                                grown[:n_pairs] = keys
                                keys = grown
                            keys[n_pairs] = min(k, m) * n + max(k, m)
                            n_pairs += 1
        for q in range(n_active):
            mark[active[q]] = 0
        if n_pairs == 0:
            return keys
        keys[:n_pairs].sort()
        for q in range(n_pairs):
            i = keys[q] // n
            j = keys[q] - i * n
            mark[i] = 1
            mark[j] = 1
            ex = x[j] - x[i]
            ey = y[j] - y[i]
            d = math.sqrt(ex * ex + ey * ey)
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
        n_active = 0
        for m in range(n):
            x[m] += dx[m]
            y[m] += dy[m]
            dx[m] = 0.0
            dy[m] = 0.0
            if mark[m] == 1:
                mark[m] = 0
                active[n_active] = m
                n_active += 1
    return keys


@njit(cache=True)
def collide(p, x, y, n, sx, sy):
    radius = p[0]
    passes = int(p[1])
    if n < GRID_MIN_AGENTS or radius <= 0.0:
        resolve_collisions(x, y, n, radius, passes, sx, sy)
    else:
        resolve_collisions_grid(x, y, n, radius, passes, sx, sy, new_grid(n, p[2]), np.empty(n, np.int64),
                                np.zeros(n, np.uint8), np.empty(4 * n, np.int64))
