"""The processor against outputs of the real Caspian C++ simulator (tests/data/golden)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from swarmlab.snn.inspect import trace
from swarmlab.snn.network import Network
from swarmlab.snn.processor import Processor, compile_networks, new_state, run_ticks

DATA = Path(__file__).resolve().parents[1] / "swarmlab" / "data"  # network_file paths are relative to it
GOLDEN = Path(__file__).resolve().parent / "data" / "golden" / "caspian_authors_networks.json"


def _golden() -> dict:
    return json.loads(GOLDEN.read_text())


G = _golden()
CASES = G["cases"]
PROBES = G["unit_checks_text"]


def _case_id(case):
    return f"{Path(case['network_file']).stem}-pre{case['pre']}"


# ---------------------------------------------------------------- 30-tick traces of the authors' networks
@pytest.mark.parametrize("case", CASES, ids=_case_id)
def test_authors_network_trace(case):
    net = Network.load(DATA / case["network_file"])
    want = np.array(case["counts"], np.int64)
    sensors = np.array(case["sensor"], np.int64)

    # The compiled wrapper (what the episode kernels use).
    arrays = compile_networks([net])
    state = new_state(arrays, 0, 1)
    got = np.zeros_like(want)
    run_ticks(arrays, 0, state, 0, sensors, case["pre"], case["run_cycles"], 10, got)
    np.testing.assert_array_equal(got, want)

    # The traced path (inspection) and the Python Processor give the same counts.
    tr = trace(net, case["sensor"], pre=case["pre"], run_cycles=case["run_cycles"])
    np.testing.assert_array_equal(tr.counts, want)
    assert tr.spikes.shape == (len(sensors) * (case["pre"] + case["run_cycles"]), net.num_neurons)
    last_run = np.concatenate([np.arange(case["pre"], tr.cycles_per_tick) + k * tr.cycles_per_tick for k in range(len(sensors))])
    out_cols = [tr.column(o) for o in net.outputs]
    per_tick = tr.spikes[last_run][:, out_cols].reshape(len(sensors), case["run_cycles"], -1).sum(axis=1)
    np.testing.assert_array_equal(per_tick, want)

    proc = Processor(net, pre=case["pre"], run_len=case["run_cycles"])
    np.testing.assert_array_equal([proc.tick(s) for s in case["sensor"]], want)


def test_batch_padding_keeps_each_network_exact():
    """Both networks compiled into one padded batch, each agent on its own network."""
    files = sorted({c["network_file"] for c in CASES})
    nets = [Network.load(DATA / f) for f in files]
    arrays = compile_networks(nets)
    for case in CASES:
        c = files.index(case["network_file"])
        state = new_state(arrays, c, 3)
        got = np.zeros((len(case["sensor"]), 4), np.int64)
        for a in range(3):
            run_ticks(arrays, c, state, a, np.array(case["sensor"], np.int64), case["pre"], case["run_cycles"], 10, got)
            np.testing.assert_array_equal(got, case["counts"])


# ---------------------------------------------------------------- single-neuron probes
def _single(threshold, leak=-1, self_loop=None) -> Network:
    """One neuron that is both input 0 and output 0."""
    net = Network.template(n_inputs=1, n_outputs=0, threshold=threshold, leak=leak)
    net.outputs = [0]
    if self_loop is not None:
        net.add_edge(0, 0, *self_loop)
    return net


def _relay(delay, weight=100, out_threshold=10) -> Network:
    """Input 0 (threshold 0) -> output (threshold out_threshold) through one synapse."""
    net = Network.template(n_inputs=1, n_outputs=1, threshold=0)
    net.nodes[1][0] = out_threshold
    net.add_edge(0, 1, weight, delay)
    return net


def _pair_into_output(w0, w1) -> Network:
    """Inputs 0 and 1 (threshold 0) -> output 2 (threshold 0), delay-0 synapses."""
    net = Network.template(n_inputs=2, n_outputs=1, threshold=0)
    net.add_edge(0, 2, w0, 0)
    net.add_edge(1, 2, w1, 0)
    return net


def _ints(s: str) -> list[int]:
    return [int(x) for x in s.split()]


def _charge_seen(leak, w, refresh_at: list[int]) -> int:
    """Charge w at cycle 0, 0-weight events at `refresh_at`; the stored charge after the last one."""
    p = Processor(_single(threshold=127, leak=leak))
    p.apply_spike(0, 0, w, normalized=False)
    for t in refresh_at:
        p.apply_spike(0, t, 0, normalized=False)
    p.run(max(refresh_at) + 1)
    return p.neuron_charges()[0]


def check_probe(line: str) -> None:
    kind = line.split()[0]
    if kind == "timing":
        m = re.fullmatch(r"timing delay=(\d+) out_fire_times=([\d ]*?)\s*last=(-?\d+) count=(\d+)", line)
        delay, times, last, count = int(m[1]), _ints(m[2]), int(m[3]), int(m[4])
        p = Processor(_relay(delay))
        p.apply_spike(0, 0, 1.0)
        p.run(delay + 10)
        assert p.output_vectors()[0] == times
        assert p.output_last_fires()[0] == last
        assert p.output_counts()[0] == count
    elif kind == "threshold":
        m = re.fullmatch(r"threshold thr=(\d+) charge_in=(\d+) fired=(\d) last=(-?\d+)", line)
        thr, q, fired, last = (int(x) for x in m.groups())
        p = Processor(_single(thr))
        p.apply_spike(0, 0, q, normalized=False)
        p.run(3)
        assert p.output_counts()[0] == fired
        assert p.output_last_fires()[0] == last
    elif kind == "leak":
        m = re.fullmatch(r"leak L=(-?\d+) w=(-?\d+) charge_after_k: ([-\d ]+)", line)
        leak, w, want = int(m[1]), int(m[2]), _ints(m[3])
        got = [_charge_seen(leak, w, [k]) for k in range(1, len(want) + 1)]
        assert got == want
    elif kind == "leak_lump_vs_step":
        m = re.fullmatch(r"leak_lump_vs_step L=(-?\d+) w=(-?\d+) one_refresh_at4=(-?\d+) refresh_every_step=(-?\d+)", line)
        leak, w, lump, step = (int(x) for x in m.groups())
        assert _charge_seen(leak, w, [4]) == lump
        assert _charge_seen(leak, w, [1, 2, 3, 4]) == step
    elif kind == "leak_lazy":
        m = re.fullmatch(r"leak_lazy L=(-?\d+) w=(-?\d+) charge_after_(\d+)_steps_no_event=(-?\d+) after_update\(\)=(-?\d+)", line)
        leak, w, steps, idle, updated = (int(x) for x in m.groups())
        p = Processor(_single(threshold=127, leak=leak))
        p.apply_spike(0, 0, w, normalized=False)
        p.run(steps)
        assert p.neuron_charges()[0] == idle
        p.apply_spike(0, 0, 0, normalized=False)  # a 0-weight event refreshes it
        p.run(1)
        assert p.neuron_charges()[0] == updated
    elif kind == "leak_then_fire":
        m = re.fullmatch(r"leak_then_fire thr=(\d+) L=(-?\d+) ((?:\+\d+@\d+ ?)+) fired=(\d) last=(-?\d+) charge=(-?\d+)", line)
        thr, leak = int(m[1]), int(m[2])
        p = Processor(_single(thr, leak=leak))
        for q, t in re.findall(r"\+(\d+)@(\d+)", m[3]):
            p.apply_spike(0, int(t), int(q), normalized=False)
        p.run(6)
        assert p.output_counts()[0] == int(m[4])
        assert p.output_last_fires()[0] == int(m[5])
        assert p.neuron_charges()[0] == int(m[6])
    elif kind == "once_per_cycle":
        m = re.fullmatch(r"once_per_cycle count=(\d+) last=(-?\d+) charge_after=(-?\d+)", line)
        p = Processor(_pair_into_output(100, 100))  # two events in one cycle, far over threshold
        p.apply_spike(0, 0, 1.0)
        p.apply_spike(1, 0, 1.0)
        p.run(5)
        assert p.output_counts()[0] == int(m[1])
        assert p.output_last_fires()[0] == int(m[2])
        assert p.neuron_charges()[2] == int(m[3])
    elif kind == "cancel_same_cycle":
        m = re.fullmatch(r"cancel_same_cycle count=(\d+) charge=(-?\d+)", line)
        p = Processor(_pair_into_output(100, -100))
        p.apply_spike(0, 0, 1.0)
        p.apply_spike(1, 0, 1.0)
        p.run(5)
        assert p.output_counts()[0] == int(m[1])
        assert p.neuron_charges()[2] == int(m[2])
    elif kind == "self_loop_d0":
        want = _ints(line.split("times=")[1])
        p = Processor(_single(0, self_loop=(1, 0)))
        p.apply_spike(0, 0, 1.0)
        p.run(max(want) + 1)
        assert p.output_vectors()[0] == want
    elif kind == "runs":
        m = re.fullmatch(r"runs run#(\d+)\((\d+) steps\) count=(\d+) last=(-?\d+) times=([\d ]*?)\s*time=(\d+)", line)
        idx, steps, count, last, times, now = int(m[1]), int(m[2]), int(m[3]), int(m[4]), _ints(m[5]), int(m[6])
        p = Processor(_relay(4))
        p.apply_spike(0, 0, 1.0)
        for _ in range(idx + 1):
            p.run(steps)
        assert p.output_counts()[0] == count
        assert p.output_last_fires()[0] == last
        assert p.output_vectors()[0] == times
        assert p.now == now
    elif kind == "boundary":
        m = re.fullmatch(r"boundary run1\(1 step\) count=(\d+); run2\(1 step\) count=(\d+) last=(-?\d+)", line)
        p = Processor(_single(0))
        p.apply_spike(0, 0, 1.0)
        p.run(1)
        assert p.output_counts()[0] == int(m[1])
        p.run(1)
        assert p.output_counts()[0] == int(m[2])
        assert p.output_last_fires()[0] == int(m[3])
    else:
        raise AssertionError(f"unknown probe kind {kind!r}")


@pytest.mark.parametrize("line", PROBES, ids=PROBES)
def test_unit_probe(line):
    check_probe(line)


def test_every_probe_kind_is_understood():
    kinds = {line.split()[0] for line in PROBES}
    assert kinds <= {
        "timing", "threshold", "leak", "leak_lump_vs_step", "leak_lazy", "leak_then_fire",
        "once_per_cycle", "cancel_same_cycle", "self_loop_d0", "runs", "boundary",
    }


# ---------------------------------------------------------------- long idle gaps (caspian.md, measured)
@pytest.mark.parametrize("gap,wrapped", [(31, 0), (32, 100), (33, 50), (40, 0), (64, 100)])
def test_long_gap_leak_shift(gap, wrapped):
    """tau = 1, charge 100: Caspian on x86 wraps the shift count mod 32; the default saturates to 0."""
    for x86_wrap, want in ((False, 0), (True, wrapped)):
        p = Processor(_single(threshold=127, leak=0), x86_wrap=x86_wrap)
        p.apply_spike(0, 0, 100, normalized=False)
        p.run(gap)
        p.apply_spike(0, 0, 0, normalized=False)
        p.run(1)
        assert p.neuron_charges()[0] == want, (gap, x86_wrap)


def test_int16_clamp_on_refresh():
    """A no-leak neuron under sustained inhibition: clamped at -32768 when refreshed, not after the add."""
    p = Processor(_single(threshold=127))
    for _ in range(300):
        p.apply_spike(0, 0, -127, normalized=False)
        p.run(1)
    # 299 refreshes clamp at -32768 at most, then the last add goes below it.
    assert p.neuron_charges()[0] == -32768 - 127
    p.apply_spike(0, 0, 0, normalized=False)
    p.run(1)
    assert p.neuron_charges()[0] == -32768


def test_leak_enable_off_disables_every_leak():
    """Leak_Enable = false in the processor params: leak exponents are ignored."""
    from swarmlab.snn.network import CaspianParams

    net = Network.template(1, 0, params=CaspianParams(leak_enable=False), threshold=127, leak=0)
    net.outputs = [0]
    p = Processor(net)
    p.apply_spike(0, 0, 100, normalized=False)
    p.apply_spike(0, 5, 0, normalized=False)
    p.run(6)
    assert p.neuron_charges()[0] == 100
