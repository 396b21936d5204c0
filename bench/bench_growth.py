"""How an episode's cost grows: against N (10 .. 10,000), T, population size and network size.

    python bench/bench_growth.py [--max-agents 10000] [--out bench_growth] [--quick]

One core (numba threads = 1), CPU time of the process (time.process_time: other processes
sharing the machine do not count), minimum over repeats, after a warm-up call. The spawn
square grows with N to keep the paper's density (10 agents on 1.2 m x 1.2 m); the symbolic
miller genome drives every robot unless stated. Writes a table (stdout and OUT.md), a
log-log plot (OUT.png) and the fitted exponent of time per episode against N (least squares
on log-log, N >= 100) and the ratio of the cost per agent-tick at N = 1000 to N = 10. That
ratio is also measured on its own, N = 10 and N = 1000 alternating for --ratio-rounds rounds
(the minimum of each side): a shared machine whose speed drifts then slows both alike.
"""
from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numba
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
NETWORKS = ROOT.parent / "shared" / "data" / "networks"
MILLER = [0.8, 0.5, 0.85, 0.4]


def network_path(name: str) -> Path:
    for base in (ROOT / "swarmlab" / "data" / "networks", NETWORKS):
        if (base / name).is_file():
            return base / name
    raise FileNotFoundError(name)


def episode(n: int, ticks: int = 1000, extra=()):
    from swarmlab.core.assembly import episode_for

    window = min(450, ticks)
    return episode_for([f"world.n_agents={n}", f"world.arena_size={1.2 * math.sqrt(n / 10)}",
                        f"world.ticks={ticks}", f"fitness.window={window}", *extra])


def seconds(ep, genomes, repeats: int) -> float:
    ep.run(genomes[:1])  # warm-up: compile / cache load
    best = math.inf
    for _ in range(repeats):
        t = time.process_time()
        ep.run(genomes)
        best = min(best, time.process_time() - t)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-agents", type=int, default=10000)
    ap.add_argument("--out", default="bench_growth")
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    ap.add_argument("--ratio-rounds", type=int, default=5, help="alternating N = 10 / N = 1000 rounds (0: off)")
    args = ap.parse_args()
    numba.set_num_threads(1)
    rep = 1 if args.quick else 3
    miller = np.array([MILLER])
    rows = []

    def add(kind, value, n, ticks, pop, secs, episodes):
        per_ep = secs / episodes
        rows.append((kind, value, n, ticks, pop, 1e3 * per_ep, 1e9 * per_ep / (n * ticks)))
        print(f"{kind:<12}{value:>8}  N={n:<6} T={ticks:<5} P={pop:<4} {1e3 * per_ep:12.2f} ms/episode "
              f"{1e9 * per_ep / (n * ticks):10.1f} ns/agent-tick", flush=True)

    # N
    for n in [10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000]:
        if n > args.max_agents:
            break
        k = max(1, min(200, 20000 // n))
        secs = seconds(episode(n), np.repeat(miller, k, axis=0), rep if n < 5000 else 1)
        add("agents", n, n, 1000, k, secs, k)
    # T
    for ticks in [250, 500, 1000, 2000, 4000]:
        secs = seconds(episode(10, ticks), np.repeat(miller, 100, axis=0), rep)
        add("ticks", ticks, 10, ticks, 100, secs, 100)
    # population (one call evaluates P candidates on one spawn)
    ep = episode(10)
    for pop in [1, 10, 100, 1000]:
        secs = seconds(ep, np.repeat(miller, pop, axis=0), rep)
        add("population", pop, 10, 1000, pop, secs, pop)
    # network size (SNN controller)
    from swarmlab.snn.network import Network

    ep = episode(10, extra=["controller=snn"])
    for name in ["authors_mill_7node.json", "authors_mill_52node.json"]:
        net = Network.load(network_path(name))
        secs = seconds(ep, [net] * 20, rep)
        add("network", f"{net.num_neurons}n", 10, 1000, 20, secs, 20)

    agents = [(r[2], r[5], r[6]) for r in rows if r[0] == "agents"]
    ns = np.array([a[0] for a in agents], float)
    ms = np.array([a[1] for a in agents])
    sel = ns >= 100
    slope = float(np.polyfit(np.log(ns[sel]), np.log(ms[sel]), 1)[0]) if sel.sum() >= 2 else float("nan")
    per = {a[0]: a[2] for a in agents}
    ratio = per.get(1000, float("nan")) / per[10]
    summary = (f"fitted exponent (time per episode ~ N^k, N >= 100): k = {slope:.2f}; "
               f"cost per agent-tick at N = 1000 / N = 10: {ratio:.2f}")
    if args.ratio_rounds > 0 and args.max_agents >= 1000:
        small, large = episode(10), episode(1000)
        g_small, g_large = np.repeat(miller, 200, axis=0), np.repeat(miller, 20, axis=0)
        best = {10: math.inf, 1000: math.inf}
        for _ in range(args.ratio_rounds):
            best[10] = min(best[10], seconds(small, g_small, 1) / (200 * 10 * 1000))
            best[1000] = min(best[1000], seconds(large, g_large, 1) / (20 * 1000 * 1000))
        summary += (f"\nalternating, {args.ratio_rounds} rounds: {1e9 * best[10]:.1f} / {1e9 * best[1000]:.1f} ns per "
                    f"agent-tick at N = 10 / 1000: x{best[1000] / best[10]:.2f}")
    print(summary)

    out = Path(args.out)
    lines = ["| varied | value | N | T | P | ms / episode | ns / agent-tick |", "|---|---|---|---|---|---|---|"]
    lines += [f"| {r[0]} | {r[1]} | {r[2]} | {r[3]} | {r[4]} | {r[5]:.2f} | {r[6]:.1f} |" for r in rows]
    out.with_suffix(".md").write_text("\n".join(lines) + "\n\n" + summary + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 4))
    ax.loglog(ns, ms, "o-", label="swarmlab, 1 core")
    ax.loglog(ns, ms[0] * ns / ns[0], ":", color="grey", label="linear in N")
    ax.set_xlabel("agents N")
    ax.set_ylabel("ms per 1000-tick episode")
    ax.set_title(f"k = {slope:.2f} (N >= 100)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out.with_suffix(".png"), dpi=120)
    print(f"wrote {out.with_suffix('.md')} and {out.with_suffix('.png')}")


if __name__ == "__main__":
    main()
