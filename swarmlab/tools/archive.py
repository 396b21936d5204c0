"""swarmlab-archive: what a quality-diversity run found, drawn from its archive.

    python -m swarmlab.tools.archive RUN_DIR [x=scatter] [y=group_rotation] [clusters=6] [out=DIR]

writes into RUN_DIR/archive/ (or `out`):

  heatmap.png    descriptor x descriptor, each cell coloured by the best fitness of the
                 elites in it (the other descriptors' best, where there are more than two)
  gallery.png    the final frame of one episode of each cluster's typical elite (the one nearest
                 its centre), side by side
  extremes.png   the final frames of the elites at each descriptor's two ends and of the fittest
                 (where the archive's corners are: dispersal has the largest scatter, ...)
  clusters.md    the elites grouped by k-means on their descriptors (scaled to the archive's
  clusters.csv   ranges): size, mean descriptors, the fittest and the typical member

Clustering is scipy's k-means (`scipy.cluster.vq.kmeans2`, seeded, so the same archive gives
the same table). Naming a cluster's behaviour (milling, aggregation, ...) is for the reader of
the gallery; docs/discovering.md does it for the shipped presets. Other `key=value` arguments
are config overrides for the episodes the gallery renders (world.ticks=2000).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from swarmlab.components.archive import Archive, load
from swarmlab.core.errors import ConfigError
from swarmlab.tools import cli
from swarmlab.tools.plots import _figure, _save

PROG = "swarmlab-archive"
USAGE = f"usage: {PROG} RUN_DIR [x=NAME] [y=NAME] [clusters=K] [out=DIR]"
KEYS = (cli.Key("x"), cli.Key("y"), cli.Key("clusters", cli.integer(1, maximum=cli.MAX_COUNT), 6), cli.Key("out"))


def _axes(archive: Archive, x: str | None, y: str | None) -> tuple[int, int]:
    names = archive.names
    if len(names) < 2:
        raise ConfigError(f"archive: one descriptor ({names[0]}); a heatmap needs two")
    pick = []
    for key, value, default in (("x", x, names[-2]), ("y", y, names[-1])):
        value = default if value is None else value
        if value not in names:
            raise ConfigError(f"{key}: expected one of the archive's descriptors ({', '.join(names)}), got {value!r}")
        pick.append(names.index(value))
    if pick[0] == pick[1]:
        raise ConfigError(f"y: expected another descriptor than x = {names[pick[0]]}")
    return pick[0], pick[1]


def heatmap(archive: Archive, out: Path, x: str | None = None, y: str | None = None, label: str = "fitness") -> Path:
    """Each (x, y) cell of the grid coloured by its best elite's fitness (max over the other dimensions)."""
    ix, iy = _axes(archive, x, y)
    bins = [int(b) for b in archive.bins]
    grid = np.full((bins[iy], bins[ix]), np.nan)
    index = np.array(np.unravel_index(archive.cells, bins)).T if len(archive.cells) else np.zeros((0, len(bins)), int)
    for (cell, f) in zip(index, archive.fitness):
        r, c = cell[iy], cell[ix]
        grid[r, c] = f if np.isnan(grid[r, c]) else max(grid[r, c], f)
    fig, ax = _figure((6.4, 5.2))
    (x0, x1), (y0, y1) = archive.ranges[ix], archive.ranges[iy]
    im = ax.imshow(grid, origin="lower", extent=(x0, x1, y0, y1), aspect="auto", cmap="viridis")
    fig.colorbar(im, ax=ax, label=f"best {label} in the cell")
    ax.set(xlabel=archive.names[ix], ylabel=archive.names[iy],
           title=f"{len(archive.cells)} elites, coverage {archive.coverage:.1%}, QD score {archive.qd_score():.1f}")
    _save(fig, out, left=0.12, right=0.95, bottom=0.11, top=0.92)
    return out


def clusters(archive: Archive, k: int, seed: int = 0) -> list[dict]:
    """The elites in at most k groups by k-means on their descriptors scaled to [0, 1] by the
    archive's ranges; each group's size, mean descriptors, fittest member and typical member (the
    one nearest the group's centre: what most of the group does), fittest group first."""
    from scipy.cluster.vq import kmeans2

    if len(archive.fitness) == 0:
        return []
    lo, hi = archive.ranges[:, 0], archive.ranges[:, 1]
    z = np.clip((archive.descriptors - lo) / (hi - lo), 0.0, 1.0)
    k = min(k, len(np.unique(z, axis=0)))
    if k <= 1:
        labels = np.zeros(len(z), int)
    else:
        _, labels = kmeans2(z, k, minit="++", seed=np.random.default_rng(seed))
    rows = []
    for c in np.unique(labels):
        members = np.flatnonzero(labels == c)
        best = members[np.argmax(archive.fitness[members])]
        typical = members[np.argmin(((z[members] - z[members].mean(axis=0)) ** 2).sum(axis=1))]
        rows.append({"size": int(len(members)),
                     **{f"mean_{n}": float(archive.descriptors[members, d].mean()) for d, n in enumerate(archive.names)},
                     "best_fitness": float(archive.fitness[best]),
                     **{f"best_{n}": float(archive.descriptors[best, d]) for d, n in enumerate(archive.names)},
                     "best_genome": archive.genomes[best], "best_index": int(best),
                     "typical_fitness": float(archive.fitness[typical]),
                     **{f"typical_{n}": float(archive.descriptors[typical, d]) for d, n in enumerate(archive.names)},
                     "typical_genome": archive.genomes[typical]})
    rows.sort(key=lambda r: -r["best_fitness"])
    for i, r in enumerate(rows):
        r["cluster"] = i
    return rows


def _genome_text(g: dict) -> str:
    if "genome" in g and isinstance(g["genome"], list):
        return "[" + ", ".join(f"{v:.3f}" for v in g["genome"]) + "]"
    nodes = g.get("Nodes") or g.get("network", {}).get("Nodes") if isinstance(g, dict) else None
    return f"network ({len(nodes)} neurons)" if nodes is not None else "network"


def cluster_table(rows: list[dict], names: list[str], label: str = "fitness") -> str:
    head = ["cluster", "elites", *[f"mean {n}" for n in names], f"best {label}", "best genome", "typical genome",
            f"typical {label}"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        lines.append("| " + " | ".join([str(r["cluster"]), str(r["size"]),
                                        *[f"{r[f'mean_{n}']:.3f}" for n in names], f"{r['best_fitness']:.4f}",
                                        _genome_text(r["best_genome"]), _genome_text(r["typical_genome"]),
                                        f"{r['typical_fitness']:.4f}"]) + " |")
    return "\n".join(lines) + "\n"


def gallery(episode, genomes: list, titles: list[str], out: Path, spawn_seed: int = 0) -> Path:
    """The final frame of one episode of each genome (bodies, headings, the last 100 ticks' paths)."""
    from matplotlib.patches import Circle

    n = max(1, len(genomes))
    cols = min(n, 4)
    rows = (n + cols - 1) // cols
    fig, axes = _figure((3.2 * cols, 3.3 * rows), nrows=rows, ncols=cols, squeeze=False)
    res = episode.run(genomes, spawn_seeds=[spawn_seed], record=True) if genomes else None
    radius = float(episode.world.radius)
    for k, ax in enumerate(axes.ravel()):
        ax.set_axis_off()
        if k >= len(genomes):
            continue
        traj = res.trajectory[k, 0]
        tail = traj[-100:]
        for i in range(traj.shape[1]):
            ax.plot(tail[:, i, 0], tail[:, i, 1], lw=0.6, color="0.6")
            x, y, th, on = traj[-1, i]
            ax.add_patch(Circle((x, y), radius, fc="limegreen" if on > 0 else "tab:blue", ec="black", lw=0.5))
            ax.plot([x, x + 2 * radius * np.cos(th)], [y, y + 2 * radius * np.sin(th)], lw=1.0, color="black")
        ax.set_aspect("equal")
        ax.autoscale_view()
        ax.set_title(titles[k], fontsize=8)
    _save(fig, out, left=0.02, right=0.98, bottom=0.02, top=0.92, wspace=0.1, hspace=0.25)
    return out


def extremes(archive: Archive) -> list[tuple[str, int]]:
    """(label, elite) of the lowest and highest elite of every descriptor, then the fittest; each elite once."""
    picks: dict[int, str] = {}
    for d, n in enumerate(archive.names):
        for label, i in ((f"least {n}", np.argmin(archive.descriptors[:, d])),
                         (f"most {n}", np.argmax(archive.descriptors[:, d]))):
            picks.setdefault(int(i), label)
    picks.setdefault(int(np.argmax(archive.fitness)), "fittest")
    return [(label, i) for i, label in picks.items()]


def write_archive_figures(run_dir: Path, out: Path | None = None, x: str | None = None, y: str | None = None,
                          k: int = 6, overrides=(), episode=None) -> list[Path]:
    """heatmap.png, gallery.png, clusters.md and clusters.csv of a run's archive, into `out`."""
    run_dir = Path(run_dir)
    archive = load(run_dir)
    out = Path(out) if out is not None else run_dir / "archive"
    out.mkdir(parents=True, exist_ok=True)
    from swarmlab.core.assembly import load_run, run_config, spawns_of

    spawn = spawns_of(run_config(run_dir)).seeds("train")[0]  # the elites drawn on the first training spawn
    if episode is None:
        episode = load_run(run_dir, overrides).episode
    label = episode.fitness.label
    paths = [heatmap(archive, out / "heatmap.png", x, y, label)] if len(archive.names) >= 2 else []
    rows = clusters(archive, k)
    (out / "clusters.md").write_text(cluster_table(rows, archive.names, label))
    import csv

    with open(out / "clusters.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["cluster", "elites", *[f"mean_{n}" for n in archive.names], "best_fitness",
                    *[f"best_{n}" for n in archive.names], "best_genome", "typical_fitness",
                    *[f"typical_{n}" for n in archive.names], "typical_genome"])
        for r in rows:
            w.writerow([r["cluster"], r["size"], *[r[f"mean_{n}"] for n in archive.names], r["best_fitness"],
                        *[r[f"best_{n}"] for n in archive.names], _genome_text(r["best_genome"]),
                        r["typical_fitness"], *[r[f"typical_{n}"] for n in archive.names],
                        _genome_text(r["typical_genome"])])
    paths += [out / "clusters.md", out / "clusters.csv"]
    if rows:
        ctrl = episode.controller
        genomes = [ctrl.genome_from_json(r["typical_genome"], source=f"{run_dir}/archive.csv") for r in rows]
        titles = [f"cluster {r['cluster']}: {_genome_text(r['typical_genome'])}\n{label} {r['typical_fitness']:.3f}, "
                  + ", ".join(f"{n[:5]} {r[f'typical_{n}']:.2f}" for n in archive.names) for r in rows]
        paths.append(gallery(episode, genomes, titles, out / "gallery.png", spawn))
        picks = extremes(archive)
        genomes = [ctrl.genome_from_json(archive.genomes[i], source=f"{run_dir}/archive.csv") for _, i in picks]
        titles = [f"{lab}: {_genome_text(archive.genomes[i])}\n{label} {archive.fitness[i]:.3f}, "
                  + ", ".join(f"{n[:5]} {archive.descriptors[i, d]:.2f}" for d, n in enumerate(archive.names))
                  for lab, i in picks]
        paths.append(gallery(episode, genomes, titles, out / "extremes.png", spawn))
    return paths


def archive_figures(run_dirs, out: Path) -> list[Path]:
    """For `swarmlab.tools.report`: the archive figures of every run that has an archive, each
    into out/archive_<run directory's name>/; runs without one are passed over."""
    paths: list[Path] = []
    for d in run_dirs:
        d = Path(d)
        if (d / "archive.npz").is_file():
            paths += write_archive_figures(d, Path(out) / f"archive_{d.name}")
    return paths


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    with cli.errors(PROG):
        args = cli.parse(argv, KEYS, USAGE, __doc__, dirs=True)
        if len(args.dirs) != 1:
            raise ConfigError(f"RUN_DIR: expected one run directory; {USAGE}")
        own = args.own
        paths = write_archive_figures(Path(args.dirs[0]), own["out"], own["x"], own["y"], own["clusters"],
                                      args.overrides)
        print(Path(args.dirs[0], "archive").joinpath("clusters.md").read_text() if own["out"] is None
              else Path(own["out"], "clusters.md").read_text(), end="")
    print(f"{len(paths)} files -> {paths[0].parent}")


if __name__ == "__main__":
    main()
