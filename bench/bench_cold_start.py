"""Cold start: the CPU time of a whole first run on empty kernel caches, against the same run warm.

    python bench/bench_cold_start.py [--rounds 2] [--base DIR] [--no-warm] [--config NAME ...]

Each measurement is the real command (`python -m swarmlab epochs=1`, then the same with
`experiment=paper_snn`) in a fresh directory with a fresh SWARMLAB_CACHE_DIR (so no generated
kernel module and no numba machine code: swarmlab points numba's cache into it) and no
NUMBA_CACHE_DIR of the caller's. The figure is the process's user + sys CPU seconds (its own
rusage from wait4), which the machine's load inflates less than wall time. Warm: the same command
again on the cache the cold run filled. `--base DIR` times a second checkout (e.g. one made with
`git archive main | tar -x -C DIR`) with the same interpreter, alternating with this one in
every round (the order flips each round), so both see the same load. The script also checks
that a cold run printed the compile notice and that both versions found the same best score.
Targets (issue 32): at most 10 s for the default pipeline and 20 s for paper_snn, cold.
"""
from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = {"default": ["epochs=1"], "paper_snn": ["experiment=paper_snn", "epochs=1"]}
NOTICE = "compiling the episode kernel"


def run_once(root: Path, cache: Path, overrides: list[str]) -> dict:
    """CPU seconds (user + sys), wall seconds, the notice and the best score of one command."""
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "MLFLOW_TRACKING_URI")}
    env["SWARMLAB_CACHE_DIR"] = str(cache)
    env["PYTHONPATH"] = str(root)  # ahead of an editable install: this checkout's package
    with tempfile.TemporaryDirectory(prefix="swarmlab-cold-") as d:
        out, err = Path(d) / "stdout", Path(d) / "stderr"
        with open(out, "w") as fo, open(err, "w") as fe:
            t0 = time.perf_counter()
            p = subprocess.Popen([sys.executable, "-m", "swarmlab", *overrides], cwd=d, env=env, stdout=fo, stderr=fe)
            _, status, usage = os.wait4(p.pid, 0)
            wall = time.perf_counter() - t0
        p.returncode = os.waitstatus_to_exitcode(status)
        text = out.read_text() + err.read_text()
        if p.returncode != 0:
            sys.exit(f"{root}: {' '.join(overrides)} failed ({p.returncode}):\n{text[-2000:]}")
    best = re.search(r"best \S+: train ([0-9.]+)", text)
    return {"cpu": usage.ru_utime + usage.ru_stime, "wall": wall, "notice": NOTICE in text,
            "train": best.group(1) if best else "?"}


def check_package(root: Path) -> None:
    out = subprocess.run([sys.executable, "-c", "import swarmlab; print(swarmlab.__file__)"],
                         env={**os.environ, "PYTHONPATH": str(root)}, cwd=tempfile.gettempdir(),
                         capture_output=True, text=True, check=False).stdout
    if not Path(out.strip()).resolve().is_relative_to(root.resolve()):
        sys.exit(f"{root}: `import swarmlab` gives {out.strip()}, not this checkout's package")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--base", type=Path, help="a second checkout to time alternately with this one")
    ap.add_argument("--no-warm", action="store_true", help="cold runs only")
    ap.add_argument("--config", nargs="*", choices=sorted(CONFIGS), default=list(CONFIGS))
    args = ap.parse_args()
    roots = {"this": ROOT}
    if args.base:
        roots = {"base": args.base.resolve(), **roots}
    for root in roots.values():
        check_package(root)
    results: dict[tuple[str, str, str], list[dict]] = {}
    with tempfile.TemporaryDirectory(prefix="swarmlab-cold-cache-") as caches:
        for r in range(args.rounds):
            order = list(roots.items()) if r % 2 == 0 else list(roots.items())[::-1]
            for config in args.config:
                for name, root in order:
                    cache = Path(caches) / f"{name}-{config}-{r}"
                    cold = run_once(root, cache, CONFIGS[config])
                    results.setdefault((config, name, "cold"), []).append(cold)
                    line = f"round {r + 1} {config:9s} {name:4s} cold {cold['cpu']:6.2f} s CPU ({cold['wall']:6.2f} s wall)"
                    if not args.no_warm:
                        warm = run_once(root, cache, CONFIGS[config])
                        results.setdefault((config, name, "warm"), []).append(warm)
                        line += f", warm {warm['cpu']:6.2f} s CPU ({warm['wall']:6.2f} s wall)"
                    print(line + f"; notice {'yes' if cold['notice'] else 'NO'}; train {cold['train']}", flush=True)
    load = os.getloadavg()
    print(f"\nload average at the end: {load[0]:.1f} {load[1]:.1f} {load[2]:.1f} on {os.cpu_count()} cores")
    for config in args.config:
        for name in roots:
            cold = [x["cpu"] for x in results[(config, name, "cold")]]
            line = f"{config:9s} {name:4s} cold CPU min {min(cold):6.2f} s, median {statistics.median(cold):6.2f} s"
            if not args.no_warm:
                warm = [x["cpu"] for x in results[(config, name, "warm")]]
                line += f"; warm min {min(warm):6.2f} s (compile and cache writes: {min(cold) - min(warm):6.2f} s)"
            print(line)
        if args.base:
            ratios = [t["cpu"] / b["cpu"] for t, b in zip(results[(config, "this", "cold")],
                                                          results[(config, "base", "cold")])]
            scores = {x["train"] for name in roots for x in results[(config, name, "cold")]}
            print(f"{config:9s} this / base, cold CPU: {', '.join(f'x{q:.2f}' for q in ratios)}"
                  f"; best train scores {'the same' if len(scores) == 1 else 'DIFFER: ' + ', '.join(sorted(scores))}")


if __name__ == "__main__":
    main()
