"""SNN-controlled episodes: swarmlab's compiled batch against the same episode through caspyan.

    python bench/bench_snn_episode.py [--episodes 100] [--pre 3]

For the authors' 7-node and 52-node networks: milliseconds per 1000-tick, 10-agent
episode in swarmlab's compiled batch on one core and on all cores, and the same episode
with caspyan (the paper author's pure-Python Caspian) driving every robot while swarmlab's
compiled physics moves them tick by tick. The caspyan episode's circliness is printed
beside swarmlab's: with identical processors they are the same number. The batch runs up to 8
episodes of the network side by side (SNNController.lanes); the line below each network also
gives one episode per task, and the symbolic episode measured beside it: the SNN / symbolic
ratio takes the minimum of each over --ratio-rounds rounds that alternate the two on one core
(a machine whose speed drifts then slows both alike; measured one after the other, the ratio
read x2.9-x5.5 within minutes).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
MILLER = [0.8, 0.5, 0.85, 0.4]  # the symbolic miller genome, for the same-core comparison


def network_path(name: str) -> Path:
    """The authors' network: from the repository's data/, else the shared data folder beside it."""
    for base in (ROOT / "swarmlab" / "data" / "networks", ROOT.parent / "shared" / "data" / "networks"):
        if (base / name).is_file():
            return base / name
    raise FileNotFoundError(name)


def symbolic_ms(n_episodes: int, repeats: int = 3, ep=None) -> float:
    from swarmlab.core.assembly import episode_for

    numba.set_num_threads(1)
    ep = episode_for([]) if ep is None else ep
    genomes = np.array([MILLER] * n_episodes)
    ep.run(genomes[:1])
    best = np.inf
    for _ in range(repeats):
        t = time.process_time()
        ep.run(genomes)
        best = min(best, time.process_time() - t)
    return 1000 * best / n_episodes


def swarmlab_ms(ep, net, n_episodes: int, threads: int, repeats: int = 3) -> tuple[float, float]:
    numba.set_num_threads(threads)
    ep.run([net], spawn_seeds=[0])  # warm-up
    seeds = list(range(n_episodes))
    clock = time.process_time if threads == 1 else time.perf_counter  # one core: CPU time, not wall
    best = np.inf
    for _ in range(repeats):
        t = clock()
        res = ep.run([net], spawn_seeds=seeds)
        best = min(best, clock() - t)
    return 1000 * best / n_episodes, float(res.scores[0, 0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--pre", type=int, default=3)
    ap.add_argument("--no-caspyan", action="store_true")
    ap.add_argument("--ratio-rounds", type=int, default=5, help="alternating SNN / symbolic rounds for the ratio")
    args = ap.parse_args()
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))  # the test oracles
    from oracles import caspyan_episode

    from swarmlab.core.assembly import episode_for

    from swarmlab.snn.network import Network

    cores = numba.config.NUMBA_NUM_THREADS
    ep = episode_for(["controller=snn", f"controller.pre={args.pre}"])
    sym_ep = episode_for([])
    print(f"SNN episodes: N=10, T=1000, pre={args.pre}; {cores} cores; 1 core: CPU time, min of 3")
    print(f"{'network':<26}{'1 core ms/ep':>14}{f'{cores} cores ms/ep':>16}{'caspyan ms/ep':>16}{'ratio':>9}"
          f"{'circliness swarmlab / caspyan':>32}")
    for name in ("authors_mill_7node.json", "authors_mill_52node.json"):
        net = Network.load(network_path(name))
        one, score = swarmlab_ms(ep, net, args.episodes, 1)
        allc, _ = swarmlab_ms(ep, net, args.episodes, cores)
        if args.no_caspyan:
            cas, cas_score = float("nan"), float("nan")
        else:
            cas, cas_score = caspyan_episode(ep, net, args.pre)
        print(f"{name:<26}{one:>14.2f}{allc:>16.2f}{cas:>16.0f}{cas / one:>9.0f}"
              f"{score:>18.4f} / {cas_score:.4f}")
        together = ep.episodes_together
        ep.episodes_together = 1  # one episode per task: the 10 agents' processors alone
        alone, alone_score = swarmlab_ms(ep, net, args.episodes, 1)
        ep.episodes_together = together
        assert alone_score == score
        # the ratio: SNN and symbolic alternating on one core, the minimum of each
        sym = symbolic_ms(args.episodes, 1, sym_ep)
        side = one
        for _ in range(args.ratio_rounds):
            side = min(side, swarmlab_ms(ep, net, args.episodes, 1, 1)[0])
            sym = min(sym, symbolic_ms(args.episodes, 1, sym_ep))
        print(f"{'':<26}symbolic episode (miller genome) {sym:.2f} ms on 1 core, alternating with the SNN one "
              f"({side:.2f} ms), {args.ratio_rounds} rounds: SNN / symbolic = x{side / sym:.2f} "
              f"({together} episodes side by side); one episode per task {alone:.2f} ms = x{alone / sym:.2f}")


if __name__ == "__main__":
    main()
