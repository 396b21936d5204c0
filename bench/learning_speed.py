"""Learning speed: the test score a method's result reaches against the episodes it spent.

    python bench/learning_speed.py run --method symbolic --seeds 10 11 12 13 14 15 16 17 18 19
    python bench/learning_speed.py run --method paper --seeds 10 ... 19 --budget 10000
    python bench/learning_speed.py run --method refine --seeds 10 ... 19
    python bench/learning_speed.py table --out bench/results/learning_speed    # table + figure

The benchmark Zhu et al. propose in their conclusion: how many simulated episodes a method
needs to find a milling controller. Each (method, seed) is one ordinary run (`swarmlab.run.
experiment.run`, the loop of `python -m swarmlab`, with its spawn sets and its budget
`max_episodes`), plus the reporter `learning_curve` defined here (registered like any
plugin's): whenever the run's best changes (the candidate it would return if stopped now,
chosen on the validation spawns where the method has any, else on its training fitness),
that candidate is scored on the test spawns 1..100 and the point (episodes so far, test mean)
is recorded. Nothing in the run reads those scores; the episodes they cost are not counted.

`--tune` leaves the test set out (`spawns.test=[]`, no curve scoring): the validation scores
are what settings are chosen on. Results append to OUT/<method>.jsonl, one line per seed.

The target is the symbolic controller's test score measured in the same results (the mean
of its seeds' results); "episodes to target" is where a run's curve reaches it for good (from
that point on the run's result stays at or above it).
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

METHODS: dict[str, list[str]] = {
    "symbolic": ["experiment=paper_symbolic"],  # CMA-ES, P = 100, selected on training spawn 0
    "paper": ["experiment=paper_snn"],  # EONS with the paper's settings, selected on spawn 0
    "robust": ["experiment=snn_robust"],  # EONS with racing and restarts
    "refine": ["experiment=snn_refine"],  # EONS, then CMA-ES on the found structure's parameters
    "paper_rate3": ["experiment=ablation_rate3"],  # the 3-bin decoder, the paper's EONS
    "refine_rate3": ["experiment=snn_refine_rate3"],
}
DEFAULT_BUDGET = 30_000
RATE3_TARGET = 0.90  # the 3-bin decoder's target (issue: every seed at least 0.90 on the test spawns)
CURVE = "learning_curve.jsonl"  # in the run directory: one line per change of the run's best
# reporters of a plain run that draw or track: not what is measured, and they cost time
DROPPED = ["~reporter.mlflow", "~reporter.figures", "~reporter.animation"]


def register_curve_reporter() -> None:
    from swarmlab.core.contracts import Reporter
    from swarmlab.core.registry import reporters

    if "learning_curve" in reporters.names():
        return

    @dataclass
    class CurveConfig:
        name: str = "learning_curve"

    @reporters.register("learning_curve", CurveConfig)
    class Curve(Reporter):
        """Scores the run's best on the test spawns each time it changes (see the module doc)."""

        order = 15  # after history

        def __init__(self, cfg, **_):
            super().__init__(cfg)
            self._seen: tuple | None = None

        def on_epoch(self, run, record: dict) -> None:
            from swarmlab.run import heldout

            best = run.best
            if best.genome is None or (best.epoch, best.score) == self._seen:
                return
            self._seen = (best.epoch, best.score)
            point = {"epoch": run.epoch, "episodes": run.episodes, "selected_on": best.selected_on,
                     "selection": best.score, "train": best.train}
            seeds = run.spawns.seeds("test")
            if seeds:
                point["test"] = heldout.score(run.episode, best.genome, seeds, run.evaluator)["mean"]
            with open(Path(run.run_dir) / CURVE, "a") as f:
                f.write(json.dumps(point) + "\n")


def run_one(method: str, seed: int, budget: int, out: Path, tune: bool, extra: list[str], name: str) -> dict:
    from omegaconf import OmegaConf

    from swarmlab.core.assembly import compose
    from swarmlab.run import experiment

    register_curve_reporter()
    overrides = [*METHODS[method], *extra, f"seed={seed}", f"max_episodes={budget}", *DROPPED,
                 "+reporter=learning_curve"]
    if tune:
        overrides.append("spawns.test=[]")
    cfg = compose(overrides)
    run_dir = out / "runs" / name / f"seed_{seed}"
    if run_dir.exists():
        shutil.rmtree(run_dir)
    run_dir.mkdir(parents=True)
    OmegaConf.save(cfg, run_dir / "config.yaml")
    t0 = time.perf_counter()
    summary = experiment.run(cfg, run_dir)
    curve = [json.loads(line) for line in (run_dir / CURVE).read_text().splitlines()] if (run_dir / CURVE).exists() else []
    best = summary["best"]
    return {"method": method, "seed": seed, "budget": budget, "tune": tune, "overrides": overrides,
            "episodes": summary.get("episodes"), "epochs": summary.get("epochs"),
            "stop_reason": summary.get("stop_reason"), "selected_on": best.get("selected_on"),
            "train": best.get("train"), "validation": best.get("validation"),
            "test": (best.get("test") or {}).get("mean"), "seconds": round(time.perf_counter() - t0, 1),
            "curve": curve}


def load(out: Path) -> dict[str, dict[int, dict]]:
    runs: dict[str, dict[int, dict]] = {}
    for path in sorted(out.glob("*.jsonl")):
        for line in path.read_text().splitlines():
            r = json.loads(line)
            if not r.get("tune"):
                runs.setdefault(r["method"], {})[r["seed"]] = r  # the last line of a seed wins
    return runs


def reached(run: dict, target: float) -> int | None:
    """The episodes from which on the run's result stays at or above target (None: it ends below).

    A result chosen on the training spawn can fall back below the target later, so the first
    crossing alone would flatter it; a run counts as there once its result no longer leaves."""
    points = [p for p in run["curve"] if p.get("test") is not None]
    if not points or points[-1]["test"] < target:
        return None
    at = points[-1]["episodes"]
    for p in reversed(points):
        if p["test"] < target:
            break
        at = p["episodes"]
    return int(at)


def target_of(method: str, symbolic: float) -> float:
    return RATE3_TARGET if method.endswith("_rate3") else symbolic


def curve_at(run: dict, grid: np.ndarray) -> np.ndarray:
    """The test score of the run's best after each budget in grid (0 before it has one, NaN
    past the run's budget)."""
    out = np.zeros(len(grid))  # no result yet: 0, so the median over seeds does not skip a slow seed
    for p in run["curve"]:
        if p.get("test") is not None:
            out[grid >= p["episodes"]] = p["test"]
    if run.get("stop_reason") in ("max_episodes", "epochs"):  # its budget ended it; a converged search's result stands
        out[grid > run["budget"]] = np.nan  # the budget, not the last epoch's count: seeds end a few episodes apart
    return out


def table(out: Path, figure: Path | None) -> str:
    runs = load(out)
    if "symbolic" not in runs:
        raise SystemExit("learning_speed: no symbolic runs in the results; the target is their test score")
    target = float(np.mean([r["test"] for r in runs["symbolic"].values()]))
    lines = [f"Target: the symbolic controller's test score, mean of its {len(runs['symbolic'])} seeds' results: "
             f"**{target:.4f}**.", "",
             "The 3-bin decoder's rows (`*_rate3`) count episodes to 0.90 instead.", "",
             "| method | seeds | budget | result test score: median [min, max] | seeds at or above the target | "
             "episodes to the target: median [min, max] | per seed: test (episodes to target) |",
             "|---|---|---|---|---|---|---|"]
    for method in [m for m in METHODS if m in runs]:
        rs = [runs[method][s] for s in sorted(runs[method])]
        tests = np.array([r["test"] for r in rs])
        hits = [reached(r, target_of(method, target)) for r in rs]
        ok = sum(h is not None for h in hits)
        # a seed that never reached it counts as above its budget, so the median is an upper figure only then
        eps = np.array([h if h is not None else np.inf for h in hits], dtype=float)
        med = np.median(eps)
        med_s = f"{med:,.0f}" if np.isfinite(med) else "> budget"
        fin = eps[np.isfinite(eps)]
        rng = f"[{fin.min():,.0f}, {fin.max():,.0f}]" if len(fin) else "-"
        per = "; ".join(f"s{r['seed']}: {r['test']:.4f} ({h:,})" if h is not None else f"s{r['seed']}: {r['test']:.4f} (-)"
                        for r, h in zip(rs, hits))
        lines.append(f"| {method} | {len(rs)} | {rs[0]['budget']:,} | {np.median(tests):.4f} [{tests.min():.4f}, "
                     f"{tests.max():.4f}] | {ok} / {len(rs)} | {med_s} {rng} | {per} |")
    if figure is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        budget = max(r["budget"] for m in runs.values() for r in m.values())
        grid = np.linspace(0, budget, 301)
        fig, ax = plt.subplots(figsize=(7.5, 4.5))
        for method in [m for m in METHODS if m in runs and not m.endswith("_rate3")]:
            curves = np.array([curve_at(r, grid) for r in runs[method].values()])
            with np.errstate(all="ignore"):
                import warnings

                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)
                    med = np.nanmedian(curves, axis=0)
                    lo, hi = np.nanmin(curves, axis=0), np.nanmax(curves, axis=0)
            (line,) = ax.plot(grid, med, label=f"{method} (median of {len(curves)})")
            ax.fill_between(grid, lo, hi, color=line.get_color(), alpha=0.15)
        ax.axhline(target, color="k", lw=0.8, ls="--", label=f"symbolic test score {target:.4f}")
        ax.axvline(10_000, color="grey", lw=0.6, ls=":", label="the paper's budget (100 epochs)")
        ax.set_ylim(0.9, 1.0)
        ax.set_xlabel("simulated episodes (training and validation)")
        ax.set_ylabel("test score of the run's best (spawns 1..100)")
        ax.set_title("Learning speed: milling, 10 robots (band: range over seeds; no result yet = 0)")
        ax.legend(loc="lower right", fontsize=8)
        fig.tight_layout()
        figure.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(figure, dpi=120)
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--method", choices=list(METHODS), required=True)
    r.add_argument("--seeds", type=int, nargs="+", default=list(range(10, 20)))
    r.add_argument("--budget", type=int, default=DEFAULT_BUDGET)
    r.add_argument("--tune", action="store_true", help="no test scoring: for choosing settings on validation")
    r.add_argument("--set", nargs="*", default=[], help="more overrides, e.g. optimizer.refine_sigma=0.05")
    r.add_argument("--tag", default=None, help="results file name (default: the method, + _tune)")
    r.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "learning_speed")
    t = sub.add_parser("table")
    t.add_argument("--out", type=Path, default=ROOT / "bench" / "results" / "learning_speed")
    t.add_argument("--figure", type=Path, default=ROOT / "docs" / "figures" / "learning_speed.png")
    args = ap.parse_args(argv)
    if args.cmd == "table":
        print(table(args.out, args.figure))
        return
    args.out.mkdir(parents=True, exist_ok=True)
    name = args.tag or (args.method + ("_tune" if args.tune else ""))
    for seed in args.seeds:
        res = run_one(args.method, seed, args.budget, args.out, args.tune, list(args.set), name)
        res["tag"] = name
        with open(args.out / f"{name}.jsonl", "a") as f:
            f.write(json.dumps(res) + "\n")
        shown = f"validation {res['validation']}" if res["test"] is None else f"test {res['test']:.4f}"
        print(f"{name} seed {seed}: {shown}, train {res['train']:.4f}, {res['episodes']} episodes, "
              f"{res['seconds']} s", flush=True)


if __name__ == "__main__":
    main()
