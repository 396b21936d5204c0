"""`Network.live_graph`: the episode simulates only the neurons and synapses on some
input-to-output path, and the outputs spike exactly as in the whole network.

The reference is the per-agent processor (`run_cycles`), which tests/test_caspian_golden.py
holds to the real Caspian simulator.
"""
from __future__ import annotations

from pathlib import Path

import numba as nb
import numpy as np
import pytest

from swarmlab.core.assembly import build_episode, component_configs, compose
from swarmlab.snn.lockstep import lockstep_cycles, lockstep_spike, new_lockstep
from swarmlab.snn.network import CaspianParams, Network
from swarmlab.snn.processor import (
    ENCODER_CHARGE,
    apply_spike,
    compile_networks,
    new_state,
    run_cycles,
)
from swarmlab.run.spawns import ScoreCache

DATA = Path(__file__).resolve().parents[1] / "swarmlab" / "data" / "networks"


def _network_with_dead_parts(rng: np.random.Generator) -> Network:
    """Random live core plus dead parts of every kind: sinks fed by live neurons, neurons no input
    reaches (some feeding live ones or outputs), isolated neurons, cycles among dead neurons."""
    net = Network.template(2, 4, CaspianParams(max_axon_delay=15))
    for nid in list(net.nodes):
        net.nodes[nid] = [int(rng.integers(0, 128)), int(rng.integers(-1, 5)), int(rng.integers(0, 4))]
    for _ in range(int(rng.integers(2, 10))):
        net.add_node(int(rng.integers(0, 128)), int(rng.integers(-1, 5)), int(rng.integers(0, 4)))
    ids = list(net.nodes)
    for _ in range(int(rng.integers(len(ids), 3 * len(ids) + 1))):
        a, b = (int(x) for x in rng.choice(ids, 2))
        if (a, b) not in net.edges:
            net.add_edge(a, b, int(np.clip(rng.integers(-127, 128) + 50, -127, 127)), int(rng.integers(0, 12)))
    return net


@nb.njit(cache=False)
def _per_agent_counts(net, c, readings, pre, window, out):
    """The one-hot encoder's spikes (input h, cycles 0..9, charge 255) for readings[k, a]; out[k, a]
    = the output counts of the tick's counting window."""
    n_ticks, n_agents = readings.shape
    st = new_state(net, c, n_agents)
    scratch = np.zeros(out.shape[2], np.int64)
    for k in range(n_ticks):
        for a in range(n_agents):
            for j in range(10):
                apply_spike(net, c, st, a, readings[k, a], j, ENCODER_CHARGE)
            run_cycles(net, c, st, a, pre, scratch)
            run_cycles(net, c, st, a, window, out[k, a])


@nb.njit(cache=False)
def _lockstep_counts(net, c, readings, pre, window, out):
    n_ticks, n_agents = readings.shape
    st = new_lockstep(net, c, n_agents)
    scratch = np.zeros((out.shape[2], n_agents), np.int64)
    counts = np.zeros((out.shape[2], n_agents), np.int64)
    for k in range(n_ticks):
        for a in range(n_agents):
            for j in range(10):
                lockstep_spike(net, c, st, a, readings[k, a], j, ENCODER_CHARGE)
        lockstep_cycles(net, c, st, pre, scratch)
        lockstep_cycles(net, c, st, window, counts)
        out[k] = counts.T


def _counts(net: Network, readings: np.ndarray, kernel=_per_agent_counts) -> np.ndarray:
    arrays = compile_networks([net])
    out = np.zeros((*readings.shape, arrays.outputs.shape[1]), np.int64)
    kernel(arrays, 0, readings, 3, 10, out)
    return out


def test_hand_built_network():
    net = Network.template(1, 1)
    i, o = net.inputs[0], net.outputs[0]
    h_live = net.add_node(10, 1)
    h_sink = net.add_node(10, 1)  # fed by the input, reaches no output
    h_orphan = net.add_node(0, 1)  # no input reaches it, but it feeds the output
    net.add_edge(i, h_live, 100, 1)
    net.add_edge(h_live, o, 100, 0)
    net.add_edge(i, h_sink, 50, 2)
    net.add_edge(h_live, h_sink, 50, 0)
    net.add_edge(h_orphan, o, 127, 0)
    net.add_edge(h_sink, h_sink, 5, 1)
    live = net.live_part()
    assert sorted(live.nodes) == sorted([i, o, h_live])
    assert sorted(live.edges) == sorted([(i, h_live), (h_live, o)])
    assert live.inputs == net.inputs and live.outputs == net.outputs
    assert net.num_neurons == 5 and net.num_synapses == 6  # the network itself is untouched
    assert live.live_graph() == (set(live.nodes), list(live.edges))  # nothing dead left
    for got, want in zip(compile_networks([net, live], live_only=True), compile_networks([live, live])):
        np.testing.assert_array_equal(got, want)  # the episode's packing: the live part


@pytest.mark.parametrize("seed", range(4))
def test_outputs_spike_as_in_the_whole_network(seed):
    rng = np.random.default_rng(seed)
    pruned_any = spikes = 0
    for _ in range(10):
        net = _network_with_dead_parts(rng)
        live = net.live_part()
        pruned_any += live.num_neurons < net.num_neurons or live.num_synapses < net.num_synapses
        readings = (np.cumsum(rng.random((80, 3)) < 0.2, axis=0) % 2).astype(np.int64)
        whole = _counts(net, readings)
        np.testing.assert_array_equal(_counts(live, readings), whole)
        np.testing.assert_array_equal(_counts(live, readings, _lockstep_counts), whole)
        spikes += int(whole.sum())
    assert pruned_any >= 5 and spikes > 0  # the test exercises pruning on networks that spike


def test_authors_networks():
    small = Network.load(DATA / "authors_mill_7node.json")
    assert small.live_graph() == (set(small.nodes), list(small.edges))  # all on some path
    big = Network.load(DATA / "authors_mill_52node.json")
    live = big.live_part()
    assert (live.num_neurons, live.num_synapses) == (14, 22)
    readings = (np.cumsum(np.random.default_rng(5).random((300, 4)) < 0.1, axis=0) % 2).astype(np.int64)
    np.testing.assert_array_equal(_counts(live, readings), _counts(big, readings))


def test_episode_is_unchanged_and_dead_twins_share_a_score(monkeypatch):
    configs = component_configs(compose(["controller=snn", "~reporter.mlflow", "world.ticks=200", "fitness.window=100"]))
    episode = build_episode(configs)
    big = Network.load(DATA / "authors_mill_52node.json")
    twin = big.copy()
    twin.add_edge(twin.add_node(1, 0), twin.outputs[0], 100, 1)  # a neuron no input reaches
    pruned = episode.run([big, twin], spawn_seeds=[0, 1])
    np.testing.assert_array_equal(pruned.scores[0], pruned.scores[1])
    assert ScoreCache(episode.controller).key(twin) == ScoreCache(episode.controller).key(big)
    monkeypatch.setattr(Network, "live_graph", lambda self: (set(self.nodes), list(self.edges)))
    whole = episode.run([big], spawn_seeds=[0, 1])
    np.testing.assert_array_equal(pruned.scores[:1], whole.scores)
    np.testing.assert_array_equal(pruned.series[:1], whole.series)
