"""Episode cost of this checkout against a baseline checkout, measured side by side.

    python bench/bench_compare.py --baseline /path/to/other/checkout [--rounds 5]

Each round runs the same measurement in a fresh interpreter for the baseline and for this
checkout, alternating, on one numba thread: a 1000-tick, 10-agent symbolic episode batch
and an SNN batch of the authors' 7-node network. Time is the process's CPU time
(`time.thread_time`) of the batch call, so other processes on a busy machine inflate it far
less than wall time; the figure per side is the minimum over rounds.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

PROBE = r'''
import json, sys, time
import numpy as np
import numba
numba.set_num_threads(1)
root = sys.argv[1]
import os
if os.path.exists(root + "/swarmlab/core/assembly.py"):
    from swarmlab.core.assembly import episode_for
else:  # checkouts before swarmlab.core.assembly
    sys.path.insert(0, root + "/tests")
    from helpers import episode_for as _ef
    episode_for = lambda o: _ef(o)[0]
from swarmlab.snn.network import Network

def cpu_ms(ep, genomes, seeds, repeats=3):
    ep.run(genomes[:1], spawn_seeds=seeds[:1])  # warm-up: compile or load the cache
    best = float("inf")
    for _ in range(repeats):
        t = time.thread_time()
        res = ep.run(genomes, spawn_seeds=seeds)
        best = min(best, time.thread_time() - t)
    return 1000 * best / (len(genomes) * len(seeds)), float(res.scores[0, 0])

rng = np.random.default_rng(0)
sym = np.clip(np.array([0.8, 0.5, 0.85, 0.4]) + rng.normal(0, 0.1, size=(200, 4)), 0, 1)
out = {}
out["symbolic_ms"], out["symbolic_score"] = cpu_ms(episode_for([]), sym, [0])
net = Network.load(sys.argv[2])
out["snn_ms"], out["snn_score"] = cpu_ms(episode_for(["controller=snn", "optimizer=eons"]), [net], list(range(40)))
print(json.dumps(out))
'''


def network_file() -> Path:
    for p in (ROOT / "swarmlab" / "data" / "networks" / "authors_mill_7node.json",
              ROOT.parent / "shared" / "data" / "networks" / "authors_mill_7node.json"):
        if p.is_file():
            return p
    raise SystemExit("authors_mill_7node.json not found")


def probe(checkout: Path, net: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(checkout), NUMBA_NUM_THREADS="1")
    env.pop("NUMBA_CACHE_DIR", None)  # each checkout keys its own cache by its sources
    r = subprocess.run([sys.executable, "-c", PROBE, str(checkout), str(net)], capture_output=True, text=True,
                       cwd=checkout, env=env)
    if r.returncode != 0:
        raise SystemExit(f"{checkout}: {r.stderr.strip().splitlines()[-1]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", required=True, type=Path, help="another swarmlab checkout")
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    net = network_file()
    sides = {"baseline": args.baseline.resolve(), "this": ROOT}
    results: dict[str, list[dict]] = {k: [] for k in sides}
    for _ in range(args.rounds):
        for name, checkout in sides.items():
            results[name].append(probe(checkout, net))
    print(f"CPU ms per episode (1 thread, min of {args.rounds} rounds; N=10, T=1000)")
    print(f"{'':<10}{'symbolic':>12}{'SNN 7-node':>12}{'symbolic score':>16}{'SNN score':>12}")
    best = {}
    for name, rs in results.items():
        best[name] = {k: min(r[k] for r in rs) for k in ("symbolic_ms", "snn_ms")}
        print(f"{name:<10}{best[name]['symbolic_ms']:>12.3f}{best[name]['snn_ms']:>12.3f}"
              f"{rs[0]['symbolic_score']:>16.6f}{rs[0]['snn_score']:>12.6f}")
    for k in ("symbolic_ms", "snn_ms"):
        print(f"{k}: this / baseline = {best['this'][k] / best['baseline'][k]:.3f}")


if __name__ == "__main__":
    main()
