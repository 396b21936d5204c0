"""The paper's figures and a cross-seed comparison table, from runs:

    swarmlab-report DIR [DIR ...]            run or sweep directories
    swarmlab-report parent=RUN_ID            a sweep's MLflow parent run
    swarmlab-report experiment=NAME          every run of an MLflow experiment
    options: out=DIR  test=1..100  tracking_uri=URI  mlflow=true|false

Runs are grouped into pipelines by their name without the seed (experiment or preset,
components, hash of the result-changing overrides; `swarmlab.run.naming`). It writes, as PNG
and SVG, into `out` (default: `<sweep dir>/report` for one directory, else
`outputs/reports/<time>`):

- best_fitness: the best training score per epoch, one line per run, a band (min to max
  across the seeds) per pipeline, each pipeline's best run highlighted with the epoch its
  best was first reached, and a panel zoomed on the top band (the paper's "Population Best
  Fitness per Epoch");
- population: every candidate's training score per epoch of each pipeline's best run;
- network_size: neurons and synapses of the epoch's best network (runs whose optimiser records them);
- test: a violin of the scores over the test spawns for each pipeline's best run, its mean
  marked and its training (and validation) score as dots (the paper's robustness figure);
- trials (an Optuna sweep): the objective and the test score of every trial against each
  swept parameter, with the rank correlation of objective and test; trials.csv;
- comparison.md / comparison.csv: per pipeline the number of runs, the best's train,
  validation and test scores (mean ± std over the runs; median and IQR of the selection
  score), the epochs to reach each of the fitness's `thresholds` (`Fitness.thresholds`) and
  the wall time; runs.csv: the same per run.

A run's best is the one the run selected (README, "The run's best"): on its validation set
where it has one, else on the training score; a pipeline's best run is chosen the same way,
never by a test score. Test scores come from each run's `test.json` (written at the end of
a run); a run without one is scored here on its own `spawns.test`, or on `test=SET`
(`first..last` or a list; `test=` leaves them out).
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
from swarmlab.run.heldout import TEST_FILE
from swarmlab.tools import cli, inputs

PROG = "swarmlab-report"
USAGE = (f"usage: {PROG} DIR [DIR ...] | parent=RUN_ID | experiment=NAME "
         "[out=DIR] [test=1..100] [tracking_uri=URI] [mlflow=true|false]")
KEYS = (cli.Key("parent"), cli.Key("experiment"), cli.Key("out"), cli.Key("test"), cli.Key("tracking_uri"),
        cli.Key("mlflow", cli.boolean, True))
FIGURES = ("best_fitness", "population", "network_size", "test", "trials")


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
    test: dict | None = None  # test.json: {"seeds": [...], "scores": [...], "mean": ...}
    test_spawns: list | None = None  # the run's own spawns.test
    overrides: tuple = ()  # its command-line overrides (the swept values of a sweep's trial)
    sweeper: str = ""  # the sweeper of the sweep it belongs to (hydra.sweeper._target_)
    run_id: str | None = None  # its MLflow run, when known
    parent_id: str | None = None
    thresholds: tuple[float, ...] = ()  # the fitness's scores to reach (`Fitness.thresholds`)

    @property
    def best(self) -> dict:
        return (self.summary or {}).get("best") or {}

    @property
    def final_best(self) -> float:
        """The best's training score (a run without summary: the best training score so far)."""
        if self.best.get("train") is not None:
            return float(self.best["train"])
        return float(self.history[-1]["train/best_so_far"]) if self.history else float("nan")

    @property
    def validation(self) -> float | None:
        return self.best.get("validation")

    @property
    def selection(self) -> float:
        """The score the run selected its best on: validation where it has a set, else training."""
        return float(self.validation) if self.validation is not None else self.final_best

    @property
    def objective(self) -> float | None:
        return ((self.summary or {}).get("objective") or {}).get("value")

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
        so_far = self.column("train/best_so_far")
        hit = np.nonzero(so_far >= threshold)[0]
        return int(self.epochs[hit[0]]) if hit.size else None

    @property
    def first_best_epoch(self) -> int:
        so_far = self.column("train/best_so_far")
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
    test_path = run_dir / TEST_FILE
    test = inputs.read_scores(test_path) if test_path.is_file() else None
    from omegaconf import OmegaConf

    from swarmlab.run.spawns import spawn_set

    spawns = OmegaConf.select(cfg, "spawns.test", default=None)
    spawns = OmegaConf.to_container(spawns) if OmegaConf.is_config(spawns) else spawns
    hydra = run_dir / ".hydra" / "hydra.yaml"
    sweeper = str(OmegaConf.select(OmegaConf.load(hydra), "hydra.sweeper._target_", default="")) \
        if hydra.is_file() else ""
    return RunData(run_dir=run_dir, name=run_name(cfg, overrides), pipeline=pipeline_name(cfg, overrides),
                   seed=int(cfg.seed), label=str(cfg.fitness.name), history=history, summary=summary,
                   test=test, test_spawns=spawn_set(spawns, f"{run_dir}: spawns.test"),
                   overrides=tuple(str(o) for o in overrides or ()), sweeper=sweeper,
                   thresholds=fitness_thresholds(str(cfg.fitness.name)))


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


def fill_test(runs: list[RunData], spawns: list[int] | None = None) -> None:
    """Score every run that has no test scores on the test spawns: `spawns`, else its own
    `spawns.test` (an empty set: leave it)."""
    from swarmlab.core.assembly import load_run
    from swarmlab.run.heldout import score

    for run in runs:
        seeds = run.test_spawns if spawns is None else spawns
        if run.test is not None or not seeds:
            continue
        loaded = load_run(run.run_dir)
        if loaded.genome is None:
            continue
        run.test = score(loaded.episode, loaded.genome, seeds)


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
    """The run whose best scores highest on the set it was selected on (never the test set)."""
    return max(runs, key=lambda r: r.selection)


def is_sampled_sweep(runs: list[RunData]) -> bool:
    """Trials of one sampling sweep (Optuna): drawn as trials, not as a pipeline per trial."""
    return len(runs) > 1 and all("optuna" in r.sweeper.lower() for r in runs) and len({r.parent_id for r in runs}) <= 1


def swept_values(runs: list[RunData]) -> dict[str, list[str]]:
    """The overrides whose value differs between the runs: the swept parameters, a value per run."""
    per_run = [dict(o.lstrip("+").split("=", 1) for o in r.overrides if "=" in o) for r in runs]
    keys = sorted({k for d in per_run for k in d})
    return {k: [d.get(k, "") for d in per_run] for k in keys if len({d.get(k) for d in per_run}) > 1}


def spearman(a, b) -> float | None:
    """Rank correlation of two score lists (average ranks for ties); None below three pairs."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    keep = np.isfinite(a) & np.isfinite(b)
    if keep.sum() < 3:
        return None

    def ranks(x):
        order = np.argsort(x, kind="stable")
        r = np.empty(len(x))
        r[order] = np.arange(len(x), dtype=float)
        for v in np.unique(x):  # ties share their mean rank
            r[x == v] = r[x == v].mean()
        return r

    ra, rb = ranks(a[keep]), ranks(b[keep])
    if ra.std() == 0 or rb.std() == 0:
        return None
    return float(np.corrcoef(ra, rb)[0, 1])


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
            grid[k, : len(r.history)] = r.column("train/best")
        epochs = np.arange(1, n_epochs + 1)
        with np.errstate(all="ignore"):
            lo, hi = np.nanmin(grid, axis=0), np.nanmax(grid, axis=0)
        for ax in (top, zoom):
            ax.fill_between(epochs, lo, hi, color=color, alpha=0.18, lw=0, label=f"{name}: min-max of {len(runs)} seeds")
            for r in runs:
                is_best = r is champion
                ax.plot(r.epochs, r.column("train/best"), color=color, lw=2.2 if is_best else 0.8, alpha=1 if is_best else 0.6,
                        label=f"{r.name} (best run)" if is_best else r.name, zorder=3 if is_best else 2)
        first = champion.first_best_epoch
        zoom.annotate(f"{champion.name}: {champion.final_best:.4f} first at epoch {first}",
                      xy=(first, champion.final_best), xytext=(0.3, 0.06 + 0.08 * index),
                      textcoords="axes fraction",
                      fontsize=8, color=color, arrowprops={"arrowstyle": "->", "color": color, "lw": 0.8})
    top.set(ylabel=f"best training {label} of the epoch", ylim=(0, 1.02),
            title=f"population best {label} per epoch (training spawns)")
    zoom.set(xlabel="epoch", ylabel=f"best training {label} (top band)", ylim=_top_band(groups))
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
        xs = np.concatenate([np.full(len(h["train/fitness"]), h["epoch"]) for h in r.history])
        ys = np.concatenate([np.asarray(h["train/fitness"], dtype=float) for h in r.history])
        ax.scatter(xs, ys, s=4, alpha=0.2, color=color, lw=0, label="one candidate (training score)")
        ax.plot(r.epochs, r.column("train/best"), color="black", lw=0.8, label="best of epoch")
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


def fig_test(groups: dict[str, list[RunData]]):
    """A violin per pipeline of its best run's test scores, mean as a bar, training and validation
    scores as dots (None when no run has test scores)."""
    rows = []
    for name, runs in groups.items():
        scored = [r for r in runs if r.test]
        if scored:
            rows.append((name, best_run(scored)))
    if not rows:
        return None
    fig = _figure(figsize=(9, 1.2 + 1.3 * len(rows)))
    ax = fig.subplots()
    data = [np.asarray(r.test["scores"], dtype=float) for _, r in rows]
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
    validated = [(r.validation, p) for (_, r), p in zip(rows, pos) if r.validation is not None]
    if validated:
        ax.scatter(*zip(*validated), color="tab:purple", marker="D", zorder=3, s=22, label="validation score")
    for p, d in zip(pos, data):
        ax.annotate(f"test mean {d.mean():.4f}", (d.mean(), p), xytext=(0, 22), textcoords="offset points",
                    ha="center", fontsize=7)
    ax.set_yticks(pos, [f"{name}\n{r.name}" for name, r in rows], fontsize=7)
    label = _label([r for _, r in rows])
    n = {len(r.test["scores"]) for _, r in rows}
    ax.set(xlabel=label, title=f"{label} over {'/'.join(str(k) for k in sorted(n))} test spawns "
                                f"(bar: mean; dots: training / validation score)")
    ax.legend(loc="lower left", fontsize=7)
    fig.tight_layout()
    return fig


def trial_rows(runs: list[RunData]) -> list[dict]:
    """One row per trial of a sampled sweep: its swept values, objective, scores per set."""
    swept = swept_values(runs)
    rows = []
    for k, r in enumerate(runs):
        objective = (r.summary or {}).get("objective") or {}
        rows.append({"trial": r.run_dir.name.split("_", 1)[0], **{key: v[k] for key, v in swept.items()},
                     "objective": objective.get("name"), "objective_value": objective.get("value"),
                     "train": r.final_best, "validation": r.validation,
                     "test_mean": r.test["mean"] if r.test else None, "run_dir": str(r.run_dir)})
    return rows


def fig_trials(runs: list[RunData]):
    """A sampled sweep as trials: objective and test score against each swept parameter."""
    swept = swept_values(runs)
    if not swept:
        return None
    objective = np.array([np.nan if r.objective is None else r.objective for r in runs], dtype=float)
    test = np.array([r.test["mean"] if r.test else np.nan for r in runs], dtype=float)
    names = {((r.summary or {}).get("objective") or {}).get("name") for r in runs} - {None}
    what = "/".join(sorted(names)) or "objective"
    rho = spearman(objective, test)
    fig = _figure(figsize=(4.2 * len(swept), 3.6))
    axes = np.atleast_1d(fig.subplots(1, len(swept), squeeze=False)[0])
    for ax, (key, values) in zip(axes, swept.items()):
        try:
            xs = np.array([float(v) for v in values])
            labels = None
        except ValueError:  # categorical
            cats = sorted(set(values))
            xs = np.array([cats.index(v) for v in values], dtype=float)
            labels = cats
        ax.scatter(xs, objective, color="tab:blue", s=22, label=f"objective ({what})")
        ax.scatter(xs, test, color="tab:red", marker="x", s=22, label="test mean")
        if labels is not None:
            ax.set_xticks(range(len(labels)), labels, fontsize=7)
        ax.set(xlabel=key, ylabel=_label(runs))
    axes[0].legend(fontsize=7, loc="lower right")
    fig.suptitle(f"{len(runs)} trials; rank correlation of objective and test: "
                 f"{'–' if rho is None else f'{rho:.2f}'}", fontsize=9)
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
    """One row per pipeline: runs, the best's train / validation / test scores, epochs to the
    thresholds (default: the fitnesses' own), wall time."""
    thresholds = thresholds_of(groups) if thresholds is None else thresholds
    rows = []
    for name, runs in groups.items():
        best = _stats([r.final_best for r in runs])
        val = _stats([r.validation for r in runs])
        held = _stats([r.test["mean"] for r in runs if r.test])
        wall = _stats([r.wall_seconds for r in runs])
        row = {"pipeline": name, "runs": len(runs), "fitness": _label(runs),
               "train_mean": best["mean"], "train_std": best["std"], "train_median": best["median"],
               "train_q25": best["q25"], "train_q75": best["q75"],
               "validation_runs": val["n"], "validation_mean": val["mean"], "validation_std": val["std"],
               "test_runs": held["n"], "test_mean": held["mean"], "test_std": held["std"],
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
                   "train": r.final_best, "validation": r.validation, "first_best_epoch": r.first_best_epoch,
                   "test_mean": r.test["mean"] if r.test else None,
                   "test_std": r.test["std"] if r.test else None,
                   "test_spawns": len(r.test["scores"]) if r.test else 0,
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
    head = ["pipeline", "runs", "train (mean ± std)", "median", "IQR", "validation (mean ± std)", "test (mean ± std)"]
    head += [f"epochs to {t} (median, reached)" for t in thresholds] + ["wall s (mean ± std)"]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] * len(head)) + "|"]
    for r in rows:
        cells = [r["pipeline"], str(r["runs"]), f"{_f(r['train_mean'])} ± {_f(r['train_std'])}", _f(r["train_median"]),
                 f"{_f(r['train_q25'])} – {_f(r['train_q75'])}"]
        for key in ("validation", "test"):
            n = r[f"{key}_runs"]
            cells.append("–" if not n else f"{_f(r[f'{key}_mean'])} ± {_f(r[f'{key}_std'])}"
                         + (f" ({n} runs)" if n != r["runs"] else ""))
        for t in thresholds:
            med = r[f"epochs_to_{t}_median"]
            cells.append(f"{'–' if med is None else f'{med:g}'} ({r[f'reached_{t}']}/{r['runs']})")
        cells.append(f"{_f(r['wall_mean'], 1)} ± {_f(r['wall_std'], 1)}")
        lines.append("| " + " | ".join(cells) + " |")
    label = rows[0]["fitness"] if rows else "fitness"
    return (f"Fitness: {label}. Each run's best (selected on its validation spawns where it has them, else on "
            f"its training score): train, its mean {label} on the training spawns; validation, on the validation "
            f"spawns; test, on the test spawns (scored once, read by no selection); epochs to a threshold: the "
            f"first epoch whose best training score so far reaches it, median over the runs that did.\n\n"
            + "\n".join(lines) + "\n")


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
                    if a.path == TEST_FILE:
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
              "test": fig_test}
    sampled = is_sampled_sweep(runs)
    if sampled:  # one pipeline of trials, and the trials figure
        groups = {"trials": [r for g in groups.values() for r in g]}
        makers["trials"] = lambda _groups: fig_trials(runs)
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
    from swarmlab.tools.archive import archive_figures  # quality-diversity runs: their archives (docs/discovering.md)

    paths += archive_figures([r.run_dir for r in runs], out)
    rows = comparison(groups)
    md = out / "comparison.md"
    md.write_text(markdown(rows))
    (out / "comparison.csv").write_text(to_csv(rows))
    (out / "runs.csv").write_text(to_csv(run_rows(groups)))
    paths += [md, out / "comparison.csv", out / "runs.csv"]
    if sampled:
        (out / "trials.csv").write_text(to_csv(trial_rows(runs)))
        paths.append(out / "trials.csv")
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
        use_mlflow = own["mlflow"]
        from swarmlab.run.spawns import spawn_set

        test = None if own.get("test") is None else spawn_set(own["test"], "test")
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
        fill_test(runs, test)
        report = write_report(runs, out, client if use_mlflow else None, own.get("parent"))
    print(markdown(report["rows"]).split("\n\n", 1)[1], end="")
    where = f" (logged to MLflow run {report['mlflow_run']})" if report["mlflow_run"] else ""
    n = len(report["rows"])
    print(f"{len(runs)} runs, {n} pipeline{'' if n == 1 else 's'} -> {report['out']}{where}")


if __name__ == "__main__":
    main()
