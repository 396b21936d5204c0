"""Where an episode's time goes: controller, dynamics, collisions, sensing, fitness per tick.

    python bench/profile_episode.py [--agents 10] [--episodes 50] [--snn NETWORK.json]

Runs the default episode loop (the same parts, in the same order, as the compiled kernel)
on one core with the processor's cycle counter read around every part, and reports each
part's share in ns per agent-tick (the counter's own cost, measured on empty intervals,
is subtracted). The miller genome drives the symbolic controller; with --snn the given
TENNlab network drives every robot through the default encoder and decoder.
"""
from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numba
import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from swarmlab.core.borrow import borrow, keep
from swarmlab.components.dynamics import step
from swarmlab.components.fitness import tick
from swarmlab.components.sensors import init as sensor_init, sense
from swarmlab.components.world import collide, init as world_init

MILLER = np.array([[0.8, 0.5, 0.85, 0.4]])
PARTS = ("controller", "dynamics", "collisions", "sensing", "fitness")


@intrinsic
def _cycles(typingctx):
    def codegen(context, builder, signature, args):
        fn = builder.module.declare_intrinsic("llvm.readcyclecounter", fnty=ir.FunctionType(ir.IntType(64), []))
        return builder.call(fn, [])
    return types.uint64(), codegen


def make_profiled(act, init):
    @njit
    def profiled(pos0, heading0, radius, world_p, dynamics_p, sensor_p, controller_p, fitness_p, ticks, acc,
                 memory_words, first_tick):
        n = pos0.shape[0]
        own = (pos0[:, 0].copy(), pos0[:, 1].copy(), heading0.copy(), np.cos(heading0), np.sin(heading0), np.zeros(n),
               np.zeros(n), np.zeros(n, np.int64), np.empty(n), np.empty(n), np.empty(2))
        own_memory = np.full(memory_words * n, -1, np.int64)  # the sensor's, as in the kernel
        own_state = init(controller_p, 0, n)
        own_world = world_init(world_p, n)  # the collisions' neighbour list, kept across ticks
        own_sensor = sensor_init(sensor_p, n)  # the sensor's cell lists, kept across ticks
        # borrowed views, as the kernel passes them (swarmlab.core.borrow)
        x, y, heading, hx, hy, v, w, reading, sx, sy, out, memory, state, world_state, sensor_state = borrow(
            own + (own_memory, own_state, own_world, own_sensor))
        for t in range(ticks):
            c0 = _cycles()
            act(controller_p, state, 0, reading, v, w, n)
            c1 = _cycles()
            step(dynamics_p, x, y, heading, hx, hy, v, w, n)
            c2 = _cycles()
            collide(world_p, x, y, n, sx, sy, world_state)
            c3 = _cycles()
            sense(sensor_p, x, y, hx, hy, radius, n, reading, 0, t, memory, sensor_state)
            c4 = _cycles()
            if t >= first_tick:  # as in the kernel: only the ticks the fitness reads
                tick(fitness_p, x, y, hx, hy, n, out)
            c5 = _cycles()
            c6 = _cycles()
            acc[0] += c1 - c0
            acc[1] += c2 - c1
            acc[2] += c3 - c2
            acc[3] += c4 - c3
            acc[4] += c5 - c4
            acc[5] += c6 - c5  # the counter's own cost
        result = out[0]
        keep((own, own_memory, own_state, own_world, own_sensor))
        return result
    return profiled


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", type=int, default=10)
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--snn", help="a TENNlab network JSON for the SNN controller")
    args = ap.parse_args()
    from swarmlab.core.assembly import episode_for

    numba.set_num_threads(1)
    n = args.agents
    overrides = [f"world.n_agents={n}", f"world.arena_size={1.2 * math.sqrt(n / 10)}"]
    if args.snn:
        from swarmlab.components.controllers import snn
        from swarmlab.components.decoders import decode
        from swarmlab.components.encoders import encode
        from swarmlab.snn.network import Network

        ep = episode_for(overrides + ["controller=snn"])
        genomes = [Network.load(args.snn)]
        act, init = snn.make_act(encode, decode), snn.init
    else:
        from swarmlab.components.controllers import symbolic

        ep = episode_for(overrides)
        genomes = MILLER
        act, init = symbolic.act, symbolic.init
    profiled = make_profiled(act, init)
    ticks = ep.world.ticks
    pos, head = ep.world.spawn(range(args.episodes))
    ps = (float(ep.world.radius), ep.world.kernel_params(), ep.dynamics.kernel_params(), ep.sensor.kernel_params(),
          ep.controller.kernel_params(genomes), ep.fitness.kernel_params(), ticks)
    acc = np.zeros(6, np.uint64)
    ps = ps + (acc, int(getattr(ep.sensor, "memory", 0)), ep.first_tick)
    profiled(pos[0], head[0], *ps)  # compile
    acc[:] = 0
    wall = time.perf_counter()
    for s in range(args.episodes):
        profiled(pos[s], head[s], *ps)
    wall = time.perf_counter() - wall
    total_cycles = float(acc[:5].sum())
    overhead = float(acc[5])
    agent_ticks = args.episodes * ticks * n
    net = acc[:5].astype(float) - overhead  # each interval includes one counter read
    ns_per_cycle = wall / (total_cycles + overhead) * 1e9
    label = Path(args.snn).name if args.snn else "miller genome (symbolic)"
    print(f"N={n}, T={ticks}, {args.episodes} spawns, {label}; 1 core; ns per agent-tick")
    for name, cyc in zip(PARTS, net):
        ns = cyc * ns_per_cycle / agent_ticks
        print(f"  {name:<12}{ns:8.1f}  ({100 * cyc / net.sum():4.1f}%)")
    print(f"  {'sum':<12}{net.sum() * ns_per_cycle / agent_ticks:8.1f}  "
          f"(wall {1e9 * wall / agent_ticks:.1f} incl. counters; {1e3 * wall / args.episodes:.3f} ms per episode)")


if __name__ == "__main__":
    main()
