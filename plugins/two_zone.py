"""A two-zone cone sensor: the binary cone split at `near` metres.

Reading 0: nothing in the cone; 1: the nearest body seen is beyond `near`; 2: a body is
seen within `near`. Three readings, so `encoder=onehot` gives the SNN three input
neurons; the symbolic controller treats 1 and 2 alike (anything seen).

    python -m swarmlab sensor=two_zone sensor.near=0.5 controller=snn optimizer=eons
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from swarmlab.core.contracts import Sensor
from swarmlab.core.errors import check
from swarmlab.core.registry import sensors
from swarmlab.components.sensors import cone_polygons, sees


@dataclass
class TwoZoneConfig:
    name: str = "two_zone"
    range: float = 3.6  # m, as the paper's cone
    near: float = 0.5  # m, the border between the zones
    fov: float = 0.4  # rad, total opening

    def __post_init__(self) -> None:
        check(self.range > 0 and math.isfinite(self.range), "sensor.range", "a positive length in m", self.range)
        check(0 < self.near < self.range, "sensor.near", f"a length in (0, sensor.range = {self.range}) m", self.near)
        check(0 < self.fov <= 2 * math.pi, "sensor.fov", "an angle in (0, 2 pi] rad", self.fov)


@sensors.register("two_zone", TwoZoneConfig)
class TwoZone(Sensor):
    kernel_module = __name__
    n_values = 3

    def kernel_params(self) -> np.ndarray:
        half = self.cfg.fov / 2
        return np.array([self.cfg.range, self.cfg.near, math.cos(half), math.sin(half)])

    def regions(self, x, y, heading) -> np.ndarray:
        return cone_polygons(x, y, heading, self.cfg.range, self.cfg.fov)  # the whole cone, both zones


@njit(cache=True)
def sense(p, x, y, hx, hy, radius, n, reading, noise_key, tick):
    rng, near, cos_half, sin_half = p[0], p[1], p[2], p[3]
    for i in range(n):
        h = 0
        for j in range(n):
            if j == i:
                continue
            dx = x[j] - x[i]
            dy = y[j] - y[i]
            if sees(dx, dy, hx[i], hy[i], near, cos_half, sin_half, 0, radius):
                h = 2
                break  # the near zone wins: nothing can raise the reading further
            if h == 0 and sees(dx, dy, hx[i], hy[i], rng, cos_half, sin_half, 0, radius):
                h = 1
        reading[i] = h
