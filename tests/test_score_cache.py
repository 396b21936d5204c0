"""The score cache: a candidate the kernel sees as one already scored is not simulated again,
and a run's course is the same with or without it."""
from __future__ import annotations

import json

import numpy as np

from swarmlab.core import registry
from swarmlab.core.assembly import build_episode, component_configs, compose
from swarmlab.run.experiment import Experiment
from swarmlab.run.spawns import ScoreCache

SHORT = ["world.ticks=40", "fitness.window=20"]


class CountingEvaluator:
    def __init__(self, inner):
        self.inner, self.simulated = inner, 0

    def evaluate(self, episode, genomes, spawn_seeds=None, record=False):
        self.simulated += len(genomes) * len(spawn_seeds)
        return self.inner.evaluate(episode, genomes, spawn_seeds=spawn_seeds, record=record)


def _setup(overrides):
    configs = component_configs(compose(["~reporter.mlflow", *SHORT, *overrides]))
    episode = build_episode(configs)
    return episode, CountingEvaluator(registry.evaluators.build(configs["evaluator"]))


def test_symbolic_repeats_and_rounding_twins_are_not_simulated():
    episode, ev = _setup([])
    cache = ScoreCache(episode.controller)
    a, b = np.array([0.8, 0.5, 0.85, 0.4]), np.array([0.2, 0.9, 0.1, 0.6])
    twin = a + 0.01  # rounds to the same 0.05 grid: the same actions in the kernel
    genomes = [a, b, a.copy(), twin]
    got = cache.evaluate(ev, episode, genomes, [0, 3])
    assert ev.simulated == 2 * 2 and cache.hits == 2
    direct = episode.run(genomes, [0, 3]).scores
    np.testing.assert_array_equal(got.scores, direct)
    np.testing.assert_array_equal(got.fitness, direct.mean(axis=1))
    cache.evaluate(ev, episode, [b], [3, 0])  # other spawns (order counts): simulated
    assert ev.simulated == 4 + 2


def test_two_epochs_are_kept():
    episode, ev = _setup([])
    cache = ScoreCache(episode.controller)
    g = [np.array([0.8, 0.5, 0.85, 0.4])]
    cache.evaluate(ev, episode, g, [0])
    cache.next_epoch()
    cache.evaluate(ev, episode, g, [0])  # from the epoch before
    assert ev.simulated == 1 and cache.hits == 1
    cache.next_epoch()
    cache.next_epoch()
    cache.evaluate(ev, episode, g, [0])  # two epochs without it: gone, simulated again
    assert ev.simulated == 2 and cache.hits == 0


def test_networks_keyed_by_everything_the_kernel_sees():
    episode, ev = _setup(["controller=snn", "optimizer=eons"])
    cache = ScoreCache(episode.controller)
    net = episode.controller.template()
    copy, other = net.copy(), net.copy()
    nid = min(other.nodes)
    other.nodes[nid] = [other.nodes[nid][0] + 1, *other.nodes[nid][1:]]  # one threshold differs
    got = cache.evaluate(ev, episode, [net, copy, other], [0])
    assert ev.simulated == 2 and cache.hits == 1
    np.testing.assert_array_equal(got.scores, episode.run([net, copy, other], [0]).scores)


def test_runs_are_the_same_with_and_without_the_cache(tmp_path):
    """EONS keeps elites and unmutated children: the cache serves them, the history is identical."""
    common = ["experiment=paper_snn", "epochs=4", "~reporter.mlflow", "figures=false", "progress=false", "spawns.test=[]",
              "optimizer.population_size=20", *SHORT]
    hist = {}
    for flag in ("true", "false"):
        (tmp_path / flag).mkdir()
        Experiment(compose([*common, f"cache_scores={flag}"]), tmp_path / flag).run()
        hist[flag] = [json.loads(line) for line in (tmp_path / flag / "history.jsonl").read_text().splitlines()]
    assert [h["train/fitness"] for h in hist["true"]] == [h["train/fitness"] for h in hist["false"]]
    assert [h["episodes"] for h in hist["true"]] == [h["episodes"] for h in hist["false"]] == [20] * 4
    assert sum(h["cached"] for h in hist["true"]) > 0 and "cached" not in hist["false"][0]


def test_checkpointed_cache_serves_the_same_hits():
    """The cache rides in the checkpoint: a resumed run's next epoch finds what the straight run finds."""
    import pickle

    episode, ev = _setup([])
    cache = ScoreCache(episode.controller)
    g = [np.array([0.8, 0.5, 0.85, 0.4])]
    cache.evaluate(ev, episode, g, [0])
    resumed = ScoreCache(episode.controller)
    resumed.restore(pickle.loads(pickle.dumps(cache.state())))
    resumed.next_epoch()
    got = resumed.evaluate(ev, episode, g, [0])
    assert ev.simulated == 1 and resumed.hits == 1
    np.testing.assert_array_equal(got.scores, episode.run(g, [0]).scores)
    resumed.restore(None)  # a checkpoint of a run without the cache
    resumed.next_epoch()
    resumed.evaluate(ev, episode, g, [0])
    assert ev.simulated == 2


def test_network_key_is_the_kernel_parameters_equality():
    """The SNN controller's cheap key (read off the live graph) is equal for two networks exactly
    when their kernel parameters are: EONS networks, their mutants (many differ only in dead parts),
    renumbered twins and leak-disabled copies."""
    from swarmlab.core.contracts import Controller
    from swarmlab.components.optimizers.eons import EONSConfig, mutate, random_network
    from swarmlab.snn.network import CaspianParams

    episode, _ = _setup(["controller=snn", "optimizer=eons"])
    ctl = episode.controller
    rng = np.random.default_rng(5)
    cfg = EONSConfig()
    nets = []
    for _ in range(40):
        net = random_network(ctl.template(), rng, cfg)
        nets.append(net)
        for _ in range(3):
            child = net.copy()
            mutate(child, rng, cfg)
            nets.append(child)
            net = child
    twin = nets[5].copy()  # hidden ids shifted, order kept: the kernel sees the same network
    io = set(twin.inputs) | set(twin.outputs)
    shift = {i: (i if i in io else i + 1000) for i in twin.nodes}
    twin.nodes = {shift[i]: v for i, v in twin.nodes.items()}
    twin.edges = {(shift[a], shift[b]): v for (a, b), v in twin.edges.items()}
    nets.append(twin)
    no_leak = nets[7].copy()
    no_leak.params = CaspianParams(leak_enable=False)
    nets.append(no_leak)
    fast = [ctl.genome_key(n) for n in nets]
    full = [Controller.genome_key(ctl, n) for n in nets]
    same = 0
    for i in range(len(nets)):
        for j in range(i):
            assert (fast[i] == fast[j]) == (full[i] == full[j]), (i, j)
            same += fast[i] == fast[j]
    assert same > 0 and fast[-2] == fast[5]
