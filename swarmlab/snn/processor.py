"""Exact Caspian processor kernels (numba), for a batch of networks and many agents.

Semantics follow the Caspian C++ simulator cycle by cycle (see ``docs/snn.md``):
fire phase, then input phase, then synapse phase; lazy lump leak through a 16-entry lookup table;
int16 clamp when a charge is refreshed; a neuron fires at most once a cycle.

Compiled batch: ``compile_networks(networks) -> NetArrays`` (a ``typing.NamedTuple`` of arrays, so it
passes straight into njit code).  ``C`` networks, padded to ``M`` neurons, ``E`` synapses, ``I``
inputs and ``O`` outputs.  Neurons get dense local indices ``0..n-1`` per network, in ascending
TENNlab id order (``local_node_ids`` gives the mapping back).

====  ==============  ================  ====================================================
idx   field           dtype / shape     meaning
====  ==============  ================  ====================================================
0     n_nodes         int64[C]          neurons in network c
1     threshold       int64[C, M]       fire when charge > threshold
2     leak            int64[C, M]       -1 no leak, 0..4: tau = 2**leak (-1 if Leak_Enable off)
3     axon_delay      int64[C, M]
4     edge_ptr        int64[C, M+1]     CSR by source: synapses of m are edge_ptr[m]:edge_ptr[m+1]
5     edge_dst        int64[C, E]       local index of the target neuron
6     edge_weight     int64[C, E]
7     edge_delay      int64[C, E]       synapse delay
8     inputs          int64[C, I]       local index of input neuron i (-1 padding)
9     outputs         int64[C, O]       local index of output neuron o (-1 padding)
10    n_inputs        int64[C]
11    n_outputs       int64[C]
12    out_index       int64[C, M]       output position of neuron m, -1 if not an output
13    max_delay       int64[C]          max over synapses of synapse delay + source axon delay
====  ==============  ================  ====================================================

Agent state: ``new_state(net, c, n_agents) -> State`` (a NamedTuple of arrays; here M is network c's own
neuron count, so a small network in a batch does not pay for a large one), one copy of network
c per agent (a swarm of robots sharing one controller, each with its own charges).

====  ==============  ================  ====================================================
idx   field           dtype / shape     meaning
====  ==============  ================  ====================================================
0     charge          int64[A, M]       stored (not yet leaked) charge
1     last_event      int64[A, M]       cycle of the last incoming event, -1 = never
2     ring_weight     int64[A, R, M]    summed weight of the events due at cycle t (slot t & (R-1))
                                        for neuron m
3     ring_bits       uint64[A, R, W]   bit m of word m >> 6: neuron m has an event in that slot
                                        (W = ceil(M / 64) words)
4     queued          uint64[A, W]      neurons over threshold after the latest cycle's events:
                                        Caspian's queued neurons, which fire in the next cycle
5     now             int64[A]          the next cycle to simulate
====  ==============  ================  ====================================================

``R`` (``ring_size``) is the smallest power of two (>= 16) above ``max(max_delay[c],
MAX_INPUT_OFFSET)``: every pending event and input then lies within one turn of the ring.  Per
cycle the work is proportional to the fires and events of that cycle (set bits of a slot's words,
no scan over all neurons).

njit entry points (plain functions, no allocation in the last two; safe inside ``prange``):
``new_state(net, c, n_agents)``, ``apply_spike(net, c, state, a, input_index, offset, charge)``,
``run_cycles(net, c, state, a, n_cycles, counts, x86_wrap=False)``.
"""

from __future__ import annotations

from typing import NamedTuple, Sequence

import numba as nb
import numpy as np
from numba.cpython.unsafe.numbers import trailing_zeros

from .network import Network

__all__ = [
    "LEAK_LUT",
    "MAX_INPUT_OFFSET",
    "ENCODER_CHARGE",
    "NetArrays",
    "State",
    "Processor",
    "compile_networks",
    "local_node_ids",
    "new_state",
    "reset_state",
    "apply_spike",
    "run_cycles",
    "run_cycles_traced",
    "run_ticks",
]

# round(512 * 2**(k/16)); Caspian's fractional leak factor for a gap that is not a multiple of tau.
LEAK_LUT = np.array(
    [512, 535, 558, 583, 609, 636, 664, 693, 724, 756, 790, 825, 861, 899, 939, 981], dtype=np.int64
)
MAX_INPUT_OFFSET = 255  # latest cycle (relative to now) apply_spike may target
ENCODER_CHARGE = 255  # int(1.0 * 255): the charge of a normalised input spike of value 1
INT16_MIN = -32768
INT16_MAX = 32767


class NetArrays(NamedTuple):
    n_nodes: np.ndarray
    threshold: np.ndarray
    leak: np.ndarray
    axon_delay: np.ndarray
    edge_ptr: np.ndarray
    edge_dst: np.ndarray
    edge_weight: np.ndarray
    edge_delay: np.ndarray
    inputs: np.ndarray
    outputs: np.ndarray
    n_inputs: np.ndarray
    n_outputs: np.ndarray
    out_index: np.ndarray
    max_delay: np.ndarray


class State(NamedTuple):
    charge: np.ndarray
    last_event: np.ndarray
    ring_weight: np.ndarray
    ring_bits: np.ndarray
    queued: np.ndarray
    now: np.ndarray


def local_node_ids(network: Network) -> list[int]:
    """TENNlab ids in local-index order (ascending id)."""
    return sorted(network.nodes)


def compile_networks(networks: Sequence[Network], live_only: bool = False) -> NetArrays:
    """Pack a batch of networks into padded arrays (see the module docstring).

    live_only: only each network's `live_graph()` (the outputs spike the same; the other
    neurons' own state is not simulated)."""
    C = len(networks)
    if C == 0:
        raise ValueError("compile_networks needs at least one network")
    graphs = [n.live_graph() if live_only else (n.nodes, list(n.edges)) for n in networks]
    M = max(1, max(len(nodes) for nodes, _ in graphs))
    E = max(1, max(len(edges) for _, edges in graphs))
    I = max(1, max(len(n.inputs) for n in networks))
    O = max(1, max(len(n.outputs) for n in networks))

    n_nodes = np.zeros(C, np.int64)
    threshold = np.zeros((C, M), np.int64)
    leak = np.full((C, M), -1, np.int64)
    axon_delay = np.zeros((C, M), np.int64)
    edge_ptr = np.zeros((C, M + 1), np.int64)
    edge_dst = np.zeros((C, E), np.int64)
    edge_weight = np.zeros((C, E), np.int64)
    edge_delay = np.zeros((C, E), np.int64)
    inputs = np.full((C, I), -1, np.int64)
    outputs = np.full((C, O), -1, np.int64)
    n_inputs = np.zeros(C, np.int64)
    n_outputs = np.zeros(C, np.int64)
    out_index = np.full((C, M), -1, np.int64)
    max_delay = np.zeros(C, np.int64)

    for c, (net, (nodes, edge_keys)) in enumerate(zip(networks, graphs)):
        ids = sorted(nodes)  # local_node_ids: ascending id
        loc = {nid: k for k, nid in enumerate(ids)}
        n = len(ids)
        n_nodes[c] = n
        leak_on = net.params.leak_enable
        for nid, k in loc.items():
            thr, lk, ad = net.nodes[nid]
            threshold[c, k] = thr
            leak[c, k] = lk if leak_on else -1
            axon_delay[c, k] = ad
        edges = sorted((loc[a], loc[b], *net.edges[(a, b)]) for a, b in edge_keys)
        counts = np.zeros(M, np.int64)
        md = 0
        for e, (sa, sb, w, d) in enumerate(edges):
            counts[sa] += 1
            edge_dst[c, e] = sb
            edge_weight[c, e] = w
            edge_delay[c, e] = d
            md = max(md, d + int(axon_delay[c, sa]))
        edge_ptr[c, 1:] = np.cumsum(counts)
        max_delay[c] = md
        for i, nid in enumerate(net.inputs):
            inputs[c, i] = loc[nid]
        for o, nid in enumerate(net.outputs):
            outputs[c, o] = loc[nid]
            out_index[c, loc[nid]] = o
        n_inputs[c] = len(net.inputs)
        n_outputs[c] = len(net.outputs)

    return NetArrays(
        n_nodes, threshold, leak, axon_delay, edge_ptr, edge_dst, edge_weight, edge_delay,
        inputs, outputs, n_inputs, n_outputs, out_index, max_delay,
    )


@nb.njit(cache=True)
def ring_size(max_delay):
    """Smallest power of two > max(max_delay, MAX_INPUT_OFFSET).

    During cycle t every pending event or input is due in [t, t + max(max_delay, MAX_INPUT_OFFSET)]
    (events are sent at most max_delay ahead, inputs at most MAX_INPUT_OFFSET ahead of an earlier
    now), so with R above that span no two pending cycles share a slot.
    """
    need = max(max_delay, MAX_INPUT_OFFSET) + 1
    r = 16
    while r < need:
        r *= 2
    return r


@nb.njit(cache=True)
def state_sizes(net, c):
    """(neurons M, bit-set words W, ring slots R) of network c's own state, not the batch's largest."""
    M = max(1, net.n_nodes[c])
    return M, (M + 63) >> 6, ring_size(net.max_delay[c])


@nb.njit(cache=True)
def new_state(net, c, n_agents):
    """Fresh state (all charges 0, nothing pending, now = 0) for n_agents copies of network c.

    Sized for network c itself (its own neurons, its own delays), not for the batch's largest."""
    M, W, R = state_sizes(net, c)
    return State(
        np.zeros((n_agents, M), np.int64),
        np.full((n_agents, M), -1, np.int64),
        np.zeros((n_agents, R, M), np.int64),
        np.zeros((n_agents, R, W), np.uint64),
        np.zeros((n_agents, W), np.uint64),
        np.zeros(n_agents, np.int64),
    )


@nb.njit(cache=True)
def reset_state(state, a):
    """Clear agent a back to a fresh state without reallocating."""
    state.charge[a, :] = 0
    state.last_event[a, :] = -1
    state.ring_weight[a, :, :] = 0
    state.ring_bits[a, :, :] = 0
    state.queued[a, :] = 0
    state.now[a] = 0


@nb.njit(cache=True)
def _schedule(state, a, slot, m, w):
    # Events for the same (cycle, neuron) are summed.  This is exact: Caspian refreshes (leaks,
    # clamps) a neuron once, at its first event of the cycle, then adds each weight; the fire
    # check happens only in the next cycle's fire phase, on the final charge.  A neuron queued on
    # the way (over, then back under) does not fire, and a final charge over threshold implies it
    # was queued, so only the sum matters.  The slot's bit marks "has an event" even for a sum of
    # 0 (weight-0 events still refresh, i.e. leak, the neuron).  Setting a bit is branch free,
    # unlike appending to a list of targets.
    state.ring_bits[a, slot, m >> np.uint64(6)] |= np.uint64(1) << (m & np.uint64(63))
    state.ring_weight[a, slot, m] += w


@nb.njit(cache=True)
def _leak(charge, gap, leak, x86_wrap):
    """Caspian's lump leak of `charge` over `gap` cycles with tau = 2**leak (leak >= 0)."""
    m = -charge if charge < 0 else charge
    tau = 1 << leak
    s = gap >> leak
    r = gap & (tau - 1)
    if r != 0:
        m = (m * LEAK_LUT[(tau - r) * (16 >> leak)]) >> 10
    if x86_wrap:
        # Caspian C++ shifts a 32-bit int; x86-64 takes the count mod 32.
        m = m >> (s & 31)
    elif s >= 32:
        # Intended behaviour (and caspyan's): fully leaked.  Also keeps the shift count < 64.
        m = 0
    else:
        m = m >> s
    return -m if charge < 0 else m


@nb.njit(cache=True)
def apply_spike(net, c, state, a, input_index, offset, charge):
    """Schedule `charge` into input neuron `input_index` of agent a at cycle now + offset."""
    if input_index < 0 or input_index >= net.n_inputs[c]:
        raise IndexError("apply_spike: input index out of range")
    if offset < 0 or offset > MAX_INPUT_OFFSET:
        raise ValueError("apply_spike: offset outside [0, MAX_INPUT_OFFSET]")
    mask = state.ring_bits.shape[1] - 1
    _schedule(state, a, np.uint64((state.now[a] + offset) & mask), np.uint64(net.inputs[c, input_index]), charge)


@nb.njit(cache=True)
def run_cycles(net, c, state, a, n_cycles, counts, x86_wrap=False):
    """Simulate cycles [now, now + n_cycles) of agent a; counts[o] = fires of output o in this run.

    Each cycle: the neurons queued in the previous cycle fire, then the events due now are
    processed.  The cycle is written out here rather than called: a call that takes the
    network and state tuples costs a reference count per array, per cycle.  Full arrays are
    indexed directly (per-agent views would cost the same), and indices are unsigned, which
    spares numba's negative-index wraparound.
    """
    for o in range(counts.shape[0]):
        counts[o] = 0
    mask = np.uint64(state.ring_bits.shape[1] - 1)
    n_words = state.queued.shape[1]
    t = state.now[a]
    for _ in range(n_cycles):
        # 1. Fire phase.  Every queued neuron is still over threshold: it was queued on its final
        # charge of cycle t-1 (each neuron is processed once a cycle) and nothing changed it since.
        # The order in which neurons fire or events are processed within a cycle does not matter:
        # each neuron's update depends only on its own charge and its own summed events.
        for wd in range(n_words):
            bits = state.queued[a, wd]
            while bits != 0:
                m = np.uint64(wd * 64) + np.uint64(trailing_zeros(bits))
                bits &= bits - np.uint64(1)
                state.charge[a, m] = 0
                o = net.out_index[c, m]
                if o >= 0:
                    counts[np.uint64(o)] += 1
                base = np.uint64(t + net.axon_delay[c, m])
                for e in range(net.edge_ptr[c, m], net.edge_ptr[c, m + np.uint64(1)]):
                    _schedule(state, a, (base + np.uint64(net.edge_delay[c, e])) & mask, np.uint64(net.edge_dst[c, e]),
                              net.edge_weight[c, e])
        # 2. + 3. Input and synapse phases: one slot holds both, including delay-0 events just sent.
        slot = np.uint64(t) & mask
        for wd in range(n_words):
            bits = state.ring_bits[a, slot, wd]
            state.ring_bits[a, slot, wd] = 0
            queued = np.uint64(0)
            while bits != 0:
                j = np.uint64(trailing_zeros(bits))
                bits &= bits - np.uint64(1)
                m = np.uint64(wd * 64) + j
                w = state.ring_weight[a, slot, m]
                state.ring_weight[a, slot, m] = 0
                q = state.charge[a, m]
                lk = net.leak[c, m]
                # A charge of 0 leaks to 0; a neuron that never had an event has charge 0.
                if lk >= 0 and q != 0:
                    q = _leak(q, t - state.last_event[a, m], lk, x86_wrap)
                state.last_event[a, m] = t
                # The clamp applies on refresh only; the sum added below may leave int16 until the next one.
                if q > INT16_MAX:
                    q = INT16_MAX
                elif q < INT16_MIN:
                    q = INT16_MIN
                q += w
                state.charge[a, m] = q
                queued |= np.uint64(q > net.threshold[c, m]) << j
            state.queued[a, wd] = queued
        t += 1
    state.now[a] = t


@nb.njit(cache=True)
def run_cycles_traced(net, c, state, a, n_cycles, counts, spikes, charges, x86_wrap=False):
    """run_cycles, also recording per cycle which neurons fired (spikes[k, m]) and the stored charges.

    The neurons queued before a cycle are exactly those that fire in it.
    """
    n = net.n_nodes[c]
    for o in range(counts.shape[0]):
        counts[o] = 0
    one = np.zeros_like(counts)
    for k in range(n_cycles):
        for j in range(n):
            spikes[k, j] = (state.queued[a, j >> 6] >> np.uint64(j & 63)) & np.uint64(1) != 0
        run_cycles(net, c, state, a, 1, one, x86_wrap)
        for o in range(counts.shape[0]):
            counts[o] += one[o]
        for j in range(n):
            charges[k, j] = state.charge[a, j]


@nb.njit(cache=True)
def run_ticks(net, c, state, a, sensors, pre, run_len, n_encode, counts_out, x86_wrap=False):
    """The paper's per-tick wrapper for agent a over a sensor sequence.

    Tick k: charge 255 into input sensors[k] at relative cycles 0..n_encode-1, run(pre),
    run(run_len); counts_out[k] = the output counts of the last run.
    """
    scratch = np.zeros(counts_out.shape[1], np.int64)
    for k in range(sensors.shape[0]):
        for j in range(n_encode):
            apply_spike(net, c, state, a, sensors[k], j, ENCODER_CHARGE)
        run_cycles(net, c, state, a, pre, scratch, x86_wrap)
        run_cycles(net, c, state, a, run_len, counts_out[k], x86_wrap)


class Processor:
    """One network, one agent, with Caspian's Python-side API (for tests and inspection)."""

    def __init__(self, network: Network, pre: int = 3, x86_wrap: bool = False, run_len: int = 10, n_encode: int = 10):
        self.network = network
        self.pre = pre
        self.run_len = run_len
        self.n_encode = n_encode
        self.x86_wrap = bool(x86_wrap)
        self.node_ids = local_node_ids(network)
        self._net = compile_networks([network])
        self._n = len(self.node_ids)
        self.clear()

    def clear(self) -> None:
        self._state = new_state(self._net, 0, 1)
        self._counts = np.zeros(self._net.outputs.shape[1], np.int64)
        self._spikes = np.zeros((0, self._n), np.bool_)
        self._charges = np.zeros((0, self._n), np.int64)

    @property
    def now(self) -> int:
        return int(self._state.now[0])

    def apply_spike(self, input_index: int, time: int, value: float, normalized: bool = True) -> None:
        """Charge int(value * 255) (or int(value) when not normalised) into an input at cycle now + time."""
        charge = int(value * ENCODER_CHARGE) if normalized else int(value)
        apply_spike(self._net, 0, self._state, 0, int(input_index), int(time), charge)

    def run(self, n: int) -> None:
        n = int(n)
        self._spikes = np.zeros((n, self._n), np.bool_)
        self._charges = np.zeros((n, self._n), np.int64)
        run_cycles_traced(self._net, 0, self._state, 0, n, self._counts, self._spikes, self._charges, self.x86_wrap)

    def tick(self, sensor: int) -> list[int]:
        """One tick of the paper's wrapper; returns the output counts of its last run."""
        for j in range(self.n_encode):
            self.apply_spike(sensor, j, 1.0)
        self.run(self.pre)
        self.run(self.run_len)
        return self.output_counts()

    # -- outputs of the latest run (times are relative to its start, as in Caspian)
    def output_counts(self) -> list[int]:
        return [int(x) for x in self._counts[: len(self.network.outputs)]]

    def _col(self, nid: int) -> int:
        return self.node_ids.index(nid)

    def output_vectors(self) -> list[list[int]]:
        return [np.flatnonzero(self._spikes[:, self._col(nid)]).tolist() for nid in self.network.outputs]

    def output_last_fires(self) -> list[int]:
        return [v[-1] if v else -1 for v in self.output_vectors()]

    def neuron_counts(self) -> dict[int, int]:
        return {nid: int(self._spikes[:, k].sum()) for k, nid in enumerate(self.node_ids)}

    def neuron_vectors(self) -> dict[int, list[int]]:
        return {nid: np.flatnonzero(self._spikes[:, k]).tolist() for k, nid in enumerate(self.node_ids)}

    def neuron_charges(self) -> dict[int, int]:
        """Stored charges now (Caspian leaks lazily, so an idle neuron shows its unleaked charge)."""
        return {nid: int(self._state.charge[0, k]) for k, nid in enumerate(self.node_ids)}
