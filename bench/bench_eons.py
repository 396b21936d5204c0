"""What EONS itself costs an epoch, beside the simulation of that epoch's networks.

    python bench/bench_eons.py [--sizes 100 3200 10000] [--repeats 3] [--sample 200]

For each population size P: seconds of one `next_population` (elites, newcomers, tournaments,
crossover, mutation) as it is, and as it was: the sorted-list tournament (tests/oracles.py,
patched in for the measurement) with Python's cycle collector on, in alternating rounds of one
process, the minimum of --repeats each; both must build the same networks. Beside them, the
epoch's simulation on one core: one `experiment=paper_snn` episode per network (spawn 0, the
training setting), timed on --sample networks of the population and scaled to P. All figures
are CPU time of the process (`time.process_time`) so that a shared machine's other work counts
as little as possible; the ratios are between figures of the same run.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))  # the sorted-list tournament (tests/oracles.py)


def population(P: int, seed: int = 0):
    from swarmlab.components.optimizers import eons
    from swarmlab.snn.network import Network

    cfg = eons.EONSConfig(population_size=P)
    rng = eons.new_generator(seed)
    template = Network.template(2, 4)
    nets = [eons.random_network(template, rng, cfg) for _ in range(P)]
    # scores with ties, as an epoch's circliness has them (many networks score 0)
    fit = np.round(np.random.default_rng(seed).random(P), 2) * (np.arange(P) % 3 != 0)
    return cfg, template, nets, eons.scores(nets, fit, cfg.penalty)


def epoch_s(cfg, template, nets, score, sorted_list: bool) -> tuple[float, list]:
    from oracles import tournament_sorted_list

    from swarmlab.components.optimizers import eons

    class SortedList(eons.Tournaments):
        def pick(self, rng):
            return tournament_sorted_list(self.score, rng, self.k, self.factor)

        def __init__(self, score, k, factor):
            super().__init__(score, k, factor)
            self.score = np.asarray(score, dtype=float).tolist()

    compiled = eons.Tournaments
    if sorted_list:
        eons.Tournaments = SortedList
    try:
        rng = eons.new_generator(1)
        build = eons._next_population if sorted_list else eons.next_population  # before: the collector on
        t = time.process_time()
        nxt = build(nets, score, rng, cfg, template, None)
        return time.process_time() - t, nxt
    finally:
        eons.Tournaments = compiled


def simulation_s(P: int, nets, sample: int) -> float:
    from swarmlab.core.assembly import episode_for

    numba.set_num_threads(1)
    ep = episode_for(["experiment=paper_snn"])
    some = nets[:sample]
    ep.run(some[:2], spawn_seeds=[0])  # compile
    t = time.process_time()
    ep.run(some, spawn_seeds=[0])
    return (time.process_time() - t) * P / len(some)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 3200, 10000])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sample", type=int, default=200, help="networks simulated to estimate an epoch's simulation")
    args = ap.parse_args()
    from swarmlab.components.optimizers import eons

    cfg0, template0, nets0, score0 = population(20)
    epoch_s(cfg0, template0, nets0, score0, False)  # compile the tournament kernel
    print(f"EONS next_population, CPU s (min of {args.repeats}, alternating); simulation: one paper_snn episode "
          f"per network, 1 core, scaled from {args.sample} networks")
    print(f"{'P':>7}{'before s':>15}{'now s':>12}{'ratio':>8}{'simulation s':>14}"
          f"{'EONS / sim before':>19}{'EONS / sim now':>16}")
    for P in args.sizes:
        cfg, template, nets, score = population(P)
        old = new = np.inf
        for _ in range(args.repeats):
            t_old, a = epoch_s(cfg, template, nets, score, True)
            t_new, b = epoch_s(cfg, template, nets, score, False)
            old, new = min(old, t_old), min(new, t_new)
        same = [json.dumps(eons.network_state(n)) for n in a] == [json.dumps(eons.network_state(n)) for n in b]
        if not same:
            raise SystemExit(f"P = {P}: the compiled tournaments built other networks than the sorted list")
        sim = simulation_s(P, nets, min(args.sample, P))
        print(f"{P:>7}{old:>15.3f}{new:>12.3f}{old / new:>8.1f}{sim:>14.2f}{100 * old / sim:>18.1f}%"
              f"{100 * new / sim:>15.1f}%")


if __name__ == "__main__":
    main()
