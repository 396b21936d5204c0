"""Differential test against caspyan, an independent pure-Python Caspian (the paper's first author's).

caspyan differs from Caspian in three known ways (docs/snn.md): no int16 clamp, a
float leak applied every cycle instead of the lookup table, and (harmlessly) saturating long leak
shifts.  So:

* leak off: swarmlab and caspyan must agree exactly wherever no charge leaves int16;
* leak on: most networks agree; each disagreement must be explained by the leak rounding: swarmlab
  matches `Reference` (a plain event-by-event transcription of caspian.md, LUT leak) and caspyan
  matches the same `Reference` with caspyan's float leak and no clamp.

Measured on this module's seeds (N_NETWORKS = 300 per mode, 40 ticks each): leak off, 284/284 of the
networks that stay within int16 identical (16 leave it); leak on, 296/300 (98.7%) identical to
caspyan, every difference traced to the leak rounding.
"""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np
import pytest

from swarmlab.snn.network import CASPIAN_PAPER_PARAMS as P
from swarmlab.snn.network import Network
from swarmlab.snn.processor import LEAK_LUT, compile_networks, new_state, run_ticks

casPYan = pytest.importorskip("casPYan")

N_NETWORKS = 300  # per mode
N_TICKS = 40
PRE = 3
RUN = 10
N_ENCODE = 10
MIN_LEAK_AGREEMENT = 0.90


class Reference:
    """caspian.md, event by event (no summing), in plain Python.

    leak_mode 'lut': Caspian's lookup-table lump leak; 'float': caspyan's, charge * 2**(-1/tau) once
    per cycle in floating point, truncated when an event arrives.  clamp: int16 clamp on refresh.
    """

    LUT = [int(x) for x in LEAK_LUT]

    def __init__(self, net: Network, leak_mode="lut", clamp=True):
        self.thr = {i: v[0] for i, v in net.nodes.items()}
        self.leak = {i: v[1] for i, v in net.nodes.items()}
        self.axon = {i: v[2] for i, v in net.nodes.items()}
        self.out_edges = defaultdict(list)
        for (a, b), (w, d) in net.edges.items():
            self.out_edges[a].append((b, w, d))
        self.inputs, self.outputs = list(net.inputs), list(net.outputs)
        self.leak_mode, self.clamp = leak_mode, clamp
        self.charge = dict.fromkeys(net.nodes, 0)
        self.last = dict.fromkeys(net.nodes, None)
        self.queued: list[int] = []
        self.input_events = defaultdict(list)
        self.syn_events = defaultdict(list)
        self.now = 0
        self.left_int16 = False  # a refresh saw a charge outside int16

    def _leaked(self, q, gap, L):
        if self.leak_mode == "float":
            f = 2 ** (-1 / 2**L)
            x = float(q)
            for _ in range(gap):
                x *= f
            return int(x)
        m, tau = abs(q), 2**L
        s, r = gap >> L, gap & (tau - 1)
        if r:
            m = (m * self.LUT[(tau - r) * (16 // tau)]) >> 10
        m = 0 if s >= 32 else m >> s
        return int(math.copysign(m, q))

    def _process(self, n, w, t):
        if self.last[n] != t:
            if self.leak[n] >= 0 and self.last[n] is not None:
                self.charge[n] = self._leaked(self.charge[n], t - self.last[n], self.leak[n])
            self.last[n] = t
            q = self.charge[n]
            if not -32768 <= q <= 32767:
                self.left_int16 = True
                if self.clamp:
                    self.charge[n] = max(-32768, min(32767, q))
        self.charge[n] += w
        if self.charge[n] > self.thr[n] and n not in self.queued:
            self.queued.append(n)

    def apply_spike(self, i, offset, charge):
        self.input_events[self.now + offset].append((self.inputs[i], charge))

    def run(self, n_cycles):
        counts = [0] * len(self.outputs)
        for t in range(self.now, self.now + n_cycles):
            queued, self.queued = self.queued, []
            for n in queued:
                if self.charge[n] > self.thr[n]:
                    self.charge[n] = 0
                    if n in self.outputs:
                        counts[self.outputs.index(n)] += 1
                    for b, w, d in self.out_edges[n]:
                        self.syn_events[t + d + self.axon[n]].append((b, w))
            for n, w in self.input_events.pop(t, []):
                self._process(n, w, t)
            for n, w in self.syn_events.pop(t, []):  # includes delay-0 events sent just now
                self._process(n, w, t)
        self.now += n_cycles
        return counts


def random_network(rng: np.random.Generator, leak: bool) -> Network:
    net = Network.template(2, 4)
    for nid in list(net.nodes):
        net.nodes[nid] = [int(rng.integers(0, 128)), int(rng.integers(-1, 5)) if leak else -1, 0]
    for _ in range(int(rng.integers(0, 6))):
        net.add_node(int(rng.integers(0, 128)), int(rng.integers(-1, 5)) if leak else -1, 0)
    ids = list(net.nodes)
    # Half the networks with short delays, so plenty of traffic lands within 30 ticks.
    max_delay = 255 if rng.random() < 0.5 else 20
    for _ in range(int(rng.integers(len(ids), 4 * len(ids) + 1))):
        a, b = (int(x) for x in rng.choice(ids, 2))
        if (a, b) not in net.edges:
            # Weights lean excitatory (still within the paper's range) so networks are not all silent.
            w = int(np.clip(rng.integers(-127, 128) + 40, P.min_weight, P.max_weight))
            net.add_edge(a, b, w, int(rng.integers(0, max_delay + 1)))
    return net


def run_caspyan(net: Network, sensors) -> np.ndarray:
    proc = casPYan.Processor()
    proc.load_json(net.to_dict())
    out = []
    for s in sensors:
        for j in range(N_ENCODE):
            casPYan.apply_spike(proc.inputs[s], 1.0, j)  # int(1.0 * 255) = 255 at now + j
        proc.run(PRE)
        proc.run(RUN)
        out.append([o.fires for o in proc.outputs])
    return np.array(out, np.int64)


def run_reference(net: Network, sensors, **kw) -> tuple[np.ndarray, bool]:
    ref = Reference(net, **kw)
    out = []
    for s in sensors:
        for j in range(N_ENCODE):
            ref.apply_spike(s, j, 255)
        ref.run(PRE)
        out.append(ref.run(RUN))
    return np.array(out, np.int64), ref.left_int16


def run_swarmlab(nets: list[Network], sensors: np.ndarray) -> np.ndarray:
    arrays = compile_networks(nets)  # the whole population in one batch
    out = np.zeros((len(nets), sensors.shape[1], 4), np.int64)
    for c in range(len(nets)):
        state = new_state(arrays, c, 1)
        run_ticks(arrays, c, state, 0, sensors[c], PRE, RUN, N_ENCODE, out[c])
    return out


def _population(seed: int, leak: bool):
    rng = np.random.default_rng(seed)
    nets = [random_network(rng, leak) for _ in range(N_NETWORKS)]
    sensors = rng.integers(0, 2, size=(N_NETWORKS, N_TICKS)).astype(np.int64)
    return nets, sensors


def test_reference_agrees_with_golden_probes_style_leak():
    """The reference's leak reproduces caspian.md's measured table for w = 100."""
    table = {0: [50, 25, 12, 6, 3, 1, 0, 0], 1: [70, 50, 35, 25, 17, 12, 8, 6], 4: [95, 91, 87, 84, 80, 77, 73, 70]}
    ref = Reference(Network.template(1, 0))
    for L, want in table.items():
        assert [ref._leaked(100, d, L) for d in range(1, 9)] == want


def test_leak_off_identical_to_caspyan():
    nets, sensors = _population(20240601, leak=False)
    ours = run_swarmlab(nets, sensors)
    same = compared = left_int16 = active = clamp_mattered = 0
    for c, net in enumerate(nets):
        ref, clamped = run_reference(net, sensors[c])
        np.testing.assert_array_equal(ours[c], ref, err_msg=f"network {c} differs from the reference")
        theirs = run_caspyan(net, sensors[c])
        if clamped:
            # caspyan has no clamp: it must then follow the reference without one.
            left_int16 += 1
            unclamped, _ = run_reference(net, sensors[c], clamp=False)
            np.testing.assert_array_equal(theirs, unclamped, err_msg=f"network {c}: caspyan not explained by clamp")
            clamp_mattered += not np.array_equal(ours[c], theirs)
            continue
        compared += 1
        active += bool(theirs.any())
        same += np.array_equal(ours[c], theirs)
        assert np.array_equal(ours[c], theirs), f"network {c}: swarmlab and caspyan differ with leak off"
    print(f"leak off: {same}/{compared} identical, {left_int16} left int16 "
          f"(caspyan differs on {clamp_mattered} of them), {active} with output spikes")
    assert compared >= 0.8 * N_NETWORKS
    assert active >= 0.3 * compared  # the comparison is not trivially about silent networks


def test_leak_on_agreement_and_lut_explains_differences():
    nets, sensors = _population(20240602, leak=True)
    ours = run_swarmlab(nets, sensors)
    same = active = left_int16 = 0
    for c, net in enumerate(nets):
        theirs = run_caspyan(net, sensors[c])
        active += bool(theirs.any())
        ref_lut, clamped = run_reference(net, sensors[c])
        np.testing.assert_array_equal(ours[c], ref_lut, err_msg=f"network {c} differs from the LUT reference")
        left_int16 += clamped
        if np.array_equal(ours[c], theirs):
            same += 1
            continue
        # The difference must be caspyan's float leak (and, where reached, its missing clamp).
        ref_float, _ = run_reference(net, sensors[c], leak_mode="float", clamp=False)
        np.testing.assert_array_equal(theirs, ref_float, err_msg=f"network {c}: caspyan not explained by float leak")
    rate = same / N_NETWORKS
    print(f"leak on: {same}/{N_NETWORKS} identical to caspyan ({rate:.1%}), {active} with output spikes, "
          f"{left_int16} left int16")
    assert active >= 0.3 * N_NETWORKS
    assert rate >= MIN_LEAK_AGREEMENT
