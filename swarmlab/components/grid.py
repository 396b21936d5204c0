"""A uniform grid (cell lists) over the unbounded plane, rebuilt in O(N) whenever it is needed.

Agent i lies in cell (cx, cy) = (floor(x_i / h), floor(y_i / h)). The plane has no bounds, so
cells are folded into a power-of-two table of buckets (at least 2 N) row by row, as on a torus:
bucket = (cy * stride + cx) mod B. Cells of one row are then consecutive buckets, so a run of
cells along a row is one contiguous slice of agents; a bucket may hold several far-apart
cells, so a lookup compares the cell coordinates stored beside each agent. The agents are
counting-sorted by bucket (stable: ascending index inside a bucket), and their positions and
cell coordinates copied in that order, so neighbouring agents lie side by side in memory.

Interaction ranges and cell sizes: a pair closer than `h` (with h chosen a hair above the
range, see `cell_size`) lies in the same or adjacent cells, even with the rounding of
floor(x / h); the collision pass visits the 3 x 3 block, the cone sensor a precomputed list
of cells per heading (`swarmlab.components.sensors`).

Below `GRID_MIN_AGENTS` agents the episode's parts test every pair instead: at small N that
is faster than building a grid (`bench/bench_growth.py` measures the crossover).

The grid is a tuple of arrays (see `new_grid`):
    inv_h (float64[1]), mask and stride (int64[2]), start int64[B + 1], order int64[N],
    gx, gy float64[N] (positions in bucket order), gcx, gcy int64[N] (their cells),
    acx, acy int64[N] (each agent's cell, by agent index)
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from swarmlab.core.borrow import NOALIAS

GRID_MIN_AGENTS = 36  # from this many agents on, collisions and sensing use the grid (crossover measured at 34-36)

# relative slack of a cell over the interaction range: floor(x / h) may round either way at a border
_SLACK = 1e-9


def cell_size(reach: float) -> float:
    """A cell side for interactions up to `reach`: pairs within reach lie in adjacent cells."""
    return reach * (1.0 + _SLACK) + 1e-12


def _spread_bits(v: np.ndarray) -> np.ndarray:
    """The low 32 bits of v moved to the even bit positions (v's bit i to bit 2 i)."""
    v = v.astype(np.uint64) & np.uint64(0xFFFFFFFF)
    for shift, mask in ((16, 0x0000FFFF0000FFFF), (8, 0x00FF00FF00FF00FF), (4, 0x0F0F0F0F0F0F0F0F),
                        (2, 0x3333333333333333), (1, 0x5555555555555555)):
        v = (v | (v << np.uint64(shift))) & np.uint64(mask)
    return v


def cell_order(pos: np.ndarray, h: float) -> np.ndarray:
    """Agent indices along a Z-order curve over cells of side h (ties by index).

    Agents numbered in this order lie near their neighbours in memory at every scale, so the
    per-agent arrays a tick gathers from (positions, headings, readings) stay in cache; at
    N = 100,000 agents in the order they were drawn cost about 1.5x more per agent-tick
    (bench/RESULTS.md).
    """
    low = pos.min(axis=0)
    h = max(float(h), float((pos.max(axis=0) - low).max()) / 2**20, 1e-300)  # at most 2**20 cells a side
    c = np.floor((pos - low) / h).astype(np.int64)
    key = _spread_bits(c[:, 0]) | (_spread_bits(c[:, 1]) << np.uint64(1))
    return np.argsort(key, kind="stable")


@njit(cache=True, inline="always")
def bucket(cx, cy, ms):
    return (cy * ms[1] + cx) & ms[0]


@njit(cache=True)
def new_grid(n, h):
    """Scratch for a grid of n agents and cell side h (allocated once, rebuilt by `build`)."""
    n_buckets = 16
    while n_buckets < 8 * n:
        n_buckets *= 2
    stride = 4
    while stride * stride < n_buckets:
        stride *= 2
    ms = np.empty(2, np.int64)
    ms[0] = n_buckets - 1
    ms[1] = stride
    return (np.full(1, 1.0 / h), ms, np.zeros(n_buckets + 1, np.int64),
            np.empty(n, np.int64), np.empty(n), np.empty(n), np.empty(n, np.int64), np.empty(n, np.int64),
            np.empty(n, np.int64), np.empty(n, np.int64))


@njit(cache=True, **NOALIAS)
def build(grid, x, y, n):
    """Sort the n agents into their cells (O(N + buckets))."""
    inv_h_a, ms, start, order, gx, gy, gcx, gcy, acx, acy = grid
    inv_h = inv_h_a[0]
    n_buckets = start.shape[0] - 1
    for b in range(n_buckets + 1):
        start[b] = 0
    for i in range(n):
        cx = np.int64(math.floor(x[i] * inv_h))
        cy = np.int64(math.floor(y[i] * inv_h))
        acx[i] = cx
        acy[i] = cy
        start[bucket(cx, cy, ms) + 1] += 1
    for b in range(n_buckets):
        start[b + 1] += start[b]
    # place agents; start[b] is used as the fill cursor of bucket b, then restored
    for i in range(n):
        b = bucket(acx[i], acy[i], ms)
        k = start[b]
        start[b] = k + 1
        order[k] = i
        gx[k] = x[i]
        gy[k] = y[i]
        gcx[k] = acx[i]
        gcy[k] = acy[i]
    for b in range(n_buckets, 0, -1):
        start[b] = start[b - 1]
    start[0] = 0


@njit(cache=True, inline="always")
def row_slices(grid, cx_lo, cx_hi, cy):
    """The agent slices [a0, a1) and [b0, b1) (the second empty unless the row wraps the table)
    that hold every agent of cells cx_lo .. cx_hi of row cy, among others: check gcx, gcy."""
    ms = grid[1]
    start = grid[2]
    n_buckets = ms[0] + 1
    b0 = bucket(cx_lo, cy, ms)
    b_end = b0 + min(cx_hi - cx_lo + 1, n_buckets)
    if b_end <= n_buckets:
        return start[b0], start[b_end], 0, 0
    return start[b0], start[n_buckets], 0, start[b_end - n_buckets]
