"""The lockstep processor (all agents of one network together) against the per-agent processor.

`swarmlab.snn.processor.run_cycles` is the reference here: it is held to the real Caspian simulator
by tests/test_caspian_golden.py and to caspyan by tests/test_caspyan_oracle.py.  The lockstep kernel
must give the same output counts, charges and event times, agent by agent, cycle by cycle.
"""

from __future__ import annotations

import json
from pathlib import Path

import numba as nb
import numpy as np
import pytest

from swarmlab.snn.lockstep import FIXED_LANES, LANE_BLOCK, lockstep_cycles, lockstep_spike, lockstep_spikes, lockstep_table_spikes, new_lockstep
from swarmlab.snn.network import CaspianParams, Network
from swarmlab.snn.processor import (
    ENCODER_CHARGE,
    apply_spike,
    compile_networks,
    new_state,
    run_cycles,
)

DATA = Path(__file__).resolve().parents[1] / "swarmlab" / "data"
GOLDEN = Path(__file__).resolve().parent / "data" / "golden" / "caspian_authors_networks.json"


def random_network(rng: np.random.Generator, n_extra: int, leak: bool, axon: bool) -> Network:
    net = Network.template(2, 4, CaspianParams(max_axon_delay=15))
    for nid in list(net.nodes):
        net.nodes[nid] = [int(rng.integers(0, 128)), int(rng.integers(-1, 5)) if leak else -1,
                          int(rng.integers(0, 16)) if axon else 0]
    for _ in range(n_extra):
        net.add_node(int(rng.integers(0, 128)), int(rng.integers(-1, 5)) if leak else -1,
                     int(rng.integers(0, 16)) if axon else 0)
    ids = list(net.nodes)
    max_delay = 200 if rng.random() < 0.5 else 12
    for _ in range(int(rng.integers(len(ids), 4 * len(ids) + 1))):
        a, b = (int(x) for x in rng.choice(ids, 2))
        if (a, b) not in net.edges:
            net.add_edge(a, b, int(np.clip(rng.integers(-127, 128) + 40, -127, 127)), int(rng.integers(0, max_delay + 1)))
    return net


@nb.njit(cache=False)
def _both(net, c, n_agents, spikes, pre, window, x86, out_ref, out_new, charges_ref, charges_new):
    """Feed both processors the same spikes (tick k, agent a: spikes[k, a] = (input, offset, charge)
    rows, input -1 = none) and record counts and charges after every tick.  The lockstep side gets
    them as the SNN controller passes them, an agent's rows of a tick at once (lockstep_spikes)."""
    ref = new_state(net, c, n_agents)
    new = new_lockstep(net, c, n_agents)
    n_out = out_ref.shape[3]
    scratch = np.zeros(n_out, np.int64)
    counts = np.zeros((n_out, n_agents), np.int64)
    pre_counts = np.zeros((n_out, n_agents), np.int64)
    m = charges_ref.shape[2]
    rows = spikes.shape[2]
    inputs = np.zeros(rows, np.int64)
    offsets = np.zeros(rows, np.int64)
    charges = np.zeros(rows, np.int64)
    for k in range(spikes.shape[0]):
        for a in range(n_agents):
            n = 0
            for s in range(rows):
                if spikes[k, a, s, 0] >= 0:
                    apply_spike(net, c, ref, a, spikes[k, a, s, 0], spikes[k, a, s, 1], spikes[k, a, s, 2])
                    inputs[n] = spikes[k, a, s, 0]
                    offsets[n] = spikes[k, a, s, 1]
                    charges[n] = spikes[k, a, s, 2]
                    n += 1
            lockstep_spikes(net, c, new, a, n, inputs, offsets, charges)
            run_cycles(net, c, ref, a, pre, scratch, x86)
            out_ref[k, a, 0] = scratch
            run_cycles(net, c, ref, a, window, scratch, x86)
            out_ref[k, a, 1] = scratch
            for j in range(m):
                charges_ref[k, a, j] = ref.charge[a, j] * 1_000_003 + ref.last_event[a, j]
        lockstep_cycles(net, c, new, pre, pre_counts, x86)
        lockstep_cycles(net, c, new, window, counts, x86)
        for a in range(n_agents):
            out_new[k, a, 0] = pre_counts[:, a]
            out_new[k, a, 1] = counts[:, a]
            for j in range(m):
                charges_new[k, a, j] = new.charge[j, a] * 1_000_003 + new.last_event[j, a]


def _compare(nets, c, n_agents, spikes, pre=3, window=10, x86=False):
    arrays = compile_networks(nets)
    n_ticks = spikes.shape[0]
    m = int(arrays.n_nodes[c])
    shape = (n_ticks, n_agents, 2, arrays.outputs.shape[1])
    out_ref, out_new = np.zeros(shape, np.int64), np.zeros(shape, np.int64)
    ch_ref, ch_new = np.zeros((n_ticks, n_agents, m), np.int64), np.zeros((n_ticks, n_agents, m), np.int64)
    _both(arrays, c, n_agents, spikes, pre, window, x86, out_ref, out_new, ch_ref, ch_new)
    np.testing.assert_array_equal(out_new, out_ref)
    np.testing.assert_array_equal(ch_new, ch_ref)
    return int(out_ref.sum())


def _encoder_spikes(rng, n_ticks, n_agents, n_spikes=10):
    """The paper's one-hot encoder: reading h -> charge 255 into input h at cycles 0..9; readings in runs."""
    h = (np.cumsum(rng.random((n_ticks, n_agents)) < 0.2, axis=0) % 2).astype(np.int64)
    spikes = np.zeros((n_ticks, n_agents, n_spikes, 3), np.int64)
    spikes[..., 0] = h[..., None]
    spikes[..., 1] = np.arange(n_spikes)
    spikes[..., 2] = ENCODER_CHARGE
    return spikes


@pytest.mark.parametrize("leak", [True, False])
@pytest.mark.parametrize("n_agents", [1, 3, 10, 17, 75, FIXED_LANES - 5, FIXED_LANES])  # FIXED_LANES: a group's lanes
def test_random_networks_match_per_agent_processor(leak, n_agents):
    rng = np.random.default_rng(100 + n_agents + 7 * leak)
    total = 0
    for trial in range(12):
        net = random_network(rng, int(rng.integers(0, 8)), leak, axon=trial % 2 == 1)
        total += _compare([net], 0, n_agents, _encoder_spikes(rng, 60, n_agents))
    assert total > 0  # the networks are not all silent


def test_arbitrary_spikes_x86_wrap_and_wide_networks():
    """Random offsets and charges (0, negative, large: weight-0 events, int16 excursions), long idle
    gaps under both leak-shift rules, and networks of more than 64 neurons (two bit-set words)."""
    rng = np.random.default_rng(7)
    total = 0
    for trial in range(8):
        net = random_network(rng, 70 if trial % 2 else 3, leak=trial % 4 < 2, axon=True)
        n_agents, n_ticks = 5, 50
        spikes = np.full((n_ticks, n_agents, 4, 3), -1, np.int64)
        fire = rng.random((n_ticks, n_agents, 4)) < 0.4
        fire[n_ticks // 3 : n_ticks // 2] = False  # an idle stretch: long leak gaps
        spikes[..., 0] = np.where(fire, rng.integers(0, 2, fire.shape), -1)
        spikes[..., 1] = rng.integers(0, 256, fire.shape)
        spikes[..., 2] = rng.choice([0, -300, 255, 32768, -32768, 17], size=fire.shape)
        for x86 in (False, True):
            total += _compare([net], 0, n_agents, spikes, pre=int(rng.integers(0, 6)), window=10, x86=x86)
    assert total > 0


@pytest.mark.parametrize("longest", [254, 255])  # 255: the processor range's longest synapse delay
def test_delays_as_long_as_the_ring(longest):
    """Synapse delays up to the ring's length - 1 (255 with the 256 slots the encoder offsets
    need): an event never lands in the slot being read, between neurons read in the same cycle."""
    rng = np.random.default_rng(longest)
    total = 0
    for trial in range(6):
        net = random_network(rng, 4, leak=trial % 2 == 0, axon=False)
        ids = sorted(net.nodes)
        for a, b in zip(ids, ids[1:]):  # each neuron to the next at the longest delay (and the inputs, 0 -> 1)
            net.edges.pop((a, b), None)
            net.add_edge(a, b, int(rng.integers(20, 120)), longest)
        total += _compare([net], 0, 10, _encoder_spikes(rng, 80, 10))
    assert total > 0


def test_network_of_a_padded_batch():
    """Network c of a batch padded for a larger one runs on its own sizes."""
    rng = np.random.default_rng(3)
    nets = [random_network(rng, 40, True, True), random_network(rng, 2, True, False)]
    _compare(nets, 1, 4, _encoder_spikes(rng, 40, 4))
    _compare(nets, 0, 4, _encoder_spikes(rng, 40, 4))


@pytest.mark.parametrize("case", json.loads(GOLDEN.read_text())["cases"], ids=lambda c: f"{Path(c['network_file']).stem}-pre{c['pre']}")
def test_golden_caspian_traces(case):
    """The real Caspian simulator's output counts, for every agent of a lockstep swarm."""
    net = compile_networks([Network.load(DATA / case["network_file"])])
    n_agents = 4
    st = new_lockstep(net, 0, n_agents)
    pre_counts = np.zeros((4, n_agents), np.int64)
    counts = np.zeros((4, n_agents), np.int64)
    for tick, h in enumerate(case["sensor"]):
        for a in range(n_agents):
            for j in range(10):
                lockstep_spike(net, 0, st, a, int(h), j, ENCODER_CHARGE)
        lockstep_cycles(net, 0, st, case["pre"], pre_counts)
        lockstep_cycles(net, 0, st, case["run_cycles"], counts)
        for a in range(n_agents):
            np.testing.assert_array_equal(counts[:, a], case["counts"][tick])


@pytest.mark.parametrize("n_agents", [1, 10, 16, 17])
def test_padding_lanes_stay_silent(n_agents):
    """The lanes past the agents (up to a multiple of LANE_BLOCK) get no event, charge or fire,
    while the agents' own lanes do; counts of more columns than lanes is refused."""
    rng = np.random.default_rng(5)
    net = compile_networks([random_network(rng, 6, True, True)])
    st = new_lockstep(net, 0, n_agents)
    lanes = st.charge.shape[1]
    assert lanes % LANE_BLOCK == 0 and n_agents <= lanes < n_agents + LANE_BLOCK
    counts = np.zeros((4, n_agents), np.int64)
    spikes = _encoder_spikes(rng, 40, n_agents)
    events = 0
    for k in range(spikes.shape[0]):
        for a in range(n_agents):
            lockstep_spikes(net, 0, st, a, 10, spikes[k, a, :, 0], spikes[k, a, :, 1], spikes[k, a, :, 2])
        lockstep_cycles(net, 0, st, 13, counts)
        events += int((st.last_event[:, :n_agents] >= 0).sum())
        assert not st.ring[:, :, n_agents:].any() and not st.queued[:, n_agents:].any()
        assert not st.charge[:, n_agents:].any() and (st.last_event[:, n_agents:] == -1).all()
    assert events > 0
    with pytest.raises(IndexError, match="more columns"):
        lockstep_cycles(net, 0, st, 1, np.zeros((4, lanes + 1), np.int64))


def test_bad_spikes_raise():
    net = compile_networks([Network.template(2, 4)])
    st = new_lockstep(net, 0, 2)
    with pytest.raises(IndexError):
        lockstep_spike(net, 0, st, 0, 2, 0, 255)
    with pytest.raises(ValueError):
        lockstep_spike(net, 0, st, 0, 0, 256, 255)


@pytest.mark.parametrize("bad", ["input", "offset", "count"])
def test_bad_tick_spikes_raise_before_any_is_scheduled(bad):
    """An agent's spikes of a tick are all checked before one is scheduled."""
    net = compile_networks([Network.template(2, 4)])
    st = new_lockstep(net, 0, 2)
    k = 3
    inputs, offsets, charges = np.zeros(3, np.int64), np.arange(3), np.full(3, 255)
    if bad == "input":
        inputs[2] = 2
    elif bad == "offset":
        offsets[2] = -1
    else:
        k = 4
    with pytest.raises(ValueError if bad == "offset" else IndexError):
        lockstep_spikes(net, 0, st, 1, k, inputs, offsets, charges)
    assert not st.ring.any() and not st.ring_any.any()


def test_table_spikes_equal_agent_by_agent_spikes():
    """One encoding per reading value, scheduled for every agent with that reading, leaves the same
    ring as each agent's own spikes; a reading outside the table gets none, and a bad row of a
    reading no agent has is not checked."""
    rng = np.random.default_rng(11)
    net = compile_networks([Network.template(3, 4)])
    n_agents, n_rows, width = 13, 3, 6
    for trial in range(20):
        table = new_lockstep(net, 0, n_agents)
        agents = new_lockstep(net, 0, n_agents)
        table.now[0] = agents.now[0] = int(rng.integers(0, 1000))
        ks = rng.integers(0, width + 1, n_rows)
        inputs = rng.integers(0, 3, (n_rows, width))
        offsets = rng.integers(0, 256, (n_rows, width))
        charges = rng.integers(-300, 300, (n_rows, width))
        reading = rng.integers(0, n_rows + 1, n_agents)  # n_rows: outside the table
        absent = [h for h in range(n_rows) if h not in reading]
        if absent:
            inputs[absent[0], 0] = 99  # never checked: no agent has that reading
            ks[absent[0]] = max(ks[absent[0]], 1)
        lockstep_table_spikes(net, 0, table, reading, n_agents, ks, inputs, offsets, charges)
        for a in range(n_agents):
            h = reading[a]
            if h < n_rows:
                lockstep_spikes(net, 0, agents, a, ks[h], inputs[h], offsets[h], charges[h])
        np.testing.assert_array_equal(table.ring, agents.ring)
        np.testing.assert_array_equal(table.ring_any, agents.ring_any)
        assert table.ring.any()
    bad = np.zeros((1, 2), np.int64)
    with pytest.raises(IndexError):
        lockstep_table_spikes(net, 0, new_lockstep(net, 0, 2), np.zeros(2, np.int64), 2, np.array([2]), bad + 3, bad, bad)


def test_kernels_are_compiled_without_overlap_checks():
    """This numba takes the noalias mark, and the lockstep loops and the episode's physics carry
    it (a numba without the flag would give the same results, slower: this test says so)."""
    from swarmlab.components import dynamics, fitness, grid, sensors, world
    from swarmlab.core.borrow import NOALIAS
    from swarmlab.components.controllers import symbolic
    from swarmlab.snn import lockstep

    assert NOALIAS == {"noalias": True}
    for fn in (lockstep._cycles_any, lockstep.lockstep_table_spikes, world.resolve_collisions,
               world.resolve_collisions_grid, world._near_pairs, world._scan_pairs, world._sort_pairs, grid.build,
               sensors._sense_pairs, sensors._sense_grid, dynamics.step, fitness.tick, symbolic.act):
        assert fn.targetoptions.get("noalias") is True, fn.__name__


def test_int32_leak_is_caspians_lump_leak():
    """The lockstep's int32 leak equals the per-agent processor's int64 one for every tau, gaps up
    to past full leak (and the mod-32 shift of x86_wrap), and charges of either sign up to the
    int32 ring's bound (2**20)."""
    from swarmlab.snn.lockstep import _int32_leak
    from swarmlab.snn.processor import _leak

    @nb.njit
    def both(qs, gaps, lk, x86):
        lk32 = np.int32(lk)
        tau_mask, step = np.int32((1 << lk) - 1), np.int32(4 - lk)
        out = np.zeros((2, qs.shape[0], gaps.shape[0]), np.int64)
        for i in range(qs.shape[0]):
            for j in range(gaps.shape[0]):
                out[0, i, j] = _int32_leak(np.int32(qs[i]), np.int32(gaps[j]), lk32, tau_mask, step, x86)
                out[1, i, j] = _leak(qs[i], gaps[j], lk, x86)
        return out

    rng = np.random.default_rng(2)
    mags = np.concatenate([np.arange(0, 3000), rng.integers(0, 2**20, 3000), 2**20 - np.arange(100)]).astype(np.int64)
    qs = np.concatenate([mags, -mags])
    for lk in range(5):
        gaps = np.concatenate([np.arange(0, 32 * (1 << lk) + 70), [10**6, 10**6 + 1, 2**31 - 1]]).astype(np.int64)
        for x86 in (False, True):
            ours, caspian = both(qs, gaps, lk, x86)
            np.testing.assert_array_equal(ours, caspian, err_msg=f"leak {lk}, x86_wrap {x86}")


def test_what_the_int32_ring_cannot_hold_is_refused():
    """Networks, spikes and runs beyond the int32 encoding's bounds raise instead of wrapping."""
    from swarmlab.core.assembly import episode_for
    from swarmlab.core.errors import ConfigError
    from swarmlab.snn import lockstep

    heavy = Network.template(2, 4, CaspianParams(max_weight=10**6))
    heavy.add_edge(heavy.inputs[0], heavy.outputs[0], 10**6, 1)
    with pytest.raises(ConfigError, match="network 0 of the batch"):
        episode_for(["controller=snn"]).controller.kernel_params([heavy])
    with pytest.raises(ValueError, match="MAX_IN_WEIGHT"):
        new_lockstep(compile_networks([heavy]), 0, 3)

    net = compile_networks([Network.template(2, 4)])
    st = new_lockstep(net, 0, 3)
    with pytest.raises(ValueError, match="MAX_SPIKE_CHARGE"):
        lockstep.lockstep_spike(net, 0, st, 0, 0, 0, lockstep.MAX_SPIKE_CHARGE + 1)
    lockstep.lockstep_spike(net, 0, st, 0, 0, 0, lockstep.MAX_SPIKE_CHARGE)  # the bound itself is fine
    with pytest.raises(OverflowError, match="MAX_SLOT_SPIKES"):
        for _ in range(lockstep.MAX_SLOT_SPIKES // lockstep.MAX_SPIKE_CHARGE + 1):
            lockstep.lockstep_spike(net, 0, st, 1, 0, 0, lockstep.MAX_SPIKE_CHARGE)
    counts = np.zeros((4, 3), np.int64)

    @nb.njit
    def run(net, st, n, counts):
        lockstep.lockstep_cycles(net, 0, st, n, counts)

    st = new_lockstep(net, 0, 3)
    st.now[0] = lockstep.MAX_CYCLES - 5
    run(net, st, 5, counts)
    with pytest.raises(OverflowError, match="MAX_CYCLES"):
        run(net, st, 1, counts)


def test_lane_loops_are_compiled_512_bits_wide():
    """The lockstep cycle kernel carries LLVM's 512-bit vector width (swarmlab.core.borrow.wide_vectors),
    and on a CPU with AVX-512 its loops use the 512-bit registers (LLVM's default there is 256)."""
    import llvmlite.binding as llvm

    from swarmlab.snn import lockstep

    # a fresh, uncached compile: numba does not keep the assembly of a cache-loaded function
    opts = {k: v for k, v in lockstep._cycles_any.targetoptions.items() if k != "nopython"}
    fn = nb.njit(**{**opts, "cache": False})(lockstep._cycles_any.py_func)
    net = compile_networks([Network.template(2, 4)])
    fn(net, 0, new_lockstep(net, 0, 16), 1, np.zeros((4, 16), np.int64), False)
    (sig,) = fn.signatures
    assert '"prefer-vector-width"="512"' in fn.inspect_llvm(sig)
    asm = fn.inspect_asm(sig)
    if "+avx512f" in llvm.get_host_cpu_features().flatten().split(","):
        assert "zmm" in asm
    # the leak factor is arithmetic (no per-lane table gather) and no lane store is a select's
    # (a masked store: slow on AVX2 CPUs)
    assert "gather" not in asm and "vpmaskmov" not in asm


def test_leak_cubic_is_the_leak_table():
    from swarmlab.snn.lockstep import LEAK_FACTOR, leak_factor

    got = nb.njit(lambda: [leak_factor(np.int32(k)) for k in range(16)])()
    assert got == LEAK_FACTOR.tolist()
