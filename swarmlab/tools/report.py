"""The paper's figures and a cross-seed comparison table, from runs:

    swarmlab-report DIR [DIR ...]            run or sweep directories
    swarmlab-report parent=RUN_ID            a sweep's MLflow parent run
    swarmlab-report experiment=NAME          every run of an MLflow experiment
    options: out=DIR  eval_seeds=100  tracking_uri=URI  mlflow=true|false

Runs are grouped into pipelines by their name without the seed (experiment or preset,
components, hash of the result-changing overrides; `swarmlab.run.naming`). It writes, as PNG
and SVG, into `out` (default: `<sweep dir>/report` for one directory, else
`outputs/reports/<time>`):

- best_fitness: best fitness per epoch, one line per run, a band (min to max across the
  seeds) per pipeline, each pipeline's best run highlighted with the epoch its best was
  first reached, and a panel zoomed on the top band (the paper's "Population Best Fitness
  per Epoch");
- population: every population fitness per epoch of each pipeline's best run;
- network_size: neurons and synapses of the epoch's best network (runs whose optimiser records them);
- heldout: a violin of the fitness over the held-out spawn seeds for each pipeline's best
  run, its mean marked and its training score as a dot (the paper's robustness figure);
- comparison.md / comparison.csv: per pipeline the number of runs, the final best (mean ±
  std, median, IQR), the held-out mean ± std, the epochs to reach each of the fitness's
  `thresholds` (circliness: 0.95 and 0.98) and the wall time; runs.csv: the same per run.

Held-out scores come from each run's `heldout_<n>.json` (written at the end of a run);
a run without one is scored here over `eval_seeds` held-out spawns (0: leave it out).
The figures and tables are logged to MLflow: to the sweep's parent run when every run has
the same parent, else to a new run tagged `report` in the runs' experiment.
"""
from __future__ import annotations

import csv
import io
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from swarmlab.core.errors import ConfigError
from swarmlab.tools import cli, inputs

PROG = "swarmlab-report"
USAGE = (f"usage: {PROG} DIR [DIR ...] | parent=RUN_ID | experiment=NAME "
         "[out=DIR] [eval_seeds=100] [tracking_uri=URI] [mlflow=true|false]")
KEYS = (cli.Key("parent"), cli.Key("experiment"), cli.Key("out"),
        cli.Key("eval_seeds", cli.integer(0, "a non-negative integer", cli.MAX_SPAWNS), 100), cli.Key("tracking_uri"),
        cli.Key("mlflow", cli.boolean, True))
FIGURES = ("best_fitness", "population", "network_size", "heldout")


# -- runs -------------------------------------------------------------------------------------
@dataclass
class RunData:
    run_dir: Path
    name: str  # experiment/components/seed/hash
    pipeline: str  # the name without the seed
    seed: int
    label: str  # the fitness's name
    history: list[dict]
    summary: dict | None = None
    heldout: dict | None = None  # {"seeds": [...], "scores": [...], "mean": ...}
    run_id: str | None = None  # its MLflow run, when known
    parent_id: str | None = None
    thresholds: tuple[float, ...] = ()  # the fitness's scores to reach (`Fitness.thresholds`)

    @property
    def final_best(self) -> float:
        if self.summary and "best_fitness" in self.summary:
            return float(self.summary["best_fitness"])
        return float(self.history[-1]["best_so_far"]) if self.history else float("nan")

    @property
    def epochs(self) -> np.ndarray:
        return np.array([h["epoch"] for h in self.history])

    def column(self, key: str) -> np.ndarray:
        return np.array([h.get(key, np.nan) for h in self.history], dtype=float)

    @property
    def wall_seconds(self) -> float:
        if self.summary and "wall_seconds" in self.summary:
            return float(self.summary["wall_seconds"])
        return float(self.history[-1].get("wall_seconds", np.nan)) if self.history else float("nan")

    def epochs_to(self, threshold: float) -> int | None:
        """First epoch whose best so far reaches `threshold` (None: never)."""
        so_far = self.column("best_so_far")
        hit = np.nonzero(so_far >= threshold)[0]
        return int(self.epochs[hit[0]]) if hit.size else None

    @property
    def first_best_epoch(self) -> int:
        so_far = self.column("best_so_far")
        return int(self.epochs[int(np.argmax(so_far >= so_far.max()))])

    @property
    def has_network_size(self) -> bool:
        """The optimiser recorded the size of each epoch's best network."""
        return bool(self.history) and "best_neurons" in self.history[0]


def fitness_thresholds(name: str) -> tuple[float, ...]:
    """The scores a fitness declares worth reaching; none for one that is not registered here."""
    from swarmlab.core import registry

    try:
        cls = registry.fitnesses.entry(name).cls
    except ConfigError:
        return ()
    return tuple(float(t) for t in getattr(cls, "thresholds", ()) or ())


def thresholds_of(groups: dict[str, list[RunData]]) -> tuple[float, ...]:
    """Every threshold of the runs' fitnesses, ascending (one set of columns for the table)."""
    return tuple(sorted({t for runs in groups.values() for r in runs for t in r.thresholds}))


def read_run(run_dir: Path) -> RunData:
    """A run directory's history, summary, held-out scores and name."""
    from swarmlab.core.assembly import run_config
    from swarmlab.run.naming import pipeline_name, run_name, run_overrides
    from swarmlab.tools.plots import read_history

    run_dir = Path(run_dir)
    cfg = run_config(run_dir)
    overrides = run_overrides(run_dir)
    history = read_history(run_dir)
    if not history:
        raise ConfigError(f"{run_dir}: history.jsonl has no epochs yet")
    summary = inputs.read_summary(run_dir)
    heldout = None
    files = inputs.heldout_files(run_dir)
    if files:
        heldout = inputs.read_scores(files[-1])
    return RunData(run_dir=run_dir, name=run_name(cfg, overrides), pipeline=pipeline_name(cfg, overrides),
                   seed=int(cfg.seed), label=str(cfg.fitness.name), history=history, summary=summary,
                   heldout=heldout, thresholds=fitness_thresholds(str(cfg.fitness.name)))


def find_run_dirs(paths) -> list[Path]:
    """Run directories at or below these paths (a run has .hydra/config.yaml and history.jsonl)."""
    found = []
    for p in paths:
        p = Path(p)
        if not p.is_dir():
            raise ConfigError(f"{p}: not a directory")
        if (p / "history.jsonl").is_file() and (p / ".hydra" / "config.yaml").is_file():
            found.append(p)
            continue
        below = sorted(h.parent for h in p.glob("**/history.jsonl") if (h.parent / ".hydra" / "config.yaml").is_file())
        if not below:
            raise ConfigError(f"{p}: no run directories (history.jsonl with .hydra/config.yaml) in it")
        found.extend(below)
    return list(dict.fromkeys(found))


def fill_heldout(runs: list[RunData], n: int) -> None:
    """Score every run that has no held-out scores over n held-out spawns (n = 0: leave them)."""
    if n <= 0:
        return
    from swarmlab.core.assembly import load_run
    from swarmlab.run.heldout import heldout_seeds, score

    for run in runs:
        if run.heldout is not None:
            continue
        loaded = load_run(run.run_dir)
        if loaded.genome is None:
            continue
        run.heldout = score(loaded.episode, loaded.genome, heldout_seeds(loaded.episode.world.spawn_seeds, n))


def pipelines(runs: list[RunData]) -> dict[str, list[RunData]]:
    """Runs by pipeline, in order of first appearance; a hash is kept in the name only where
    two pipelines would otherwise read the same."""
    groups: dict[str, list[RunData]] = {}
    for r in runs:
        groups.setdefault(r.pipeline, []).append(r)
    short = {}
    for key in groups:
        parts = key.split("/")
        base = "/".join(parts[:-1]) if len(parts[-1]) == 6 and all(c in "0123456789abcdef" for c in parts[-1]) \
            else key
        short.setdefault(base, []).append(key)
    names = {}
    for base, keys in short.items():
        for key in keys:
            names[key] = base if len(keys) == 1 else key
    return {names[k]: sorted(v, key=lambda r: r.seed) for k, v in groups.items()}


def best_run(runs: list[RunData]) -> RunData:
    return max(runs, key=lambda r: r.final_best)


# -- figures ----------------------------------------------------------------------------------
def _figure(*args, **kwargs):
    from matplotlib.figure import Figure

    return Figure(*args, **kwargs)


def _colors(n: int):
    import matplotlib

    return [matplotlib.colormaps["tab10"](k % 10) for k in range(n)]


def _pipeline_colors(groups: dict) -> dict:
    return dict(zip(groups, _colors(len(groups))))


def _top_band(groups: dict[str, list[RunData]]) -> tuple[float, float]:
    """y-limits around the pipelines' best final scores, where runs differ by a few thousandths."""
    champions = [best_run(runs).final_best for runs in groups.values()]
    finals = [r.final_best for runs in groups.values() for r in runs]
    top, low = max(finals), min(champions)
    lo = low - max(0.01, top - low)
    return lo, top + 0.15 * (top - lo)


def _label(runs: list[RunData]) -> str:
    labels = {r.label for r in runs}
    return labels.pop() if len(labels) == 1 else "fitness"


def fig_best_fitness(groups: dict[str, list[RunData]]):
    """Best fitness per epoch: a line per run, a min-max band per pipeline, each pipeline's
    best run highlighted and annotated; bottom panel zoomed on the top band."""
    fig = _figure(figsize=(9, 7.5))
    top, zoom = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [1, 1.2]})
    all_runs = [r for runs in groups.values() for r in runs]
    label = _label(all_runs)
    colors = _pipeline_colors(groups)
    for index, (name, runs) in enumerate(groups.items()):
        color = colors[name]
        champion = best_run(runs)
        n_epochs = max(len(r.history) for r in runs)
        grid = np.full((len(runs), n_epochs), np.nan)
        for k, r in enumerate(runs):
            grid[k, : len(r.history)] = r.column("best")
        epochs = np.arange(1, n_epochs + 1)
        with np.errstate(all="ignore"):
            lo, hi = np.nanmin(grid, axis=0), np.nanmax(grid, axis=0)
        for ax in (top, zoom):
            ax.fill_between(epochs, lo, hi, color=color, alpha=0.18, lw=0, label=f"{name}: min-max of {len(runs)} seeds")
            for r in runs:
                is_best = r is champion
                ax.plot(r.epochs, r.column("best"), color=color, lw=2.2 if is_best else 0.8, alpha=1 if is_best else 0.6,
                        label=f"{r.name} (best run)" if is_best else r.name, zorder=3 if is_best else 2)
        first = champion.first_best_epoch
        zoom.annotate(f"{champion.name}: {champion.final_best:.4f} first at epoch {first}",
                      xy=(first, champion.final_best), xytext=(0.3, 0.06 + 0.08 * index),
                      textcoords="axes fraction",
                      fontsize=8, color=color, arrowprops={"arrowstyle": "->", "color": color, "lw": 0.8})
    top.set(ylabel=f"best {label} of the epoch", ylim=(0, 1.02), title=f"population best {label} per epoch")
    zoom.set(xlabel="epoch", ylabel=f"best {label} (top band)", ylim=_top_band(groups))
    handles, labels = top.get_legend_handles_labels()
    keep = [(h, lab) for h, lab in zip(handles, labels) if "min-max" in lab or "(best run)" in lab]
    top.legend(*zip(*keep), loc="lower right", fontsize=7)
    fig.tight_layout()
    return fig


def fig_population(groups: dict[str, list[RunData]]):
    """Every population fitness per epoch (dots, opacity 0.2) of each pipeline's best run."""
    fig = _figure(figsize=(9, 3.2 * len(groups)))
    axes = np.atleast_1d(fig.subplots(len(groups), 1, squeeze=False)[:, 0])
    colors = _pipeline_colors(groups)
    for ax, (name, runs) in zip(axes, groups.items()):
        r, color = best_run(runs), colors[name]
        xs = np.concatenate([np.full(len(h["fitness"]), h["epoch"]) for h in r.history])
        ys = np.concatenate([np.asarray(h["fitness"], dtype=float) for h in r.history])
        ax.scatter(xs, ys, s=4, alpha=0.2, color=color, lw=0, label="one candidate")
        ax.plot(r.epochs, r.column("best"), color="black", lw=0.8, label="best of epoch")
        ax.set(ylabel=r.label, ylim=(-0.02, 1.02), title=f"{name}: every candidate per epoch, best run (seed {r.seed})")
        ax.legend(loc="lower right", fontsize=7)
    axes[-1].set_xlabel("epoch")
    fig.tight_layout()
    return fig


def fig_network_size(groups: dict[str, list[RunData]]):
    """Neurons and synapses of the epoch's best network, a line per run that records them (None
    without such runs)."""
    from matplotlib.ticker import MaxNLocator

    sized = {name: [r for r in runs if r.has_network_size] for name, runs in groups.items()}
    sized = {k: v for k, v in sized.items() if v}
    if not sized:
        return None
    fig = _figure(figsize=(9, 5.5))
    neurons, synapses = fig.subplots(2, 1, sharex=True)
    colors = _pipeline_colors(groups)
    for name, runs in sized.items():
        champion, color = best_run(runs), colors[name]
        for r in runs:
            is_best = r is champion
            kw = {"color": color, "lw": 2.0 if is_best else 0.8, "alpha": 1 if is_best else 0.5,
                  "label": f"{r.name} (best run)" if is_best else r.name}
            neurons.plot(r.epochs, r.column("best_neurons"), **kw)
            synapses.plot(r.epochs, r.column("best_synapses"), **kw)
    for ax, what in ((neurons, "neurons"), (synapses, "synapses")):
        ax.yaxis.set_major_locator(MaxNLocator(integer=True, min_n_ticks=1))
        ax.set_ylabel(what)
    synapses.xaxis.set_major_locator(MaxNLocator(integer=True, min_n_ticks=1))
    neurons.set_title("size of the epoch's best network")
    synapses.set_xlabel("epoch")
    neurons.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    return fig


def fig_heldout(groups: dict[str, list[RunData]]):
    """A violin per pipeline of its best run's held-out scores, mean as a bar, training score
    as a dot (None when no run has held-out scores)."""
    rows = []
    for name, runs in groups.items():
        scored = [r for r in runs if r.heldout]
        if scored:
            rows.append((name, best_run(scored)))
    if not rows:
        return None
    fig = _figure(figsize=(9, 1.2 + 1.3 * len(rows)))
    ax = fig.subplots()
    data = [np.asarray(r.heldout["scores"], dtype=float) for _, r in rows]
    pos = np.arange(1, len(rows) + 1)
    import matplotlib

    flat = {"orientation": "horizontal"} if tuple(int(x) for x in matplotlib.__version__.split(".")[:2]) >= (3, 10) \
        else {"vert": False}
    parts = ax.violinplot(data, positions=pos, showmeans=True, showextrema=False, widths=0.8, **flat)
    colors = _pipeline_colors(groups)
    for body, color in zip(parts["bodies"], [colors[name] for name, _ in rows]):
        body.set_facecolor(color)
        body.set_alpha(0.45)
    parts["cmeans"].set_color("black")
    ax.scatter([r.final_best for _, r in rows], pos, color="tab:red", zorder=3, s=25, label="training score")
    for p, d in zip(pos, data):
        ax.annotate(f"mean {d.mean():.4f}", (d.mean(), p), xytext=(0, 22), textcoords="offset points",
                    ha="center", fontsize=7)
    ax.set_yticks(pos, [f"{name}\n{r.name}" for name, r in rows], fontsize=7)
    label = _label([r for _, r in rows])
    n = {len(r.heldout["scores"]) for _, r in rows}
    ax.set(xlabel=label, title=f"{label} over {'/'.join(str(k) for k in sorted(n))} held-out spawn seeds "
                                f"(bar: mean; dot: training score)")
    ax.legend(loc="lower left", fontsize=7)
    fig.tight_layout()
    return fig


# -- tables -----------------------------------------------------------------------------------
def _stats(values) -> dict:
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    if v.size == 0:
        return {"mean": None, "std": None, "median": None, "q25": None, "q75": None, "n": 0}
    return {"mean": float(v.mean()), "std": float(v.std()), "median": float(np.median(v)),
            "q25": float(np.quantile(v, 0.25)), "q75": float(np.quantile(v, 0.75)), "n": int(v.size)}


def comparison(groups: dict[str, list[RunData]], thresholds=None) -> list[dict]:
    """One row per pipeline: runs, final best, held-out, epochs to the thresholds (default: the
    fitnesses' own), wall time."""
    thresholds = thresholds_of(groups) if thresholds is None else thresholds
    rows = []
    for name, runs in groups.items():
        best = _stats([r.final_best for r in runs])
        held = _stats([r.heldout["mean"] for r in runs if r.heldout])
        wall = _stats([r.wall_seconds for r in runs])
        row = {"pipeline": name, "runs": len(runs), "fitness": _label(runs),
               "best_mean": best["mean"], "best_std": best["std"], "best_median": best["median"],
               "best_q25": best["q25"], "best_q75": best["q75"],
               "heldout_runs": held["n"], "heldout_mean": held["mean"], "heldout_std": held["std"],
               "wall_mean": wall["mean"], "wall_std": wall["std"]}
        for thr in thresholds:
            hits = [r.epochs_to(thr) for r in runs]
            reached = [h for h in hits if h is not None]
            row[f"reached_{thr}"] = len(reached)
            row[f"epochs_to_{thr}_median"] = float(np.median(reached)) if reached else None
        rows.append(row)
    return rows


def run_rows(groups: dict[str, list[RunData]], thresholds=None) -> list[dict]:
    thresholds = thresholds_of(groups) if thresholds is None else thresholds
    rows = []
    for name, runs in groups.items():
        for r in runs:
            row = {"pipeline": name, "run": r.name, "seed": r.seed, "epochs": len(r.history),
                   "final_best": r.final_best, "first_best_epoch": r.first_best_epoch,
                   "heldout_mean": r.heldout["mean"] if r.heldout else None,
                   "heldout_std": r.heldout["std"] if r.heldout else None,
                   "heldout_seeds": len(r.heldout["scores"]) if r.heldout else 0,
                   "wall_seconds": r.wall_seconds, "run_dir": str(r.run_dir)}
            for thr in thresholds:
                row[f"epochs_to_{thr}"] = r.epochs_to(thr)
            rows.append(row)
    return rows


def _f(x, digits=4) -> str:
    return "–" if x is None else f"{x:.{digits}f}"


def markdown(rows: list[dict], thresholds=None) -> str:
    if thresholds is None:  # the thresholds the rows were counted for
        thresholds = [float(k.removeprefix("reached_")) for k in (rows[0] if rows else {}) if k.startswith("reached_")]
    head = ["pipeline", "runs", "final best (mean ± std)", "median", "IQR", "held-out (mean ± std)"]
    head += [f"epochs to {t} (median, reached)" for t in thresholds] + ["wall s (mean ± std)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] * len(head)) + "|"]
    for r in rows:
        cells = [r["pipeline"], str(r["runs"]), f"{_f(r['best_mean'])} ± {_f(r['best_std'])}", _f(r["best_median"]),
                 f"{_f(r['best_q25'])} – {_f(r['best_q75'])}",
                 (f"{_f(r['heldout_mean'])} ± {_f(r['heldout_std'])}" + (f" ({r['heldout_runs']} runs)"
                                                                          if r["heldout_runs"] != r["runs"] else ""))]
        for t in thresholds:
            med = r[f"epochs_to_{t}_median"]
            cells.append(f"{'–' if med is None else f'{med:g}'} ({r[f'reached_{t}']}/{r['runs']})")
        cells.append(f"{_f(r['wall_mean'], 1)} ± {_f(r['wall_std'], 1)}")
        lines.append("| " + " | ".join(cells) + " |")
    label = rows[0]["fitness"] if rows else "fitness"
    return (f"Fitness: {label}. Final best: the best {label} of each run; held-out: each run's best controller's "
            f"mean over the held-out spawn seeds; epochs to a threshold: the first epoch whose best so far "
            f"reaches it, median over the runs that did.\n\n" + "\n".join(lines) + "\n")


def to_csv(rows: list[dict]) -> str:
    buf = io.StringIO()
    if rows:
        w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if v is None else v) for k, v in r.items()})
    return buf.getvalue()


# -- MLflow -----------------------------------------------------------------------------------
def _client(uri: str | None):
    from swarmlab.run.tracking import MlflowConfig, client_for

    return client_for(MlflowConfig(tracking_uri=uri))


def runs_from_mlflow(client, out: Path, parent: str | None = None, experiment: str | None = None) -> list[RunData]:
    """The runs of a sweep's parent run or of an experiment; their local directories when
    they still exist, else their artifacts downloaded under out/_mlflow/."""
    if parent:
        try:
            exp_id = client.get_run(parent).info.experiment_id
        except Exception:
            raise ConfigError(f"parent={parent}: no such MLflow run") from None
        found = client.search_runs([exp_id], filter_string=f"tags.mlflow.parentRunId = '{parent}'", max_results=5000)
    else:
        exp = client.get_experiment_by_name(experiment)
        if exp is None:
            raise ConfigError(f"experiment={experiment}: no such MLflow experiment")
        found = [r for r in client.search_runs([exp.experiment_id], max_results=5000)
                 if r.data.tags.get("sweep") != "parent" and r.data.tags.get("report") != "true"]
    runs = []
    for r in found:
        local = Path(r.data.tags.get("run_dir", ""))
        if not (local / "history.jsonl").is_file() or not (local / ".hydra" / "config.yaml").is_file():
            local = out / "_mlflow" / r.info.run_id
            local.mkdir(parents=True, exist_ok=True)
            try:
                for art in ("history.jsonl", ".hydra", "summary.json", "best_genome.json"):
                    client.download_artifacts(r.info.run_id, art, str(local))
                for a in client.list_artifacts(r.info.run_id):
                    if a.path.startswith("heldout_"):
                        client.download_artifacts(r.info.run_id, a.path, str(local))
            except Exception:
                continue  # a run that logged no history (crashed before its first epoch)
        if not (local / "history.jsonl").is_file():
            continue
        data = read_run(local)
        data.run_id = r.info.run_id
        data.parent_id = r.data.tags.get("mlflow.parentRunId")
        runs.append(data)
    if not runs:
        raise ConfigError(f"{'parent=' + parent if parent else 'experiment=' + str(experiment)}: no runs with a history")
    return runs


def link_runs(runs: list[RunData]) -> object | None:
    """MLflow run ids of local run directories (from their checkpoints); returns a client."""
    from swarmlab.tools.evaluate import tracked_run

    client = None
    for r in runs:
        found = tracked_run(r.run_dir)
        if found is None:
            continue
        client, r.run_id = found
        try:
            r.parent_id = client.get_run(r.run_id).data.tags.get("mlflow.parentRunId")
        except Exception:
            pass
    return client


def log_report(client, runs: list[RunData], figures: dict, files: list[Path], parent: str | None = None) -> str | None:
    """Figures (log_figure) and tables to the sweep's parent run, else to a new report run."""
    from swarmlab.run.tracking import log_figure

    parents = {r.parent_id for r in runs}
    target = parent or (parents.pop() if len(parents) == 1 and None not in parents else None)
    if target is None:
        ids = [r.run_id for r in runs if r.run_id]
        if not ids:
            return None
        exp_id = client.get_run(ids[0]).info.experiment_id
        names = sorted({r.pipeline for r in runs})
        target = client.create_run(exp_id, run_name=f"report {' vs '.join(names)}"[:250],
                                   tags={"report": "true"}).info.run_id
        client.set_terminated(target, "FINISHED")
    for name, fig in figures.items():
        log_figure(client, target, fig, f"report/{name}.png")
    for f in files:
        client.log_artifact(target, str(f), artifact_path="report")
    return target


# -- the whole report -------------------------------------------------------------------------
def write_report(runs: list[RunData], out: Path, client=None, parent: str | None = None) -> dict:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    groups = pipelines(runs)
    makers = {"best_fitness": fig_best_fitness, "population": fig_population, "network_size": fig_network_size,
              "heldout": fig_heldout}
    figures, paths = {}, []
    for name, make in makers.items():
        fig = make(groups)
        if fig is None:
            continue
        figures[name] = fig
        for ext in ("png", "svg"):
            path = out / f"{name}.{ext}"
            fig.savefig(path, dpi=130)
            paths.append(path)
    rows = comparison(groups)
    md = out / "comparison.md"
    md.write_text(markdown(rows))
    (out / "comparison.csv").write_text(to_csv(rows))
    (out / "runs.csv").write_text(to_csv(run_rows(groups)))
    paths += [md, out / "comparison.csv", out / "runs.csv"]
    target = None
    if client is not None:
        target = log_report(client, runs, figures, [p for p in paths if p.suffix != ".png"], parent)
    return {"out": str(out), "files": [str(p) for p in paths], "rows": rows, "mlflow_run": target,
            "figures": list(figures)}


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    with cli.errors(PROG):
        args = cli.parse(argv, KEYS, USAGE, __doc__, dirs=True, overrides=False)
        own, dirs = args.own, args.dirs
        sources = bool(dirs) + (own["parent"] is not None) + (own["experiment"] is not None)
        if sources != 1:
            raise ConfigError(f"source: expected run / sweep directories, parent=RUN_ID or experiment=NAME (one "
                              f"of them); {USAGE}")
        n, use_mlflow = own["eval_seeds"], own["mlflow"]
        if own.get("out"):
            out = Path(own["out"])
        elif len(dirs) == 1 and not (Path(dirs[0]) / "history.jsonl").is_file():
            out = Path(dirs[0]) / "report"
        else:
            out = Path("outputs") / "reports" / time.strftime("%Y-%m-%d_%H-%M-%S")
        inputs.check_out_dir("out", out)
        client = None
        if dirs:
            found = find_run_dirs(dirs)
            for d in found:
                inputs.check_run_dir(d)  # every file read below, before any is
            runs = [read_run(d) for d in found]
            if use_mlflow:
                client = link_runs(runs)
        else:
            client = _client(own.get("tracking_uri"))
            runs = runs_from_mlflow(client, out, own.get("parent"), own.get("experiment"))
        fill_heldout(runs, n)
        report = write_report(runs, out, client if use_mlflow else None, own.get("parent"))
    print(markdown(report["rows"]).split("\n\n", 1)[1], end="")
    where = f" (logged to MLflow run {report['mlflow_run']})" if report["mlflow_run"] else ""
    n = len(report["rows"])
    print(f"{len(runs)} runs, {n} pipeline{'' if n == 1 else 's'} -> {report['out']}{where}")


if __name__ == "__main__":
    main()
