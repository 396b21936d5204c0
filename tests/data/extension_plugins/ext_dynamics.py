"""Test plugin (dynamics): nothing moves."""
from dataclasses import dataclass

from numba import njit

from swarmlab.core.contracts import Dynamics
from swarmlab.core.registry import dynamics


@dataclass
class StillConfig:
    name: str = "still"


@dynamics.register("still", StillConfig)
class Still(Dynamics):
    kernel_module = __name__
    v_max = 0.2
    w_max = 2.0


@njit(cache=True)
def step(p, x, y, heading, hx, hy, v, w, n):
    pass
