"""Held-out scoring: a controller over spawn seeds it was not trained on.

At the end of a run (`eval_seeds`, default 100; 0 turns it off) the `test` reporter
(`swarmlab.components.reporters`) scores the best controller on the `eval_seeds` spawn seeds that follow the largest training seed
(training `world.spawn_seeds=[0]` gives 1 .. 100, as `swarmlab.tools.evaluate` does). The scores
go to `heldout_<n>.json` in the run directory, into `summary.json` (`heldout`), and to
MLflow as the metrics `heldout_mean`, `heldout_std`, `heldout_median`, `heldout_min`,
`heldout_max` with the file as an artifact.
"""
from __future__ import annotations

import time

import numpy as np

STATS = ("mean", "std", "median", "min", "max")


def heldout_seeds(spawn_seeds, n: int) -> list[int]:
    """The n spawn seeds after the largest training seed."""
    first = max(int(s) for s in spawn_seeds) + 1 if len(spawn_seeds) else 1
    return list(range(first, first + int(n)))


def score(episode, genome, seeds, evaluator=None) -> dict:
    """Scores of one genome over these spawn seeds, with their statistics."""
    t0 = time.perf_counter()
    if evaluator is not None:
        result = evaluator.evaluate(episode, [genome], spawn_seeds=list(seeds))
    else:
        result = episode.run([genome], spawn_seeds=list(seeds))
    scores = np.asarray(result.scores[0], dtype=float)
    return {
        "fitness": episode.fitness.label,
        "seeds": [int(s) for s in seeds],
        "scores": [float(s) for s in scores],
        **score_stats(scores),
        "wall_seconds": round(time.perf_counter() - t0, 3),
    }


def score_stats(scores) -> dict:
    """Mean, std, median, min and max of per-spawn scores (held-out reports and swarmlab.tools.evaluate)."""
    scores = np.asarray(scores, dtype=float)
    return {"mean": float(np.mean(scores)), "std": float(np.std(scores)), "median": float(np.median(scores)),
            "min": float(np.min(scores)), "max": float(np.max(scores))}


def brief(report: dict) -> dict:
    """What summary.json keeps of a held-out report: the seeds' range and the statistics."""
    seeds = report["seeds"]
    return {"seeds": len(seeds), "first_seed": seeds[0] if seeds else None, **{k: report[k] for k in STATS}}
