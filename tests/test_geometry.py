"""Geometry and metric pinned to hand-computed cases."""
import math

import numpy as np
import pytest

from swarmlab.components import dynamics, fitness, sensors, world
from swarmlab.components.fitness import Circliness, CirclinessConfig
from swarmlab.components.sensors import BinaryCone, BinaryConeConfig

R = 0.075


def test_unicycle_one_tick():
    p = dynamics.Unicycle(dynamics.UnicycleConfig()).kernel_params()
    x, y, th = np.array([1.0, 0.0]), np.array([2.0, 0.0]), np.array([0.3, 0.0])
    v, w = np.array([0.1, 5.0]), np.array([1.0, -9.0])  # second agent is clipped
    dynamics.step(p, x, y, th, np.cos(th), np.sin(th), v, w, 2)
    dt = 1 / 7.5
    assert x[0] == pytest.approx(1.0 + 0.1 * math.cos(0.3) * dt)
    assert y[0] == pytest.approx(2.0 + 0.1 * math.sin(0.3) * dt)
    assert th[0] == pytest.approx(0.3 + 1.0 * dt)
    assert x[1] == pytest.approx(0.2 * dt) and y[1] == 0.0
    assert th[1] == pytest.approx(-2.0 * dt)


def reading(mode, other, heading=0.0, fov=0.4, rng=3.6):
    p = BinaryCone(BinaryConeConfig(mode=mode, fov=fov, range=rng)).kernel_params()
    x = np.array([0.0, other[0]])
    y = np.array([0.0, other[1]])
    th = np.array([heading, math.pi])  # the other agent looks away
    out = np.zeros(2, np.int64)
    sensors.sense(p, x, y, np.cos(th), np.sin(th), R, 2, out, 0, 0)
    return int(out[0])


def polar(d, angle):
    return (d * math.cos(angle), d * math.sin(angle))


@pytest.mark.parametrize("mode", ["body", "centre"])
def test_sensor_range_limit(mode):
    assert reading(mode, (3.6, 0.0)) == 1
    assert reading(mode, (3.6 + 0.001, 0.0)) == (1 if mode == "body" else 0)  # body pokes into the sector
    assert reading(mode, (3.6 + R + 0.001, 0.0)) == 0


def test_sensor_just_outside_cone():
    # centre 0.01 rad beyond the edge ray at 1 m: body-aware still sees the disc
    # (it crosses the edge ray, 1 * sin(0.01) < r), the centre-only test does not
    assert reading("centre", polar(1.0, 0.21)) == 0
    assert reading("body", polar(1.0, 0.21)) == 1
    assert reading("centre", polar(1.0, 0.19)) == 1


def test_sensor_body_overlapping_cone_edge():
    # perpendicular distance from the edge ray: 1 * sin(0.05) = 0.050 < r -> seen;
    # 1 * sin(0.1) = 0.0998 > r -> not seen
    assert reading("body", polar(1.0, 0.25)) == 1
    assert reading("body", polar(1.0, -0.25)) == 1
    assert reading("body", polar(1.0, 0.30)) == 0


@pytest.mark.parametrize("mode", ["body", "centre"])
def test_sensor_behind_agent(mode):
    assert reading(mode, (-1.0, 0.0)) == 0
    assert reading(mode, polar(0.5, math.pi - 0.1)) == 0


def test_sensor_follows_heading_and_wide_fov():
    assert reading("centre", (0.0, 1.0), heading=math.pi / 2) == 1
    assert reading("centre", (0.0, 1.0), heading=0.0) == 0
    assert reading("centre", (-1.0, 0.0), fov=2 * math.pi) == 1  # full circle sees behind


def test_sensor_noise_is_deterministic_and_rated():
    p = BinaryCone(BinaryConeConfig(p_false_positive=0.3)).kernel_params()
    hits = []
    for t in range(4000):
        out = np.zeros(1, np.int64)
        sensors.sense(p, np.zeros(1), np.zeros(1), np.ones(1), np.zeros(1), R, 1, out, 7, t)
        hits.append(out[0])
    assert abs(np.mean(hits) - 0.3) < 0.03
    out2 = np.zeros(1, np.int64)
    sensors.sense(p, np.zeros(1), np.zeros(1), np.ones(1), np.zeros(1), R, 1, out2, 7, 3999)
    assert out2[0] == hits[-1]


def test_overlapping_discs_pushed_apart_symmetrically():
    x, y = np.array([0.0, 0.1]), np.array([0.0, 0.0])
    world.resolve_collisions(x, y, 2, R, 3, np.empty(2), np.empty(2))
    assert x == pytest.approx([-0.025, 0.125])
    assert y == pytest.approx([0.0, 0.0])
    # diagonal overlap: pushed along the line of centres
    x, y = np.array([0.0, 0.1]), np.array([0.0, 0.1])
    world.resolve_collisions(x, y, 2, R, 3, np.empty(2), np.empty(2))
    assert math.hypot(x[1] - x[0], y[1] - y[0]) == pytest.approx(2 * R)
    assert x[0] + x[1] == pytest.approx(0.1) and x[0] == pytest.approx(y[0])


def test_separated_discs_untouched():
    x, y = np.array([0.0, 0.2]), np.array([0.0, 0.0])
    world.resolve_collisions(x, y, 2, R, 3, np.empty(2), np.empty(2))
    assert list(x) == [0.0, 0.2]


def circle_series(headings_offset, n=10, ticks=5):
    phi = np.linspace(0, 2 * np.pi, n, endpoint=False)
    x, y = 3 + np.cos(phi), -1 + np.sin(phi)
    th = phi + headings_offset
    out = np.zeros((ticks, 2))
    for t in range(ticks):
        fitness.tick(np.zeros(1), x, y, np.cos(th), np.sin(th), n, out[t])
    return out


def test_circliness_perfect_mill_is_one():
    s = circle_series(math.pi / 2)
    assert s[0] == pytest.approx([0.0, 0.0], abs=1e-12)
    assert Circliness(CirclinessConfig(window=3)).reduce(s[None])[0] == pytest.approx(1.0)


def test_circliness_radial_headings_is_zero():
    s = circle_series(0.0)
    assert s[0, 1] == pytest.approx(1.0)
    assert Circliness(CirclinessConfig(window=3)).reduce(s[None])[0] == pytest.approx(0.0, abs=1e-12)


def test_fatness_of_a_filled_disc():
    # r_min / r_max = 0.5 -> fatness 0.75
    x, y, th = np.array([1.0, -0.5, 0.0, 0.0]), np.array([0.0, 0.0, 0.8, -0.8]), np.zeros(4)
    x = x - x.mean()
    out = np.zeros(2)
    fitness.tick(np.zeros(1), x, y, np.cos(th), np.sin(th), 4, out)
    r = np.hypot(x - x.mean(), y - y.mean())
    assert out[0] == pytest.approx(1 - r.min() ** 2 / r.max() ** 2)


def test_circliness_window_is_the_last_ticks():
    s = np.zeros((1, 10, 2))
    s[0, :5, 1] = 1.0  # bad early ticks fall outside a 5-tick window
    assert Circliness(CirclinessConfig(window=5)).reduce(s)[0] == 1.0
    assert Circliness(CirclinessConfig(window=10)).reduce(s)[0] == 0.5


def _spawn_one_by_one(seed, n, side, radius, max_tries):
    """The spawn as specified, draw by draw: each position tested against every earlier agent."""
    rng = np.random.default_rng(seed)
    pos = np.empty((n, 2))
    for i in range(n):
        for _ in range(max_tries):
            p = rng.uniform(-side / 2, side / 2, size=2)
            if i == 0 or np.min(np.sum((pos[:i] - p) ** 2, axis=1)) > (2.0 * radius) ** 2:
                pos[i] = p
                break
        else:
            return None
    return pos, rng.uniform(0.0, 2.0 * math.pi, size=n)


@pytest.mark.parametrize("n,side,radius,max_tries,refusals", [
    (10, 1.2, R, 10000, "none"), (100, 2.4, R, 10000, "none"), (400, 12.0, R, 10000, "none"),
    (200, 1.5, 0.0, 10, "none"),
    (18, 1.0, R, 10, "some"), (300, 2.0, R, 10000, "all"), (60, 0.8, 0.06, 10000, "all")])
def test_spawn_equals_the_draw_by_draw_definition(n, side, radius, max_tries, refusals):
    """The compiled placement (cell lists, draws read ahead in blocks) gives the positions and
    headings of drawing and testing one by one, bit for bit, including dense squares where many
    draws are refused, and refuses where the definition runs out of tries."""
    refused = 0
    for seed in range(12):
        want = _spawn_one_by_one(seed, n, side, radius, max_tries)
        if want is None:
            refused += 1
            with pytest.raises(world.ConfigError, match="world.arena_size"):
                world.spawn_square(seed, n, side, radius, max_tries)
            continue
        pos, heading = world.spawn_square(seed, n, side, radius, max_tries)
        np.testing.assert_array_equal(pos, want[0])
        np.testing.assert_array_equal(heading, want[1])
    assert {"none": refused == 0, "some": 0 < refused < 12, "all": refused == 12}[refusals]


def test_spawn_is_seeded_and_overlap_free():
    w = world.PlaneWorld(world.WorldConfig())
    pos, th = w.spawn([3, 3, 4])
    assert np.array_equal(pos[0], pos[1]) and not np.array_equal(pos[0], pos[2])
    assert np.all(np.abs(pos) <= 0.6) and np.all((th >= 0) & (th < 2 * np.pi))
    d = np.linalg.norm(pos[0][:, None] - pos[0][None], axis=-1) + np.eye(10)
    assert d.min() > 2 * R
