"""The preflight's cost model against measured episodes: seconds per agent-tick, and an epoch.

    python bench/bench_cost_model.py [--agents 1000 12000] [--ticks 100] [--epoch-agents 12000]

Part 1, one core (numba threads = 1), CPU time of the process, minimum of 3 after a warm-up:
one symbolic episode at each N, at the paper's density; prints the seconds per agent-tick
beside `swarmlab.run.validate.AGENT_TICK_SECONDS`, the constant the resource check uses.
Part 2: one epoch (popsize 4 x 2 spawns) at --epoch-agents on all cores, wall and CPU time,
against the estimate `validate.estimate` gives for it on those cores (wall time counts
other processes' load on a shared machine; CPU time does not).
"""
from __future__ import annotations

import argparse
import math
import os
import time

import numba
import numpy as np


def overrides(n: int, ticks: int) -> list[str]:
    return [f"world.n_agents={n}", f"world.arena_size={1.2 * math.sqrt(n / 10):.3f}", f"world.ticks={ticks}",
            f"fitness.window={min(ticks, 50)}"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", type=int, nargs="*", default=[1000, 12000])
    ap.add_argument("--ticks", type=int, default=100)
    ap.add_argument("--epoch-agents", type=int, default=12000)
    args = ap.parse_args()

    from swarmlab.core import assembly
    from swarmlab.run import validate

    genome = [np.array([0.8, 0.5, 0.85, 0.4])]
    numba.set_num_threads(1)
    print(f"model: AGENT_TICK_SECONDS = {validate.AGENT_TICK_SECONDS * 1e9:.0f} ns per agent-tick (one core)")
    for n in args.agents:
        ep = assembly.episode_for(overrides(n, args.ticks))
        ep.run(genome, [0])
        best = math.inf
        for _ in range(3):
            t = time.process_time()
            ep.run(genome, [0])
            best = min(best, time.process_time() - t)
        print(f"N = {n}: {best * 1e9 / (n * args.ticks):.0f} ns per agent-tick ({best:.3f} s for {args.ticks} ticks)")

    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    cfg = assembly.compose([*overrides(args.epoch_agents, args.ticks), "optimizer.popsize=4", "world.spawn_seeds=[0,1]"])
    configs = assembly.component_configs(cfg)
    est = validate.estimate(configs)
    ep = assembly.build_episode(configs)
    genomes = [np.random.default_rng(k).uniform(size=4) for k in range(4)]
    ep.run(genomes[:1], [0])
    t, c = time.perf_counter(), time.process_time()
    ep.run(genomes)
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    print(f"epoch, N = {args.epoch_agents}, popsize 4 x 2 spawns x {args.ticks} ticks on {os.cpu_count()} cores: "
          f"measured {wall:.2f} s wall ({cpu:.2f} s CPU), estimated {est['seconds']:.2f} s "
          f"(estimate / wall x{est['seconds'] / wall:.2f}; estimate x cores / CPU x{est['core_seconds'] / cpu:.2f})")


if __name__ == "__main__":
    main()
