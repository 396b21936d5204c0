"""Render an episode to MP4 or GIF:

    swarmlab-animate genome=PATH [spawn=S] [agent=A] [out=PATH] [every=1] [fps=30]
                     [ticks=T] [trail=100] [width=1280] [overrides ...]

PATH is a run's `best_genome.json` / `best_network.json` (the run's settings are used) or a
TENNlab network JSON (controller=snn at the defaults); `key=value` overrides apply on top,
as in `swarmlab.tools.evaluate`. The spawn defaults to the first training spawn.

Each frame shows the arena: every agent's body and heading, its sensor cone (the chosen
agent's drawn stronger), a whisker that turns green while the sensor sees something, the
trail of the last `trail` ticks, the tick and the running fitness (the score the episode
would get if it ended at that tick), with the fitness curve below. For SNN controllers a
side panel shows the chosen agent's network, inputs at the top and outputs at the bottom,
each output labelled with its contribution to v and w and its fire count in the tick; the
neurons' colour is their charge relative to the threshold, a yellow ring a spike in the tick,
and the raster under it every neuron's spikes and charge per cycle over the last ticks.

Frames are drawn with matplotlib (the static parts once, the moving parts blitted on top)
and encoded by ffmpeg (imageio-ffmpeg): one frame per `every` ticks of the first `ticks`,
`width` pixels wide (MP4: every=1, width=1280; GIF: every=2, width=640 unless given).
Default output: `animation_s<spawn>_a<agent>.mp4` in the run directory, or under
`outputs/animations/` for a genome outside a run directory.
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from swarmlab.core.errors import ConfigError
from swarmlab.core.paths import genome_path as genome_path_of
from swarmlab.tools import cli, inputs

PROG = "swarmlab-animate"
USAGE = (f"usage: {PROG} genome=PATH [spawn=S] [agent=A] [out=PATH.mp4|.gif] [every=1] "
         "[fps=30] [ticks=T] [trail=100] [width=1280] [overrides ...]")
FIG_SIZE = (12.8, 7.2)  # inches; the frame width in pixels sets the dpi
ARENA_SIZE = (8.0, 7.2)  # inches, without the network panel
TRAIL_PIECES = 5  # alpha steps of a fading trail


# -- what is drawn ---------------------------------------------------------------------------
@dataclass
class Recording:
    """One recorded episode of one controller, and what the drawing needs to know about it."""

    trajectory: np.ndarray  # [T, N, 4] x, y, heading, reading after each tick
    series: np.ndarray  # [T, K] per-tick fitness features
    running: np.ndarray  # [T] fitness if the episode ended at each tick
    score: float
    label: str  # the fitness's name
    spawn: int
    radius: float
    regions: object = None  # the sensor's `regions(x, y, heading)` -> one polygon per agent, or None
    network: object = None  # a network genome (swarmlab.snn.network.Network), None otherwise
    codec: dict | None = None  # what the network panel asks the components (`_codec`)

    @property
    def ticks(self) -> int:
        return self.trajectory.shape[0]

    @property
    def n_agents(self) -> int:
        return self.trajectory.shape[1]

    def readings_in(self, agent: int) -> np.ndarray:
        """The reading agent `agent` acts on in each tick: the previous tick's (0 at the start)."""
        r = self.trajectory[:, agent, 3].astype(np.int64)
        return np.concatenate([[0], r[:-1]])


def record(episode, genome, spawn: int) -> Recording:
    """Run one episode of `genome` on spawn seed `spawn`, keeping everything the drawing needs."""
    from swarmlab.tools.plots import running_fitness

    res = episode.run([genome], spawn_seeds=[spawn], record=True)
    series = res.series[0, 0]
    network, codec = None, None
    if getattr(episode.controller, "genome_kind", None) == "network":
        network = genome
        codec = _codec(episode, genome)
    return Recording(
        trajectory=res.trajectory[0, 0], series=series, running=running_fitness(episode.fitness, series),
        score=float(res.scores[0, 0]), label=episode.fitness.label, spawn=int(spawn),
        radius=float(episode.world.radius), regions=getattr(episode.sensor, "regions", None), network=network,
        codec=codec,
    )


def _codec(episode, genome) -> dict:
    """What the network panel asks the components: the agent's trace (the controller's `trace`,
    through its encoder), the labels of the inputs (encoder) and outputs (decoder), the counting
    window and the decoding of one tick's counts (decoder)."""
    ctrl, enc, dec = episode.controller, episode.encoder, episode.decoder
    trace = getattr(ctrl, "trace", None)
    return {
        "trace": (lambda readings: trace(genome, readings)) if trace is not None else None,
        "window": int(getattr(dec, "window", 10)),
        "input_labels": _labels(enc, "input_labels", "in", len(genome.inputs)),
        "output_labels": _labels(dec, "output_labels", "out", len(genome.outputs)),
        "decode": getattr(dec, "decode_counts", None),
        "v_max": float(episode.dynamics.v_max),
        "w_max": float(episode.dynamics.w_max),
    }


def _labels(component, method: str, prefix: str, n: int) -> list[str]:
    """The component's labels of its n neurons, `in0` / `out0` ... where it gives none."""
    given = list(getattr(component, method, list)())
    return [given[k] if k < len(given) else f"{prefix}{k}" for k in range(n)]


def layout(network) -> dict[int, tuple[float, float]]:
    """Neuron positions: inputs on the top row, outputs on the bottom row, hidden neurons in
    layers between them by their distance (in synapses) from the inputs."""
    ins, outs = list(network.inputs), list(network.outputs)
    hidden = [n for n in sorted(network.nodes) if n not in set(ins) | set(outs)]
    succ: dict[int, list[int]] = {}
    for (a, b) in network.edges:
        succ.setdefault(a, []).append(b)
    depth = {n: 0 for n in ins}
    frontier = list(ins)
    while frontier:
        nxt = []
        for a in frontier:
            for b in succ.get(a, []):
                if b not in depth:
                    depth[b] = depth[a] + 1
                    nxt.append(b)
        frontier = nxt
    levels = sorted({depth[n] for n in hidden if n in depth})
    unreached = [n for n in hidden if n not in depth]
    rows = [[n for n in hidden if depth.get(n) == lv] for lv in levels]
    if unreached:
        rows.insert(len(rows) // 2, unreached)
    rows = [row for r in rows for row in _wrap(r, 8)]  # at most 8 neurons per row
    pos = {}
    all_rows = [ins, *rows, outs]
    for k, row in enumerate(all_rows):
        y = 1.0 - k / max(1, len(all_rows) - 1)
        for j, n in enumerate(row):
            pos[n] = ((j + 1) / (len(row) + 1), y)
    return pos


def _wrap(row: list, width: int) -> list[list]:
    return [row[i:i + width] for i in range(0, len(row), width)] or []


class NetworkView:
    """The chosen agent's network, cycle by cycle (the controller's `trace`, a
    `swarmlab.snn.inspect.Trace`)."""

    def __init__(self, rec: Recording, agent: int):
        net, codec = rec.network, rec.codec
        self.agent = int(agent)
        self.ids = sorted(net.nodes)
        make = codec.get("trace")
        self.trace = make(rec.readings_in(agent)) if make is not None else None
        if self.trace is not None:
            self.ids = list(self.trace.node_ids)
        thresholds = np.array([max(1, net.threshold(n)) for n in self.ids], dtype=float)
        self.per_tick = int(self.trace.cycles_per_tick) if self.trace is not None else 1
        if self.trace is not None:
            T = rec.ticks
            spikes = self.trace.spikes.reshape(T, self.per_tick, -1)
            self.fired = spikes.any(axis=1)  # [T, nodes]
            self.level = self.trace.charges.reshape(T, self.per_tick, -1)[:, -1, :] / thresholds  # end of tick
            self.counts = self.trace.counts
            level = np.clip(self.trace.charges / thresholds, -1.0, 1.5)  # [cycles, nodes]
            self.raster = _raster_rgb(level, self.trace.spikes)  # [nodes, cycles, 3]
            decode = codec.get("decode")
            self.controls = (np.array([decode(c, codec["v_max"], codec["w_max"]) for c in self.counts])
                             if decode is not None else None)
        else:
            self.fired = self.level = self.counts = self.raster = self.controls = None


def _raster_rgb(level: np.ndarray, spikes: np.ndarray) -> np.ndarray:
    """Charge / threshold as colour, spikes in black: [nodes, cycles, 4] RGBA bytes."""
    import matplotlib

    rgba = matplotlib.colormaps["RdBu_r"]((level + 1.5) / 3.0, bytes=True)
    rgba[spikes, :3] = 0
    return np.ascontiguousarray(np.transpose(rgba, (1, 0, 2)))


# -- the scene --------------------------------------------------------------------------------
class Scene:
    """The drawing of one recording on one matplotlib figure; `update(tick)` moves what moves.

    The static parts (axes, fitness curve, network synapses, labels) are drawn once into a
    background; `frame(tick)` restores it and draws the moving artists on top (blitting)."""

    def __init__(self, rec: Recording, agent: int = 0, trail: int = 100, width: int = 1280, figure=None,
                 paint: bool = True):
        self.rec, self.trail = rec, int(trail)
        # paint: the changing numbers and the raster go straight into the frame's pixels (files);
        # otherwise they are matplotlib artists (a window, which redraws everything)
        self.paint = paint
        self.painted: list = []  # Text artists drawn by PixelText instead of matplotlib
        self.agent = int(agent)
        self.dpi = width / FIG_SIZE[0]
        self.side = rec.network is not None
        if figure is None:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            figure = Figure(figsize=FIG_SIZE if self.side else ARENA_SIZE, dpi=self.dpi)
            FigureCanvasAgg(figure)
        self.fig = figure
        self.animated: list = []
        self._build()
        self.background = None

    # layout and static parts
    def _build(self) -> None:
        fig = self.fig
        if self.side:
            gs = fig.add_gridspec(2, 2, width_ratios=[1.15, 1], height_ratios=[4.2, 1], left=0.05, right=0.98,
                                  bottom=0.07, top=0.94, wspace=0.12, hspace=0.28)
            self.ax = fig.add_subplot(gs[0, 0])
            self.cx = fig.add_subplot(gs[1, 0])
            sub = gs[:, 1].subgridspec(2, 1, height_ratios=[2.3, 1], hspace=0.25)
            self.nx = fig.add_subplot(sub[0])
            self.rx = fig.add_subplot(sub[1])
        else:
            gs = fig.add_gridspec(2, 1, height_ratios=[4.2, 1], left=0.1, right=0.97, bottom=0.07, top=0.94,
                                  hspace=0.28)
            self.ax = fig.add_subplot(gs[0])
            self.cx = fig.add_subplot(gs[1])
            self.nx = self.rx = None
        self._build_arena()
        self._build_curve()
        if self.side:
            self._build_network()

    def _anim(self, artist):
        artist.set_animated(True)
        self.animated.append(artist)
        return artist

    def _number_text(self, text):
        """A text whose content changes every frame: painted (fast) or a matplotlib artist."""
        if self.paint:
            text.set_animated(True)  # kept out of the background, never drawn by matplotlib
            self.painted.append(text)
        else:
            self._anim(text)
        return text

    def _build_arena(self) -> None:
        from matplotlib.collections import (
            EllipseCollection,
            LineCollection,
            PolyCollection,
        )

        ax, rec = self.ax, self.rec
        xy = rec.trajectory[:, :, :2].reshape(-1, 2)
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        centre, half = (lo + hi) / 2, max(float((hi - lo).max()) / 2, 0.3) + 3 * rec.radius
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("x (m)", fontsize=8)
        ax.set_ylabel("y (m)", fontsize=8)
        ax.tick_params(labelsize=7)
        self.whisker_len = 0.18 * half
        n = rec.n_agents
        self.colors = _agent_colors(n)
        self.cones = self._anim(PolyCollection([], closed=True, lw=0, zorder=1))
        ax.add_collection(self.cones)
        self.trails = self._anim(LineCollection([], lw=1.0, zorder=2))
        ax.add_collection(self.trails)
        self.whiskers = self._anim(LineCollection([], lw=1.8, zorder=3))
        ax.add_collection(self.whiskers)
        d = 2 * rec.radius
        self.bodies = self._anim(EllipseCollection(np.full(n, d), np.full(n, d), np.zeros(n), units="xy",
                                                   offsets=rec.trajectory[0, :, :2], offset_transform=ax.transData,
                                                   facecolors=self.colors, edgecolors="black", linewidths=0.6,
                                                   zorder=4))
        ax.add_collection(self.bodies)
        self.headings = self._anim(LineCollection([], lw=1.2, colors="black", zorder=5))
        ax.add_collection(self.headings)
        # static labels in the background, only the numbers are redrawn per frame
        labels = (("tick", f"/{rec.ticks}"), (f"{rec.label} so far", f"(final {rec.score:.4f})"),
                  ("sensors on", f"/{rec.n_agents}"))
        ax.text(0.01, 0.985, "\n".join(b for b, _ in labels), transform=ax.transAxes, va="top", fontsize=8,
                zorder=6)
        ax.text(0.37, 0.985, "\n".join(a for _, a in labels), transform=ax.transAxes, va="top", fontsize=8,
                zorder=6, color="0.35")
        self.status = self._number_text(ax.text(0.36, 0.985, "", transform=ax.transAxes, va="top", ha="right",
                                         fontsize=8, zorder=6))
        ax.set_title(f"spawn {rec.spawn}: {rec.n_agents} agents; green whisker: sensor sees something",
                     fontsize=9)

    def _build_curve(self) -> None:
        cx, rec = self.cx, self.rec
        t = np.arange(rec.ticks)
        cx.plot(t, rec.running, color="0.8", lw=1.0)
        self.curve = self._anim(cx.plot([], [], color="black", lw=1.5)[0])
        self.cursor = self._anim(cx.axvline(0, color="tab:red", lw=0.8))
        cx.set_xlim(0, max(1, rec.ticks - 1))
        lo, hi = float(np.nanmin(rec.running)), float(np.nanmax(rec.running))
        lo, hi = (min(lo, 0.0), max(hi, 1.0)) if lo >= -1e-9 and hi <= 1 + 1e-9 else (lo, hi)  # 0..1 metrics
        pad = 0.02 * max(hi - lo, 1e-9)
        cx.set_ylim(lo - pad, hi + pad)
        cx.set_xlabel("tick", fontsize=8)
        cx.set_ylabel(f"{rec.label}\nso far", fontsize=8)
        cx.tick_params(labelsize=7)

    def _build_network(self) -> None:
        from matplotlib.collections import LineCollection

        nx, rec = self.nx, self.rec
        net = rec.network
        self.pos = layout(net)
        ids = sorted(net.nodes)
        segs, cols = [], []
        for (a, b), (weight, _delay) in net.edges.items():
            if a == b:
                continue
            segs.append([self.pos[a], self.pos[b]])
            cols.append((0.8, 0.2, 0.1, 0.35) if weight > 0 else (0.1, 0.3, 0.8, 0.35))
        nx.add_collection(LineCollection(segs, colors=cols, lw=0.7, zorder=1))
        self.edge_src = [a for (a, b) in net.edges if a != b]
        self.edge_segs = segs
        self.active_edges = self._anim(LineCollection([], colors=[(1.0, 0.75, 0.0, 0.7)], lw=1.4, zorder=2))
        nx.add_collection(self.active_edges)
        in_labels, labels = rec.codec["input_labels"], rec.codec["output_labels"]
        for k, n in enumerate(net.inputs):
            nx.annotate(in_labels[k], self.pos[n], xytext=(0, 9), textcoords="offset points", ha="center",
                        fontsize=7)
        for o, n in enumerate(net.outputs):
            nx.annotate(labels[o], self.pos[n], xytext=(0, -12), textcoords="offset points", ha="center",
                        fontsize=7, va="top")
            x, y = self.pos[n]
            nx.plot([x - 0.035, x + 0.035], [y - 0.11, y - 0.11], color="0.6", lw=0.6)  # the bar's full scale
        self.count_bars = self._anim(LineCollection([], colors="0.25", lw=3.0, zorder=3))
        nx.add_collection(self.count_bars)
        self.node_order = ids
        xy = np.array([self.pos[n] for n in ids])
        self.nodes = self._anim(nx.scatter(xy[:, 0], xy[:, 1], s=110, c=np.zeros(len(ids)), cmap="RdBu_r",
                                           vmin=-1.5, vmax=1.5, edgecolors="0.2", linewidths=0.8, zorder=3))
        nx.set_xlim(0, 1)
        nx.set_ylim(-0.16, 1.2)
        nx.axis("off")
        self.net_title = nx.text(0.5, 1.0, "", ha="center", va="top", fontsize=9, transform=nx.transAxes)
        nx.text(0.5, -0.02, "output bars: fires in the tick's counting window", ha="center", va="top", fontsize=6,
                color="0.4", transform=nx.transAxes)
        self.controls_text = self._number_text(nx.text(0.5, -0.07, "", ha="center", va="top", fontsize=8,
                                                family="monospace", transform=nx.transAxes))
        rx = self.rx
        self.raster_ticks = 12
        self.view = NetworkView(rec, self.agent)  # the agent's trace gives the cycles of a tick
        per_tick = self.view.per_tick
        width = self.raster_ticks * per_tick
        rx.set_xlim(-width, 0)
        # the raster is an image at the axes' pixels (no resampling per frame)
        box = rx.get_window_extent()
        self.raster_px = (max(1, int(box.height) - 1), max(1, int(box.width) - 1))
        self.raster_rows = np.arange(self.raster_px[0]) * len(ids) // self.raster_px[0]
        self.raster_cols = np.arange(self.raster_px[1]) * width // self.raster_px[1]
        self.raster_box = (int(box.x0) + 1, int(box.y0) + 1)  # display pixels, origin bottom left
        self.raster_img = np.full((*self.raster_px, 4), 255, np.uint8)
        self.raster_artist = None if self.paint else self._anim(
            rx.imshow(self.raster_img, aspect="auto", interpolation="nearest", extent=(-width, 0, len(ids) - 0.5, -0.5)))
        rx.set_xticks([-width, -width // 2, 0], [f"-{self.raster_ticks}", f"-{self.raster_ticks // 2}", "now"])
        rx.set_ylim(len(ids) - 0.5, -0.5)
        rx.set_ylabel("neuron", fontsize=7)
        if len(ids) <= 16:
            rx.set_yticks(range(len(ids)), [str(n) for n in ids], fontsize=5)
        else:
            rx.set_yticks([])
        rx.set_xlabel(f"last {self.raster_ticks} ticks, {per_tick} cycles each (black: spike; "
                      "colour: charge / threshold, blue < 0 < red)", fontsize=7)
        rx.tick_params(labelsize=6)
        self.select(self.agent)

    def select(self, agent: int) -> None:
        """Show agent `agent` in the side panel (and its cone stronger)."""
        self.agent = int(agent) % self.rec.n_agents
        if self.side:
            if getattr(self, "view", None) is None or self.view.agent != self.agent:
                self.view = NetworkView(self.rec, self.agent)
            self.net_title.set_text(f"agent {self.agent}'s network ({len(self.node_order)} neurons, "
                                    f"{len(self.rec.network.edges)} synapses)")
            self.background = None  # the title is part of the background
            # the trace's column order -> scatter order
            col = {n: j for j, n in enumerate(self.view.ids)}
            self.node_cols = np.array([col.get(n, -1) for n in self.node_order])

    # moving parts
    def update(self, t: int) -> list:
        rec = self.rec
        t = int(min(max(t, 0), rec.ticks - 1))
        traj = rec.trajectory
        x, y, th, on = traj[t, :, 0], traj[t, :, 1], traj[t, :, 2], traj[t, :, 3] > 0
        hx, hy = np.cos(th), np.sin(th)
        self.bodies.set_offsets(np.column_stack([x, y]))
        lw = np.full(rec.n_agents, 0.6)
        lw[self.agent] = 2.0
        self.bodies.set_linewidths(lw)
        r = rec.radius
        self.headings.set_segments(np.stack([np.column_stack([x, y]), np.column_stack([x + 1.4 * r * hx,
                                                                                       y + 1.4 * r * hy])], axis=1))
        wl = self.whisker_len
        self.whiskers.set_segments(np.stack([np.column_stack([x + r * hx, y + r * hy]),
                                             np.column_stack([x + (r + wl) * hx, y + (r + wl) * hy])], axis=1))
        self.whiskers.set_colors([(0.1, 0.8, 0.1, 1.0) if o else (0.45, 0.45, 0.45, 0.8) for o in on])
        polys = rec.regions(x, y, th) if rec.regions is not None else None  # the sensor's own drawing
        if polys is not None:
            cols = []
            for i in range(rec.n_agents):
                chosen = i == self.agent
                cols.append((0.1, 0.8, 0.1, 0.22 if chosen else 0.05) if on[i] else
                            (0.5, 0.5, 0.5, 0.18 if chosen else 0.035))
            self.cones.set_verts(list(polys))
            self.cones.set_facecolors(cols)
        # the trail of the last `trail` ticks, fading in TRAIL_PIECES steps (one polyline per agent and piece)
        t0 = max(0, t - self.trail)
        segs, cols = [], []
        if t > t0:
            edges = np.unique(np.linspace(t0, t, TRAIL_PIECES + 1).astype(int))
            for k in range(len(edges) - 1):
                piece = traj[edges[k]:edges[k + 1] + 1, :, :2]
                alpha = 0.1 + 0.7 * (k + 1) / (len(edges) - 1)
                for i in range(rec.n_agents):
                    segs.append(piece[:, i])
                    cols.append((*self.colors[i, :3], alpha))
        self.trails.set_segments(segs)
        self.trails.set_colors(cols if cols else "none")
        self.status.set_text(f"{t + 1}\n{rec.running[t]:.4f}\n{int(on.sum())}")
        self.curve.set_data(np.arange(t + 1), rec.running[:t + 1])
        self.cursor.set_xdata([t, t])
        if self.side:
            self._update_network(t)
        return self.animated

    def _update_network(self, t: int) -> None:
        v = self.view
        if v.trace is None:
            self.controls_text.set_text("(no trace for this controller)")
            return
        cols = self.node_cols
        level = np.where(cols >= 0, v.level[t][np.maximum(cols, 0)], 0.0)
        fired = np.where(cols >= 0, v.fired[t][np.maximum(cols, 0)], False)
        self.nodes.set_array(np.clip(level, -1.5, 1.5))
        self.nodes.set_edgecolors([(1.0, 0.8, 0.0, 1.0) if f else (0.2, 0.2, 0.2, 1.0) for f in fired])
        self.nodes.set_linewidths(np.where(fired, 2.6, 0.8))
        firing = {n for n, f in zip(self.node_order, fired) if f}
        self.active_edges.set_segments([s for a, s in zip(self.edge_src, self.edge_segs) if a in firing])
        counts = v.counts[t]
        window = self.rec.codec["window"]
        bars = []
        for o, n in enumerate(self.rec.network.outputs):
            if o < len(counts):
                x, y = self.pos[n]
                left = x - 0.035
                bars.append([(left, y - 0.11), (left + 0.07 * counts[o] / window, y - 0.11)])
        self.count_bars.set_segments(bars)
        h = int(self.rec.readings_in(self.agent)[t])
        if v.controls is not None:
            vv, ww = v.controls[t]
            self.controls_text.set_text(f"h={h}  v={vv:+.3f} m/s  w={ww:+.3f} rad/s")
        k1 = (t + 1) * v.per_tick
        width = self.raster_ticks * v.per_tick
        window_img = np.full((v.raster.shape[0], width, 4), 255, np.uint8)
        part = v.raster[:, max(0, k1 - width):k1]
        window_img[:, width - part.shape[1]:] = part
        self.raster_img = window_img[self.raster_rows][:, self.raster_cols]
        if self.raster_artist is not None:
            self.raster_artist.set_data(window_img)

    # drawing
    def draw_background(self) -> None:
        canvas = self.fig.canvas
        canvas.draw()
        self.background = canvas.copy_from_bbox(self.fig.bbox)

    def frame_rgba(self, t: int) -> np.ndarray:
        """The picture at tick t: a view [H, W, 4] (uint8) of the canvas, valid until the next frame."""
        if self.background is None:
            self.update(t)
            self.draw_background()
        canvas = self.fig.canvas
        canvas.restore_region(self.background)
        for artist in self.update(t):
            self.fig.draw_artist(artist)
        buf = np.asarray(canvas.buffer_rgba())
        if self.paint:
            if self.side:
                self._paint_raster(buf)
            for text in self.painted:
                _pixel_text(buf, text, self.fig.dpi)
        return buf

    def _paint_raster(self, buf: np.ndarray) -> None:
        """The raster straight into the frame's pixels (an image artist would resample every frame)."""
        x0, y0 = self.raster_box
        h, w = self.raster_img.shape[:2]
        top = buf.shape[0] - y0 - h
        buf[top:top + h, x0:x0 + w] = self.raster_img

    def frame(self, t: int) -> np.ndarray:
        """The picture at tick t as an RGB array [H, W, 3] (uint8)."""
        return self.frame_rgba(t)[:, :, :3].copy()


_FONTS: dict = {}


def _pixel_text(buf: np.ndarray, text, dpi: float) -> None:
    """Paint a matplotlib Text's string into an RGBA frame with PIL (same font and size), blending
    it over what is there; about a tenth of what matplotlib's text drawing costs per frame."""
    from matplotlib import font_manager
    from PIL import Image, ImageDraw, ImageFont

    content = text.get_text()
    if not content:
        return
    size = max(1, round(text.get_fontsize() * dpi / 72))
    key = (tuple(text.get_fontfamily()), size)
    if key not in _FONTS:
        path = font_manager.findfont(font_manager.FontProperties(family=text.get_fontfamily()))
        _FONTS[key] = ImageFont.truetype(path, size)
    font = _FONTS[key]
    lines = content.split("\n")
    ascent, descent = font.getmetrics()
    spacing = getattr(text, "_linespacing", 1.2)
    step = round((ascent + descent) * (spacing if isinstance(spacing, (int, float)) else 1.2))
    w = max(int(font.getlength(line)) for line in lines) + 2
    h = step * len(lines) + 2
    mask = Image.new("L", (w, h), 0)
    draw = ImageDraw.Draw(mask)
    ha = text.get_horizontalalignment()
    for k, line in enumerate(lines):
        lw = font.getlength(line)
        x = {"left": 0, "center": (w - lw) / 2, "right": w - lw - 1}[ha]
        draw.text((x, k * step), line, font=font, fill=255)
    x_px, y_px = text.get_transform().transform(text.get_position())
    left = int(round(x_px - {"left": 0, "center": w / 2, "right": w}[ha]))
    top = int(round(buf.shape[0] - y_px))  # va="top"
    a = np.asarray(mask, dtype=np.float32)[:, :, None] / 255.0
    y0, y1, x0, x1 = max(top, 0), min(top + h, buf.shape[0]), max(left, 0), min(left + w, buf.shape[1])
    if y1 <= y0 or x1 <= x0:
        return
    a = a[y0 - top:y1 - top, x0 - left:x1 - left]
    import matplotlib.colors as mcolors

    color = np.array(mcolors.to_rgb(text.get_color()), dtype=np.float32) * 255
    region = buf[y0:y1, x0:x1, :3]
    region[...] = (region * (1 - a) + color * a).astype(np.uint8)


def _agent_colors(n: int) -> np.ndarray:
    import matplotlib

    if n <= 10:
        return np.asarray(matplotlib.colormaps["tab10"](np.arange(n)))
    return np.asarray(matplotlib.colormaps["turbo"](np.linspace(0.05, 0.95, n)))


# -- files ------------------------------------------------------------------------------------
def frame_ticks(n_ticks: int, every: int = 1, ticks: int | None = None) -> range:
    """The ticks that become frames: 0, every, 2 every, ... below min(ticks, n_ticks)."""
    stop = n_ticks if ticks is None else min(int(ticks), n_ticks)
    return range(0, stop, max(1, int(every)))


def render(rec: Recording, out: Path, agent: int = 0, every: int = 1, fps: int = 30, ticks: int | None = None,
           trail: int = 100, width: int = 1280) -> dict:
    """Write the animation of `rec` to `out` (.mp4 or .gif); returns frames, size and seconds."""
    import imageio_ffmpeg

    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in (".mp4", ".gif"):
        raise ConfigError(f"out={out}: expected a .mp4 or .gif file name")
    t0 = time.perf_counter()
    scene = Scene(rec, agent=agent, trail=trail, width=width)
    steps = frame_ticks(rec.ticks, every, ticks)
    first = scene.frame_rgba(steps[0])
    h, w = first.shape[:2]
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.stem}.partial{out.suffix}")
    if suffix == ".mp4":
        writer = imageio_ffmpeg.write_frames(str(tmp), (w, h), pix_fmt_in="rgba", fps=fps, codec="libx264",
                                             quality=6, macro_block_size=2, ffmpeg_log_level="error",
                                             output_params=["-preset", "veryfast", "-f", "mp4"])
    else:
        graph = "split[a][b];[a]palettegen=stats_mode=single:max_colors=64[p];[b][p]paletteuse=new=1:dither=none"
        writer = imageio_ffmpeg.write_frames(str(tmp), (w, h), pix_fmt_in="rgba", fps=fps, codec="gif",
                                             pix_fmt_out="pal8", ffmpeg_log_level="error",
                                             macro_block_size=1, output_params=["-filter_complex", graph, "-loop", "0",
                                                                                "-f", "gif"])
    writer.send(None)
    n = 0
    try:
        writer.send(first)
        n = 1
        for t in steps[1:]:
            writer.send(scene.frame_rgba(t))
            n += 1
    finally:
        writer.close()
    tmp.replace(out)
    return {"path": str(out), "frames": n, "width": w, "height": h, "fps": fps, "every": every,
            "seconds": round(time.perf_counter() - t0, 2)}


# -- command line -------------------------------------------------------------------------------
# spawn defaults to the first training spawn; every and width to 1 and 1280 (MP4) or 2 and 640 (GIF)
KEYS = (cli.Key("genome", required=True), cli.Key("spawn", cli.integer(0, maximum=cli.MAX_SEED)),
        cli.Key("agent", cli.integer(0, maximum=cli.MAX_COUNT), 0), cli.Key("out"),
        cli.Key("every", cli.integer(1, maximum=cli.MAX_COUNT)), cli.Key("fps", cli.integer(1, maximum=240), 30),
        cli.Key("ticks", cli.integer(1, maximum=cli.MAX_COUNT)), cli.Key("trail", cli.integer(0, maximum=cli.MAX_COUNT), 100),
        cli.Key("width", cli.integer(160, maximum=7680)))  # 8K: a frame buffer of a few hundred MB at most


def parse(argv: list[str]) -> tuple[dict, list[str]]:
    """The tool's own keys (typed, defaults filled in) and the config overrides."""
    args = cli.parse(argv, KEYS, USAGE, __doc__)
    return args.own, args.overrides


def check_agent(episode, agent: int) -> int:
    if agent >= episode.world.n_agents:
        raise ConfigError(f"agent: expected an agent index below world.n_agents = {episode.world.n_agents}, "
                          f"got {agent}")
    return agent


def load(genome_path: Path, overrides: list[str]):
    """The episode, genome and spawn sets of a saved controller, with the settings it was trained with."""
    from swarmlab.core import assembly
    from swarmlab.tools.evaluate import checked_genome, compose_config, is_run_dir, load_genome_file

    if is_run_dir(genome_path.parent):  # the same checks as swarmlab-evaluate, in the same order
        inputs.check_run_config(genome_path.parent)
    data = load_genome_file(genome_path)
    cfg = compose_config(genome_path, data, overrides)
    episode = assembly.build_episode(assembly.component_configs(cfg))
    genome = checked_genome(episode, data, genome_path)
    return episode, genome, assembly.spawns_of(cfg)


def default_out(genome_path: Path, spawn: int, agent: int, suffix: str = ".mp4") -> Path:
    run_dir = genome_path.parent
    name = f"animation_s{spawn}_a{agent}{suffix}"
    if (run_dir / ".hydra" / "config.yaml").is_file():
        return run_dir / name
    return Path("outputs") / "animations" / f"{genome_path.stem}_{name}"


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    with cli.errors(PROG, also=(RuntimeError,)):  # imageio-ffmpeg's refusals are RuntimeErrors
        own, overrides = parse(argv)
        genome_path = genome_path_of(own["genome"])  # a file, or a shipped network's name (as evaluate)
        gif = str(own["out"] or "").lower().endswith(".gif")  # GIFs are big: fewer, smaller frames by default
        opts = {"every": own["every"] or (2 if gif else 1), "fps": own["fps"], "ticks": own["ticks"],
                "trail": own["trail"], "width": own["width"] or (640 if gif else 1280)}
        episode, genome, spawns = load(genome_path, overrides)
        spawn = spawns.seeds("train")[0] if own["spawn"] is None else own["spawn"]
        agent = check_agent(episode, own["agent"])
        out = Path(own["out"]) if own["out"] else default_out(genome_path, spawn, agent)
        if out.suffix.lower() not in (".mp4", ".gif"):
            raise ConfigError(f"out={out}: expected a .mp4 or .gif file name")
        inputs.check_out_file("out", out)
        info = render(record(episode, genome, spawn), out, agent=agent, **opts)
    from swarmlab.tools.evaluate import log_to_run

    log_to_run(genome_path, files=[out])
    print(f"{info['frames']} frames {info['width']}x{info['height']} in {info['seconds']:.1f} s -> {out}")


if __name__ == "__main__":
    main()
