"""Behaviour descriptors: where in behaviour space an episode's swarm ended up.

A descriptor has a compiled per-tick part, `tick(p, x, y, hx, hy, v, w, n, out)`, called in the
same generated episode kernel as the fitness's `tick` (`swarmlab.core.episode`), and a numpy
`reduce(series) -> descriptors` over the series of every episode. A quality-diversity
optimiser (`swarmlab.components.optimizers.qd`) files each candidate by its descriptors.

`swarm`: the swarm-level measures of Brown et al., "Discovery and exploration of novel swarm
behaviors given limited robot capabilities" (DARS 2016), the work the seed paper cites for the
behaviours the binary controller can show. With mu the swarm's centroid, r_i an agent's
position, u_i = v_i (cos, sin)(theta_i) its velocity (the forward control it moved with this
tick), R a length scale (`scale`, default the spawn square's side) and v_max the dynamics'
top speed:

    average_speed     (1/N) sum |u_i| / v_max                                   in [0, 1]
    angular_momentum  (1/(N R v_max)) sum u_i x (r_i - mu)                       (signed)
    radial_variance   (1/(N R^2)) sum (|r_i - mu| - (1/N) sum_j |r_j - mu|)^2
    scatter           (1/(N R^2)) sum |r_i - mu|^2
    group_rotation    (1/(N v_max)) sum u_i x (r_i - mu) / |r_i - mu|           in [-1, 1] (signed)

(x: the 2-D cross product, a_x b_y - a_y b_x.) Brown et al. normalise by their arena's size; the
plane here has no walls, so R is a setting, and speeds are divided by v_max so that every
measure is a fraction. Each measure is averaged over the last `window` ticks; the two signed
ones are then taken as magnitudes, since a clockwise and an anticlockwise mill are one
behaviour (the binary controller's genome picks the turning direction).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba import njit

from swarmlab.core.borrow import NOALIAS
from swarmlab.core.contracts import Descriptor
from swarmlab.core.errors import ConfigError, check, check_finite
from swarmlab.core.registry import descriptors

# the per-tick features of `swarm`, in the order `tick` writes them
MEASURES = ("average_speed", "angular_momentum", "radial_variance", "scatter", "group_rotation")
SIGNED = ("angular_momentum", "group_rotation")
SPEED, MOMENTUM, RADIAL_VARIANCE, SCATTER, ROTATION = range(5)


@dataclass
class NoDescriptorConfig:
    name: str = "none"


@descriptors.register("none", NoDescriptorConfig)
class NoDescriptor(Descriptor):
    """No behaviour measures: the episode measures nothing beyond the fitness (the default)."""

    kernel_module = "swarmlab.components.descriptors"
    n_features = 0
    names = ()
    ranges = ()

    def reduce(self, series: np.ndarray) -> np.ndarray:
        return np.zeros(series.shape[:-2] + (0,))

    def first_tick(self, ticks: int) -> int:
        return ticks  # never measured


@dataclass
class SwarmConfig:
    name: str = "swarm"
    # the measures that make the descriptor, in this order (each one of MEASURES)
    measures: list[str] = field(default_factory=lambda: ["scatter", "group_rotation"])
    window: int = 450  # the last ticks averaged (as the fitness's T_window)
    scale: float = "${world.arena_size}"  # R, m: the length that distances are divided by
    # the archive's bounds of each measure, in order; empty: each measure's default (RANGES)
    ranges: list[Any] = field(default_factory=list)

    def __post_init__(self) -> None:
        check(len(self.measures) >= 1, "descriptor.measures", f"at least one of {', '.join(MEASURES)}",
              list(self.measures))
        for m in self.measures:
            check(m in MEASURES, "descriptor.measures", f"names from {', '.join(MEASURES)}", m)
        check(len(set(self.measures)) == len(self.measures), "descriptor.measures", "each measure once",
              list(self.measures))
        check(not isinstance(self.window, bool) and self.window >= 1, "descriptor.window",
              "a positive number of ticks", self.window)
        check_finite("descriptor.scale", self.scale, "a positive finite length in m", 0, low_open=True)
        if self.ranges:
            check(len(self.ranges) == len(self.measures), "descriptor.ranges",
                  f"one [low, high] per measure ({len(self.measures)})", list(self.ranges))
            for r in self.ranges:
                ok = (isinstance(r, (list, tuple)) and len(r) == 2
                      and all(isinstance(b, (int, float)) and not isinstance(b, bool) and math.isfinite(b) for b in r)
                      and r[0] < r[1])
                check(ok, "descriptor.ranges", "pairs [low, high] of finite numbers with low < high", r)


# where each measure's values lie (magnitudes for the signed ones): the default archive bounds.
# speed and rotation are fractions; the others depend on the scale, these cover a swarm spread
# over about the spawn square
RANGES = {"average_speed": (0.0, 1.0), "angular_momentum": (0.0, 0.5), "radial_variance": (0.0, 0.05),
          "scatter": (0.0, 0.5), "group_rotation": (0.0, 1.0)}


@descriptors.register("swarm", SwarmConfig)
class SwarmMeasures(Descriptor):
    kernel_module = "swarmlab.components.descriptors"
    n_features = len(MEASURES)

    def __init__(self, cfg: SwarmConfig, world=None, dynamics=None, **_):
        if world is not None and cfg.window > world.ticks:
            raise ConfigError(f"descriptor.window: expected at most world.ticks = {world.ticks}, got {cfg.window}")
        self.cfg = cfg
        self.v_max = float(dynamics.v_max) if dynamics is not None else 1.0
        self.names = tuple(cfg.measures)
        self.columns = [MEASURES.index(m) for m in cfg.measures]
        self.ranges = tuple(tuple(float(b) for b in r) for r in cfg.ranges) if cfg.ranges else \
            tuple(RANGES[m] for m in cfg.measures)

    def kernel_params(self) -> np.ndarray:
        return np.array([float(self.cfg.scale), self.v_max])

    def reduce(self, series: np.ndarray) -> np.ndarray:
        """series [..., T, 5] -> descriptors [..., len(measures)]"""
        tail = series[..., -self.cfg.window:, :].mean(axis=-2)
        out = tail[..., self.columns]
        for k, m in enumerate(self.names):
            if m in SIGNED:
                out[..., k] = np.abs(out[..., k])
        return out

    def first_tick(self, ticks: int) -> int:
        return max(0, ticks - self.cfg.window)


@njit(cache=True, **NOALIAS)
def tick(p, x, y, hx, hy, v, w, n, out):
    if out.shape[0] == 0:  # `none`: nothing to measure
        return
    scale = p[0]
    v_max = p[1]
    mx = 0.0
    my = 0.0
    for i in range(n):
        mx += x[i]
        my += y[i]
    mx /= n
    my /= n
    speed = 0.0
    momentum = 0.0
    rotation = 0.0
    mean_r = 0.0
    sum_r2 = 0.0
    for i in range(n):
        dx = x[i] - mx
        dy = y[i] - my
        r2 = dx * dx + dy * dy
        r = math.sqrt(r2)
        ux = v[i] * hx[i]
        uy = v[i] * hy[i]
        cross = ux * dy - uy * dx
        speed += abs(v[i])
        momentum += cross
        if r > 0.0:
            rotation += cross / r
        mean_r += r
        sum_r2 += r2
    mean_r /= n
    spread = 0.0
    for i in range(n):
        dx = x[i] - mx
        dy = y[i] - my
        d = math.sqrt(dx * dx + dy * dy) - mean_r
        spread += d * d
    out[SPEED] = speed / (n * v_max)
    out[MOMENTUM] = momentum / (n * scale * v_max)
    out[RADIAL_VARIANCE] = spread / (n * scale * scale)
    out[SCATTER] = sum_r2 / (n * scale * scale)
    out[ROTATION] = rotation / (n * v_max)
