"""The world: agent bodies, spawning and collisions.

Choices where the paper is silent (see docs/semantics.md):
- Spawn: positions uniform in the W x W square centred on the origin, headings
  uniform in [0, 2 pi); an agent overlapping an earlier one (distance <= 2r) is
  redrawn, so the result depends only on the spawn seed. From GRID_MIN_AGENTS agents on, the
  agents are then numbered along a Z-order curve of the plane (`grid.cell_order`), which
  changes no position, only which agent is which, and keeps neighbours near in memory.
- Collisions: inelastic; every overlapping pair is pushed apart symmetrically (each
  disc by half the overlap) along the line of centres, no velocity change. All pairs
  are resolved from the same positions (a Jacobi pass, independent of agent order),
  repeated up to `collision_passes` times while overlaps remain.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from swarmlab.core.borrow import NOALIAS, borrow
from swarmlab.core.contracts import World
from swarmlab.core.errors import ConfigError, check, check_finite
from swarmlab.components.grid import GRID_MIN_AGENTS, build, cell_order, cell_size, new_grid, row_slices
from swarmlab.core.registry import worlds


@dataclass
class WorldConfig:
    name: str = "plane"
    n_agents: int = 10
    arena_size: float = 1.2  # W: side of the spawn square, m
    agent_radius: float = 0.075  # RSSim flockbot body radius, m
    ticks: int = 1000  # T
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
        check(self.collision_passes >= 0, "world.collision_passes", "a non-negative integer", self.collision_passes)
        check(self.spawn_max_tries >= 1, "world.spawn_max_tries", "a positive integer", self.spawn_max_tries)


@worlds.register("plane", WorldConfig)
class PlaneWorld(World):
    """An unbounded plane; agents spawn in a W x W square; bodies collide inelastically."""

    kernel_module = "swarmlab.components.world"
    stateful = True  # `init`: the collisions' neighbour list, kept across ticks

    def __init__(self, cfg: WorldConfig, **_):
        self.cfg = cfg
        self.n_agents = cfg.n_agents
        self.ticks = cfg.ticks
        self.radius = cfg.agent_radius
        self.extent = cfg.arena_size
        if cfg.n_agents < GRID_MIN_AGENTS:  # every pair tested each tick: no grid to compile, no state
            self.kernel_module, self.stateful = "swarmlab.components.pairs", False

    def preflight(self) -> None:
        # random sequential placement of discs in a square jams near 55 % cover: refuse well before that
        n, r, side = self.n_agents, self.radius, self.cfg.arena_size
        cover = n * math.pi * r * r / (side * side)
        if cover > 0.45:
            raise ConfigError(f"world.arena_size: {n} agents of radius {r} m cover {cover:.0%} of a {side} m square; "
                              f"they do not fit without overlap (at most 45 %)")

    def kernel_params(self) -> np.ndarray:
        """[r, passes, grid cell side, skin of the neighbour list] (`resolve_collisions_grid`)."""
        diameter = 2.0 * self.cfg.agent_radius
        return np.array([self.cfg.agent_radius, float(self.cfg.collision_passes),
                         cell_size(diameter * (1.0 + SKIN)), diameter * SKIN])

    def spawn(self, seeds) -> tuple[np.ndarray, np.ndarray]:
        """Start poses for each spawn seed: positions [S, N, 2] and headings [S, N]."""
        seeds = [int(s) for s in seeds]
        n = self.cfg.n_agents
        pos = np.empty((len(seeds), n, 2))
        heading = np.empty((len(seeds), n))
        for k, seed in enumerate(seeds):
            pos[k], heading[k] = spawn_square(seed, n, self.cfg.arena_size, self.cfg.agent_radius, self.cfg.spawn_max_tries)
            if n >= GRID_MIN_AGENTS:  # a swarm on the grid: agents numbered along the plane (see cell_order)
                order = cell_order(pos[k], cell_size(2.0 * self.cfg.agent_radius))
                pos[k], heading[k] = pos[k][order], heading[k][order]
        return pos, heading


def spawn_square(seed: int, n: int, side: float, radius: float, max_tries: int) -> tuple[np.ndarray, np.ndarray]:
    """Positions drawn uniform in the square, each redrawn while it overlaps an earlier one
    (distance <= 2r; at most max_tries draws an agent), then the headings. A second generator
    on the same seed reads the draws ahead in blocks for a compiled placement through cell lists
    (O(N); testing every earlier agent was O(N^2), 1.5 s at N = 10,000); the seed's generator
    then skips exactly the draws used, so every number is the one the draws in turn would give."""
    rng = np.random.default_rng(seed)
    ahead = np.random.default_rng(seed)
    min_d2 = (2.0 * radius) ** 2
    pos = np.empty((n, 2))
    n_buckets = 16
    while n_buckets < 2 * n:
        n_buckets *= 2
    head = np.full(n_buckets, -1, np.int64)  # cell lists: the last agent of each bucket, then chained
    chain = np.empty(n, np.int64)
    cells = np.empty((n, 2), np.int64)
    h = cell_size(2.0 * radius)
    drawn = np.empty((0, 2))
    placed = used = tries = consumed = 0
    while placed < n:
        if used == drawn.shape[0]:
            consumed += used
            drawn = ahead.uniform(-side / 2, side / 2, size=(max(64, n - placed), 2))
            used = 0
        placed, used, tries, failed = _place(pos, placed, drawn, used, tries, min_d2, 1.0 / h, max_tries,
                                             head, chain, cells)
        if failed:
            raise ConfigError(
                f"world.arena_size: {n} agents of radius {radius} m do not fit without overlap in a {side} m square"
            )
    rng.uniform(-side / 2, side / 2, size=(consumed + used, 2))  # the position draws, skipped
    heading = rng.uniform(0.0, 2.0 * math.pi, size=n)
    return pos, heading


@njit(cache=True, inline="always")
def _spawn_bucket(cx, cy, mask):
    return ((cx * np.int64(0x9E3779B1)) ^ (cy * np.int64(0x85EBCA77))) & mask


@njit(cache=True)
def _place(pos, placed, drawn, used, tries, min_d2, inv_h, max_tries, head, chain, cells):
    """Place agents placed, placed + 1, ... from the draws drawn[used:]: a draw is taken when no
    earlier agent lies within d^2 <= min_d2 (those are in the 3 x 3 cells around it, cells of
    side >= 2r), else the agent draws again, max_tries times at most. Returns (placed, used,
    tries of the agent being placed, failed)."""
    n = pos.shape[0]
    mask = head.shape[0] - 1
    while placed < n:
        if used == drawn.shape[0]:
            return placed, used, tries, False
        px = drawn[used, 0]
        py = drawn[used, 1]
        used += 1
        tries += 1
        cx = np.int64(math.floor(px * inv_h))
        cy = np.int64(math.floor(py * inv_h))
        free = True
        for ox in range(-1, 2):
            for oy in range(-1, 2):
                k = head[_spawn_bucket(cx + ox, cy + oy, mask)]
                while k >= 0 and free:
                    if cells[k, 0] == cx + ox and cells[k, 1] == cy + oy:
                        ex = pos[k, 0] - px
                        ey = pos[k, 1] - py
                        if ex * ex + ey * ey <= min_d2:
                            free = False
                    k = chain[k]
        if free:
            pos[placed, 0] = px
            pos[placed, 1] = py
            b = _spawn_bucket(cx, cy, mask)
            chain[placed] = head[b]
            head[b] = placed
            cells[placed, 0] = cx
            cells[placed, 1] = cy
            placed += 1
            tries = 0
        elif tries >= max_tries:
            return placed, used, tries, True
    return placed, used, tries, False


@njit(cache=True, fastmath=False, **NOALIAS)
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


# Skin of the neighbour list of `resolve_collisions_grid`, in body diameters: the list holds
# the pairs closer than 2r (1 + SKIN) and is kept across ticks until some body has moved 0.45 of
# the skin since it was made. Agents move at most v_max dt (0.027 m at the paper's settings) a
# tick, so a skin of a diameter (0.15 m) lasts a few ticks (`bench/bench_growth.py`).
SKIN = 1.0
PAIRS_PER_AGENT = 16  # the list's room (a call that outgrows it lists into bigger arrays of its own, kept by no one)


@njit(cache=True)
def new_neighbours(n, h):
    """The neighbour list's state for n agents and cells of side h: (grid, [count of listed
    pairs, -1: none], positions when it was made x0, y0, pair i's, pair j's, scratch)."""
    cap = PAIRS_PER_AGENT * n
    return (new_grid(n, h), np.full(1, -1, np.int64), np.empty(n), np.empty(n), np.empty(cap, np.int64),
            np.empty(cap, np.int64), np.empty(cap, np.int64), np.zeros(n + 1, np.int64))


@njit(cache=True, fastmath=False, **NOALIAS)
def resolve_collisions_grid(x, y, n, radius, passes, dx, dy, skin, neighbours):
    """`resolve_collisions` through a neighbour list, with bit-identical results.

    The list (`neighbours`: `new_neighbours(n, cell_size(2r + skin))`, kept from call to call)
    holds every pair (i < j) closer than near = 2r + skin when it was made, found through a
    grid of cells of side >= near and ordered as the all-pairs loop visits them (i, then j,
    ascending). Every pass tests the listed pairs at the current positions and sums the pushes
    in that order, so each body gets its partners in ascending index, as in the all-pairs loop.
    A pair that overlaps now was closer than 2r + D_i + D_j when the list was made (D: how far
    each body has moved since), so the list holds it while every D < skin / 2 (0.45 skin: a
    margin far above rounding); each pass checks that first, and makes the list again past it.
    Scratch `dx`, `dy`: float64[n]."""
    grid, listed, x0, y0, pair_i, pair_j, hits, count = neighbours
    min_d = 2.0 * radius
    min_d2 = min_d * min_d
    near = min_d + skin
    reach = 0.45 * skin  # the most any body may move before the list is made again (D_i + D_j < skin)
    reach2 = reach * reach
    n_near = listed[0]
    kept = True  # the list lives in `neighbours` (not in arrays of this call)
    for i in range(n):
        dx[i] = 0.0
        dy[i] = 0.0
    for _ in range(passes):
        if n_near >= 0:
            moved2 = 0.0
            for m in range(n):
                ex = x[m] - x0[m]
                ey = y[m] - y0[m]
                moved2 = max(moved2, ex * ex + ey * ey)
            if not moved2 < reach2:
                n_near = -1
        if n_near < 0:
            n_near = _near_pairs(x, y, n, near * near, grid, pair_i, pair_j, count, hits)
            while n_near < 0:  # more pairs than the list has room for: bigger arrays, for this call alone
                room = 2 * pair_i.shape[0] + 16
                pair_i = np.empty(room, np.int64)
                pair_j = np.empty(room, np.int64)
                hits = np.empty(room, np.int64)
                kept = False
                n_near = _near_pairs(x, y, n, near * near, grid, pair_i, pair_j, count, hits)
            for m in range(n):
                x0[m] = x[m]
                y0[m] = y[m]
        n_hits = 0
        for e in range(n_near):  # branch-free: which listed pairs overlap, in list order
            i = pair_i[e]
            j = pair_j[e]
            ex = x[j] - x[i]
            ey = y[j] - y[i]
            hits[n_hits] = e
            n_hits += ex * ex + ey * ey < min_d2
        for q in range(n_hits):
            e = hits[q]
            i = pair_i[e]
            j = pair_j[e]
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
        if n_hits == 0:
            break
        for m in range(n):
            x[m] += dx[m]
            y[m] += dy[m]
            dx[m] = 0.0
            dy[m] = 0.0
    listed[0] = n_near if kept else -1


@njit(cache=True, **NOALIAS)
def _near_pairs(x, y, n, near2, grid, pair_i, pair_j, count, scratch):
    """The number of pairs (i < j) with |x_j - x_i|^2 < near2, written to pair_i, pair_j
    ordered by i then j; -1 when they do not fit (scratch: as long as pair_i; count: int64[n + 1]).
    Cells of side >= sqrt(near2): each pair is found once, from the agent whose cell comes first
    (its own cell, later slots; the next cell of its row; the three cells of the next row)."""
    build(grid, x, y, n)
    for i in range(n + 1):
        count[i] = 0
    n_pairs = _scan_pairs(n, near2, borrow(grid), pair_i, pair_j, count)
    if n_pairs < 0:
        return -1
    # order by i (counting sort), then by j within each i (insertion sort: a few partners each)
    _sort_pairs(n, n_pairs, pair_i, pair_j, count, scratch)
    return n_pairs


@njit(cache=True, **NOALIAS)
def _scan_pairs(n, near2, grid, pair_i, pair_j, count):
    """`_near_pairs`' scan of the built grid: the number of pairs, or -1 when pair_i may be too
    short for the next slice of candidates (each candidate is written before it is tested).
    (No array is rebound inside its loops, and the grid is borrowed: no reference counts per agent.)"""
    order, gx, gy, gcx, gcy = grid[3:8]
    cap = pair_i.shape[0]
    n_pairs = 0
    for pos in range(n):
        k = order[pos]
        xk = gx[pos]
        yk = gy[pos]
        ck = gcx[pos]
        rk = gcy[pos]
        for row in range(2):
            ty = rk + row
            lo_x = ck - row
            a0, a1, b0, b1 = row_slices(grid, lo_x, ck + 1, ty)
            if row == 0:
                a0 = pos + 1  # own bucket: the slots before this one found it already
            hi_x = ck + 1
            for seg in range(2):
                lo, hi = (a0, a1) if seg == 0 else (b0, b1)
                if n_pairs + (hi - lo) > cap:
                    return -1
                for q in range(lo, hi):  # branch-free: every candidate written, kept if it is a pair
                    cx = gcx[q]
                    ex = gx[q] - xk
                    ey = gy[q] - yk
                    ok = (gcy[q] == ty) & (cx >= lo_x) & (cx <= hi_x) & (ex * ex + ey * ey < near2)
                    m = order[q]
                    a = min(k, m)
                    pair_i[n_pairs] = a
                    pair_j[n_pairs] = max(k, m)
                    count[a + 1] += ok
                    n_pairs += ok
    return n_pairs


@njit(cache=True, **NOALIAS)
def _sort_pairs(n, n_pairs, pair_i, pair_j, count, sorted_j):
    """Order the pairs by i, then j; count[i + 1] holds the number of pairs of each i."""
    for i in range(n):
        count[i + 1] += count[i]
    for e in range(n_pairs):
        i = pair_i[e]
        sorted_j[count[i]] = pair_j[e]
        count[i] += 1
    lo = 0
    for i in range(n):  # count[i] is now the end of i's partners
        hi = count[i]
        for a in range(lo + 1, hi):
            v = sorted_j[a]
            b = a - 1
            while b >= lo and sorted_j[b] > v:
                sorted_j[b + 1] = sorted_j[b]
                b -= 1
            sorted_j[b + 1] = v
        for e in range(lo, hi):
            pair_i[e] = i
            pair_j[e] = sorted_j[e]
        lo = hi


@njit(cache=True)
def init(p, n):
    """`collide`'s state for one episode: the neighbour list kept across its ticks (room for
    none below GRID_MIN_AGENTS, where every pair is tested)."""
    return new_neighbours(n if n >= GRID_MIN_AGENTS and p[0] > 0.0 else 0, p[2])


@njit(cache=True, inline="always")  # the state is many arrays: no call that copies them at small N
def collide(p, x, y, n, sx, sy, state=None):
    """Resolve the tick's collisions; `state`: `init(p, n)`, kept across the episode's ticks
    (None: a list for this call alone)."""
    radius = p[0]
    passes = int(p[1])
    if n < GRID_MIN_AGENTS or radius <= 0.0:
        resolve_collisions(x, y, n, radius, passes, sx, sy)
    elif state is None:
        resolve_collisions_grid(x, y, n, radius, passes, sx, sy, p[3], new_neighbours(n, p[2]))
    else:
        resolve_collisions_grid(x, y, n, radius, passes, sx, sy, p[3], state)
