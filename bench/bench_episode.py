"""Episode throughput of swarmlab's compiled simulator (symbolic controller).

    python bench/bench_episode.py [--episodes 400] [--peer /path/to/python-with-swarmsim] [--ratio-rounds 3]

Reports milliseconds per 1000-tick episode for N = 10 on one core (CPU time of the process, the
minimum of repeats, as for the peer) and on all cores (wall time),
how the cost grows with N = 10, 100, 1000 (spawn square scaled to keep the density of
the paper's setting), and the full paper CMA-ES run's wall time. With --peer, the
paper's simulator (RobotSwarmSimulator, bench/peer_swarmsim.py) is timed in the same
run for the ratio, in rounds that alternate it with swarmlab's N = 10 episode (the minimum of
each). Every measurement runs real episodes after a warm-up compile.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[1]

MILLER = [0.8, 0.5, 0.85, 0.4]  # a milling genome (normalised)


def episode(n_agents: int, ticks: int = 1000):
    from swarmlab.core.assembly import episode_for

    side = 1.2 * math.sqrt(n_agents / 10)
    ep = episode_for([f"world.n_agents={n_agents}", f"world.arena_size={side}", f"world.ticks={ticks}"])
    return ep


def ms_per_episode(ep, n_episodes: int, threads: int, repeats: int = 3) -> float:
    numba.set_num_threads(threads)
    rng = np.random.default_rng(0)
    genomes = np.clip(np.array(MILLER) + rng.normal(0, 0.1, size=(n_episodes, 4)), 0, 1)
    ep.run(genomes[:2])  # warm-up (compile / cache load)
    clock = time.process_time if threads == 1 else time.perf_counter  # one core: CPU time, not wall
    best = math.inf
    for _ in range(repeats):
        t = clock()
        ep.run(genomes)
        best = min(best, clock() - t)
    return 1000 * best / n_episodes


def full_cmaes_run() -> dict:
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        r = subprocess.run([sys.executable, "-m", "swarmlab", "epochs=300", "progress=false"], cwd=d,
                           capture_output=True, text=True)
        wall = time.perf_counter() - t
        if r.returncode != 0:
            return {"error": r.stderr.strip().splitlines()[-1]}
        summary = json.loads(next(Path(d).glob("outputs/runs/*/*/summary.json")).read_text())
    return {"process_seconds": wall, **{k: summary[k] for k in ("best_fitness", "epochs", "stop_reason", "wall_seconds")}}


def peer(python: str) -> dict | None:
    script = ROOT / "bench" / "peer_swarmsim.py"
    if not script.is_file():
        return None
    r = subprocess.run([python, str(script), "--json", "--episodes", "3"], capture_output=True, text=True)
    if r.returncode != 0:
        print("peer failed:", r.stderr.strip().splitlines()[-1:], file=sys.stderr)
        return None
    return json.loads(r.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=400)
    ap.add_argument("--peer", default=os.environ.get("SWARMSIM_PYTHON"), help="python with swarmsim installed")
    ap.add_argument("--no-cmaes", action="store_true")
    ap.add_argument("--ratio-rounds", type=int, default=3, help="alternating peer / swarmlab rounds for the ratio")
    args = ap.parse_args()
    cores = numba.config.NUMBA_NUM_THREADS
    print(f"numba {numba.__version__}, {cores} cores")

    ep10 = episode(10)
    one = ms_per_episode(ep10, args.episodes, 1)
    allc = ms_per_episode(ep10, args.episodes, cores)
    print(f"N=10, T=1000: {one:.3f} ms/episode on 1 core; {allc:.3f} ms/episode on {cores} cores "
          f"(x{one / allc:.2f}); budget 2 ms per core")

    print("scaling with N (1 core, T=1000):")
    base = None
    for n, k in ((10, args.episodes), (100, 20), (1000, 2)):
        ms = ms_per_episode(episode(n) if n != 10 else ep10, k, 1, repeats=2 if n < 1000 else 1)
        base = base or ms
        print(f"  N={n:5d}: {ms:10.2f} ms/episode  (x{ms / base:8.1f} vs N=10; {1e6 * ms / (n * 1000):.1f} ns per agent-tick)")

    if args.peer:
        # rounds alternate the peer and swarmlab on one core, the ratio from the minimum of each:
        # a machine whose speed drifts between two measurements minutes apart then slows both alike
        ours, theirs, version = [], [], "?"
        for k in range(args.ratio_rounds):
            p = peer(args.peer)
            if not p:
                break
            version = p.get("swarmsim_version", "?")
            theirs.append(p["ms_per_episode"])
            ours.append(ms_per_episode(ep10, args.episodes, 1))
            print(f"  round {k + 1}: RobotSwarmSimulator {theirs[-1]:.1f} ms/episode, swarmlab {ours[-1]:.3f}")
        if theirs:
            print(f"RobotSwarmSimulator {version}: {min(theirs):.1f} ms/episode, swarmlab {min(ours):.3f} "
                  f"-> swarmlab is x{min(theirs) / min(ours):.0f} faster per core "
                  f"(minimum of {len(theirs)} alternating rounds each)")
    if not args.no_cmaes:
        r = full_cmaes_run()
        print(f"full paper CMA-ES run (P=100, <=300 epochs, {cores} cores): {r}")


if __name__ == "__main__":
    main()
