"""SNN-controlled episodes: swarmlab's compiled batch against the same episode through caspyan.

    python bench/bench_snn_episode.py [--episodes 100] [--pre 3]

For the authors' 7-node and 52-node networks: milliseconds per 1000-tick, 10-agent
episode in swarmlab's compiled batch on one core and on all cores, and the same episode
with caspyan (the paper author's pure-Python Caspian) driving every robot while swarmlab's
compiled physics moves them tick by tick. The caspyan episode's circliness is printed
beside swarmlab's: with identical processors they are the same number.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "networks"


def swarmlab_ms(ep, net, n_episodes: int, threads: int) -> tuple[float, float]:
    numba.set_num_threads(threads)
    ep.run([net], spawn_seeds=[0])  # warm-up
    seeds = list(range(n_episodes))
    best = np.inf
    for _ in range(3):
        t = time.perf_counter()
        res = ep.run([net], spawn_seeds=seeds)
        best = min(best, time.perf_counter() - t)
    return 1000 * best / n_episodes, float(res.scores[0, 0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--pre", type=int, default=3)
    ap.add_argument("--no-caspyan", action="store_true")
    args = ap.parse_args()
    from swarmlab.assembly import episode_for
    from swarmlab.oracles import caspyan_episode

    from swarmlab.snn.network import Network

    cores = numba.config.NUMBA_NUM_THREADS
    ep = episode_for(["controller=snn", f"controller.pre={args.pre}"])
    print(f"SNN episodes: N=10, T=1000, pre={args.pre}; {cores} cores; budget 8 ms per episode per core")
    print(f"{'network':<26}{'1 core ms/ep':>14}{f'{cores} cores ms/ep':>16}{'caspyan ms/ep':>16}{'ratio':>9}"
          f"{'circliness swarmlab / caspyan':>32}")
    for name in ("authors_mill_7node.json", "authors_mill_52node.json"):
        net = Network.load(DATA / name)
        one, score = swarmlab_ms(ep, net, args.episodes, 1)
        allc, _ = swarmlab_ms(ep, net, args.episodes, cores)
        if args.no_caspyan:
            cas, cas_score = float("nan"), float("nan")
        else:
            cas, cas_score = caspyan_episode(ep, net, args.pre)
        print(f"{name:<26}{one:>14.2f}{allc:>16.2f}{cas:>16.0f}{cas / one:>9.0f}"
              f"{score:>18.4f} / {cas_score:.4f}")


if __name__ == "__main__":
    main()
