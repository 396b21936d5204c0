"""Processor speed: microseconds per agent-tick (pre + 10 cycles) for the authors' networks.

swarmlab's compiled processor runs many agents x ticks in one compiled call (after a warm-up call),
both ways: each agent's copy of the network on its own (`run_cycles`, the per-agent processor) and
all agents' copies together (`lockstep_cycles`), and lockstep on the network's live part
(`compile_networks(..., live_only=True)`: what the episode runs); all must count the same
output spikes.  Last column: the live part with `--lanes` (160) agents advanced together, as the
episode kernel runs 16 ten-agent episodes of one network side by side (SNNController.lanes).  caspyan (pure Python) runs fewer ticks, with the same encoder.  Random sensor
sequences, fixed seed.

    .venv/bin/python bench/bench_processor.py [--agents 10] [--ticks 2000] [--pre 3]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numba as nb
import numpy as np

from swarmlab.snn.lockstep import lockstep_cycles, lockstep_spike, new_lockstep
from swarmlab.snn.network import Network
from swarmlab.snn.processor import (
    ENCODER_CHARGE,
    apply_spike,
    compile_networks,
    new_state,
    reset_state,
    run_cycles,
)

DATA = Path(__file__).resolve().parents[1] / "swarmlab" / "data" / "networks"
NETWORKS = ["authors_mill_7node.json", "authors_mill_52node.json"]


# No cache: numba's cache does not notice edits to the processor kernels this one inlines.
@nb.njit(cache=False)
def _episode(net, c, state, sensors, pre, run_len, counts):
    """One swarm episode: every tick, every agent runs its own copy of network c."""
    n_agents, n_ticks = sensors.shape
    scratch = np.zeros(counts.shape[1], np.int64)
    for a in range(n_agents):
        reset_state(state, a)
    total = 0
    for t in range(n_ticks):
        for a in range(n_agents):
            for j in range(10):
                apply_spike(net, c, state, a, sensors[a, t], j, ENCODER_CHARGE)
            run_cycles(net, c, state, a, pre, scratch)
            run_cycles(net, c, state, a, run_len, counts[a])
            total += counts[a, 0] + counts[a, 1] + counts[a, 2] + counts[a, 3]
    return total


@nb.njit(cache=False)
def _episode_lockstep(net, c, sensors, pre, run_len, counts):
    """The same episode, every agent's copy of network c advanced together."""
    n_agents, n_ticks = sensors.shape
    state = new_lockstep(net, c, n_agents)
    counts = np.zeros((counts.shape[1], n_agents), np.int64)  # lockstep counts are [output, agent]
    scratch = np.zeros_like(counts)
    total = 0
    for t in range(n_ticks):
        for a in range(n_agents):
            for j in range(10):
                lockstep_spike(net, c, state, a, sensors[a, t], j, ENCODER_CHARGE)
        lockstep_cycles(net, c, state, pre, scratch)
        lockstep_cycles(net, c, state, run_len, counts)
        for a in range(n_agents):
            total += counts[0, a] + counts[1, a] + counts[2, a] + counts[3, a]
    return total


def bench_swarmlab(net: Network, sensors: np.ndarray, pre: int, repeats: int, lockstep: bool,
                   live_only: bool = False) -> tuple[float, int]:
    arrays = compile_networks([net], live_only=live_only)
    counts = np.zeros((sensors.shape[0], 4), np.int64)
    if lockstep:
        run = lambda s: _episode_lockstep(arrays, 0, s, pre, 10, counts)
    else:
        state = new_state(arrays, 0, sensors.shape[0])
        run = lambda s: _episode(arrays, 0, state, s, pre, 10, counts)
    spikes = run(np.ascontiguousarray(sensors[:, :10]))  # warm-up (compile, same array layout as timed)
    best = np.inf
    for _ in range(repeats):
        t0 = time.process_time()
        spikes = run(sensors)
        best = min(best, time.process_time() - t0)
    return best / sensors.size * 1e6, int(spikes)


def bench_caspyan(net: Network, sensors: np.ndarray, pre: int) -> tuple[float, int]:
    import casPYan

    procs = []
    for _ in range(sensors.shape[0]):
        p = casPYan.Processor()
        p.load_json(net.to_dict())
        procs.append(p)
    total = 0
    t0 = time.process_time()
    for t in range(sensors.shape[1]):
        for a, p in enumerate(procs):
            for j in range(10):
                casPYan.apply_spike(p.inputs[sensors[a, t]], 1.0, j)
            p.run(pre)
            p.run(10)
            total += sum(o.fires for o in p.outputs)
    return (time.process_time() - t0) / sensors.size * 1e6, total


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", type=int, default=10)
    ap.add_argument("--ticks", type=int, default=2000, help="ticks per agent for swarmlab")
    ap.add_argument("--caspyan-ticks", type=int, default=50, help="ticks per agent for caspyan")
    ap.add_argument("--pre", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--lanes", type=int, default=160, help="agents advanced together in the last column")
    args = ap.parse_args()

    rng = np.random.default_rng(12345)
    sensors = rng.integers(0, 2, size=(args.agents, args.ticks)).astype(np.int64)
    wide = rng.integers(0, 2, size=(args.lanes, args.ticks * args.agents // args.lanes)).astype(np.int64)
    print(f"{args.agents} agents, pre={args.pre} (+10 cycles a tick); swarmlab {args.ticks} ticks x best of "
          f"{args.repeats}, caspyan {args.caspyan_ticks} ticks; numba threads unused (one core)")
    print("us per agent-tick; ratio = caspyan / swarmlab")
    print(f"{'network':<50}{'per-agent':>11}{'lockstep':>10}{'live part':>11}{f'{args.lanes} lanes':>10}{'caspyan':>10}"
          f"{'ratio per-agent':>17}{'ratio lockstep':>16}{'ratio live':>12}{f'ratio {args.lanes}':>10}")
    for name in NETWORKS:
        net = Network.load(DATA / name)
        single, spikes_single = bench_swarmlab(net, sensors, args.pre, args.repeats, lockstep=False)
        lock, spikes_lock = bench_swarmlab(net, sensors, args.pre, args.repeats, lockstep=True)
        live, spikes_live = bench_swarmlab(net, sensors, args.pre, args.repeats, lockstep=True, live_only=True)
        if not spikes_single == spikes_lock == spikes_live:
            raise SystemExit(f"{name}: output spikes per-agent {spikes_single}, lockstep {spikes_lock}, live part {spikes_live}")
        lanes, spikes_lanes = bench_swarmlab(net, wide, args.pre, args.repeats, lockstep=True, live_only=True)
        _, spikes_wide = bench_swarmlab(net, wide, args.pre, 1, lockstep=False)
        if spikes_lanes != spikes_wide:
            raise SystemExit(f"{name}: {args.lanes} lanes counted {spikes_lanes} output spikes, per-agent {spikes_wide}")
        theirs, _ = bench_caspyan(net, sensors[:, : args.caspyan_ticks], args.pre)
        nodes, edges = net.live_graph()
        label = f"{name} ({net.num_neurons}n/{net.num_synapses}e, live {len(nodes)}n/{len(edges)}e)"
        print(f"{label:<50}{single:>11.3f}{lock:>10.3f}{live:>11.3f}{lanes:>10.3f}{theirs:>10.1f}{theirs / single:>16.0f}x"
              f"{theirs / lock:>15.0f}x{theirs / live:>11.0f}x{theirs / lanes:>9.0f}x")


if __name__ == "__main__":
    main()
