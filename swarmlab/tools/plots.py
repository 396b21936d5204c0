"""Figures of a run: `swarmlab-plots RUN_DIR` (also written at the end of every run).

- figures/fitness.png: every population fitness per epoch (dots, as the paper's figure),
  best / mean per epoch and the best so far, with a panel zoomed on the top band;
- figures/network_size.png: neurons and synapses of the epoch's best network (EONS runs);
- figures/episode.png: the best controller on the first training spawn: labelled
  trajectories (final bodies with headings, green whiskers where the sensor sees something)
  and the per-tick fitness features, fraction of sensors on and running fitness; features
  with a unit (the fitness's `feature_units`) get an axis per unit below.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from swarmlab.run import rundir
from swarmlab.tools import cli

PROG = "swarmlab-plots"
USAGE = f"usage: {PROG} RUN_DIR"


def _figure(figsize, **subplots):
    """A figure drawn with Agg and its axes, through matplotlib's object API: pyplot (its
    import alone is about a second) is not needed to write a file."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig, fig.subplots(**subplots)


def _save(fig, out: Path, **margins) -> None:
    # fixed margins: tight_layout draws the whole figure once more only to measure it
    fig.subplots_adjust(**margins)
    fig.savefig(out, dpi=120)


def read_history(run_dir: Path) -> list[dict]:
    return rundir.read_history(Path(run_dir) / "history.jsonl")  # validated: corrupt input fails in one line


def zoom_limits(values, floor: float = 0.0) -> tuple[float, float]:
    """y-limits of the top band of `values` (fitness near its best), so that the differences
    between runs are visible: from a low quantile of the later half to a little above the max."""
    v = np.asarray([x for x in values if np.isfinite(x)], dtype=float)
    if v.size == 0:
        return 0.0, 1.0
    top = float(v.max())
    lo = float(np.min(v[v.size // 5:])) if v.size > 1 else top
    span = max(top - lo, 0.005)
    return max(floor, lo - 0.15 * span), top + 0.15 * span


def running_fitness(fitness, series: np.ndarray) -> np.ndarray:
    """The score the fitness would give if the episode ended at each tick: series [T, K] -> [T]."""
    return np.array([float(fitness.reduce(series[None, : t + 1])[0]) for t in range(series.shape[0])])


def plot_fitness(history: list[dict], out: Path, label: str = "fitness", title: str | None = None) -> Path:
    """Every population fitness per epoch (dots), mean, best of epoch and best so far; a second
    panel zooms on the top band where runs differ."""
    fig, (ax, zx) = _figure((7.5, 6.5), nrows=2, ncols=1, sharex=True, gridspec_kw={"height_ratios": [1.4, 1]})
    epochs = np.array([h["epoch"] for h in history])
    best = np.array([h["train/best"] for h in history])
    so_far = np.array([h["train/best_so_far"] for h in history])
    # every population fitness as one scatter per panel (one per epoch is thousands of artists)
    dots_x = np.concatenate([np.full(len(h["train/fitness"]), h["epoch"]) for h in history])
    dots_y = np.concatenate([np.asarray(h["train/fitness"], dtype=float) for h in history])
    for a in (ax, zx):
        a.scatter(dots_x, dots_y, s=4, alpha=0.2, color="tab:blue", lw=0, zorder=1)
        a.step(epochs, so_far, where="post", color="0.35", lw=2.5, alpha=0.5, label="best so far", zorder=2)
        a.plot(epochs, best, color="tab:green", lw=1.0, marker="o", ms=2.5, label="best of epoch", zorder=3)
    ax.plot(epochs, [h["train/mean"] for h in history], color="tab:orange", lw=1.0, label="mean", zorder=3)
    first = int(epochs[int(np.argmax(so_far >= so_far[-1]))])
    zx.annotate(f"{so_far[-1]:.4f} first at epoch {first}", xy=(first, so_far[-1]), xytext=(0.55, 0.12),
                textcoords="axes fraction", arrowprops={"arrowstyle": "->", "lw": 0.8}, fontsize=8)
    ax.set(ylabel=label, ylim=(0, 1.02), title=title or "population fitness per epoch (training spawns)")
    zx.set(xlabel="epoch", ylabel=f"{label} (top band)", ylim=zoom_limits(best))
    ax.legend(loc="lower right", fontsize=8)
    _save(fig, out, left=0.1, right=0.97, bottom=0.08, top=0.93, hspace=0.08)
    return out


def plot_network_size(history: list[dict], out: Path, title: str | None = None) -> Path | None:
    if not history or "best_neurons" not in history[0]:
        return None
    from matplotlib.ticker import MaxNLocator

    fig, ax = _figure((7, 3))
    epochs = [h["epoch"] for h in history]
    ax.plot(epochs, [h["best_neurons"] for h in history], label="neurons")
    ax.plot(epochs, [h["best_synapses"] for h in history], label="synapses")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True, min_n_ticks=1))
    ax.xaxis.set_major_locator(MaxNLocator(integer=True, min_n_ticks=1))
    ax.set(xlabel="epoch", ylabel="count", title=title or "size of the epoch's best network")
    ax.legend()
    _save(fig, out, left=0.1, right=0.97, bottom=0.16, top=0.88)
    return out


def plot_episode(episode, genome, out: Path, spawn_seed: int, title: str | None = None) -> Path:
    """Trajectories (one labelled colour per agent, start as a ring, final bodies with heading
    and a green whisker where the sensor sees something) beside the per-tick features, the
    fraction of sensors on and the running fitness; the features of each unit other than a
    plain number on an axis of their own below (one per unit)."""
    import matplotlib
    from matplotlib.patches import Circle

    res = episode.run([genome], spawn_seeds=[spawn_seed], record=True)
    traj = res.trajectory[0, 0]  # [T, N, 4]
    series = res.series[0, 0]
    n = traj.shape[1]
    radius = float(episode.world.radius)
    label = episode.fitness.label
    names = getattr(episode.fitness, "feature_names", None) or [f"feature {k}" for k in range(series.shape[1])]
    units = feature_units(episode.fitness, len(names))
    own = list(dict.fromkeys(u for u in units if u))  # the units with an axis of their own, in feature order
    if own:
        fig, grid = _figure((12, 5 + 2 * len(own)), nrows=1 + len(own), ncols=2,
                            gridspec_kw={"width_ratios": [1, 1.3], "height_ratios": [2.5] + [1] * len(own)})
        gs = grid[0, 0].get_gridspec()
        for a in grid[:, 0]:
            a.remove()
        ax = fig.add_subplot(gs[:, 0])  # the trajectories span the rows
        bx = grid[0, 1]
        unit_axes = dict(zip(own, grid[1:, 1]))
        for a in unit_axes.values():
            a.sharex(bx)
    else:
        fig, (ax, bx) = _figure((12, 5), nrows=1, ncols=2, gridspec_kw={"width_ratios": [1, 1.3]})
        unit_axes = {}
    colors = matplotlib.colormaps.get_cmap("tab10" if n <= 10 else "turbo")(np.linspace(0, 1, n) if n > 10 else np.arange(n))
    reach = max(radius * 4, 0.12)
    for i in range(n):
        ax.plot(traj[:, i, 0], traj[:, i, 1], lw=0.7, alpha=0.55, color=colors[i], label=f"agent {i}", zorder=1)
        ax.plot(traj[0, i, 0], traj[0, i, 1], "o", mfc="none", mec=colors[i], ms=5, zorder=2)
        ax.annotate(str(i), traj[0, i, :2], xytext=(3, -8), textcoords="offset points", fontsize=6, color=colors[i])
        x, y, th, on = traj[-1, i]
        ax.add_patch(Circle((x, y), radius, fc=colors[i], ec="black", lw=0.8, zorder=4))
        ax.plot([x, x + reach * np.cos(th)], [y, y + reach * np.sin(th)], lw=1.6, zorder=3,
                color="limegreen" if on > 0 else "0.3")
        ax.annotate(str(i), (x, y), xytext=(4, 4), textcoords="offset points", fontsize=7, zorder=5)
    ax.set(aspect="equal", title=title or f"trajectories (spawn {spawn_seed})", xlabel="x (m)", ylabel="y (m)")
    ax.text(0.01, 0.01, "o start, disc: end pose (numbered); green whisker: sensor on", transform=ax.transAxes,
            fontsize=7, color="0.3")
    ticks = np.arange(series.shape[0])
    for k, name in enumerate(names):
        if units[k]:
            unit_axes[units[k]].plot(ticks, series[:, k], label=f"{name} ({units[k]})", lw=0.8)
        else:
            bx.plot(ticks, series[:, k], label=name, lw=0.8)
    on = (traj[:, :, 3] > 0).mean(axis=1)
    k = min(25, len(on))
    kernel = np.ones(k)
    smooth = np.convolve(on, kernel, mode="same") / np.convolve(np.ones_like(on), kernel, mode="same")  # no edge dip
    bx.plot(ticks, smooth, lw=0.8, color="limegreen",
            label=f"sensors on ({k}-tick mean)")
    running = running_fitness(episode.fitness, series)
    bx.plot(ticks, running, color="black", lw=1.5, label=f"{label} so far")
    window = getattr(episode.fitness.cfg, "window", None)
    if window:
        bx.axvspan(series.shape[0] - window, series.shape[0], color="grey", alpha=0.15, label="fitness window")
    bx.set(xlabel="tick", title=f"per-tick features; {label} {res.scores[0, 0]:.4f}")
    bx.legend(fontsize=8, loc="center right")
    if not unit_axes:
        _save(fig, out, left=0.06, right=0.98, bottom=0.1, top=0.88, wspace=0.15)
        return out
    bx.set_xlabel("")
    for unit, a in unit_axes.items():
        if window:
            a.axvspan(series.shape[0] - window, series.shape[0], color="grey", alpha=0.15)
        a.set(ylabel=unit)
        a.legend(fontsize=8, loc="center right")
    a.set_xlabel("tick")
    _save(fig, out, left=0.06, right=0.98, bottom=0.1 * 5 / (5 + 2 * len(own)), top=1 - 0.12 * 5 / (5 + 2 * len(own)),
          wspace=0.15, hspace=0.3)
    return out


def feature_units(fitness, n: int) -> list[str]:
    """The unit of each of the fitness's n features ("" for a plain number: the features axis)."""
    given = [str(u) for u in (getattr(fitness, "feature_units", None) or ())]
    return [given[k] if k < len(given) else "" for k in range(n)]


def run_title(run_dir: Path) -> str | None:
    """The run's name: experiment/components/seed/hash."""
    from swarmlab.core.assembly import run_config
    from swarmlab.core.errors import ConfigError
    from swarmlab.run.naming import run_name, run_overrides

    try:
        cfg = run_config(run_dir)
        return run_name(cfg, run_overrides(run_dir))
    except (ConfigError, AttributeError, KeyError):
        return None


def write_figures(run_dir: Path, episode=None, genome=None, spawn_seed: int = 0) -> list[Path]:
    run_dir = Path(run_dir)
    history = read_history(run_dir)  # first: a corrupt history leaves nothing behind
    figures = run_dir / "figures"
    figures.mkdir(exist_ok=True)
    name = run_title(run_dir)
    label = episode.fitness.label if episode is not None else "fitness"
    made = [plot_fitness(history, figures / "fitness.png", label=label,
                         title=f"{name}: population {label} per epoch" if name else None)]
    made.append(plot_network_size(history, figures / "network_size.png",
                                  title=f"{name}: size of the epoch's best network" if name else None))
    if episode is not None and genome is not None:
        made.append(plot_episode(episode, genome, figures / "episode.png", spawn_seed,
                                 title=f"{name}\nspawn {spawn_seed}" if name else None))
    return [p for p in made if p is not None]


def main(argv: list[str] | None = None) -> None:
    from swarmlab.core.errors import ConfigError

    argv = sys.argv[1:] if argv is None else argv
    with cli.errors(PROG):
        args = cli.parse(argv, (), USAGE, __doc__, dirs=True, overrides=False)
        if len(args.dirs) != 1:
            raise ConfigError(f"expected one run directory, got {len(args.dirs)}; {USAGE}")
        run_dir = Path(args.dirs[0])
        if not (run_dir / "history.jsonl").is_file():
            raise ConfigError(f"{run_dir}: no history.jsonl (not a run directory)")
        from swarmlab.core.assembly import load_run

        from swarmlab.tools import inputs

        inputs.check_out_dir("figures", run_dir / "figures")
        if (run_dir / ".hydra" / "config.yaml").is_file():
            inputs.check_run_dir(run_dir)
        episode = genome = None
        spawn = 0
        if (run_dir / ".hydra" / "config.yaml").is_file():
            run = load_run(run_dir)
            episode, genome, spawn = run.episode, run.genome, run.train_spawns[0]
        made = write_figures(run_dir, episode, genome, spawn)
    for p in made:
        print(p)


if __name__ == "__main__":
    main()
