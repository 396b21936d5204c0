"""The binary cone sensor. The compiled episode calls
`sense(params, x, y, hx, hy, radius, n, reading, noise_key, tick)`
(hx, hy: cos / sin of each heading).

h_i = 1 when another agent is in agent i's cone (half-angle fov/2 either side of
the heading, out to `range`):
- mode "body" (default): the other agent's disc intersects the cone sector (its
  centre inside the sector, or the disc touching an edge ray segment, or poking over
  the far arc);
- mode "centre": the other agent's centre lies inside the sector.
The test is trig-free: a centre d is inside the cone when d . h >= |d| cos(fov/2),
which holds for any fov in (0, 2 pi].
Noise flips readings with probabilities p_false_positive / p_false_negative, drawn
from a counter-based hash of (noise seed, spawn, tick, agent), so results do not
depend on threads or on which candidate is evaluated.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from swarmlab.contracts import Sensor
from swarmlab.errors import check, check_finite, is_number
from swarmlab.registry import sensors

MODES = {"body": 0, "centre": 1}


@dataclass
class BinaryConeConfig:
    name: str = "binary_cone"
    range: float = 3.6  # m
    fov: float = 0.4  # total opening, rad
    mode: str = "body"
    p_false_positive: float = 0.0
    p_false_negative: float = 0.0
    noise_seed: int = 0

    def __post_init__(self) -> None:
        check_finite("sensor.range", self.range, "a positive finite length in m", 0, low_open=True)
        check_finite("sensor.fov", self.fov, "an angle in (0, 2 pi] rad", 0, 2 * math.pi, low_open=True)
        check(self.mode in MODES, "sensor.mode", f"one of {sorted(MODES)}", self.mode)
        check_finite("sensor.p_false_positive", self.p_false_positive, "a probability in [0, 1]", 0, 1)
        check_finite("sensor.p_false_negative", self.p_false_negative, "a probability in [0, 1]", 0, 1)
        check(is_number(self.noise_seed) and 0 <= self.noise_seed < 2**63, "sensor.noise_seed",
              "an integer in [0, 2**63)", self.noise_seed)


@sensors.register("binary_cone", BinaryConeConfig)
class BinaryCone(Sensor):
    kernel_module = "swarmlab.sensors"
    n_values = 2  # h in {0, 1}

    def __init__(self, cfg: BinaryConeConfig, **_):
        self.cfg = cfg

    def kernel_params(self) -> np.ndarray:
        half = self.cfg.fov / 2
        return np.array([
            self.cfg.range, math.cos(half), math.sin(half), float(MODES[self.cfg.mode]),
            self.cfg.p_false_positive, self.cfg.p_false_negative, float(self.cfg.noise_seed),
        ])


@njit(cache=True, inline="always")
def _mix64(z):
    # splitmix64 finaliser: a cheap, well-distributed counter-based generator
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@njit(cache=True)
def uniform01(seed, a, b, c):
    z = _mix64(np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15) + np.uint64(a))
    z = _mix64(z + np.uint64(b) * np.uint64(0xD1B54A32D192ED03))
    z = _mix64(z + np.uint64(c) * np.uint64(0x8CB92BA72F3D8DD7))
    return (z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True, inline="always")
def _segment_hit(dx, dy, ex, ey, length, r2):
    # distance from point d to the segment [0, length * e] is at most r
    t = dx * ex + dy * ey
    if t <= 0.0:
        return dx * dx + dy * dy <= r2
    if t >= length:
        qx = dx - length * ex
        qy = dy - length * ey
        return qx * qx + qy * qy <= r2
    return dx * dx + dy * dy - t * t <= r2


@njit(cache=True)
def sees(dx, dy, hx, hy, rng, cos_half, sin_half, mode, radius):
    """Does an agent at offset (dx, dy) lie in the cone along unit heading (hx, hy)?"""
    d2 = dx * dx + dy * dy
    d = math.sqrt(d2)
    along = dx * hx + dy * hy
    inside_angle = along >= d * cos_half
    if mode == 1:
        return inside_angle and d <= rng
    if d - radius > rng:
        return False
    if inside_angle and d <= rng + radius:
        return True
    r2 = radius * radius
    # edge rays: heading rotated by +-half
    ex = hx * cos_half - hy * sin_half
    ey = hx * sin_half + hy * cos_half
    if _segment_hit(dx, dy, ex, ey, rng, r2):
        return True
    ex = hx * cos_half + hy * sin_half
    ey = -hx * sin_half + hy * cos_half
    return _segment_hit(dx, dy, ex, ey, rng, r2)


@njit(cache=True)
def sense(p, x, y, hx_all, hy_all, radius, n, reading, noise_key, tick):
    rng = p[0]
    cos_half = p[1]
    sin_half = p[2]
    mode = int(p[3])
    p_fp = p[4]
    p_fn = p[5]
    reach2 = (rng + radius) * (rng + radius)
    for i in range(n):
        hx = hx_all[i]
        hy = hy_all[i]
        hit = 0
        for j in range(n):
            if j == i:
                continue
            dx = x[j] - x[i]
            dy = y[j] - y[i]
            if dx * dx + dy * dy > reach2:
                continue
            if sees(dx, dy, hx, hy, rng, cos_half, sin_half, mode, radius):
                hit = 1
                break
        if p_fp > 0.0 or p_fn > 0.0:
            u = uniform01(int(p[6]), noise_key, tick, i)
            if hit == 1 and u < p_fn:
                hit = 0
            elif hit == 0 and u < p_fp:
                hit = 1
        reading[i] = hit
