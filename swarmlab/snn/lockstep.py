"""The Caspian processor for a swarm: every agent's copy of one network advanced together.

The robots of an episode share one network and run the same number of cycles per tick, so
their processors stay in lockstep: the same cycle, the same ring slot, the same neurons and
synapses, only the charges differ.  Here the agent is the innermost axis of every array, and
each neuron's update is one branch-free loop over the agents, which the compiler turns into
vector code.  The per-cycle work follows the events as in ``swarmlab.snn.processor``: bit sets,
OR-ed over the agents, list the neurons that have an event (or fire) for *some* agent, and
only those are visited.  The arithmetic is exactly ``run_cycles``'s, agent by agent (tested
against it on random networks and against the golden Caspian traces).

Ring entries carry the event count and the summed weight in one integer:
``sum(EVENT + w)`` with ``EVENT = 2**40``.  A nonzero entry means "has an event" (a weight-0
event still refreshes, i.e. leaks, its neuron), and the weight sum is the entry minus
``count * EVENT``; weights sum far below ``EVENT / 2``.

The lane axis A is the agent count rounded up to a multiple of ``LANE_BLOCK``: the loops over
the lanes then run whole vector iterations, with no scalar remainder (10 agents alone ran one
8-lane vector step and two scalar ones per neuron).  The extra lanes get no spikes, so they
never have an event, never fire and cost only their share of the vector work.

====  ==============  ==================  ==================================================
idx   field           dtype / shape       meaning
====  ==============  ==================  ==================================================
0     charge          int64[M, A]         stored (not yet leaked) charge (A: lanes, see above)
1     last_event      int64[M, A]         cycle of the last incoming event, -1 = never
2     ring            int64[R, M, A]      events due at cycle t (slot t & (R-1)), encoded as above
3     ring_any        uint64[R, W]        bit m: some agent has an event for neuron m in that slot
4     queued          int64[M, A]         -1 (all bits set): over threshold after the latest cycle
                                          (fires next), else 0; a mask, so the fire phase
                                          selects with AND instead of multiplying
5     queued_any      uint64[W]           bit m: queued for some agent
6     now             int64[1]            the next cycle to simulate (shared by all agents)
====  ==============  ==================  ==================================================

njit entry points (no allocation in the last two; safe inside ``prange``; no array they write may
share memory with another argument: the last two are marked noalias, ``lockstep_cycles`` in the
loops it dispatches to, see ``swarmlab.borrow``):
``new_lockstep(net, c, n_agents)``, ``lockstep_spike(net, c, st, a, input_index, offset, charge)``,
``lockstep_spikes(net, c, st, a, k, inputs, offsets, charges)`` (k spikes at once),
``lockstep_table_spikes(net, c, st, reading, n, ks, inputs, offsets, charges)`` (every agent, from
one encoding per reading value),
``lockstep_cycles(net, c, st, n_cycles, counts, x86_wrap=False)`` (counts[a, o]; a state of
``FIXED_LANES`` lanes with as many count rows runs a loop compiled for that lane count).
"""
from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np
from numba.cpython.unsafe.numbers import trailing_zeros

from swarmlab.borrow import NOALIAS, wide_vectors

from .processor import INT16_MAX, INT16_MIN, LEAK_LUT, MAX_INPUT_OFFSET, state_sizes

EVENT = np.int64(1 << 40)
LANE_BLOCK = 16  # lanes per state row: a multiple of the widest vector loop's step (16 int64)
_HALF_EVENT = np.int64(1 << 39)
# LEAK_LUT with a 17th entry for a gap that is a multiple of tau: (m * 1024) >> 10 == m
LEAK_LUT17 = np.append(LEAK_LUT, 1024).astype(np.int64)
# the same factors over 1024, for the float form of (mag * factor) >> 10 in _lump_leak
LEAK_F17 = LEAK_LUT17 / 1024.0


class Lockstep(NamedTuple):
    charge: np.ndarray
    last_event: np.ndarray
    ring: np.ndarray
    ring_any: np.ndarray
    queued: np.ndarray
    queued_any: np.ndarray
    now: np.ndarray


@nb.njit(cache=True)
def new_lockstep(net, c, n_agents):
    """Fresh state (charges 0, nothing pending, cycle 0) for n_agents copies of network c, in
    n_agents rounded up to LANE_BLOCK lanes."""
    M, W, R = state_sizes(net, c)
    lanes = (n_agents + LANE_BLOCK - 1) // LANE_BLOCK * LANE_BLOCK
    return Lockstep(
        np.zeros((M, lanes), np.int64),
        np.full((M, lanes), -1, np.int64),
        np.zeros((R, M, lanes), np.int64),
        np.zeros((R, W), np.uint64),
        np.zeros((M, lanes), np.int64),
        np.zeros(W, np.uint64),
        np.zeros(1, np.int64),
    )


@nb.njit(cache=True, inline="always")
def _mark(bits, m):
    bits[m >> np.uint64(6)] |= np.uint64(1) << (m & np.uint64(63))


@nb.njit(cache=True, inline="always")
def _check_spike(n_inputs, input_index, offset):
    if input_index < 0 or input_index >= n_inputs:
        raise IndexError("lockstep_spike: input index out of range")
    if offset < 0 or offset > MAX_INPUT_OFFSET:
        raise ValueError("lockstep_spike: offset outside [0, MAX_INPUT_OFFSET]")


@nb.njit(cache=True, inline="always")
def _check_spikes(n_inputs, k, inputs, offsets):
    """The first k rows of an encoder's output (before any is scheduled)."""
    if k < 0 or k > inputs.shape[0]:
        raise IndexError("encoder: returned more spikes than its max_spikes")
    for s in range(k):
        _check_spike(n_inputs, inputs[s], offsets[s])


@nb.njit(cache=True)
def lockstep_spike(net, c, st, a, input_index, offset, charge):
    """Schedule `charge` into input neuron `input_index` of agent a at cycle now + offset."""
    _check_spike(net.n_inputs[c], input_index, offset)
    slot = np.uint64((st.now[0] + offset) & (st.ring.shape[0] - 1))
    m = np.uint64(net.inputs[c, input_index])
    st.ring[slot, m, a] += EVENT + charge
    _mark(st.ring_any[slot], m)


@nb.njit(cache=True)
def lockstep_spikes(net, c, st, a, k, inputs, offsets, charges):
    """lockstep_spike for the first k rows of (inputs, offsets, charges): a whole tick's encoder
    output for agent a, checked first and then scheduled in one loop."""
    _check_spikes(net.n_inputs[c], k, inputs, offsets)
    mask = st.ring.shape[0] - 1
    now = st.now[0]
    for s in range(k):
        slot = np.uint64((now + offsets[s]) & mask)
        m = np.uint64(net.inputs[c, inputs[s]])
        st.ring[slot, m, a] += EVENT + charges[s]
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
    for h in range(ks.shape[0]):
        present = False
        for a in range(n):
            present |= reading[a] == h
        if not present:
            continue
        k = ks[h]
        _check_spikes(n_in, k, inputs[h], offsets[h])
        for s in range(k):
            slot = np.uint64((now + offsets[h, s]) & mask)
            m = np.uint64(net.inputs[c, inputs[h, s]])
            add = EVENT + charges[h, s]
            for a in range(n):
                ring[slot, m, a] += add & -np.int64(reading[a] == h)
            _mark(st.ring_any[slot], m)


@nb.njit(cache=True, inline="always")
def _halve(mag, s, x86_wrap):
    """mag >> s (mag >= 0): 0 once s reaches 32, or Caspian C++'s shift mod 32 on x86."""
    if x86_wrap:
        return mag >> (s & 31)
    return (mag >> min(s, 63)) if s < 32 else 0


@nb.njit(cache=True, inline="always")
def _lump_leak(q, gap, lk, tau, step, x86_wrap):
    """`swarmlab.snn.processor._leak` in branch-free form (it vectorises): the 17-entry table
    covers a gap that is a multiple of tau, and a shift of 32 or more gives 0 (or wraps mod 32).
    step = 4 - lk: the table index (tau - r) * (16 // tau) is 16 - (r << step), a shift where
    the product would be a slow 64-bit vector multiply.  (mag * factor) >> 10 is taken in float64
    as mag * (factor / 1024), truncated: exact while mag * factor < 2**53, i.e. |charge| < 2**43,
    which the ring's encoding (weight sums below 2**39 a slot) already implies; the vector
    conversions cost less than the 64-bit integer multiply."""
    mag = q if q >= 0 else -q
    mag = _halve(np.int64(np.float64(mag) * LEAK_F17[np.int64(16) - ((gap & (tau - 1)) << step)]), gap >> lk, x86_wrap)
    return mag if q >= 0 else -mag


@nb.njit(cache=True, inline="always")
def _shift_leak(q, gap, x86_wrap):
    """`_lump_leak` for tau = 1 (leak 0): the charge halves each cycle of the gap, no table
    gather or multiply (the loop over the agents gets its own copy for these neurons)."""
    mag = _halve(q if q >= 0 else -q, gap, x86_wrap)
    return mag if q >= 0 else -mag


def _cycles_kernel(fixed_lanes):
    """lockstep_cycles' loop, compiled for states of `fixed_lanes` lanes and counts of as many rows
    (a compile-time trip count: LLVM drops the loops' remainder dispatch and unrolls them), or for
    any lane and row count with fixed_lanes = 0."""

    @nb.njit(cache=True, error_model="numpy", **NOALIAS)
    def cycles(net, c, st, n_cycles, counts, x86_wrap):
        wide_vectors()  # the lane loops at 512 bits where the CPU has them (swarmlab.borrow)
        n_lanes = fixed_lanes if fixed_lanes else st.charge.shape[1]
        n_agents = fixed_lanes if fixed_lanes else counts.shape[0]
        counts[:, :] = 0
        mask = np.uint64(st.ring.shape[0] - 1)
        n_words = st.queued_any.shape[0]
        charge = st.charge
        last = st.last_event
        queued = st.queued
        ring = st.ring
        t = st.now[0]
        for _ in range(n_cycles):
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
                            counts[a, o] -= queued[m, a]
                    base = np.uint64(t + net.axon_delay[c, m])
                    for e in range(net.edge_ptr[c, m], net.edge_ptr[c, m + np.uint64(1)]):
                        slot = (base + np.uint64(net.edge_delay[c, e])) & mask
                        dst = np.uint64(net.edge_dst[c, e])
                        we = EVENT + net.edge_weight[c, e]
                        for a in range(n_lanes):
                            ring[slot, dst, a] += queued[m, a] & we
                        _mark(st.ring_any[slot], dst)
                    for a in range(n_lanes):
                        charge[m, a] &= ~queued[m, a]
                        queued[m, a] = 0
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
                    thr = net.threshold[c, m]
                    q_any = np.int64(0)
                    tau = np.int64(1) << max(lk, 0)
                    step = np.int64(4) - max(lk, 0)
                    for a in range(n_lanes):  # LLVM unswitches the loop-invariant leak tests
                        v = ring[slot, m, a]
                        ring[slot, m, a] = 0
                        n_ev = (v + _HALF_EVENT) >> 40
                        q = charge[m, a]
                        if lk > 0:
                            q = _lump_leak(q, t - last[m, a], lk, tau, step, x86_wrap)
                        elif lk == 0:  # tau = 1: every gap is a multiple of tau, no table factor
                            q = _shift_leak(q, t - last[m, a], x86_wrap)
                        q = min(max(q, INT16_MIN), INT16_MAX) + (v - (n_ev << 40))
                        has = n_ev != 0
                        charge[m, a] = q if has else charge[m, a]
                        last[m, a] = t if has else last[m, a]
                        f = -(np.int64(has) & np.int64(q > thr))
                        queued[m, a] = f
                        q_any |= f
                    any_q |= np.uint64(q_any != 0) << j
                st.queued_any[wd] = any_q
            t += 1
        st.now[0] = t

    return cycles


# 8 episodes of 10 robots side by side (SNNController.lanes): the lane count of the groups most
# episodes run in, with its own compiled loop; every other count runs the general one
FIXED_LANES = 80
_cycles_fixed = _cycles_kernel(FIXED_LANES)
_cycles_any = _cycles_kernel(0)


@nb.njit(cache=True, inline="always")  # into the caller: one call (and its reference counts) per run
def lockstep_cycles(net, c, st, n_cycles, counts, x86_wrap=False):
    """Simulate cycles [now, now + n_cycles) of every agent; counts[a, o] = fires of output o
    (one row per agent, at most one per lane)."""
    if counts.shape[0] > st.charge.shape[1]:
        raise IndexError("lockstep_cycles: counts has more rows than the state has lanes")
    if st.charge.shape[1] == FIXED_LANES and counts.shape[0] == FIXED_LANES:
        _cycles_fixed(net, c, st, n_cycles, counts, x86_wrap)
    else:
        _cycles_any(net, c, st, n_cycles, counts, x86_wrap)
