"""Behaviour descriptors: the compiled measures against hand-computed values, and the episode's
in-kernel measures against the same formulas applied to its recorded trajectory."""
import math

import numpy as np
import pytest

from swarmlab.components.descriptors import MEASURES, tick
from swarmlab.core.assembly import episode_for
from swarmlab.core.errors import ConfigError


def measure(x, y, heading, v, scale=1.0, v_max=0.2):
    x, y, heading, v = (np.asarray(a, dtype=float) for a in (x, y, heading, v))
    out = np.zeros(len(MEASURES))
    tick(np.array([scale, v_max]), x, y, np.cos(heading), np.sin(heading), v, np.zeros_like(v), len(x), out)
    return dict(zip(MEASURES, out))


def test_two_agents_by_hand():
    # centroid (1, 0); offsets (-1, 0) and (1, 0); velocities (0.1, 0) and (0, 0.2)
    m = measure([0, 2], [0, 0], [0, math.pi / 2], [0.1, 0.2])
    assert m["average_speed"] == pytest.approx(0.75)  # (0.1 + 0.2) / (2 * 0.2)
    # u x d: 0.1 * 0 - 0 * -1 = 0 and 0 * 0 - 0.2 * 1 = -0.2
    assert m["angular_momentum"] == pytest.approx(-0.5)  # -0.2 / (2 * 1 * 0.2)
    assert m["group_rotation"] == pytest.approx(-0.5)  # (-0.2 / 1) / (2 * 0.2)
    assert m["radial_variance"] == pytest.approx(0.0)  # both at distance 1
    assert m["scatter"] == pytest.approx(1.0)  # (1 + 1) / 2


def test_three_collinear_agents_by_hand():
    # centroid (4/3, 0); distances 4/3, 1/3, 5/3 (mean 10/9); at rest
    m = measure([0, 1, 3], [0, 0, 0], [0, 0, 0], [0, 0, 0], scale=2.0)
    assert m["radial_variance"] == pytest.approx((26 / 81) / 4)  # (4 + 49 + 25) / 81 / 3, over R^2 = 4
    assert m["scatter"] == pytest.approx((14 / 9) / 4)  # (16 + 1 + 25) / 9 / 3, over R^2
    assert m["average_speed"] == m["angular_momentum"] == m["group_rotation"] == 0.0


def test_a_mill_turns_at_full_speed():
    # four agents on a circle of radius 0.5, each heading along the circle, anticlockwise
    phi = np.arange(4) * math.pi / 2
    m = measure(0.5 * np.cos(phi), 0.5 * np.sin(phi), phi + math.pi / 2, [0.2] * 4, scale=1.0)
    assert m["average_speed"] == pytest.approx(1.0)
    assert abs(m["group_rotation"]) == pytest.approx(1.0)
    assert abs(m["angular_momentum"]) == pytest.approx(0.5)  # radius / R
    assert m["radial_variance"] == pytest.approx(0.0, abs=1e-15)
    assert m["scatter"] == pytest.approx(0.25)
    # the clockwise mill is the same behaviour: the descriptor takes magnitudes
    m2 = measure(0.5 * np.cos(phi), 0.5 * np.sin(phi), phi - math.pi / 2, [0.2] * 4, scale=1.0)
    assert m2["group_rotation"] == pytest.approx(-m["group_rotation"])


ALL = "[" + ",".join(MEASURES) + "]"


def test_reduce_averages_the_window_and_takes_magnitudes():
    ep = episode_for(["descriptor=swarm", "world.ticks=6", "fitness.window=3", "descriptor.window=2",
                      f"descriptor.measures=[group_rotation,scatter]"])
    series = np.zeros((1, 6, 5))
    series[0, :, MEASURES.index("group_rotation")] = [9, 9, 9, 9, -0.25, -0.75]
    series[0, :, MEASURES.index("scatter")] = [9, 9, 9, 9, 0.1, 0.3]
    assert ep.descriptor.reduce(series)[0] == pytest.approx([0.5, 0.2])
    assert ep.descriptor.names == ("group_rotation", "scatter")


def _from_trajectory(traj, actions, scale, v_max, window):
    """The measures of one recorded episode, in numpy from the formulas: traj [T, N, 4]."""
    x, y, th, reading = traj[..., 0], traj[..., 1], traj[..., 2], traj[..., 3]
    before = np.vstack([np.zeros((1, x.shape[1])), reading[:-1]])  # the controller acts on last tick's reading
    v = np.where(before != 0, actions[0], actions[2])
    dx, dy = x - x.mean(1, keepdims=True), y - y.mean(1, keepdims=True)
    r = np.hypot(dx, dy)
    cross = v * np.cos(th) * dy - v * np.sin(th) * dx
    n = x.shape[1]
    per_tick = np.stack([
        np.abs(v).sum(1) / (n * v_max),
        cross.sum(1) / (n * scale * v_max),
        ((r - r.mean(1, keepdims=True)) ** 2).sum(1) / (n * scale ** 2),
        (r ** 2).sum(1) / (n * scale ** 2),
        (cross / r).sum(1) / (n * v_max),
    ], axis=1)
    tail = per_tick[-window:].mean(0)
    tail[[1, 4]] = np.abs(tail[[1, 4]])
    return tail


@pytest.mark.parametrize("genome", [[0.9, 0.1, 0.6, 0.3], [0.8, 0.55, 0.8, 0.2]])
def test_the_episode_measures_what_its_trajectory_shows(genome):
    ep = episode_for(["descriptor=swarm", "world.ticks=120", "fitness.window=50", "descriptor.window=40",
                      f"descriptor.measures={ALL}"])
    g = [np.array(genome)]
    plain = ep.run(g, [0, 3])
    recorded = ep.run(g, [0, 3], record=True)
    assert np.array_equal(plain.descriptors, recorded.descriptors)  # skipping early ticks changes nothing
    actions = ep.controller.actions(g)[0]
    for s in range(2):
        expected = _from_trajectory(recorded.trajectory[0, s], actions, 1.2, 0.2, 40)
        assert plain.descriptors[0, s] == pytest.approx(expected, rel=1e-9, abs=1e-12)
    # the fitness is the same with or without the descriptor measured beside it
    bare = episode_for(["world.ticks=120", "fitness.window=50"]).run(g, [0, 3])
    assert np.array_equal(bare.scores, plain.scores)
    assert bare.descriptors is None


@pytest.mark.parametrize("override, field", [
    ("descriptor.measures=[speed]", "descriptor.measures"),
    ("descriptor.measures=[]", "descriptor.measures"),
    ("descriptor.window=0", "descriptor.window"),
    ("descriptor.scale=-1", "descriptor.scale"),
    ("descriptor.ranges=[[0,1]]", "descriptor.ranges"),
    ("descriptor.window=5000", "descriptor.window"),
])
def test_bad_descriptor_settings_are_refused_in_one_line(override, field):
    with pytest.raises(ConfigError) as e:
        episode_for(["descriptor=swarm", override])
    assert str(e.value).startswith(field) and "\n" not in str(e.value)
