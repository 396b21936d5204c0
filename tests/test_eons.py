"""EONS operators and optimiser, on a synthetic fitness (no simulator)."""
import json
import math
import pickle

import numpy as np
import pytest

from swarmlab.core.errors import ConfigError
from swarmlab.components.optimizers.eons import (
    EONS,
    EONSConfig,
    crossover,
    mutate,
    new_generator,
    next_population,
    random_network,
    scores,
    tournament,
    Tournaments,
)
from swarmlab.snn.network import CaspianParams, Network

TEMPLATE = Network.template(2, 4)
IO = set(TEMPLATE.inputs) | set(TEMPLATE.outputs)


def synthetic_fitness(nets):
    """Deterministic in network structure, and not simply 'smaller is better'."""
    out = []
    for n in nets:
        w = sum(v[0] for v in n.edges.values())
        t = sum(v[0] for v in n.nodes.values())
        out.append(math.sin(0.01 * w + 0.003 * t) + 0.01 * n.num_synapses)
    return np.array(out)


def key(net):
    return json.dumps(net.to_dict(), sort_keys=True)


def assert_valid(net, params=CaspianParams(), io=IO):
    assert io <= set(net.nodes)
    assert set(net.inputs) | set(net.outputs) == io
    nr, er = params.node_ranges(), params.edge_ranges()
    for vals in net.nodes.values():
        for v, p in zip(vals, ("Threshold", "Leak", "Delay")):
            assert nr[p][0] <= v <= nr[p][1] and isinstance(v, int)
    for (a, b), vals in net.edges.items():
        assert a in net.nodes and b in net.nodes
        for v, p in zip(vals, ("Weight", "Delay")):
            assert er[p][0] <= v <= er[p][1] and isinstance(v, int)
    assert net.next_id > max(net.nodes)
    # edges is a dict keyed by pair; a round trip through TENNlab JSON catches duplicates too
    Network.from_dict(net.to_dict())


# ------------------------------------------------------------------ config
def test_defaults_are_the_papers_values(shared_data):
    paper = json.loads((shared_data / "eons_paper_params.json").read_text())
    cfg = EONSConfig()
    for k, v in paper.items():
        got = getattr(cfg, k)
        assert (dict(got) if isinstance(v, dict) else list(got) if isinstance(v, list) else got) == v, k
    assert (cfg.merge_rate, cfg.multi_edges, cfg.net_mutations) == (0, 0, {})


def test_yaml_option_composes_to_the_defaults():
    from helpers import compose_cfg
    from swarmlab.core import assembly

    a = assembly.component_configs(compose_cfg(["optimizer=eons"]))["optimizer"]
    b = assembly.component_configs(compose_cfg(["optimizer=eons_paper"]))["optimizer"]
    assert isinstance(a, EONSConfig) and a == b == EONSConfig()
    with pytest.raises(ConfigError, match="optimizer.population_size"):
        assembly.component_configs(compose_cfg(["optimizer=eons", "optimizer.population_size=0"]))


@pytest.mark.parametrize("kw,field", [
    ({"population_size": 0}, "optimizer.population_size"),
    ({"crossover_rate": -0.1}, "optimizer.crossover_rate"),
    ({"mutation_rate": 1.5}, "optimizer.mutation_rate"),
    ({"add_node_rate": -1.0}, "optimizer.add_node_rate"),
    ({"starting_edges": -1}, "optimizer.starting_edges"),
    ({"merge_rate": 0.2}, "optimizer.merge_rate"),
    ({"multi_edges": 1}, "optimizer.multi_edges"),
    ({"crossover": "uniform"}, "optimizer.crossover"),
    ({"selection_type": "roulette"}, "optimizer.selection_type"),
    ({"node_mutations": {"Weight": 1.0}}, "optimizer.node_mutations"),
    ({"edge_mutations": {"Delay": -1.0}}, "optimizer.edge_mutations"),
    ({"penalty": [1e-7]}, "optimizer.penalty"),
    ({"num_best": 101}, "optimizer.num_best"),
    ({"num_best": 95, "random_factor": 0.1}, "optimizer.random_factor"),
])
def test_config_errors_name_the_field(kw, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        EONSConfig(**kw)


# ------------------------------------------------------------------ operators
def test_random_network_shape_and_ranges():
    cfg, rng = EONSConfig(), new_generator(0)
    for _ in range(50):
        net = random_network(TEMPLATE, rng, cfg)
        assert_valid(net)
        assert net.num_neurons == 6 + cfg.starting_nodes
        assert net.num_synapses == cfg.starting_edges  # 256 pairs: redraws always find a free one
        assert net.inputs == TEMPLATE.inputs and net.outputs == TEMPLATE.outputs
    assert TEMPLATE.num_neurons == 6 and not TEMPLATE.edges  # the template is not touched


def test_random_network_saturates_without_duplicates():
    cfg = EONSConfig(starting_nodes=1, starting_edges=200, self_loops=False)
    net = random_network(Network.template(1, 1), new_generator(1), cfg)
    assert net.num_synapses <= 3 * 2 and all(a != b for a, b in net.edges)
    assert_valid(net, io={0, 1})


def test_mutations_keep_io_ranges_and_fresh_ids():
    cfg, rng = EONSConfig(), new_generator(2)
    kinds = set()
    for _ in range(30):
        net = random_network(TEMPLATE, rng, cfg)
        seen = set(net.nodes)
        for _ in range(100):
            before = net.next_id
            kind = mutate(net, rng, cfg)
            kinds.add(kind)
            new_ids = set(net.nodes) - seen
            assert all(i >= before for i in new_ids)  # never an id used before
            seen |= new_ids
            assert IO <= set(net.nodes)
        assert_valid(net)
    assert kinds >= {"add_node", "delete_node", "add_edge", "delete_edge", "node_param", "edge_param"}


def test_io_thresholds_mutate_but_io_neurons_survive():
    cfg = EONSConfig(add_node_rate=0, add_edge_rate=0, delete_edge_rate=0, edge_param_rate=0,
                     delete_node_rate=1.0, node_param_rate=1.0)
    net, rng = random_network(TEMPLATE, new_generator(3), cfg), new_generator(4)
    io_before = {i: list(net.nodes[i]) for i in IO}
    for _ in range(300):
        mutate(net, rng, cfg)
    assert set(net.nodes) == IO  # every hidden neuron gone, with its synapses
    assert all(a in IO and b in IO for a, b in net.edges)
    assert any(net.nodes[i][0] != io_before[i][0] for i in IO)
    assert all(net.nodes[i][1:] == io_before[i][1:] for i in IO)  # leak / delay only set at creation
    assert mutate(net, rng, cfg) in ("node_param", None)


def test_ids_not_reused_after_deleting_the_max_id_neuron():
    net = random_network(TEMPLATE, new_generator(5), EONSConfig())
    top = max(net.nodes)
    net.remove_node(top)
    add_only = EONSConfig(delete_node_rate=0, add_edge_rate=0, delete_edge_rate=0, node_param_rate=0,
                          edge_param_rate=0)
    assert mutate(net, new_generator(6), add_only) == "add_node"
    assert max(net.nodes) == top + 1
    # also through a checkpoint round trip
    back = Network.from_dict(net.to_dict())
    back.remove_node(top + 1)
    back = Network.from_dict(back.to_dict())
    mutate(back, new_generator(7), add_only)
    assert max(back.nodes) == top + 2


def test_mutation_that_cannot_apply_does_nothing():
    bare = Network.template(2, 4)
    for rate in ("delete_node_rate", "delete_edge_rate", "edge_param_rate"):
        only = {r: 0.0 for r in ("add_node_rate", "delete_node_rate", "add_edge_rate", "delete_edge_rate",
                                  "node_param_rate", "edge_param_rate")}
        only[rate] = 1.0
        net = bare.copy()
        assert mutate(net, new_generator(0), EONSConfig(**only)) is None
        assert key(net) == key(bare)


@pytest.mark.parametrize("mode", ["neat_split", "random_partition"])
def test_crossover_children_are_valid(mode):
    cfg, rng = EONSConfig(), new_generator(8)
    parents = [random_network(TEMPLATE, rng, cfg) for _ in range(10)]
    for p in parents:  # diverge the id ranges, so collisions and remapping happen
        for _ in range(int(rng.integers(0, 30))):
            mutate(p, rng, cfg)
    for _ in range(200):
        a, b = parents[int(rng.integers(10))], parents[int(rng.integers(10))]
        ka, kb = key(a), key(b)
        c1, c2 = crossover(a, b, rng, mode)
        assert key(a) == ka and key(b) == kb  # parents untouched
        for c, primary in ((c1, a), (c2, b)):
            assert_valid(c)
            assert c.next_id >= max(a.next_id, b.next_id)
            assert all(c.nodes[i] == primary.nodes[i] for i in IO)
        # hidden neurons are split, not duplicated or lost
        assert len(c1.hidden_ids) + len(c2.hidden_ids) == len(a.hidden_ids) + len(b.hidden_ids)
        if mode == "neat_split":  # same template: no id collides, every gene keeps its id
            for c in (c1, c2):
                for i, v in c.nodes.items():
                    assert v in (a.nodes.get(i), b.nodes.get(i))
                for e, v in c.edges.items():
                    assert v in (a.edges.get(e), b.edges.get(e))


def test_tournament_follows_its_definition():
    rng, n, f = new_generator(9), 6, 0.9
    score = [0.3, 0.9, 0.1, 0.5, 0.7, 0.2]  # k = n: every network is a member
    order = sorted(range(n), key=lambda i: -score[i])
    draws = 40000
    counts = np.bincount([tournament(score, rng, n, f) for _ in range(draws)], minlength=n)
    for rank, idx in enumerate(order):
        p = f * (1 - f) ** rank if rank < n - 1 else (1 - f) ** (n - 1)
        std = math.sqrt(draws * p * (1 - p))
        assert abs(counts[idx] - draws * p) <= 5 * std + 1, (rank, counts[idx], draws * p)
    # members are k distinct networks: with factor 0 the worst member wins, so the overall worst
    # wins exactly when it is drawn, with probability k / n
    n, k = 20, 5
    score = list(np.arange(n, dtype=float))
    wins = sum(tournament(score, rng, k, 0.0) == 0 for _ in range(draws))
    p = k / n
    assert abs(wins - draws * p) <= 5 * math.sqrt(draws * p * (1 - p))
    picks = [tournament(score, rng, k, 1.0) for _ in range(2000)]  # factor 1: the best member
    assert min(picks) >= k - 1  # the best of k distinct members is at least the k-th worst


def test_tournaments_draw_what_the_sorted_list_drew():
    """The compiled picks choose the same parents and leave the generator in the same state."""
    from oracles import tournament_sorted_list

    gen = np.random.default_rng(3)
    for case in range(60):
        n = int(gen.integers(1, 400))
        score = np.round(gen.normal(size=n), int(gen.integers(0, 3)))  # rounding makes ties
        score[gen.random(n) < 0.05] = -np.inf
        k = int(gen.integers(1, n + 3))
        f = float(gen.choice([0.0, 0.3, 0.9, 1.0]))
        a, b = new_generator(case), new_generator(case)
        select = Tournaments(score, k, f)
        got = [select.pick(a) for _ in range(50)]
        want = [tournament_sorted_list(score.tolist(), b, k, f) for _ in range(50)]
        assert got == want, (case, n, k, f)
        assert a.random() == b.random()
        assert tournament(score, a, k, f) == tournament_sorted_list(score.tolist(), b, k, f)


def test_elites_unchanged_and_newcomers_counted():
    cfg = EONSConfig(population_size=30, num_best=4, random_factor=0.2, crossover_rate=0.0, mutation_rate=0.0)
    rng = new_generator(10)
    pop = [random_network(TEMPLATE, rng, cfg) for _ in range(30)]
    score = scores(pop, synthetic_fitness(pop), cfg.penalty)
    nxt = next_population(pop, score, rng, cfg, TEMPLATE)
    assert len(nxt) == 30
    best = np.argsort(-score, kind="stable")[:4]
    assert [key(n) for n in nxt[:4]] == [key(pop[i]) for i in best]
    assert all(nxt[j] is not pop[i] for j, i in enumerate(best))  # copies, not the same objects
    old = {key(n) for n in pop}
    assert sum(key(n) not in old for n in nxt) == 6  # round(0.2 * 30): all others copy a parent
    # with the paper's values: 4 elites, 10 newcomers, 86 offspring
    cfg = EONSConfig()
    pop = [random_network(TEMPLATE, rng, cfg) for _ in range(100)]
    score = scores(pop, synthetic_fitness(pop), cfg.penalty)
    nxt = next_population(pop, score, rng, cfg, TEMPLATE)
    assert len(nxt) == 100 and [key(n) for n in nxt[:4]] == [key(pop[i]) for i in np.argsort(-score)[:4]]
    for n in nxt:
        assert_valid(n)


def test_size_penalty_smaller_wins():
    big = random_network(TEMPLATE, new_generator(11), EONSConfig())
    small = big.copy()
    small.remove_node(small.hidden_ids[0])
    s = scores([big, small], [0.5, 0.5], (1e-7, 1e-7))
    assert s[1] > s[0]
    assert s[0] == pytest.approx(0.5 - 1e-7 * big.num_neurons - 1e-7 * big.num_synapses, abs=1e-15)
    opt = EONS(EONSConfig(population_size=2, num_best=1, random_factor=0.0), seed=0, template=TEMPLATE)
    opt.tell([big, small], [0.5, 0.5])
    net, raw = opt.best
    assert key(net) == key(small) and raw == 0.5
    assert key(opt.ask()[0]) == key(small)  # the elite
    stats = opt.epoch_stats()
    assert stats["best_neurons"] == small.num_neurons and stats["best_fitness_raw"] == 0.5
    assert stats["best_score"] < 0.5


def run_epochs(opt, n):
    pops = []
    for _ in range(n):
        nets = opt.ask()
        pops.append([key(x) for x in nets])
        opt.tell(nets, synthetic_fitness(nets))
    return pops


def test_same_seed_same_populations():
    cfg = EONSConfig(population_size=20, num_best=2)
    a = run_epochs(EONS(cfg, seed=3, template=TEMPLATE), 5)
    b = run_epochs(EONS(cfg, seed=3, template=TEMPLATE), 5)
    c = run_epochs(EONS(cfg, seed=4, template=TEMPLATE), 5)
    assert a == b and a != c


def test_state_restore_continues_identically():
    cfg = EONSConfig(population_size=30)
    ref = EONS(cfg, seed=5, template=TEMPLATE)
    run_epochs(ref, 4)
    state = pickle.loads(pickle.dumps(ref.state()))
    tail = run_epochs(ref, 4)
    resumed = EONS(cfg, seed=999, template=Network.template(2, 4))
    resumed.restore(state)
    assert resumed.epoch == 4
    assert run_epochs(resumed, 4) == tail
    assert key(resumed.best[0]) == key(ref.best[0]) and resumed.best[1] == ref.best[1]
    assert resumed.epoch_stats() == ref.epoch_stats()


def test_optimiser_protocol_and_template_sources():
    class Ctl:
        def template(self):
            return Network.template(3, 2)

    opt = EONS(EONSConfig(population_size=10, num_best=1), controller=Ctl(), seed=0)
    pop = opt.ask()
    assert len(pop) == 10 and all(len(n.inputs) == 3 and len(n.outputs) == 2 for n in pop)
    assert opt.stop() is None and opt.best is None
    opt.tell(pop, synthetic_fitness(pop))
    assert set(opt.epoch_stats()) >= {"best_neurons", "best_synapses", "best_score", "best_fitness_raw"}
    # the experiment passes the controller itself as template
    opt = EONS(EONSConfig(population_size=4, num_best=1, random_factor=0.0), controller=Ctl(), seed=0,
               template=Ctl())
    assert len(opt.ask()[0].inputs) == 3
    opt = EONS(EONSConfig(population_size=4, num_best=1, random_factor=0.0), controller=object(), seed=0)
    assert (len(opt.ask()[0].inputs), len(opt.ask()[0].outputs)) == (2, 4)
