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

from swarmlab.core.borrow import NOALIAS, borrow
from swarmlab.core.contracts import Sensor
from swarmlab.core.errors import check, check_finite, is_number
from swarmlab.components.grid import GRID_MIN_AGENTS, build, new_grid, row_slices
from swarmlab.core.registry import sensors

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
    kernel_module = "swarmlab.components.sensors"
    n_values = 2  # h in {0, 1}
    memory = 1  # the agent each one saw last tick (the grid path tests it first)
    stateful = True  # `init`: the grid path's cell lists, kept across ticks

    def __init__(self, cfg: BinaryConeConfig, world=None, **_):
        self.cfg = cfg
        self.radius = world.radius if world is not None else None
        self._params: np.ndarray | None = None
        if getattr(world, "n_agents", GRID_MIN_AGENTS) < GRID_MIN_AGENTS:  # every pair tested each tick
            # (the same readings as the grid path's): no grid to compile, no memory, no state
            self.kernel_module, self.memory, self.stateful = "swarmlab.components.pairs", 0, False

    def kernel_params(self) -> np.ndarray:
        """[range, cos(fov/2), sin(fov/2), mode, p_fp, p_fn, noise_seed] then the cell table
        of the grid path (`cone_cells`), for the world's body radius."""
        if self._params is None:
            half = self.cfg.fov / 2
            head = np.array([
                self.cfg.range, math.cos(half), math.sin(half), float(MODES[self.cfg.mode]),
                self.cfg.p_false_positive, self.cfg.p_false_negative, float(self.cfg.noise_seed),
            ])
            self._params = np.concatenate([head, cone_cells(self.cfg.range, half, self.radius)])
        return self._params

    def regions(self, x, y, heading) -> np.ndarray:
        return cone_polygons(x, y, heading, self.cfg.range, self.cfg.fov)


def cone_polygons(x, y, heading, rng: float, fov: float, points: int = 9) -> np.ndarray:
    """The cones of agents at (x, y) facing `heading`, out to `rng` m with total opening `fov`:
    [n, points + 1, 2], the apex then `points` points along the far arc (for drawing)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    a = np.asarray(heading, dtype=float)[:, None] + np.linspace(-fov / 2, fov / 2, points)[None, :]
    polys = np.empty((x.shape[0], points + 1, 2))
    polys[:, 0, 0], polys[:, 0, 1] = x, y
    polys[:, 1:, 0] = x[:, None] + rng * np.cos(a)
    polys[:, 1:, 1] = y[:, None] + rng * np.sin(a)
    return polys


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


# The grid path: cells of side reach / CONE_CELLS_PER_REACH; headings fall into HEADING_BINS
# bins of the pseudo-angle (no trig); for each bin, the cells that may hold a body the cone sees.
CONE_CELLS_PER_REACH = 8
HEADING_BINS = 64
_TABLE = 7  # index in the params where the grid table starts
# The grid is kept across ticks while no body has moved GRID_SKIN (m) since it was made: the cell
# table allows for a body that far from the cell it was filed in (several ticks at 0.027 m a
# tick; at N = 1000, 0.1 and 0.2 measured alike, 0.05 and 0.3 slower).
GRID_SKIN = 0.2


def _pseudo_inverse(pa: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The direction of pseudo-angle pa in [0, 4] (inverse of `_pseudo_angle`)."""
    q = np.minimum(np.floor(pa), 3)
    f = pa - q
    ux = np.select([q == 0, q == 1, q == 2], [1 - f, -f, f - 1], f)
    uy = np.select([q == 0, q == 1, q == 2], [f, 1 - f, -f], f - 1)
    return ux, uy


def cone_cells(rng: float, half: float, radius: float | None, skin: float = GRID_SKIN) -> np.ndarray:
    """Per heading bin, the cells (offsets a, b) that may hold the centre of a body of radius r
    that a cone (range rng, half-angle half) from anywhere in cell (0, 0) sees, as runs of
    cells along a row (b, a_lo, a_hi), nearest run first. Conservative: the cell's 2h x 2h
    box of possible offsets, grown by r, is tested against the cone widened by the bin's
    spread (plus margins far above rounding).

    A body may lie up to `skin` from the cell it is filed in (a grid kept from an earlier tick).

    Layout: [h, r, skin, B, ptr[0 .. B], b_0, a_lo_0, a_hi_0, b_1, ...] (floats)."""
    r = 0.1 if radius is None else float(radius)
    h = (rng + r) / CONE_CELLS_PER_REACH
    k = CONE_CELLS_PER_REACH + 2 + math.ceil(skin / h)
    a, b = np.meshgrid(np.arange(-k, k + 1), np.arange(-k, k + 1), indexing="ij")
    a, b = a.ravel(), b.ravel()
    px, py = a * h, b * h
    grow = r + skin + h * math.sqrt(2) + 1e-6
    edges = np.arange(HEADING_BINS + 1) * (4.0 / HEADING_BINS)
    ex, ey = _pseudo_inverse(edges)
    angles = np.unwrap(np.arctan2(ey, ex))
    ptr = [0]
    cells = []
    for k_bin in range(HEADING_BINS):
        a0, a1 = angles[k_bin], angles[k_bin + 1]
        c = 0.5 * (a0 + a1)
        hw = half + 0.5 * abs(a1 - a0) + 1e-6
        u = px * math.cos(c) + py * math.sin(c)
        v = np.abs(-px * math.sin(c) + py * math.cos(c))
        rho = np.hypot(u, v)
        if hw >= math.pi:
            dist = np.maximum(rho - rng, 0.0)
        else:
            phi = np.arctan2(v, u)
            t = np.clip(u * math.cos(hw) + v * math.sin(hw), 0.0, rng)
            edge = np.hypot(u - t * math.cos(hw), v - t * math.sin(hw))
            dist = np.where(phi <= hw, np.maximum(rho - rng, 0.0), edge)
        keep = dist <= grow
        runs = []
        for row in np.unique(b[keep]):
            sel = keep & (b == row)
            cols = a[sel]
            near = rho[sel]
            cut = np.flatnonzero(np.diff(cols) != 1) + 1
            for c_run, r_run in zip(np.split(cols, cut), np.split(near, cut)):
                runs.append((r_run.min(), row, c_run[0], c_run[-1]))
        runs.sort()
        cells.append(np.array([r[1:] for r in runs], dtype=np.float64).ravel())
        ptr.append(ptr[-1] + len(runs))
    return np.concatenate([[h, r, skin, HEADING_BINS], ptr, *cells]).astype(np.float64)


@njit(cache=True, inline="always")
def _pseudo_angle(hx, hy):
    """A monotone stand-in for the angle of (hx, hy), in [0, 4): no trig."""
    if hy >= 0.0:
        if hx >= 0.0:
            return hy / (hx + hy)
        return 1.0 - hx / (hy - hx)
    if hx < 0.0:
        return 2.0 - hy / (-hx - hy)
    return 3.0 + hx / (hx - hy)


@njit(cache=True, inline="always")
def _visible(dx, dy, hx, hy, rng, cos_half, sin_half, mode, radius, reach2, wedge, slack):
    """sees(), behind two cheap necessary conditions (squared reach; the wedge test below)."""
    if dx * dx + dy * dy > reach2:
        return False
    # A body the cone sees lies within r of both edge lines: |cross| cos - along sin <= r
    # (exact for fov <= pi; the slack is far above rounding). Most pairs fail this test.
    if wedge:
        cross = hx * dy - hy * dx
        if cross < 0.0:
            cross = -cross
        if cross * cos_half - (dx * hx + dy * hy) * sin_half > slack:
            return False
    return sees(dx, dy, hx, hy, rng, cos_half, sin_half, mode, radius)


@njit(cache=True)
def _noisy(p, hit, noise_key, tick, i):
    u = uniform01(int(p[6]), noise_key, tick, i)
    if hit == 1 and u < p[5]:
        return 0
    if hit == 0 and u < p[4]:
        return 1
    return hit


@njit(cache=True)
def new_grid_state(n, h):
    """The grid path's state for n agents and cells of side h: (grid, [1: made], positions when
    it was made x0, y0)."""
    return new_grid(n, h), np.zeros(1, np.int64), np.empty(n), np.empty(n)


@njit(cache=True)
def init(p, n):
    """`sense`'s state for one episode: the grid path's cell lists, kept across its ticks (room
    for none where every pair is tested)."""
    grid_path = n >= GRID_MIN_AGENTS and p.shape[0] > _TABLE
    return new_grid_state(n if grid_path else 0, p[_TABLE] if grid_path else 1.0)


@njit(cache=True, inline="always")  # the state is many arrays: no call that copies them at small N
def sense(p, x, y, hx_all, hy_all, radius, n, reading, noise_key, tick, memory=None, state=None):
    """Write every agent's reading. `memory` (int64[n], -1 at the start of an episode and kept
    across its ticks, see `BinaryCone.memory`) is where the grid path notes the agent each one
    saw, to test that one first next tick. A reading is an OR over the other agents, so the
    order of the tests cannot change it: the readings are the same with or without memory.
    `state`: `init(p, n)`, kept across the episode's ticks (None: a grid for this call alone)."""
    if n >= GRID_MIN_AGENTS and p.shape[0] > _TABLE and radius <= p[_TABLE + 1]:
        if state is None:
            own = new_grid_state(n, p[_TABLE])
        else:
            own = state
        if memory is None:
            _sense_grid(p, x, y, hx_all, hy_all, radius, n, reading, noise_key, tick, np.empty(0, np.int64), own)
        else:
            _sense_grid(p, x, y, hx_all, hy_all, radius, n, reading, noise_key, tick, memory, own)
    else:
        _sense_pairs(p, x, y, hx_all, hy_all, radius, n, reading, noise_key, tick)


@njit(cache=True, **NOALIAS)
def _sense_pairs(p, x, y, hx_all, hy_all, radius, n, reading, noise_key, tick):
    """Every pair tested (the reference, and the faster path for small swarms)."""
    rng = p[0]
    cos_half = p[1]
    sin_half = p[2]
    mode = int(p[3])
    noisy = p[4] > 0.0 or p[5] > 0.0
    reach2 = (rng + radius) * (rng + radius)
    wedge = cos_half >= 0.0
    slack = radius + 1e-9 * (1.0 + rng + radius)
    for i in range(n):
        hx = hx_all[i]
        hy = hy_all[i]
        xi = x[i]
        yi = y[i]
        hit = 0
        for j in range(n):
            if j == i:
                continue
            if _visible(x[j] - xi, y[j] - yi, hx, hy, rng, cos_half, sin_half, mode, radius, reach2, wedge, slack):
                hit = 1
                break
        reading[i] = _noisy(p, hit, noise_key, tick, i) if noisy else hit


@njit(cache=True, inline="always")
def _seen_before(memory, i, x, y, xi, yi, hx, hy, rng, cos_half, sin_half, mode, radius, reach2, wedge, slack):
    """Does agent i still see the agent it saw last tick (memory[i], -1 for none)?"""
    m = memory[i]
    # plain ifs: numba compiled the same test as one `and` chain about 6x slower (measured)
    if m < 0 or m >= x.shape[0] or m == i:
        return False
    return _visible(x[m] - xi, y[m] - yi, hx, hy, rng, cos_half, sin_half, mode, radius, reach2, wedge, slack)


@njit(cache=True, **NOALIAS)
def _sense_grid(p, x, y, hx_all, hy_all, radius, n, reading, noise_key, tick, memory, state):
    """`sense` through cell lists: per agent, first the agent it saw last tick (with `memory`),
    then the cells of its heading bin, nearest first, stopping at the first body seen (the same
    predicate on every pair it tests; the pairs it skips cannot be seen, so the readings equal
    the all-pairs loop's). The grid in `state` is made again once some body has moved 0.9 of
    the table's skin since it was made; until then the bodies are tested at their current
    positions, each filed in the cell of its earlier one, which the table allows for."""
    rng = p[0]
    cos_half = p[1]
    sin_half = p[2]
    mode = int(p[3])
    noisy = p[4] > 0.0 or p[5] > 0.0
    reach2 = (rng + radius) * (rng + radius)
    wedge = cos_half >= 0.0
    slack = radius + 1e-9 * (1.0 + rng + radius)
    remember = memory.shape[0] >= n
    skin = p[_TABLE + 2]
    n_bins = int(p[_TABLE + 3])
    ptr0 = _TABLE + 4
    cells0 = ptr0 + n_bins + 1
    own_grid, made, x0, y0 = state
    fresh = made[0] == 0
    if not fresh:
        reach = 0.9 * skin
        moved2 = 0.0
        for m in range(n):
            ex = x[m] - x0[m]
            ey = y[m] - y0[m]
            moved2 = max(moved2, ex * ex + ey * ey)
        fresh = not moved2 < reach * reach
    if fresh:
        build(own_grid, x, y, n)
        for m in range(n):
            x0[m] = x[m]
            y0[m] = y[m]
        made[0] = 1
    grid = borrow(own_grid)  # no reference counts for the tuple passed per cell run (swarmlab.core.borrow)
    order, gcx, gcy = grid[3], grid[6], grid[7]
    inv_h = grid[0][0]
    scale = n_bins / 4.0
    for pi in range(n):  # in cell order: neighbours are near in memory
        i = order[pi]
        hx = hx_all[i]
        hy = hy_all[i]
        xi = x[i]
        yi = y[i]
        if remember and _seen_before(memory, i, x, y, xi, yi, hx, hy, rng, cos_half, sin_half, mode, radius, reach2,
                                     wedge, slack):
            reading[i] = _noisy(p, 1, noise_key, tick, i) if noisy else 1
            continue
        k_bin = int(_pseudo_angle(hx, hy) * scale)
        if k_bin >= n_bins:
            k_bin = n_bins - 1
        ci = np.int64(math.floor(xi * inv_h))  # its cell now (the table allows for the others' moves)
        ri = np.int64(math.floor(yi * inv_h))
        forward = hx >= 0.0
        hit = 0
        seen = -1
        for e in range(int(p[ptr0 + k_bin]), int(p[ptr0 + k_bin + 1])):
            ty = ri + np.int64(p[cells0 + 3 * e])
            lo_x = ci + np.int64(p[cells0 + 3 * e + 1])
            hi_x = ci + np.int64(p[cells0 + 3 * e + 2])
            a0, a1, b0, b1 = row_slices(grid, lo_x, hi_x, ty)
            for k in range(2):
                seg = k if forward else 1 - k
                lo, hi = (a0, a1) if seg == 0 else (b0, b1)
                for q in range(lo, hi):
                    pos = q if forward else lo + hi - 1 - q  # nearer cells first along the row
                    cx = gcx[pos]
                    if gcy[pos] != ty or cx < lo_x or cx > hi_x or pos == pi:
                        continue
                    j = order[pos]
                    if _visible(x[j] - xi, y[j] - yi, hx, hy, rng, cos_half, sin_half, mode, radius, reach2,
                                wedge, slack):
                        hit = 1
                        seen = j
                        break
                if hit == 1:
                    break
            if hit == 1:
                break
        if remember:
            memory[i] = seen
        reading[i] = _noisy(p, hit, noise_key, tick, i) if noisy else hit
