"""The Caspian processor for a swarm: every agent's copy of one network advanced together.

The robots of an episode share one network and run the same number of cycles per tick, so
their processors stay in lockstep: the same cycle, the same ring slot, the same neurons and
synapses, only the charges differ.  Here the agent is the innermost axis of every array, and
each neuron's update is one branch-free loop over the agents, which the compiler turns into
vector code.  The per-cycle work follows the events as in ``swarmlab.snn.processor``: bit sets,
OR-ed over the agents, list the neurons that have an event (or fire) for *some* agent, and
only those are visited.  The arithmetic is exactly ``run_cycles``'s, agent by agent (tested
against it on random networks and against the golden Caspian traces).

The lanes are int32, 16 to a 512-bit vector (int64 lanes ran the 52-node network's episode
~1.4x slower).  Ring entries carry the event count and the summed weight in one int32:
``sum(EVENT + w)`` with ``EVENT = 2**20``.  A nonzero entry means "has an event" (a weight-0
event still refreshes, i.e. leaks, its neuron), and the weight sum is the entry minus
``count * EVENT``, exact while it stays within +-2**19 and the count below 2048.  That holds by
what is checked where events enter: a neuron's incoming |weights| sum to at most MAX_IN_WEIGHT
over at most MAX_IN_DEGREE synapses (each sends at most one event into a slot; new_lockstep),
an input spike's |charge| is at most MAX_SPIKE_CHARGE, and the spikes added into one entry keep
its weight sum within MAX_SLOT_SPIKES (checked after each add).  Charges then stay below 2**20,
so the leak's products and the threshold test fit int32; a run ends before cycle MAX_CYCLES.

The lane axis A is the agent count rounded up to a multiple of ``LANE_BLOCK``: the loops over
the lanes then run whole vector iterations, with no scalar remainder (10 agents alone ran one
8-lane vector step and two scalar ones per neuron).  The extra lanes get no spikes, so they
never have an event, never fire and cost only their share of the vector work.

====  ==============  ==================  ==================================================
idx   field           dtype / shape       meaning
====  ==============  ==================  ==================================================
0     charge          int32[M, A]         stored (not yet leaked) charge (A: lanes, see above)
1     last_event      int32[M, A]         cycle of the last incoming event, -1 = never
2     ring            int32[R, M, A]      events due at cycle t (slot t & (R-1)), encoded as above
3     ring_any        uint64[R, W]        bit m: some agent has an event for neuron m in that slot
4     queued          int32[M, A]         -1 (all bits set): over threshold after the latest cycle
                                          (fires next), else 0; a mask, so the fire phase
                                          selects with AND instead of multiplying; valid for
                                          the neurons of queued_any (others keep stale rows)
5     queued_any      uint64[W]           bit m: queued for some agent
6     now             int64[1]            the next cycle to simulate (shared by all agents)
7     lane_mask       int32[A]            scratch of lockstep_table_spikes: -1 in the lanes of
                                          the agents with the reading whose row it schedules
====  ==============  ==================  ==================================================

njit entry points (no allocation in the last two; safe inside ``prange``; no array they write may
share memory with another argument: the last two are marked noalias, ``lockstep_cycles`` in the
loops it dispatches to, see ``swarmlab.core.borrow``):
``new_lockstep(net, c, n_agents)``, ``lockstep_spike(net, c, st, a, input_index, offset, charge)``,
``lockstep_spikes(net, c, st, a, k, inputs, offsets, charges)`` (k spikes at once),
``lockstep_table_spikes(net, c, st, reading, n, ks, inputs, offsets, charges)`` (every agent, from
one encoding per reading value),
``lockstep_cycles(net, c, st, n_cycles, counts, x86_wrap=False)`` (counts[o, a]).
"""
from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np
from numba.cpython.unsafe.numbers import trailing_zeros

from swarmlab.core.borrow import NOALIAS, ashr32, borrow, llvm_inline, shl32, wide_vectors

from .processor import INT16_MAX, INT16_MIN, LEAK_LUT, MAX_INPUT_OFFSET, state_sizes

EVENT = np.int64(1 << 20)
I32 = np.int32  # every lane operation is cast back to int32: numba computes on int64, LLVM then narrows
# What the int32 encoding holds (module docstring): checked where events are scheduled
MAX_IN_WEIGHT = 1 << 17  # sum of |weight| over a neuron's incoming synapses
MAX_IN_DEGREE = 511
MAX_SPIKE_CHARGE = 1 << 15  # |charge| of one input spike
MAX_SLOT_SPIKES = 1 << 18  # |weight sum| of a slot entry right after an input spike is added
MAX_CYCLES = (1 << 31) - 1  # cycles are int32 in the lanes (gaps between events stay exact)
LANE_BLOCK = 16  # lanes per state row: a multiple of the widest vector loop's step (16 int32)
_HALF_EVENT = np.int64(1 << 19)


class Lockstep(NamedTuple):
    charge: np.ndarray
    last_event: np.ndarray
    ring: np.ndarray
    ring_any: np.ndarray
    queued: np.ndarray
    queued_any: np.ndarray
    now: np.ndarray
    lane_mask: np.ndarray


@nb.njit(cache=True)
def in_bounds(net, c):
    """Whether network c's synapses fit the int32 ring: no neuron with more than MAX_IN_DEGREE
    incoming synapses or their |weights| summing above MAX_IN_WEIGHT."""
    M = max(1, net.n_nodes[c])
    weight = np.zeros(M, np.int64)
    degree = np.zeros(M, np.int64)
    for e in range(net.edge_ptr[c, M]):
        weight[net.edge_dst[c, e]] += abs(net.edge_weight[c, e])
        degree[net.edge_dst[c, e]] += 1
    return weight.max() <= MAX_IN_WEIGHT and degree.max() <= MAX_IN_DEGREE


@nb.njit(cache=True)
def new_lockstep(net, c, n_agents):
    """Fresh state (charges 0, nothing pending, cycle 0) for n_agents copies of network c, in
    n_agents rounded up to LANE_BLOCK lanes."""
    M, W, R = state_sizes(net, c)
    if not in_bounds(net, c):
        raise ValueError("lockstep: a neuron's incoming synapses exceed MAX_IN_DEGREE or their |weights| MAX_IN_WEIGHT")
    lanes = (n_agents + LANE_BLOCK - 1) // LANE_BLOCK * LANE_BLOCK
    return Lockstep(
        np.zeros((M, lanes), np.int32),
        np.full((M, lanes), -1, np.int32),
        np.zeros((R, M, lanes), np.int32),
        np.zeros((R, W), np.uint64),
        np.zeros((M, lanes), np.int32),
        np.zeros(W, np.uint64),
        np.zeros(1, np.int64),
        np.zeros(lanes, np.int32),
    )


@nb.njit(cache=True, inline="always")
def _mark(bits, m):
    bits[m >> np.uint64(6)] |= np.uint64(1) << (m & np.uint64(63))


@nb.njit(cache=True, inline="always")
def _check_spike(n_inputs, input_index, offset, charge):
    if input_index < 0 or input_index >= n_inputs:
        raise IndexError("lockstep_spike: input index out of range")
    if offset < 0 or offset > MAX_INPUT_OFFSET:
        raise ValueError("lockstep_spike: offset outside [0, MAX_INPUT_OFFSET]")
    if abs(charge) > MAX_SPIKE_CHARGE:
        raise ValueError("lockstep_spike: |charge| above MAX_SPIKE_CHARGE")


@nb.njit(cache=True, inline="always")
def _entry_overflows(v):
    """Nonzero if ring entry v = count * EVENT + w holds more input spikes than the int32
    encoding allows (w outside [-MAX_SLOT_SPIKES, MAX_SLOT_SPIKES) or a count above 1023): then
    v + MAX_SLOT_SPIKES has bit 19 (w) or bit 30 (the count) set.  One add and one and a lane."""
    return I32(I32(v + I32(MAX_SLOT_SPIKES)) & I32((1 << 19) | (1 << 30)))


@nb.njit(cache=True, inline="always")
def _raise_overflow():
    raise OverflowError("lockstep: input spikes into one neuron and cycle beyond MAX_SLOT_SPIKES (int32 ring)")


@nb.njit(cache=True, inline="always")
def _check_spikes(n_inputs, k, inputs, offsets, charges):
    """The first k rows of an encoder's output (before any is scheduled)."""
    if k < 0 or k > inputs.shape[0]:
        raise IndexError("encoder: returned more spikes than its max_spikes")
    for s in range(k):
        _check_spike(n_inputs, inputs[s], offsets[s], charges[s])


@nb.njit(cache=True)
def lockstep_spike(net, c, st, a, input_index, offset, charge):
    """Schedule `charge` into input neuron `input_index` of agent a at cycle now + offset."""
    _check_spike(net.n_inputs[c], input_index, offset, charge)
    slot = np.uint64((st.now[0] + offset) & (st.ring.shape[0] - 1))
    m = np.uint64(net.inputs[c, input_index])
    st.ring[slot, m, a] = I32(st.ring[slot, m, a] + I32(EVENT + charge))
    if _entry_overflows(st.ring[slot, m, a]):
        _raise_overflow()
    _mark(st.ring_any[slot], m)


@nb.njit(cache=True)
def lockstep_spikes(net, c, st, a, k, inputs, offsets, charges):
    """lockstep_spike for the first k rows of (inputs, offsets, charges): a whole tick's encoder
    output for agent a, checked first and then scheduled in one loop."""
    _check_spikes(net.n_inputs[c], k, inputs, offsets, charges)
    mask = st.ring.shape[0] - 1
    now = st.now[0]
    for s in range(k):
        slot = np.uint64((now + offsets[s]) & mask)
        m = np.uint64(net.inputs[c, inputs[s]])
        st.ring[slot, m, a] = I32(st.ring[slot, m, a] + I32(EVENT + charges[s]))
        if _entry_overflows(st.ring[slot, m, a]):
            _raise_overflow()
        _mark(st.ring_any[slot], m)


@nb.njit(cache=True, **NOALIAS)
def lockstep_table_spikes(net, c, st, reading, n, ks, inputs, offsets, charges):
    """lockstep_spikes for agents 0 .. n-1 at once, from one encoding per reading value: row h of
    (inputs, offsets, charges) holds the ks[h] spikes of reading h, and agent a gets row
    reading[a] (a reading outside 0 .. len(ks) - 1 gets none here).  Each spike of a row is added
    to the lanes of the agents with that reading in one branch-free loop; the rows of readings
    no agent has are neither checked nor scheduled."""
    wide_vectors()
    n_in = net.n_inputs[c]
    mask = st.ring.shape[0] - 1
    now = st.now[0]
    ring = st.ring
    lane_mask = st.lane_mask
    for h in range(ks.shape[0]):
        present = I32(0)
        for a in range(n):  # the agents with reading h, as an int32 mask (read by every spike of the row)
            lane_mask[a] = I32(-I32(reading[a] == h))
            present = I32(present | lane_mask[a])
        if not present:
            continue
        k = ks[h]
        _check_spikes(n_in, k, inputs[h], offsets[h], charges[h])
        for s in range(k):
            slot = np.uint64((now + offsets[h, s]) & mask)
            m = np.uint64(net.inputs[c, inputs[h, s]])
            add = I32(EVENT + charges[h, s])
            over = I32(0)
            for a in range(n):
                v = I32(ring[slot, m, a] + I32(add & lane_mask[a]))
                ring[slot, m, a] = v
                over = I32(over | _entry_overflows(v))
            if over:
                _raise_overflow()
            _mark(st.ring_any[slot], m)


# LEAK_LUT's factor for a gap that is r (mod tau) cycles past a multiple of tau, indexed by
# k = r * 16 / tau (0 .. 15): 1024 for k = 0 (only the halvings apply), else LEAK_LUT[16 - k]
LEAK_FACTOR = np.array([1024] + [int(LEAK_LUT[16 - k]) for k in range(1, 16)], np.int32)
# The same 16 factors as a cubic in k, floor(poly(k) / 2**9), exact on 0 .. 15 (tested): a table
# lookup per lane is a gather, which AVX2 CPUs run as 8 scalar loads (the controller ran ~1.3x slower)
LEAK_CUBIC = (-5, 471, -22643, 524551)


@nb.njit(cache=True, inline="always")
def leak_factor(k):
    """LEAK_FACTOR[k] for int32 k in 0 .. 15, by LEAK_CUBIC (vector arithmetic, no lookup)."""
    f = I32(I32(I32(LEAK_CUBIC[0]) * k) + I32(LEAK_CUBIC[1]))
    f = I32(I32(f * k) + I32(LEAK_CUBIC[2]))
    f = I32(I32(f * k) + I32(LEAK_CUBIC[3]))
    return ashr32(f, I32(9))


@nb.njit(cache=True, inline="always")
def _int32_leak(q, gap, lk, tau_mask, step, x86_wrap):
    """`swarmlab.snn.processor._leak` in int32 lanes, branch-free (it vectorises 16 lanes a
    register): ((|q| * factor) >> 10) >> s as one shift by 10 + s, which is exact because
    |q| * factor < 2**31 (charges stay below 2**20, factors at most 1024), and a shift of 31 or
    more leaves 0 there, as a full leak (s >= 32) or Caspian C++'s shift mod 32 (x86_wrap) does.
    lk in 0 .. 4, tau_mask = tau - 1, step = 4 - lk (r << step = r * 16 / tau)."""
    if lk == 0:
        factor = I32(1024)  # tau = 1: no fraction of tau
    elif lk == 1:
        factor = I32(I32(1024) - I32(I32(300) & I32(-I32(gap & I32(1)))))  # k = 0 or 8: 1024 or 724
    elif lk == 2:  # k = 0, 4, 8, 12: 1024, 861, 724, 609, by the two bits of r
        r = I32(gap & I32(3))
        b0 = I32(-I32(r & I32(1)))
        b1 = I32(-I32(I32(r >> I32(1)) & I32(1)))
        factor = I32(I32(I32(1024) - I32(I32(163) & b0)) - I32(I32(I32(300) - I32(I32(48) & b0)) & b1))
    else:
        factor = leak_factor(shl32(I32(gap & tau_mask), step))
    s = ashr32(gap, lk)  # gap >= 0
    s = I32(s & I32(31)) if x86_wrap else I32(min(s, I32(31)))
    m = ashr32(I32(I32(abs(q)) * factor), I32(min(I32(s + I32(10)), I32(31))))
    return m if q >= 0 else I32(-m)


@nb.njit(cache=True, inline="always")
def _visit(ring, charge, last, queued, slot, m, n_lanes, t32, thr, lk, x86_wrap):
    """The input and synapse phases of neuron m in every lane (lk: its leak, -1 = none; a constant
    where it is inlined); returns whether some lane is now over threshold."""
    q_any = I32(0)
    lk32 = I32(min(max(lk, 0), 4))
    tau_mask = I32(I32(I32(1) << lk32) - I32(1))
    step = I32(I32(4) - lk32)
    for a in range(n_lanes):
        v = ring[slot, m, a]
        ring[slot, m, a] = 0
        hm = I32(-I32(v != I32(0)))  # an entry is nonzero exactly when it holds an event
        q = charge[m, a]
        gap = I32(I32(t32 - last[m, a]) & hm)  # 0 without an event: the leak is then the identity
        if lk >= 0:
            q = _int32_leak(q, gap, lk32, tau_mask, step, x86_wrap)
        # Clamped only with an event (without: to int32's own bounds, a no-op), so that a lane
        # with no event keeps its charge and last event by arithmetic; a select would become a
        # masked store, which AVX2 CPUs (AMD's above all) run slowly
        lo = I32(I32(INT16_MIN) & I32(hm | I32(-(1 << 31))))
        hi = I32(I32(INT16_MAX) | I32(I32(~hm) & I32((1 << 31) - 1)))
        w = I32(I32(I32(v + I32(_HALF_EVENT)) & I32(EVENT - 1)) - I32(_HALF_EVENT))  # the entry's weight sum
        q = I32(I32(min(max(q, lo), hi)) + w)
        charge[m, a] = q
        last[m, a] = I32(last[m, a] + gap)
        over = I32(I32(thr - q) & hm)  # negative: an event and over threshold (no overflow: |thr| <= 2**30)
        queued[m, a] = ashr32(over, I32(31))
        q_any = I32(q_any | over)  # an or of the values, not of masks: a plain vector or
    return q_any < I32(0)


def _visit_kernel(lk):
    """`_visit` for the leak lk (-1 .. 4), compiled once on its own with lk a constant and inlined
    by LLVM into the cycle loops (six copies inlined by numba's IR inliner were about half of the
    cycle loop's compile)."""

    @nb.njit(cache=True, error_model="numpy", **NOALIAS)
    def visit(ring, charge, last, queued, slot, m, n_lanes, t32, thr, x86_wrap):
        llvm_inline()
        wide_vectors()
        return _visit(ring, charge, last, queued, slot, m, n_lanes, t32, thr, lk, x86_wrap)

    return visit


_visit_none, _visit_0, _visit_1, _visit_2, _visit_3, _visit_4 = (_visit_kernel(lk) for lk in range(-1, 5))


def _cycles_kernel(fixed_lanes):
    """lockstep_cycles' loop, compiled for states of `fixed_lanes` lanes and counts of as many columns
    (a compile-time trip count: LLVM drops the loops' remainder dispatch and unrolls them), or for
    any lane and row count with fixed_lanes = 0."""

    @nb.njit(cache=True, error_model="numpy", **NOALIAS)
    def cycles(net, c, st, n_cycles, counts, x86_wrap):
        wide_vectors()  # the lane loops at 512 bits where the CPU has them (swarmlab.core.borrow)
        n_lanes = fixed_lanes if fixed_lanes else st.charge.shape[1]
        n_agents = fixed_lanes if fixed_lanes else counts.shape[1]
        counts[:, :] = 0
        mask = np.uint64(st.ring.shape[0] - 1)
        n_words = st.queued_any.shape[0]
        # borrowed (swarmlab.core.borrow): the visits, inlined by LLVM, pass them on with no reference counts
        charge, last, queued, ring = borrow((st.charge, st.last_event, st.queued, st.ring))
        t = st.now[0]
        for _ in range(n_cycles):
            t32 = I32(t)
            # 1. Fire phase: the neurons queued after the previous cycle fire (see run_cycles).
            for wd in range(n_words):
                bits = st.queued_any[wd]
                st.queued_any[wd] = 0
                while bits != 0:
                    m = np.uint64(wd * 64) + np.uint64(trailing_zeros(bits))
                    bits &= bits - np.uint64(1)
                    o = net.out_index[c, m]
                    if o >= 0:
                        for a in range(n_agents):
                            counts[o, a] -= queued[m, a]
                    base = np.uint64(t + net.axon_delay[c, m])
                    for e in range(net.edge_ptr[c, m], net.edge_ptr[c, m + np.uint64(1)]):
                        slot = (base + np.uint64(net.edge_delay[c, e])) & mask
                        dst = np.uint64(net.edge_dst[c, e])
                        we = I32(EVENT + net.edge_weight[c, e])
                        for a in range(n_lanes):
                            ring[slot, dst, a] = I32(ring[slot, dst, a] + I32(queued[m, a] & we))
                        _mark(st.ring_any[slot], dst)
                    for a in range(n_lanes):  # queued[m] is left: the next visit of m rewrites it, none reads it before
                        charge[m, a] = I32(charge[m, a] & I32(~queued[m, a]))
            # 2. + 3. Input and synapse phases.
            slot = np.uint64(t) & mask
            for wd in range(n_words):
                bits = st.ring_any[slot, wd]
                st.ring_any[slot, wd] = 0
                any_q = np.uint64(0)
                while bits != 0:
                    j = np.uint64(trailing_zeros(bits))
                    bits &= bits - np.uint64(1)
                    m = np.uint64(wd * 64) + j
                    lk = net.leak[c, m]
                    thr = I32(min(max(net.threshold[c, m], -(1 << 30)), 1 << 30))  # charges stay below 2**20
                    # one loop per tau = 2**lk, so that its leak constants fold into it (a run-time lk
                    # made every shift a per-lane variable one and kept the factor's cubic for all)
                    if lk < 0:
                        q_any = _visit_none(ring, charge, last, queued, slot, m, n_lanes, t32, thr, x86_wrap)
                    elif lk == 0:
                        q_any = _visit_0(ring, charge, last, queued, slot, m, n_lanes, t32, thr, x86_wrap)
                    elif lk == 1:
                        q_any = _visit_1(ring, charge, last, queued, slot, m, n_lanes, t32, thr, x86_wrap)
                    elif lk == 2:
                        q_any = _visit_2(ring, charge, last, queued, slot, m, n_lanes, t32, thr, x86_wrap)
                    elif lk == 3:
                        q_any = _visit_3(ring, charge, last, queued, slot, m, n_lanes, t32, thr, x86_wrap)
                    else:
                        q_any = _visit_4(ring, charge, last, queued, slot, m, n_lanes, t32, thr, x86_wrap)
                    any_q |= np.uint64(q_any) << j
                st.queued_any[wd] = any_q
            t += 1
        st.now[0] = t

    return cycles


# 16 episodes of 10 robots side by side (SNNController.lanes): the lane count of the groups most
# side-by-side episodes run in. They run the general loop: a loop compiled for this count ran them
# about 10 % faster on one machine and no faster on another (bench/RESULTS.md), but its compile
# doubled the processor's share of a cold start (about 7 s of CPU), paid by every run that scores
# on several spawns, and the training path (one episode per network) never ran it. `_cycles_kernel(FIXED_LANES)` still builds it, for comparisons.
FIXED_LANES = 160
_cycles_any = _cycles_kernel(0)


@nb.njit(cache=True, inline="always")  # into the caller: one call (and its reference counts) per run
def lockstep_cycles(net, c, st, n_cycles, counts, x86_wrap=False):
    """Simulate cycles [now, now + n_cycles) of every agent; counts[o, a] = fires of output o
    (a row per output, a column per agent, at most one per lane: the lanes' fires add as vectors)."""
    if counts.shape[1] > st.charge.shape[1]:
        raise IndexError("lockstep_cycles: counts has more columns than the state has lanes")
    if n_cycles > MAX_CYCLES - st.now[0]:
        raise OverflowError("lockstep_cycles: a run past cycle MAX_CYCLES (int32 cycles in the lanes)")
    _cycles_any(net, c, st, n_cycles, counts, x86_wrap)
