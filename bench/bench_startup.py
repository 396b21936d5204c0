"""Start-up in proportion: the whole process's wall time against the run's own wall time.

    python bench/bench_startup.py [--repeats 5] [--cache warm|cold|both] [--base DIR] [-- OVERRIDE ...]

Runs the real command (`python -m swarmlab`, the defaults unless overrides follow `--`)
in a fresh temporary directory per repeat, so each run creates its own outputs/ and
SQLite store. The process wall is the time from launching the command to its exit (what
`/usr/bin/time` reports); the run wall is `wall_seconds` of the run's summary.json.
The compute column does not depend on where a version starts its clock: the epochs'
ask / evaluate / tell seconds (history.jsonl `epoch_seconds`) plus held-out scoring
(test.json `wall_seconds`); what the run wall holds beyond it is waiting (the
tracking store) and the checkpoints.
Cold: a fresh SWARMLAB_CACHE_DIR per repeat (no kernel module, no numba machine code);
warm: one cache directory primed by an unmeasured run. `--base DIR` times a second
checkout (e.g. `git worktree add /tmp/base main`) with the same interpreter, interleaved
repeat by repeat with this one, so both see the same machine load.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_once(root: Path, cache: Path, overrides: list[str]) -> tuple[float, float, float]:
    """(process wall, run wall, compute) of one command in a fresh directory."""
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "MLFLOW_TRACKING_URI")}
    env["SWARMLAB_CACHE_DIR"] = str(cache)
    env["PYTHONPATH"] = str(root)  # ahead of an editable install: this checkout's package
    with tempfile.TemporaryDirectory(prefix="swarmlab-startup-") as d:
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, "-m", "swarmlab", *overrides], cwd=d, env=env,
                           capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if r.returncode != 0:
            sys.exit(f"{root}: the command failed ({r.returncode}):\n{r.stderr[-2000:]}")
        (summary,) = Path(d).glob("outputs/runs/*/*/summary.json")
        lines = (summary.parent / "history.jsonl").read_text().splitlines()
        compute = sum(json.loads(ln)["epoch_seconds"] for ln in lines if ln.strip())
        test = summary.parent / "test.json"
        if test.is_file():
            compute += float(json.loads(test.read_text())["wall_seconds"])
        return wall, float(json.loads(summary.read_text())["wall_seconds"]), compute


def check_package(root: Path) -> None:
    out = subprocess.run([sys.executable, "-c", "import swarmlab; print(swarmlab.__file__)"],
                         env={**os.environ, "PYTHONPATH": str(root)}, cwd=tempfile.gettempdir(),
                         capture_output=True, text=True).stdout
    if not Path(out.strip()).resolve().is_relative_to(root.resolve()):
        sys.exit(f"{root}: `import swarmlab` gives {out.strip()}, not this checkout's package")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cache", choices=("warm", "cold", "both"), default="both")
    ap.add_argument("--base", type=Path, help="a second checkout to time side by side")
    ap.add_argument("overrides", nargs="*", help="overrides of the command (after --)")
    args = ap.parse_args()
    roots = {"this": ROOT}
    if args.base:
        roots = {"base": args.base.resolve(), **roots}
    for root in roots.values():
        check_package(root)
    caches = ("cold", "warm") if args.cache == "both" else (args.cache,)
    results: dict[tuple[str, str], list[tuple[float, float, float]]] = {}
    with tempfile.TemporaryDirectory(prefix="swarmlab-startup-cache-") as cache_dir:
        warm = {name: Path(cache_dir) / f"warm-{name}" for name in roots}
        if "warm" in caches:
            for name, root in roots.items():
                run_once(root, warm[name], args.overrides)  # primes the cache, not timed
        for i in range(args.repeats):
            for cache in caches:
                for name, root in roots.items():
                    where = warm[name] if cache == "warm" else Path(cache_dir) / f"cold-{name}-{i}"
                    wall, run, compute = run_once(root, where, args.overrides)
                    results.setdefault((name, cache), []).append((wall, run, compute))
                    print(f"  {name:5s} {cache:5s} #{i + 1}: process {wall:6.2f} s  run {run:6.2f} s  "
                          f"compute {compute:6.2f} s  x{wall / run:.2f}", file=sys.stderr, flush=True)
    cmd = " ".join(["python -m swarmlab", *args.overrides])
    print(f"\n{cmd}: median of {args.repeats}, load {os.getloadavg()[0]:.1f}")
    print(f"{'checkout':9s} {'cache':5s} {'process s':>9s} {'run s':>7s} {'compute s':>9s} "
          f"{'process/run':>11s} {'range':>10s} {'process/compute':>15s}")
    for (name, cache), rows in results.items():
        ratios = [w / r for w, r, _ in rows]
        print(f"{name:9s} {cache:5s} {statistics.median(w for w, _, _ in rows):9.2f} "
              f"{statistics.median(r for _, r, _ in rows):7.2f} {statistics.median(c for _, _, c in rows):9.2f} "
              f"{statistics.median(ratios):11.2f} {min(ratios):5.2f}-{max(ratios):.2f} "
              f"{statistics.median(w / c for w, _, c in rows):15.2f}")


if __name__ == "__main__":
    main()
