"""The grid paths of collisions and sensing give the all-pairs results, bit for bit."""
import math

import numpy as np
import pytest
from numba import njit

from swarmlab.components import grid, sensors, world
from swarmlab.components.sensors import BinaryCone, BinaryConeConfig, sees
from swarmlab.components.world import PlaneWorld, WorldConfig

R = 0.075


@njit(cache=False)
def reference_sense(p, x, y, hx, hy, radius, n, reading):
    """Every ordered pair through `sees`, no shortcuts (noise off)."""
    reach2 = (p[0] + radius) ** 2
    for i in range(n):
        hit = 0
        for j in range(n):
            dx = x[j] - x[i]
            dy = y[j] - y[i]
            if j != i and dx * dx + dy * dy <= reach2 and sees(dx, dy, hx[i], hy[i], p[0], p[1], p[2], int(p[3]), radius):
                hit = 1
        reading[i] = hit


def scene(rng, n, side, on_borders, h):
    x = rng.uniform(-side / 2, side / 2, n)
    y = rng.uniform(-side / 2, side / 2, n)
    if on_borders:  # a third exactly on cell borders (and corners), some at distance exactly h
        k = n // 3
        x[:k] = np.round(x[:k] / h) * h
        y[: k // 2] = np.round(y[: k // 2] / h) * h
        x[k: k + 4] = x[0] + h * np.arange(1, 5)
        y[k: k + 4] = y[0]
    heading = rng.uniform(0, 2 * math.pi, n)
    return x, y, heading


@pytest.mark.parametrize("mode", ["body", "centre"])
@pytest.mark.parametrize("fov", [0.4, 1.5, 3.5, 2 * math.pi])
@pytest.mark.parametrize("on_borders", [False, True])
def test_grid_sensing_equals_all_pairs(mode, fov, on_borders):
    rng = np.random.default_rng(hash((mode, fov, on_borders)) % 2**32)
    cone = BinaryCone(BinaryConeConfig(mode=mode, fov=fov, range=3.6))
    p = cone.kernel_params()
    h = p[sensors._TABLE]
    n_grid = 0
    for trial in range(20):
        n = int(rng.integers(grid.GRID_MIN_AGENTS, 400))
        side = float(rng.choice([1.0, 5.0, 20.0, 80.0]))
        x, y, heading = scene(rng, n, side, on_borders, h)
        hx, hy = np.cos(heading), np.sin(heading)
        if trial % 4 == 0:  # headings exactly on the pseudo-angle bin edges and axes
            hx[:8] = [1.0, 0.0, -1.0, 0.0, math.sqrt(0.5), -math.sqrt(0.5), 1.0, -1.0]
            hy[:8] = [0.0, 1.0, 0.0, -1.0, math.sqrt(0.5), math.sqrt(0.5), -0.0, -0.0]
        got = np.full(n, -1, np.int64)
        want = np.full(n, -1, np.int64)
        sensors.sense(p, x, y, hx, hy, R, n, got, 0, 0)
        reference_sense(p, x, y, hx, hy, R, n, want)
        np.testing.assert_array_equal(got, want)
        n_grid += int(want.sum())
    assert n_grid > 0  # the scenes do see something


def test_small_swarms_sense_like_the_reference():
    rng = np.random.default_rng(1)
    p = BinaryCone(BinaryConeConfig()).kernel_params()
    for _ in range(200):
        n = int(rng.integers(2, grid.GRID_MIN_AGENTS))
        x, y, heading = scene(rng, n, 1.5, False, 1.0)
        hx, hy = np.cos(heading), np.sin(heading)
        got, want = np.zeros(n, np.int64), np.zeros(n, np.int64)
        sensors.sense(p, x, y, hx, hy, R, n, got, 0, 0)
        reference_sense(p, x, y, hx, hy, R, n, want)
        np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("skin", [world.SKIN * 2 * R, 1e-4 * R])  # tiny: the list is made again every pass
@pytest.mark.parametrize("on_borders", [False, True])
def test_grid_collisions_equal_all_pairs(on_borders, skin):
    rng = np.random.default_rng(7 + on_borders)
    h = grid.cell_size(2 * R + skin)
    overlaps = 0
    for _ in range(30):
        n = int(rng.integers(grid.GRID_MIN_AGENTS, 500))
        side = float(rng.choice([0.5, 1.5, 4.0]))  # dense: many overlaps, chains of them
        x, y, _ = scene(rng, n, side, on_borders, h)
        if on_borders:
            x[5], y[5] = x[6], y[6]  # coincident centres
            x[7], y[7] = x[8] + 2 * R, y[8]  # exactly touching: no overlap
        passes = int(rng.integers(1, 5))
        xa, ya, xg, yg = x.copy(), y.copy(), x.copy(), y.copy()
        world.resolve_collisions(xa, ya, n, R, passes, np.empty(n), np.empty(n))
        world.resolve_collisions_grid(xg, yg, n, R, passes, np.empty(n), np.empty(n), skin, world.new_neighbours(n, h))
        np.testing.assert_array_equal(xg, xa)
        np.testing.assert_array_equal(yg, ya)
        overlaps += int(np.any(xa != x))
    assert overlaps > 10


@pytest.mark.parametrize("step", [0.002, 0.02, 0.1])  # the list kept for many ticks / a few / made every tick
def test_neighbour_list_kept_across_ticks_equals_all_pairs(step):
    """One list carried through a moving scene (bodies walking, pushed apart each tick): every
    tick's result equals the all-pairs one, whether the list is kept or made again."""
    rng = np.random.default_rng(21)
    n, skin = 400, world.SKIN * 2 * R
    h = grid.cell_size(2 * R + skin)
    x, y, heading = scene(rng, n, 3.0, True, h)
    neighbours = world.new_neighbours(n, h)
    kept = pushed = 0
    for _ in range(40):
        x += step * np.cos(heading)
        y += step * np.sin(heading)
        heading += rng.normal(0, 0.3, n)
        xa, ya = x.copy(), y.copy()
        world.resolve_collisions(xa, ya, n, R, 3, np.empty(n), np.empty(n))
        listed, made_at = neighbours[1][0], neighbours[2].copy()
        pushed += int(np.any(xa != x))
        world.resolve_collisions_grid(x, y, n, R, 3, np.empty(n), np.empty(n), skin, neighbours)
        np.testing.assert_array_equal(x, xa)
        np.testing.assert_array_equal(y, ya)
        kept += int(listed >= 0 and np.array_equal(neighbours[2], made_at))
    assert pushed == 40
    assert (kept > 20) if step == 0.002 else (kept == 0) if step == 0.1 else (0 < kept < 40)


def test_neighbour_list_that_outgrows_its_room_equals_all_pairs():
    """A pile far denser than the list's room (PAIRS_PER_AGENT a body): bigger arrays for the
    call, the same pushes, and no list kept for the next call."""
    rng = np.random.default_rng(4)
    n, skin = 200, world.SKIN * 2 * R
    h = grid.cell_size(2 * R + skin)
    x, y = rng.uniform(-0.2, 0.2, n), rng.uniform(-0.2, 0.2, n)
    xa, ya = x.copy(), y.copy()
    neighbours = world.new_neighbours(n, h)
    world.resolve_collisions(xa, ya, n, R, 2, np.empty(n), np.empty(n))
    world.resolve_collisions_grid(x, y, n, R, 2, np.empty(n), np.empty(n), skin, neighbours)
    np.testing.assert_array_equal(x, xa)
    np.testing.assert_array_equal(y, ya)
    assert neighbours[1][0] == -1


def test_collide_chooses_the_grid_for_large_swarms_with_the_same_result():
    n = 300
    w = PlaneWorld(WorldConfig(n_agents=n, arena_size=3.0))
    p = w.kernel_params()
    rng = np.random.default_rng(3)
    x, y = rng.uniform(-1.5, 1.5, n), rng.uniform(-1.5, 1.5, n)
    xa, ya, xg, yg = x.copy(), y.copy(), x.copy(), y.copy()
    world.collide(p, xg, yg, n, np.empty(n), np.empty(n))
    world.resolve_collisions(xa, ya, n, R, int(p[1]), np.empty(n), np.empty(n))
    assert np.any(xa != x)
    np.testing.assert_array_equal(xg, xa)
    np.testing.assert_array_equal(yg, ya)


def test_grid_lists_every_agent_once_in_its_cell():
    rng = np.random.default_rng(5)
    n, h = 1000, 0.3
    x, y = rng.uniform(-10, 10, n), rng.uniform(-10, 10, n)
    x[:50] = np.round(x[:50] / h) * h
    g = grid.new_grid(n, h)
    grid.build(g, x, y, n)
    inv_h, ms, start, order, gx, _, gcx, gcy, acx, _ = g
    assert sorted(order) == list(range(n))
    np.testing.assert_array_equal(gx, x[order])
    np.testing.assert_array_equal(acx, np.floor(x * inv_h[0]).astype(np.int64))
    for b in range(len(start) - 1):
        for k in range(start[b], start[b + 1]):
            assert grid.bucket(gcx[k], gcy[k], ms) == b
        assert list(order[start[b]:start[b + 1]]) == sorted(order[start[b]:start[b + 1]])


@pytest.mark.parametrize("mode", ["body", "centre"])
def test_grid_sensing_with_memory_equals_all_pairs(mode):
    """Whatever the memory holds (stale, random, out of range, the agent itself), the readings
    are the all-pairs ones; over a moving scene, the memory carried from tick to tick."""
    rng = np.random.default_rng(11 + (mode == "body"))
    cone = BinaryCone(BinaryConeConfig(mode=mode, fov=0.4, range=3.6))
    cone.radius = R
    p = cone.kernel_params()
    n = 300
    x, y, heading = scene(rng, n, 6.0, True, p[7])
    memory = rng.integers(-3, n + 3, n)
    memory[:5] = np.arange(5)
    for t in range(30):
        hx, hy = np.cos(heading), np.sin(heading)
        got, want = np.empty(n, np.int64), np.empty(n, np.int64)
        sensors.sense(p, x, y, hx, hy, R, n, got, 0, t, memory)
        reference_sense(p, x, y, hx, hy, R, n, want)
        np.testing.assert_array_equal(got, want)
        x += 0.05 * hx
        y += 0.05 * hy
        heading += rng.normal(0, 0.2, n)
    assert np.any(memory >= 0)


@pytest.mark.parametrize("step", [0.005, 0.05, 0.5])  # the grid kept for many ticks / a few / made every tick
def test_grid_sensing_kept_across_ticks_equals_all_pairs(step):
    """One grid state (and memory) carried through a moving scene: every tick's readings equal
    the all-pairs ones, while the bodies drift up to the table's skin from the cells they were
    filed in, and after the grid is made again."""
    rng = np.random.default_rng(13)
    cone = BinaryCone(BinaryConeConfig(fov=0.4, range=3.6))
    cone.radius = R
    p = cone.kernel_params()
    n = 300
    x, y, heading = scene(rng, n, 6.0, True, p[sensors._TABLE])
    memory, state = np.full(n, -1, np.int64), sensors.init(p, n)
    kept = 0
    for t in range(40):
        hx, hy = np.cos(heading), np.sin(heading)
        got, want = np.empty(n, np.int64), np.empty(n, np.int64)
        made_at = state[2].copy()
        sensors.sense(p, x, y, hx, hy, R, n, got, 0, t, memory, state)
        reference_sense(p, x, y, hx, hy, R, n, want)
        np.testing.assert_array_equal(got, want)
        kept += int(t > 0 and np.array_equal(state[2], made_at))
        x += step * hx
        y += step * hy
        heading += rng.normal(0, 0.5, n)
    assert (kept > 20) if step == 0.005 else (kept == 0) if step == 0.5 else (0 < kept < 39)


def test_near_pairs_list_every_close_pair_in_order_or_say_they_do_not_fit():
    """The neighbour list of the collision grid: every pair closer than the reach, once, ordered
    by i then j; -1 when the arrays given have too little room."""
    rng = np.random.default_rng(8)
    n, reach = 400, 0.3
    x, y = rng.uniform(-1.5, 1.5, n), rng.uniform(-1.5, 1.5, n)  # dense: several partners each
    g = grid.new_grid(n, grid.cell_size(reach))

    def near(room):
        pair_i, pair_j = np.empty(room, np.int64), np.empty(room, np.int64)
        count = world._near_pairs(x, y, n, reach * reach, g, pair_i, pair_j, np.zeros(n + 1, np.int64),
                                  np.empty(room, np.int64))
        return count, pair_i, pair_j

    d2 = (x[:, None] - x[None, :]) ** 2 + (y[:, None] - y[None, :]) ** 2
    want = [(i, j) for i in range(n) for j in range(i + 1, n) if d2[i, j] < reach * reach]
    count, pair_i, pair_j = near(40 * n)
    assert count == len(want) > 4 * n
    assert list(zip(pair_i[:count].tolist(), pair_j[:count].tolist())) == want
    assert near(len(want) // 2)[0] == -1


def test_large_swarms_are_numbered_along_the_plane():
    """From GRID_MIN_AGENTS agents on, spawn numbers the drawn agents in Z-order of their cells:
    the same poses, another numbering, neighbours near in memory; smaller swarms keep the draws'."""
    for n in (grid.GRID_MIN_AGENTS - 1, grid.GRID_MIN_AGENTS, 2000):
        cfg = WorldConfig(n_agents=n, arena_size=1.2 * math.sqrt(n / 10))
        pos, heading = PlaneWorld(cfg).spawn([3, 4])
        for k, seed in enumerate((3, 4)):
            drawn, drawn_heading = world.spawn_square(seed, n, cfg.arena_size, cfg.agent_radius, cfg.spawn_max_tries)
            if n < grid.GRID_MIN_AGENTS:
                assert np.array_equal(pos[k], drawn) and np.array_equal(heading[k], drawn_heading)
                continue
            order = np.lexsort((drawn[:, 1], drawn[:, 0]))
            again = np.lexsort((pos[k][:, 1], pos[k][:, 0]))
            assert np.array_equal(pos[k][again], drawn[order])  # the same poses, each once
            assert np.array_equal(heading[k][again], drawn_heading[order])
            if n == 2000:  # consecutive agents are near: far nearer than in the order drawn
                step = np.linalg.norm(np.diff(pos[k], axis=0), axis=1)
                drawn_step = np.linalg.norm(np.diff(drawn, axis=0), axis=1)
                assert np.median(step) < 0.2 * np.median(drawn_step)
    c = grid.cell_order(np.array([[0.0, 0.0], [1.5, 0.2], [0.2, 1.5], [1.6, 1.7], [0.1, 0.1]]), 1.0)
    assert c.tolist() == [0, 4, 1, 2, 3]  # cells (0,0) (0,0) (1,0) (0,1) (1,1), ties by index
    assert grid.cell_order(np.zeros((4, 2)), 0.0).tolist() == [0, 1, 2, 3]
