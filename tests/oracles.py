"""Independent implementations used as oracles by the tests and the benchmarks (needs `caspyan`)."""
from __future__ import annotations

import time

import numpy as np


def caspyan_episode(ep, net, pre: int, seed: int = 0) -> tuple[float, float]:
    """One episode: caspyan processors decide, swarmlab's compiled parts move, collide, sense, score."""
    import casPYan

    from swarmlab.components import dynamics, fitness, sensors, world

    pos, heading = ep.world.spawn([seed])
    x, y, th = pos[0, :, 0].copy(), pos[0, :, 1].copy(), heading[0].copy()
    n = ep.world.n_agents
    dyn_p, sens_p, fit_p = ep.dynamics.kernel_params(), ep.sensor.kernel_params(), ep.fitness.kernel_params()
    world_p, radius = ep.world.kernel_params(), ep.world.radius
    hx, hy = np.cos(th), np.sin(th)
    procs = []
    for _ in range(n):
        p = casPYan.Processor()
        p.load_json(net.to_dict())
        procs.append(p)
    reading = np.zeros(n, np.int64)
    v, w = np.zeros(n), np.zeros(n)
    sx, sy = np.empty(n), np.empty(n)
    series = np.zeros((ep.world.ticks, 2))
    v_max, w_max = ep.dynamics.v_max, ep.dynamics.w_max
    t0 = time.process_time()
    for t in range(ep.world.ticks):
        for a, p in enumerate(procs):
            for j in range(10):
                casPYan.apply_spike(p.inputs[int(reading[a])], 1.0, j)
            p.run(pre)
            p.run(10)
            r = [o.fires / 10 for o in p.outputs]
            v[a], w[a] = v_max * (r[1] - r[0]), w_max * (r[3] - r[2])
        dynamics.step(dyn_p, x, y, th, hx, hy, v, w, n)
        world.collide(world_p, x, y, n, sx, sy)
        sensors.sense(sens_p, x, y, hx, hy, radius, n, reading, seed, t)
        fitness.tick(fit_p, x, y, hx, hy, n, series[t])
    elapsed = time.process_time() - t0
    return 1000 * elapsed, float(ep.fitness.reduce(series[None])[0])


def tournament_sorted_list(score, rng, k: int, best_net_factor: float) -> int:
    """EONS's tournament as first written: a fresh pool and a sorted member list per pick."""
    n = len(score)
    k = max(1, min(int(k), n))
    pool = list(range(n))
    u = rng.random(k)
    for i in range(k):
        j = i + min(int(u[i] * (n - i)), n - i - 1)
        pool[i], pool[j] = pool[j], pool[i]
    members = sorted(pool[:k], key=lambda m: (-score[m], m))
    for m in members[:-1]:
        if rng.random() < best_net_factor:
            return m
    return members[-1]
