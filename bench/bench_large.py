"""Large swarms: cost per agent-tick at N = 100,000 against N = 1000, and an N = 1,000,000 episode.

    python bench/bench_large.py [--ticks 1000] [--rounds 2] [--million-ticks 100]

The symbolic miller genome on one core (CPU time), the arena grown with N at the default
density (side 1.2 * sqrt(N / 10) m), as in bench/bench_growth.py. Each N runs with the agents
numbered as spawned now (along a Z-order curve of the plane, `grid.cell_order`) and numbered as
drawn (the previous spawn, `world.spawn_square` alone), alternating, --rounds rounds, the
minimum of each. Then one N = 1,000,000 episode of --million-ticks ticks (0: skip): its time
and the process's peak memory.
"""
from __future__ import annotations

import argparse
import math
import resource
import time

import numba
import numpy as np

MILLER = np.array([[0.8, 0.5, 0.85, 0.4]])


def episode(n: int, ticks: int):
    from swarmlab.core.assembly import episode_for

    return episode_for([f"world.n_agents={n}", f"world.arena_size={1.2 * math.sqrt(n / 10)}",
                        f"world.ticks={ticks}", f"fitness.window={min(450, ticks)}"])


def as_drawn(ep):
    """The episode's world spawning agents in the order drawn (the numbering before cell_order)."""
    from swarmlab.components.world import spawn_square

    cfg = ep.world.cfg

    def spawn(seeds):
        out = [spawn_square(int(s), cfg.n_agents, cfg.arena_size, cfg.agent_radius, cfg.spawn_max_tries) for s in seeds]
        return np.stack([p for p, _ in out]), np.stack([h for _, h in out])
    return spawn


def ns_per_agent_tick(ep, n: int, ticks: int) -> tuple[float, float]:
    t = time.process_time()
    r = ep.run(MILLER, spawn_seeds=[0])
    return 1e9 * (time.process_time() - t) / (n * ticks), float(r.scores[0, 0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=1000)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--million-ticks", type=int, default=100)
    args = ap.parse_args()
    numba.set_num_threads(1)
    best: dict[tuple[int, str], float] = {}
    for n in (1000, 100_000):
        ep = episode(n, args.ticks)
        ordered, drawn = ep.world.spawn, as_drawn(ep)
        ep.run(MILLER, spawn_seeds=[0])  # compile
        for _ in range(args.rounds):
            for name, spawn in (("drawn", drawn), ("ordered", ordered)):
                ep.world.spawn = spawn
                ns, score = ns_per_agent_tick(ep, n, args.ticks)
                best[n, name] = min(best.get((n, name), math.inf), ns)
                print(f"N = {n:>7}, numbered {name:<8}: {ns:7.1f} ns per agent-tick (circliness {score:.6g})", flush=True)
    for name in ("drawn", "ordered"):
        print(f"numbered {name:<8}: N = 100,000 / N = 1000 = {best[100_000, name]:.1f} / {best[1000, name]:.1f} ns "
              f"= x{best[100_000, name] / best[1000, name]:.2f} (min of {args.rounds})")
    if args.million_ticks:
        n = 1_000_000
        ep = episode(n, args.million_ticks)
        t, c = time.perf_counter(), time.process_time()
        r = ep.run(MILLER, spawn_seeds=[0])
        wall, cpu = time.perf_counter() - t, time.process_time() - c
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20  # kB -> GiB (Linux)
        print(f"N = 1,000,000, T = {args.million_ticks}: {wall:.1f} s wall, {cpu:.1f} s CPU (with spawning), "
              f"{1e9 * cpu / (n * args.million_ticks):.0f} ns per agent-tick; peak memory {peak:.2f} GiB; "
              f"circliness {float(r.scores[0, 0]):.6g}")


if __name__ == "__main__":
    main()
