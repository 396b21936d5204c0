"""Figures of a run: `python -m swarmlab.plots RUN_DIR` (also written at the end of every run).

- figures/fitness.png: every population fitness per epoch (dots, as the paper's figure),
  best / mean per epoch and the best so far;
- figures/network_size.png: neurons and synapses of the epoch's best network (EONS runs);
- figures/episode.png: the best controller on the first training spawn: trajectories
  (sensor-on ticks highlighted, final poses as arrows) and the per-tick fitness features.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from swarmlab import rundir


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def read_history(run_dir: Path) -> list[dict]:
    return rundir.read_history(Path(run_dir) / "history.jsonl")  # validated: corrupt input fails in one line


def plot_fitness(history: list[dict], out: Path) -> Path:
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    for h in history:
        f = np.asarray(h["fitness"])
        ax.scatter(np.full(f.shape, h["epoch"]), f, s=4, alpha=0.2, color="tab:blue", lw=0)
    epochs = [h["epoch"] for h in history]
    ax.plot(epochs, [h["mean"] for h in history], color="tab:orange", label="mean")
    ax.plot(epochs, [h["best"] for h in history], color="tab:green", label="best of epoch")
    ax.plot(epochs, [h["best_so_far"] for h in history], color="black", ls="--", label="best so far")
    ax.set(xlabel="epoch", ylabel="fitness", ylim=(0, 1.02), title="population fitness per epoch")
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def plot_network_size(history: list[dict], out: Path) -> Path | None:
    if not history or "best_neurons" not in history[0]:
        return None
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 3))
    epochs = [h["epoch"] for h in history]
    ax.plot(epochs, [h["best_neurons"] for h in history], label="neurons")
    ax.plot(epochs, [h["best_synapses"] for h in history], label="synapses")
    ax.set(xlabel="epoch", ylabel="count", title="size of the epoch's best network")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def plot_episode(episode, genome, out: Path, spawn_seed: int) -> Path:
    plt = _pyplot()
    res = episode.run([genome], spawn_seeds=[spawn_seed], record=True)
    traj = res.trajectory[0, 0]  # [T, N, 4]
    series = res.series[0, 0]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.5), gridspec_kw={"width_ratios": [1, 1.3]})
    for i in range(traj.shape[1]):
        ax.plot(traj[:, i, 0], traj[:, i, 1], lw=0.6, alpha=0.6)
        on = traj[:, i, 3] > 0
        ax.scatter(traj[on, i, 0], traj[on, i, 1], s=1, color="tab:green", alpha=0.3)
    x, y, th = traj[-1, :, 0], traj[-1, :, 1], traj[-1, :, 2]
    ax.quiver(x, y, np.cos(th), np.sin(th), color="black", scale=25, width=0.004)
    ax.set(aspect="equal", title=f"trajectories (spawn {spawn_seed}; green: sensor on)", xlabel="x (m)",
           ylabel="y (m)")
    names = getattr(episode.fitness, "feature_names", [f"feature {k}" for k in range(series.shape[1])])
    for k, name in enumerate(names):
        bx.plot(series[:, k], label=name, lw=0.8)
    window = getattr(episode.fitness.cfg, "window", None)
    if window:
        bx.axvspan(series.shape[0] - window, series.shape[0], color="grey", alpha=0.15, label="fitness window")
    bx.set(xlabel="tick", title=f"per-tick features; fitness {res.scores[0, 0]:.4f}")
    bx.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def write_figures(run_dir: Path, episode=None, genome=None, spawn_seed: int = 0) -> list[Path]:
    run_dir = Path(run_dir)
    history = read_history(run_dir)  # first: a corrupt history leaves nothing behind
    figures = run_dir / "figures"
    figures.mkdir(exist_ok=True)
    made = [plot_fitness(history, figures / "fitness.png")]
    made.append(plot_network_size(history, figures / "network_size.png"))
    if episode is not None and genome is not None:
        made.append(plot_episode(episode, genome, figures / "episode.png", spawn_seed))
    return [p for p in made if p is not None]


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1 or argv[0].startswith("-"):
        print("usage: python -m swarmlab.plots RUN_DIR", file=sys.stderr)
        sys.exit(2)
    run_dir = Path(argv[0])
    if not (run_dir / "history.jsonl").is_file():
        print(f"swarmlab.plots: error: {run_dir}: no history.jsonl (not a run directory)", file=sys.stderr)
        sys.exit(2)
    from swarmlab.assembly import load_run
    from swarmlab.errors import ConfigError

    episode = genome = None
    spawn = 0
    try:
        if (run_dir / ".hydra" / "config.yaml").is_file():
            run = load_run(run_dir)
            episode, genome, spawn = run.episode, run.genome, run.episode.world.spawn_seeds[0]
        made = write_figures(run_dir, episode, genome, spawn)
    except ConfigError as exc:
        print(f"swarmlab.plots: error: {exc}", file=sys.stderr)
        sys.exit(2)
    for p in made:
        print(p)


if __name__ == "__main__":
    main()
