"""Agent dynamics. The compiled episode calls `step(params, x, y, heading, hx, hy, v, w, n)`;
hx, hy hold cos / sin of the headings, kept up to date here (one sin / cos per agent per tick)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from swarmlab.core.borrow import NOALIAS
from swarmlab.core.contracts import Dynamics
from swarmlab.core.errors import check, check_finite
from swarmlab.core.registry import dynamics


@dataclass
class UnicycleConfig:
    name: str = "unicycle"
    v_max: float = 0.2  # m/s
    w_max: float = 2.0  # rad/s
    dt: float = 1.0 / 7.5  # s per tick

    def __post_init__(self) -> None:
        check_finite("dynamics.v_max", self.v_max, "a positive finite speed in m/s", 0, low_open=True)
        check_finite("dynamics.w_max", self.w_max, "a positive finite turn rate in rad/s", 0, low_open=True)
        check_finite("dynamics.dt", self.dt, "a positive finite tick length in s", 0, low_open=True)
        # one tick must move an agent a representable distance (positions are squared by the sensors)
        check(self.v_max * self.dt < 1e100, "dynamics.dt", f"a tick length that keeps v_max * dt below 1e100 m "
              f"(v_max = {self.v_max})", self.dt)


@dynamics.register("unicycle", UnicycleConfig)
class Unicycle(Dynamics):
    """Forward-Euler unicycle with clipped controls (the paper's equations)."""

    kernel_module = "swarmlab.components.dynamics"

    def __init__(self, cfg: UnicycleConfig, **_):
        self.cfg = cfg
        self.v_max = cfg.v_max
        self.w_max = cfg.w_max

    def kernel_params(self) -> np.ndarray:
        return np.array([self.cfg.v_max, self.cfg.w_max, self.cfg.dt])


@njit(cache=True, **NOALIAS)
def step(p, x, y, heading, hx, hy, v, w, n):
    v_max = p[0]
    w_max = p[1]
    dt = p[2]
    for i in range(n):
        vi = min(max(v[i], -v_max), v_max)
        wi = min(max(w[i], -w_max), w_max)
        x[i] += vi * hx[i] * dt
        y[i] += vi * hy[i] * dt
        if wi != 0.0:
            h = heading[i] + wi * dt
            heading[i] = h
            # cos and sin of one value next to each other: LLVM fuses them into one sincos call
            # (glibc's sincos gives the bits of its sin and cos)
            c = math.cos(h)
            s = math.sin(h)
            hx[i] = c
            hy[i] = s
