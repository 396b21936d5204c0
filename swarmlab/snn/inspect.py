"""Cycle-by-cycle trace of one network under the paper's per-tick wrapper, with the paper's
one-hot input spikes or any encoder's (`Encoder.spikes`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .network import Network
from .processor import ENCODER_CHARGE, apply_spike, compile_networks, local_node_ids, new_state, run_cycles_traced

__all__ = ["Trace", "trace"]


@dataclass
class Trace:
    """What every neuron did, cycle by cycle.

    spikes[k, j]  : neuron node_ids[j] fired in cycle k (cycles counted from 0 over all ticks)
    charges[k, j] : its stored charge at the end of cycle k (Caspian leaks lazily, so an idle
                    neuron keeps showing its unleaked charge until its next event)
    counts[t, o]  : fires of output o during the decoded run of tick t (the last run_cycles cycles)
    """

    node_ids: list[int]
    spikes: np.ndarray  # bool [cycles, nodes]
    charges: np.ndarray  # int64 [cycles, nodes]
    counts: np.ndarray  # int64 [ticks, outputs]
    cycles_per_tick: int
    pre: int

    def tick_cycles(self, tick: int) -> slice:
        return slice(tick * self.cycles_per_tick, (tick + 1) * self.cycles_per_tick)

    def column(self, node_id: int) -> int:
        return self.node_ids.index(node_id)


def trace(
    network: Network,
    sensor_sequence: Sequence[int],
    pre: int = 3,
    run_cycles: int = 10,
    n_cycles_encode: int = 10,
    x86_wrap: bool = False,
    encoder=None,
) -> Trace:
    """Run `network` for one agent over `sensor_sequence` (one sensor value per tick).

    Tick: the reading's input spikes, run(pre), run(run_cycles); the tick's counts are those of
    the last run.  State carries over ticks.  Input spikes: `encoder.spikes(reading)` (inputs,
    offsets, charges; any encoder of the contract), or without an encoder the paper's one-hot
    wrapper, charge 255 into input `reading` at relative cycles 0..n_cycles_encode-1.
    """
    net = compile_networks([network])
    state = new_state(net, 0, 1)
    ids = local_node_ids(network)
    n, n_out = len(ids), len(network.outputs)
    sensors = [int(s) for s in sensor_sequence]
    per_tick = pre + run_cycles
    spikes = np.zeros((len(sensors) * per_tick, n), np.bool_)
    charges = np.zeros((len(sensors) * per_tick, n), np.int64)
    counts = np.zeros((len(sensors), n_out), np.int64)
    scratch = np.zeros(max(1, n_out), np.int64)
    encoded: dict[int, list[tuple[int, int, int]]] = {}  # reading -> its spikes (an encoder is a function of it)
    for t, s in enumerate(sensors):
        if s not in encoded:
            if encoder is None:
                encoded[s] = [(s, j, ENCODER_CHARGE) for j in range(n_cycles_encode)]
            else:
                encoded[s] = [(int(i), int(o), int(c)) for i, o, c in zip(*encoder.spikes(s))]
        for i, offset, charge in encoded[s]:
            apply_spike(net, 0, state, 0, i, offset, charge)
        k0 = t * per_tick
        run_cycles_traced(net, 0, state, 0, pre, scratch, spikes[k0 : k0 + pre], charges[k0 : k0 + pre], x86_wrap)
        run_cycles_traced(
            net, 0, state, 0, run_cycles, scratch, spikes[k0 + pre : k0 + per_tick], charges[k0 + pre : k0 + per_tick],
            x86_wrap,
        )
        counts[t] = scratch[:n_out]
    return Trace(ids, spikes, charges, counts, per_tick, pre)
