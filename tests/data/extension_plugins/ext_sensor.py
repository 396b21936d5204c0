"""Test plugin (sensor): always sees something."""
from dataclasses import dataclass

from numba import njit

from swarmlab.core.contracts import Sensor
from swarmlab.core.registry import sensors


@dataclass
class AlwaysConfig:
    name: str = "always"


@sensors.register("always", AlwaysConfig)
class Always(Sensor):
    kernel_module = __name__


@njit(cache=True)
def sense(p, x, y, hx, hy, radius, n, reading, noise_key, tick):
    for i in range(n):
        reading[i] = 1
