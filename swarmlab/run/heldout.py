"""Test scoring: a controller over the test spawns (`spawns.test`, default 1..100).

At the end of a run the `test` reporter (`swarmlab.components.reporters`) scores the run's
best on the test spawns: the scores go to `test.json` in the run directory, into
`summary.json` (`best.test`), and to MLflow as the metrics `test/mean`, `test/std`,
`test/median`, `test/min`, `test/max` with the file as an artifact. `swarmlab.tools.evaluate`
and `swarmlab.tools.report` score on the same set, so every test score of a run, a report
and an evaluation is over the same spawns whatever the training spawns were.
"""
from __future__ import annotations

import time

import numpy as np

STATS = ("mean", "std", "median", "min", "max")


TEST_FILE = "test.json"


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
