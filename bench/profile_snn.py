"""Where an SNN episode's controller time goes: the processor replayed on recorded readings.

    python bench/profile_snn.py [--network authors_mill_7node] [--spawns 16] [--rounds 5]

Runs real episodes of the network (`--spawns` of them side by side, as the episode kernel does),
records every agent's reading at every tick, and replays those readings through the controller's
compiled `act` alone (encoder, lockstep processor, decoder) with no physics: the processor does
exactly the work it does inside the episode.  The replay runs on the first 16, 32, ... lanes and
fits time = fixed + per_lane * lanes, which splits the controller's cost into what every visit of
a neuron, fire and synapse pays whatever the lanes (loop set-up, event bit sets, the tick's
encoding and decoding) and what each lane adds (the vector work).  The whole episode
(`Episode.run`) is timed beside it, alternating rounds, the minimum of each; one core, CPU time.
"""
from __future__ import annotations

import argparse
import importlib
import time

import numba
import numpy as np


@numba.njit
def _replay(params, readings, act, init, lanes):
    """act on readings[t, :lanes] for every tick; returns a checksum of the decoded commands."""
    state = init(params, 0, lanes)
    v = np.zeros(lanes)
    w = np.zeros(lanes)
    total = 0.0
    for t in range(readings.shape[0]):
        act(params, state, 0, readings[t, :lanes], v, w, lanes)
        total += 3.0 * v.sum() + w.sum()
    return total


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--network", default="authors_mill_7node")
    ap.add_argument("--spawns", type=int, default=16, help="episodes side by side (SNNController.lanes / agents)")
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    from bench_snn_episode import network_path

    from swarmlab.core.assembly import episode_for
    from swarmlab.snn.network import Network

    numba.set_num_threads(1)
    ep = episode_for(["controller=snn"])
    net = Network.load(network_path(f"{args.network}.json"))
    n = ep.world.n_agents
    seeds = list(range(args.spawns))
    rec = ep.run([net], spawn_seeds=seeds, record=True)
    # act at tick t sees the reading sensed at t - 1 (0 at the start); lane k n + i = agent i of spawn k
    sensed = rec.trajectory[0, :, :, :, 3].astype(np.int64).transpose(1, 0, 2).reshape(ep.world.ticks, -1)
    readings = np.vstack([np.zeros((1, sensed.shape[1]), np.int64), sensed[:-1]])
    snn = importlib.import_module(ep.controller.kernel_module)
    act = snn.make_act(importlib.import_module(ep.encoder.kernel_module).encode,
                       importlib.import_module(ep.decoder.kernel_module).decode)
    params = ep.controller.kernel_params([net])
    all_lanes = sensed.shape[1]
    sizes = sorted({min(all_lanes, k) for k in range(16, all_lanes + 16, 16)})
    for lanes in sizes:
        _replay(params, readings, act, snn.init, lanes)  # compile / warm
    ep.run([net], spawn_seeds=seeds)

    best = dict.fromkeys(sizes, np.inf)
    episode_best = np.inf
    for _ in range(args.rounds):
        for lanes in sizes:
            t = time.process_time()
            _replay(params, readings, act, snn.init, lanes)
            best[lanes] = min(best[lanes], time.process_time() - t)
        t = time.process_time()
        ep.run([net], spawn_seeds=seeds)
        episode_best = min(episode_best, time.process_time() - t)

    per_episode = {lanes: 1000 * s * n / lanes for lanes, s in best.items()}  # ms per n-agent episode
    general = sizes
    slope, fixed = np.polyfit(general, [1000 * best[k] for k in general], 1)  # ms per replay
    print(f"{args.network}: {ep.world.ticks} ticks, {n} agents a spawn, {args.spawns} spawns side by side; "
          f"replay of the controller alone, min of {args.rounds} rounds, 1 core")
    for lanes in sizes:
        print(f"  {lanes:4d} lanes: {1000 * best[lanes]:8.3f} ms per replay, {per_episode[lanes]:.3f} ms per episode")
    share = 1000 * best[all_lanes] / (1000 * episode_best)
    print(f"  fit ({', '.join(map(str, general))} lanes): {fixed:.3f} ms fixed + {slope:.4f} ms "
          f"a lane per replay; at {all_lanes} lanes "
          f"{100 * fixed / (fixed + slope * all_lanes):.0f} % fixed, "
          f"{1000 * fixed * n / all_lanes / ep.world.ticks:.3f} us fixed a tick and episode")
    print(f"  whole episode (Episode.run, {args.spawns} spawns): {1000 * episode_best / args.spawns:.3f} ms per episode; "
          f"the controller is {100 * share:.0f} % of it")


if __name__ == "__main__":
    main()
