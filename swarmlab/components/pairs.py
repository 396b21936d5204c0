"""The plane world's collisions and the binary cone's sensing for swarms below GRID_MIN_AGENTS:
every pair tested, no grid.

Below GRID_MIN_AGENTS agents `world.collide` and `sensors.sense` take their every-pair path
at every tick; a world or sensor of such a swarm names this module as its `kernel_module`
instead, so the episode kernel never compiles the grid paths it would not run (about a third
of the compiled code of a 10-robot episode). Both call the same every-pair functions as
`collide` and `sense` do below GRID_MIN_AGENTS: the results are the same to the bit.
"""
from __future__ import annotations

from numba import njit

from swarmlab.components.sensors import _sense_pairs
from swarmlab.components.world import resolve_collisions


@njit(cache=True, inline="always")
def collide(p, x, y, n, sx, sy, state=None):
    """`world.collide` below GRID_MIN_AGENTS (p: `PlaneWorld.kernel_params`)."""
    resolve_collisions(x, y, n, p[0], int(p[1]), sx, sy)


@njit(cache=True, inline="always")
def sense(p, x, y, hx_all, hy_all, radius, n, reading, noise_key, tick, memory=None, state=None):
    """`sensors.sense` below GRID_MIN_AGENTS (p: `BinaryCone.kernel_params`)."""
    _sense_pairs(p, x, y, hx_all, hy_all, radius, n, reading, noise_key, tick)
