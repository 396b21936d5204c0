"""What MLflow costs per epoch: the logger's per-epoch call against a fresh SQLite store.

    python bench/bench_tracking.py [--epochs 200]

Times `MlflowLogger.log_epoch` (one log_batch of the epoch's ~12 metrics) over many
epochs of a real run record, and the one-off start (store creation, params) and finish
(artifacts) costs, against an embedded SQLite store in a temporary directory.
"""
from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--epochs", type=int, default=200)
    args = ap.parse_args()
    from swarmlab.core.assembly import compose as compose_cfg

    from swarmlab.core import assembly, registry

    with tempfile.TemporaryDirectory() as d:
        os.chdir(d)
        cfg = compose_cfg(["logger=mlflow"])
        configs = assembly.component_configs(cfg)
        t0 = time.perf_counter()
        logger = registry.loggers.build(configs["logger"])
        run_dir = Path(d) / "run"
        run_dir.mkdir()
        logger.start(cfg, run_dir, configs)
        t_start = time.perf_counter() - t0
        record = {"epoch": 0, "best": 0.9, "mean": 0.5, "min": 0.1, "max": 0.9, "best_so_far": 0.95,
                  "best_neurons": 12, "best_synapses": 20, "best_score": 0.9, "sim_seconds": 0.4,
                  "opt_seconds": 0.01, "epoch_seconds": 0.41, "wall_seconds": 10.0, "fitness": [0.5] * 100}
        times = []
        for epoch in range(1, args.epochs + 1):
            record["epoch"] = epoch
            t = time.perf_counter()
            logger.log_epoch(epoch, record)
            times.append(time.perf_counter() - t)
        (run_dir / "history.jsonl").write_text("{}\n" * args.epochs)
        t = time.perf_counter()
        logger.finish("FINISHED", run_dir)
        t_finish = time.perf_counter() - t
    ms = [1000 * x for x in times]
    print(f"MLflow (SQLite) per epoch, {args.epochs} epochs: median {statistics.median(ms):.2f} ms, "
          f"mean {statistics.mean(ms):.2f} ms, p95 {sorted(ms)[int(0.95 * len(ms))]:.2f} ms")
    print(f"start (store, experiment, run, params): {1000 * t_start:.0f} ms; finish (artifacts): {1000 * t_finish:.0f} ms")


if __name__ == "__main__":
    main()
