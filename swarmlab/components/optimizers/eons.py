"""EONS: Evolutionary Optimization for Neuromorphic Systems (Schuman et al., NICE 2020).

Evolves the structure and the parameters of Caspian networks. TENNlab's implementation is
closed; this one follows what is known of it and makes every open choice a config field
(see `EONSConfig`). One epoch, as `next_population` builds it:

    score    = fitness - penalty[0] * neurons - penalty[1] * synapses   (selection sees this)
    elites   = the num_best best-scored networks, copied unchanged
    newcomers= round(random_factor * P) fresh random_network()s
    the rest : parents a, b by tournament; with probability crossover_rate crossover(a, b) gives
               two children, else copies of a and b; each child with probability mutation_rate
               gets num_mutations mutations (each chosen by the relative *_rate weights).

Every random choice draws from one generator, seeded once per run, in a fixed order, so a
seed gives the same populations whatever the number of evaluation workers, and `state()` /
`restore()` resume a run exactly.

The operators are module-level functions taking the generator explicitly:
`random_network`, `mutate`, `crossover`, `tournament`, `next_population`, `scores`.
"""
from __future__ import annotations

import copy as _copy
import gc
import math
from bisect import bisect_right
from contextlib import contextmanager
from dataclasses import dataclass, field
from itertools import accumulate
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

from swarmlab.core.contracts import Optimizer
from swarmlab.core.errors import check
from swarmlab.core.registry import optimizers
from swarmlab.snn.network import CaspianParams, Network

__all__ = [
    "CROSSOVERS",
    "EONS",
    "clone",
    "EONSConfig",
    "MUTATIONS",
    "genotype_key",
    "shared_scores",
    "structure_key",
    "crossover",
    "mutate",
    "network_from_state",
    "network_state",
    "new_generator",
    "next_population",
    "random_network",
    "scores",
    "tournament",
    "Tournaments",
]

# position of each property in Network.nodes / Network.edges values
NODE_PROPS = ("Threshold", "Leak", "Delay")
EDGE_PROPS = ("Weight", "Delay")
MUTATIONS = ("add_node", "delete_node", "add_edge", "delete_edge", "node_param", "edge_param")
CROSSOVERS = ("neat_split", "random_partition")


@dataclass
class EONSConfig:
    """EONS parameters; the defaults are the paper's (Table II, `eons_paper_params.json`)."""

    name: str = "eons"
    population_size: int = 100  # P
    starting_nodes: int = 10  # bare hidden neurons of a random network
    starting_edges: int = 20  # random synapses of a random network
    merge_rate: float = 0.0  # TENNlab's network merging; only 0 (the paper's value) is supported
    multi_edges: int = 0  # parallel synapses between one ordered pair; only 0 is supported
    crossover_rate: float = 0.5
    mutation_rate: float = 0.9
    # relative weights of the mutation kinds (not probabilities)
    add_node_rate: float = 0.55
    delete_node_rate: float = 0.45
    add_edge_rate: float = 0.6
    delete_edge_rate: float = 0.4
    node_param_rate: float = 1.0  # not in the paper's config: weight of redrawing one neuron property
    edge_param_rate: float = 1.0  # not in the paper's config: weight of redrawing one synapse property
    selection_type: str = "tournament"  # the only selection the paper uses
    tournament_size_factor: float = 0.1  # k = max(1, round(factor * P)) distinct members
    tournament_best_net_factor: float = 0.9  # chance to take the i-th best, else try the next
    random_factor: float = 0.10  # round(random_factor * P) random newcomers each epoch
    num_mutations: int = 3  # mutations given to a child that is mutated
    node_mutations: dict[str, float] = field(default_factory=lambda: {"Threshold": 1.0})
    edge_mutations: dict[str, float] = field(default_factory=lambda: {"Weight": 0.65, "Delay": 0.35})
    net_mutations: dict[str, float] = field(default_factory=dict)  # Caspian has no network properties
    penalty: list[float] = field(default_factory=lambda: [1e-7, 1e-7])  # per neuron, per synapse
    num_best: int = 4  # elites copied unchanged
    # Choices nothing public decides:
    # neat_split: one cut over the sorted union of both parents' hidden-neuron ids; child 1 takes
    #   parent a's I/O neurons, a's hidden neurons below the cut and b's at or above it; child 2
    #   the mirror. random_partition: each parent's hidden neurons split by fair coin flips.
    #   Either way a parent's synapse survives when both its endpoints came from that parent
    #   (I/O-only synapses come from the parent giving the I/O neurons).
    crossover: str = "neat_split"
    edge_redraws: int = 10  # redraws of an ordered pair that already has a synapse before giving up
    self_loops: bool = True  # evolved networks of the paper contain self-loops
    randomize_template: bool = True  # redraw the I/O neurons' properties in random networks
    distinct_parents: bool = False  # redraw parent b (at most k times) while it is parent a
    count_io_in_penalty: bool = True  # the neuron count of the penalty includes I/O neurons
    # Beyond the paper (each default leaves the paper's algorithm and its random draws unchanged):
    # restart: after restart_patience epochs in which the population's best score has not risen by
    #   more than restart_min_delta, the next population is the restart_keep best networks plus
    #   random networks (0: never restart). The best network seen so far is kept either way.
    restart_patience: int = 0
    restart_min_delta: float = 0.0
    # restart a population that has not reached restart_below within this many epochs of its start
    #   (0: no limit): a slowly creeping population never trips restart_patience, and most
    #   populations that mill at all do so within 10-35 epochs (docs/beyond-the-paper.md)
    restart_every: int = 0
    # only a population whose best score is below restart_below restarts: one that already mills
    #   is refined instead (inf: any population restarts)
    restart_below: float = math.inf
    restart_keep: int = 0
    # fitness sharing by structure: parents are chosen by score / niche ** share_exponent, where the
    #   niche counts the population's networks with the same neurons and synapses (ids, ignoring
    #   parameters); scores are circliness-like (>= 0). 0: the paper's plain tournament on score.
    share_exponent: float = 0.0
    distinct_elites: bool = False  # elites are the num_best best *distinct* networks (copies skipped)
    # parameter steps: a neuron or synapse property mutation moves the value by a rounded normal
    #   step of sd param_step x (its range) (at least 1, kept in range) instead of redrawing it
    #   over the whole range; small steps polish a network that already mills. 0: redraw.
    param_step: float = 0.0

    def __post_init__(self) -> None:
        def whole(v: Any) -> bool:
            return isinstance(v, (int, np.integer)) and not isinstance(v, bool)

        def rate(v: Any) -> bool:
            return isinstance(v, (int, float)) and not isinstance(v, bool) and 0.0 <= v <= 1.0

        check(whole(self.population_size) and self.population_size >= 1, "optimizer.population_size",
              "an integer >= 1", self.population_size)
        for f in ("starting_nodes", "starting_edges", "num_mutations", "edge_redraws", "num_best",
                  "restart_patience", "restart_keep", "restart_every"):
            v = getattr(self, f)
            check(whole(v) and v >= 0, f"optimizer.{f}", "an integer >= 0", v)
        check(self.merge_rate == 0, "optimizer.merge_rate", "0 (network merging is not implemented)", self.merge_rate)
        check(self.multi_edges == 0, "optimizer.multi_edges",
              "0 (a network holds one synapse per ordered pair)", self.multi_edges)
        for f in ("crossover_rate", "mutation_rate", "tournament_size_factor", "tournament_best_net_factor",
                  "random_factor"):
            check(rate(getattr(self, f)), f"optimizer.{f}", "a number in [0, 1]", getattr(self, f))
        weights = [getattr(self, f"{m}_rate") for m in MUTATIONS]
        for m, w in zip(MUTATIONS, weights):
            check(isinstance(w, (int, float)) and math.isfinite(w) and w >= 0, f"optimizer.{m}_rate",
                  "a finite number >= 0", w)
        check(sum(weights) > 0 or self.num_mutations == 0 or self.mutation_rate == 0,
              "optimizer.add_node_rate..edge_param_rate", "at least one mutation weight > 0", weights)
        check(self.selection_type == "tournament", "optimizer.selection_type", "'tournament'", self.selection_type)
        check(self.crossover in CROSSOVERS, "optimizer.crossover", f"one of {list(CROSSOVERS)}", self.crossover)
        for f, names in (("node_mutations", NODE_PROPS), ("edge_mutations", EDGE_PROPS)):
            d = dict(getattr(self, f))
            check(set(d) <= set(names), f"optimizer.{f}", f"keys among {list(names)}", sorted(d))
            check(all(isinstance(w, (int, float)) and math.isfinite(w) and w >= 0 for w in d.values()),
                  f"optimizer.{f}", "finite weights >= 0", d)
        check(not dict(self.net_mutations), "optimizer.net_mutations",
              "{} (Caspian networks have no network properties)", dict(self.net_mutations))
        pen = list(self.penalty)
        # a penalty is per neuron / synapse, subtracted from a fitness in [0, 1]: one above 1 outweighs any
        # score, and one near the float range makes a network's penalised fitness -inf
        check(len(pen) == 2 and all(isinstance(p, (int, float)) and not isinstance(p, bool) and 0 <= p <= 1
                                    for p in pen),
              "optimizer.penalty", "[per neuron, per synapse], two numbers in [0, 1]", pen)
        check(self.num_best <= self.population_size, "optimizer.num_best",
              f"at most optimizer.population_size = {self.population_size}", self.num_best)
        check(isinstance(self.restart_below, (int, float)) and not isinstance(self.restart_below, bool)
              and not math.isnan(self.restart_below), "optimizer.restart_below", "a number (inf: no limit)",
              self.restart_below)
        for f in ("restart_min_delta", "share_exponent", "param_step"):
            v = getattr(self, f)
            check(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v >= 0,
                  f"optimizer.{f}", "a finite number >= 0", v)
        check(self.restart_keep <= self.population_size, "optimizer.restart_keep",
              f"at most optimizer.population_size = {self.population_size}", self.restart_keep)
        n_new = round_half_up(self.random_factor * self.population_size)
        check(self.num_best + n_new <= self.population_size, "optimizer.random_factor",
              f"room for the {self.num_best} elites: num_best + round(random_factor * P) <= P", self.random_factor)

    # plain Python containers: OmegaConf hands over its own mapping types
    @property
    def node_weights(self) -> dict[str, float]:
        return {k: float(v) for k, v in dict(self.node_mutations).items()}

    @property
    def edge_weights(self) -> dict[str, float]:
        return {k: float(v) for k, v in dict(self.edge_mutations).items()}


def round_half_up(x: float) -> int:
    """round() without banker's rounding, so 0.5 * P = 2.5 gives 3 as one expects."""
    return int(math.floor(x + 0.5))


def new_generator(seed: int) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(int(seed))))


# Scalar draws go through rng.random(): Generator.integers costs microseconds per scalar call,
# the EONS budget is milliseconds per epoch. The bias is below 2**-40 for Caspian's ranges.
def _randint(rng: np.random.Generator, lo: int, hi: int) -> int:
    """Uniform integer in [lo, hi] (inclusive)."""
    return lo + min(int(rng.random() * (hi - lo + 1)), hi - lo)


def _new_value(rng: np.random.Generator, value, bounds, step: float) -> int:
    """A mutated property: redrawn over its range (step 0, the paper's), or stepped from value."""
    lo, hi = bounds
    if step <= 0 or hi <= lo:
        return _randint(rng, lo, hi)
    d = int(round(rng.normal(0.0, step * (hi - lo))))
    if d == 0:
        d = 1 if rng.random() < 0.5 else -1
    return int(min(max(int(value) + d, lo), hi))


def _index(rng: np.random.Generator, n: int) -> int:
    return min(int(rng.random() * n), n - 1)


def _weighted(rng: np.random.Generator, names: tuple | list, weights: list[float]) -> Any:
    """One name chosen with probability proportional to its weight; None when all weights are 0."""
    cum = list(accumulate(weights))
    if not cum or cum[-1] <= 0:
        return None
    i = bisect_right(cum, rng.random() * cum[-1])
    while weights[min(i, len(names) - 1)] <= 0:  # guard against a draw landing on a zero-weight edge
        i -= 1
    return names[min(i, len(names) - 1)]


_SCALARS = frozenset({str, int, float, bool, type(None)})


def _json_copy(x: Any) -> Any:
    """Deep copy of JSON-like data; several times faster than copy.deepcopy, which dominated an epoch."""
    t = type(x)
    if t is dict:
        return {k: v if type(v) in _SCALARS else _json_copy(v) for k, v in x.items()}
    if t is list:
        return [v if type(v) in _SCALARS else _json_copy(v) for v in x]
    return x if t in _SCALARS else _copy.deepcopy(x)


def clone(net: Network, nodes: dict | None = None, edges: dict | None = None) -> Network:
    """Network.copy() (optionally with other nodes / edges), with the metadata copied by _json_copy."""
    new = Network.__new__(Network)
    new.nodes = {k: list(v) for k, v in net.nodes.items()} if nodes is None else nodes
    new.edges = {k: list(v) for k, v in net.edges.items()} if edges is None else edges
    new.inputs, new.outputs = list(net.inputs), list(net.outputs)
    new.properties = _json_copy(net.properties)
    new.network_values = _json_copy(net.network_values)
    new.associated_data = _json_copy(net.associated_data)
    new.params, new.source, new.next_id = net.params, net.source, net.next_id
    return new


# ------------------------------------------------------------------------------ scoring
def scores(networks: list[Network], fitness, penalty=(1e-7, 1e-7), count_io: bool = True) -> np.ndarray:
    """score = fitness - penalty[0] * neurons - penalty[1] * synapses; NaN fitness scores -inf."""
    f = np.asarray(fitness, dtype=float)
    if count_io:
        neurons = np.array([n.num_neurons for n in networks], dtype=float)
    else:
        neurons = np.array([n.num_neurons - len(n.inputs) - len(n.outputs) for n in networks], dtype=float)
    synapses = np.array([n.num_synapses for n in networks], dtype=float)
    s = f - float(penalty[0]) * neurons - float(penalty[1]) * synapses
    return np.where(np.isnan(s), -np.inf, s)


def ranking(score: np.ndarray) -> np.ndarray:
    """Indices best first; ties keep population order, so the result is deterministic."""
    return np.argsort(-np.asarray(score, dtype=float), kind="stable")


# ------------------------------------------------------------------------------ operators
def random_network(template: Network, rng: np.random.Generator, cfg: EONSConfig,
                   params: CaspianParams | None = None) -> Network:
    """Template + starting_nodes bare hidden neurons + starting_edges random synapses.

    Every property is uniform over the processor's inclusive range. A synapse's ordered pair is
    uniform over all neurons; a pair that already has a synapse (or a self-loop when those are
    off) is redrawn up to edge_redraws times, then that synapse is skipped.
    """
    params = params or template.params
    net = clone(template)
    nr, er = params.node_ranges(), params.edge_ranges()
    nlo = np.array([nr[p][0] for p in NODE_PROPS])
    nhi = np.array([nr[p][1] for p in NODE_PROPS])
    if cfg.randomize_template and net.nodes:
        vals = rng.integers(nlo, nhi + 1, size=(len(net.nodes), len(NODE_PROPS))).tolist()
        for nid, v in zip(list(net.nodes), vals):
            net.nodes[nid] = v
    for v in rng.integers(nlo, nhi + 1, size=(cfg.starting_nodes, len(NODE_PROPS))).tolist():
        net.add_node(*v)
    ids = list(net.nodes)
    if cfg.starting_edges and ids:
        elo = np.array([er[p][0] for p in EDGE_PROPS])
        ehi = np.array([er[p][1] for p in EDGE_PROPS])
        pairs = rng.integers(0, len(ids), size=(cfg.starting_edges, 2)).tolist()
        vals = rng.integers(elo, ehi + 1, size=(cfg.starting_edges, len(EDGE_PROPS))).tolist()
        for (i, j), v in zip(pairs, vals):
            pair = _free_pair(net, ids, rng, cfg, (ids[i], ids[j]))
            if pair is not None:
                net.edges[pair] = v
    return net


def _usable(net: Network, pair: tuple[int, int], cfg: EONSConfig) -> bool:
    return pair not in net.edges and (cfg.self_loops or pair[0] != pair[1])


def _free_pair(net: Network, ids: list[int], rng: np.random.Generator, cfg: EONSConfig,
               pair: tuple[int, int] | None = None) -> tuple[int, int] | None:
    """An ordered pair with no synapse yet, with at most edge_redraws redraws; None if none found."""
    n = len(ids)
    if pair is None:
        pair = (ids[_index(rng, n)], ids[_index(rng, n)])
    for _ in range(cfg.edge_redraws):
        if _usable(net, pair, cfg):
            return pair
        pair = (ids[_index(rng, n)], ids[_index(rng, n)])
    return pair if _usable(net, pair, cfg) else None


def mutate(net: Network, rng: np.random.Generator, cfg: EONSConfig,
           params: CaspianParams | None = None) -> str | None:
    """Apply one mutation in place, chosen by the *_rate weights.

    Returns the mutation's name, or None when the chosen one cannot apply (no hidden neuron to
    delete, no synapse, no free pair, no property weight); then the network is unchanged.
    Input and output neurons are never deleted, but their properties are redrawn like any other.
    """
    params = params or net.params
    kind = _weighted(rng, MUTATIONS, [cfg.add_node_rate, cfg.delete_node_rate, cfg.add_edge_rate,  # MUTATIONS'
                                      cfg.delete_edge_rate, cfg.node_param_rate, cfg.edge_param_rate])  # order
    if kind == "add_node":
        nr = params.node_ranges()
        net.add_node(*(_randint(rng, *nr[p]) for p in NODE_PROPS))
    elif kind == "delete_node":
        hidden = net.hidden_ids
        if not hidden:
            return None
        net.remove_node(hidden[_index(rng, len(hidden))])
    elif kind == "add_edge":
        ids = list(net.nodes)
        pair = _free_pair(net, ids, rng, cfg) if ids else None
        if pair is None:
            return None
        er = params.edge_ranges()
        net.edges[pair] = [_randint(rng, *er[p]) for p in EDGE_PROPS]
    elif kind == "delete_edge":
        if not net.edges:
            return None
        keys = list(net.edges)
        del net.edges[keys[_index(rng, len(keys))]]
    elif kind == "node_param":
        w = cfg.node_weights
        if not net.nodes or not any(v > 0 for v in w.values()):
            return None
        ids = list(net.nodes)
        nid = ids[_index(rng, len(ids))]
        prop = _weighted(rng, list(w), list(w.values()))
        k = NODE_PROPS.index(prop)
        net.nodes[nid][k] = _new_value(rng, net.nodes[nid][k], params.node_ranges()[prop], cfg.param_step)
    elif kind == "edge_param":
        w = cfg.edge_weights
        if not net.edges or not any(v > 0 for v in w.values()):
            return None
        keys = list(net.edges)
        key = keys[_index(rng, len(keys))]
        prop = _weighted(rng, list(w), list(w.values()))
        k = EDGE_PROPS.index(prop)
        net.edges[key][k] = _new_value(rng, net.edges[key][k], params.edge_ranges()[prop], cfg.param_step)
    return kind


def _assemble(primary: Network, p_hidden: set[int], other: Network, o_hidden: set[int]) -> Network:
    """A child with primary's I/O neurons, primary's p_hidden and other's o_hidden neurons.

    Other's neurons whose id is taken in the child get fresh ids; other's I/O ids map to
    primary's by position. The child's id counter runs past both parents' so no id is reused.
    """
    io = set(primary.inputs) | set(primary.outputs)
    p_side = io | p_hidden
    child = clone(primary,
                  nodes={i: list(v) for i, v in primary.nodes.items() if i in p_side},
                  edges={k: list(v) for k, v in primary.edges.items() if k[0] in p_side and k[1] in p_side})
    next_id = max(primary.next_id, other.next_id)
    remap = dict(zip(other.inputs, primary.inputs))
    remap.update(zip(other.outputs, primary.outputs))
    for i, v in other.nodes.items():
        if i in o_hidden:
            if i in child.nodes:
                remap[i] = next_id
                next_id += 1
            else:
                remap[i] = i
            child.nodes[remap[i]] = list(v)
    for (a, b), v in other.edges.items():
        if (a in o_hidden or b in o_hidden) and a in remap and b in remap:
            child.edges[(remap[a], remap[b])] = list(v)
    child.next_id = next_id
    return child


def crossover(a: Network, b: Network, rng: np.random.Generator, mode: str = "neat_split") -> tuple[Network, Network]:
    """Two children, each with one parent's I/O neurons and one part of each parent's hidden neurons."""
    if len(a.inputs) != len(b.inputs) or len(a.outputs) != len(b.outputs):
        raise ValueError(f"crossover: parents differ in inputs / outputs ({a!r}, {b!r})")
    ha, hb = a.hidden_ids, b.hidden_ids
    if mode == "neat_split":
        union = sorted(set(ha) | set(hb))
        k = min(int(rng.random() * (len(union) + 1)), len(union))
        cut = union[k] if k < len(union) else math.inf
        a_lo = {i for i in ha if i < cut}
        b_lo = {i for i in hb if i < cut}
        a_hi, b_hi = set(ha) - a_lo, set(hb) - b_lo
        return _assemble(a, a_lo, b, b_hi), _assemble(b, b_lo, a, a_hi)
    if mode == "random_partition":
        fa = rng.random(len(ha)) < 0.5
        fb = rng.random(len(hb)) < 0.5
        a1 = {i for i, f in zip(ha, fa) if f}
        b2 = {i for i, f in zip(hb, fb) if f}
        return _assemble(a, a1, b, set(hb) - b2), _assemble(b, b2, a, set(ha) - a1)
    raise ValueError(f"crossover: unknown mode {mode!r}; expected one of {list(CROSSOVERS)}")


def tournament(score: np.ndarray, rng: np.random.Generator, k: int, best_net_factor: float) -> int:
    """Index of the winner among k distinct members drawn uniformly.

    Members are sorted by score (best first, ties by population order); the i-th is taken with
    probability best_net_factor, else the next is tried; the last if none was taken.
    One pick of `Tournaments`, which an epoch builds once for all its picks.
    """
    return Tournaments(score, k, best_net_factor).pick(rng)


@njit(cache=True, nogil=True)
def _member_rank(u: np.ndarray, rank: np.ndarray, pool: np.ndarray, taken: np.ndarray, g: int) -> int:
    """The g-th best rank (0: the best) among the members that the draws u choose from pool.

    Partial Fisher-Yates: swap i with i + floor(u[i] * (n - i)), so the first len(u) entries of
    pool are the members; the swaps are undone afterwards, which leaves pool as it came
    (0..n-1) for the next pick at O(k) rather than O(n). The g-th best is found by marking the
    members' ranks in taken and counting from rank 0: about g * n / k steps, no sort.
    """
    n, k = pool.shape[0], u.shape[0]
    swapped = np.empty(k, np.int64)
    for i in range(k):
        j = i + min(int(u[i] * (n - i)), n - i - 1)
        swapped[i] = j
        pool[i], pool[j] = pool[j], pool[i]
    best = n
    for i in range(k):
        r = rank[pool[i]]
        best = min(best, r)
        taken[r] = True
    found = best
    if g > 0:
        seen = 0
        for r in range(best, n):
            if taken[r]:
                if seen == g:
                    found = r
                    break
                seen += 1
    for i in range(k - 1, -1, -1):
        taken[rank[pool[i]]] = False
        j = swapped[i]
        pool[i], pool[j] = pool[j], pool[i]
    return found


class Tournaments:
    """The tournaments of one epoch's scores: members ranked once, each pick O(k) compiled.

    A pick draws exactly what one sorted-list tournament draws, in the same order: k uniforms
    for the members, then one uniform per member tried (at most k - 1), so a seed gives the same
    parents as the list-per-pick version it replaced, at O(P log P + picks * k) instead of
    O(picks * P) Python steps.
    """

    def __init__(self, score, k: int, best_net_factor: float):
        score = np.asarray(score, dtype=float)
        n = len(score)
        if n == 0:  # the compiled pick does not check its indices
            raise ValueError("tournament: no networks to choose from")
        self.k = max(1, min(int(k), n))
        self.factor = best_net_factor
        self.order = ranking(score)  # rank -> index: best first, ties by population order
        self.rank = np.empty(n, np.int64)
        self.rank[self.order] = np.arange(n)
        self.pool = np.arange(n, dtype=np.int64)
        self.taken = np.zeros(n, np.bool_)

    def pick(self, rng: np.random.Generator) -> int:
        u = rng.random(self.k)
        g = 0  # the member taken: the first try whose draw is below the factor, else the last
        while g < self.k - 1 and not rng.random() < self.factor:
            g += 1
        return int(self.order[_member_rank(u, self.rank, self.pool, self.taken, g)])


def structure_key(net: Network) -> tuple:
    """Neuron ids and synapse pairs, ignoring every parameter."""
    return (tuple(sorted(net.nodes)), tuple(sorted(net.edges)))


def genotype_key(net: Network) -> tuple:
    """Everything selection and the simulator see: neurons and synapses with their parameters."""
    return (tuple(sorted((i, tuple(v)) for i, v in net.nodes.items())),
            tuple(sorted((k, tuple(v)) for k, v in net.edges.items())))


def shared_scores(networks: list[Network], score: np.ndarray, exponent: float) -> np.ndarray:
    """score / niche ** exponent, the niche counting the networks of the same structure."""
    keys = [structure_key(n) for n in networks]
    count: dict[tuple, int] = {}
    for k in keys:
        count[k] = count.get(k, 0) + 1
    niche = np.array([count[k] for k in keys], dtype=float)
    return np.asarray(score, dtype=float) / niche ** float(exponent)


def tournament_size(cfg: EONSConfig, n: int) -> int:
    return max(1, min(n, round_half_up(cfg.tournament_size_factor * n)))


@contextmanager
def _collector_paused():
    """Python's cycle collector off while a population is built, back as it was after.

    A generation is P networks of small dicts and lists, none in a cycle; with the collector on,
    every few hundred of them made it walk every container the process holds, which at
    P = 10,000 was half of next_population's time (bench/bench_eons.py).
    """
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def next_population(networks: list[Network], score: np.ndarray, rng: np.random.Generator, cfg: EONSConfig,
                    template: Network, params: CaspianParams | None = None) -> list[Network]:
    """The next generation: elites, then random newcomers, then offspring (drawn in that order)."""
    with _collector_paused():
        return _next_population(networks, score, rng, cfg, template, params)


def _next_population(networks: list[Network], score: np.ndarray, rng: np.random.Generator, cfg: EONSConfig,
                     template: Network, params: CaspianParams | None) -> list[Network]:
    P = cfg.population_size
    score = np.asarray(score, dtype=float)
    order = ranking(score)
    n_elite = min(cfg.num_best, len(networks), P)
    if cfg.distinct_elites:
        elites, seen = [], set()
        for i in order:
            if len(elites) == n_elite:
                break
            g = genotype_key(networks[i])
            if g not in seen:
                seen.add(g)
                elites.append(clone(networks[i]))
        n_elite = len(elites)
    else:
        elites = [clone(networks[i]) for i in order[:n_elite]]
    n_new = min(round_half_up(cfg.random_factor * P), P - n_elite)
    newcomers = [random_network(template, rng, cfg, params) for _ in range(n_new)]
    n_fill = P - n_elite - n_new
    k = tournament_size(cfg, len(networks))
    sc = shared_scores(networks, score, cfg.share_exponent) if cfg.share_exponent else score
    select = Tournaments(sc, k, cfg.tournament_best_net_factor)
    offspring: list[Network] = []
    while len(offspring) < n_fill:
        ia = select.pick(rng)
        ib = select.pick(rng)
        if cfg.distinct_parents and len(networks) > 1:
            for _ in range(k):
                if ib != ia:
                    break
                ib = select.pick(rng)
        a, b = networks[ia], networks[ib]
        if rng.random() < cfg.crossover_rate:
            children = list(crossover(a, b, rng, cfg.crossover))
        else:
            children = [clone(a), clone(b)]
        for child in children[: n_fill - len(offspring)]:
            if rng.random() < cfg.mutation_rate:
                for _ in range(cfg.num_mutations):
                    mutate(child, rng, cfg, params)
            offspring.append(child)
    return elites + newcomers + offspring


# ------------------------------------------------------------------------------ optimiser
def _template_network(template: Any, controller: Any) -> Network:
    """A Network given directly, else the template() of what was given, else 2 inputs / 4 outputs."""
    for src in (template, controller):
        if isinstance(src, Network):
            return src.copy()
        make = getattr(src, "template", None)
        if callable(make):
            net = make()
            if isinstance(net, Network):
                return net.copy()
    return Network.template(2, 4)


def _network_stats(prefix: str, net: Network, fitness: float, score: float) -> dict:
    return {
        f"{prefix}_neurons": net.num_neurons,
        f"{prefix}_synapses": net.num_synapses,
        f"{prefix}_score": float(score),
        f"{prefix}_fitness_raw": float(fitness),
    }


@optimizers.register("eons", EONSConfig)
class EONS(Optimizer):
    genome_kind = "network"
    """ask() -> the population (P networks); tell(networks, fitness) builds the next one."""

    def __init__(self, cfg: EONSConfig, controller: Any = None, seed: int = 0, output_dir: Path | None = None,
                 template: Any = None, **_):
        self.cfg = cfg
        self.template = _template_network(template, controller)
        self.params: CaspianParams = self.template.params
        self.rng = new_generator(seed)
        self.epoch = 0
        self.population = [random_network(self.template, self.rng, cfg, self.params)
                           for _ in range(cfg.population_size)]
        self._best: tuple[Network, float, float] | None = None  # (network, raw fitness, score)
        self._epoch_best: tuple[Network, float, float] | None = None
        self._epoch_sizes: dict[str, float] = {}
        self._run_best, self._stall, self.restarts = -math.inf, 0, 0  # restart bookkeeping
        self._age = 0  # epochs since the population started (restart_every)

    def ask(self) -> list[Network]:
        return list(self.population)

    def tell(self, networks: list[Network], fitness) -> None:
        networks = list(networks)
        fitness = np.asarray(fitness, dtype=float)
        if len(networks) != len(fitness):
            raise ValueError(f"eons.tell: {len(networks)} networks but {len(fitness)} fitness values")
        cfg = self.cfg
        score = scores(networks, fitness, cfg.penalty, cfg.count_io_in_penalty)
        i = int(ranking(score)[0])
        self._epoch_best = (networks[i], float(fitness[i]), float(score[i]))
        self._epoch_sizes = {"mean_neurons": float(np.mean([n.num_neurons for n in networks])),
                             "mean_synapses": float(np.mean([n.num_synapses for n in networks]))}
        if self._best is None or score[i] > self._best[2]:
            self._best = (clone(networks[i]), float(fitness[i]), float(score[i]))
        self.epoch += 1
        self._age += 1
        if cfg.restart_patience:
            if score[i] > self._run_best + cfg.restart_min_delta:
                self._run_best, self._stall = float(score[i]), 0
            else:
                self._stall += 1
            if self._stall >= cfg.restart_patience and score[i] < cfg.restart_below:
                self.population = self._restart(networks, score)
                return
        if cfg.restart_every and self._age >= cfg.restart_every and score[i] < cfg.restart_below:
            self.population = self._restart(networks, score)
            return
        self.population = next_population(networks, score, self.rng, cfg, self.template, self.params)

    def _restart(self, networks: list[Network], score: np.ndarray) -> list[Network]:
        """restart_keep best networks, then random networks; the stagnation count starts again."""
        cfg = self.cfg
        keep = [clone(networks[j]) for j in ranking(score)[: min(cfg.restart_keep, len(networks))]]
        self._run_best, self._stall, self._age = -math.inf, 0, 0
        self.restarts += 1
        return keep + [random_network(self.template, self.rng, cfg, self.params)
                       for _ in range(cfg.population_size - len(keep))]

    def stop(self) -> str | None:
        return None  # the experiment loop owns the epoch budget

    @property
    def best(self) -> tuple[Network, float] | None:
        """(network, raw fitness) of the best-scored network seen so far."""
        return None if self._best is None else (self._best[0], self._best[1])

    @property
    def best_score(self) -> float | None:
        return None if self._best is None else self._best[2]

    def epoch_stats(self) -> dict:
        out: dict[str, Any] = {}
        if self._epoch_best is not None:
            out.update(_network_stats("best", *self._epoch_best))
        if self._best is not None:
            out.update(_network_stats("best_so_far", *self._best))
        out.update(self._epoch_sizes)  # of the population just told
        if self.cfg.restart_patience or self.cfg.restart_every:
            out["restarts"] = self.restarts
        return out

    # Plain values (no swarmlab classes), field by field: Network.to_dict() would add its id-counter
    # key to Associated_Data, so a resumed run's networks would differ from the uninterrupted run's.
    def state(self) -> dict:
        def entry_state(entry):
            return None if entry is None else (network_state(entry[0]), entry[1], entry[2])

        return {
            "format": "swarmlab-eons-1",
            "epoch": self.epoch,
            "template": network_state(self.template),
            "population": [network_state(n) for n in self.population],
            "rng": self.rng.bit_generator.state,
            "best": entry_state(self._best),
            "epoch_best": entry_state(self._epoch_best),
            "epoch_sizes": dict(self._epoch_sizes),
            "restart": [self._run_best, self._stall, self.restarts, self._age],
        }

    def restore(self, state: dict) -> None:
        def entry(e):
            return None if e is None else (network_from_state(e[0]), float(e[1]), float(e[2]))

        if state.get("format") != "swarmlab-eons-1":
            raise ValueError(f"eons.restore: not an EONS state (format {state.get('format')!r})")
        self.template = network_from_state(state["template"])
        self.params = self.template.params
        self.population = [network_from_state(d) for d in state["population"]]
        self.rng = np.random.Generator(np.random.PCG64())
        self.rng.bit_generator.state = state["rng"]
        self._best = entry(state["best"])
        self._epoch_best = entry(state["epoch_best"])
        self._epoch_sizes = dict(state.get("epoch_sizes", {}))
        self.epoch = int(state["epoch"])
        run_best, stall, restarts, *age = state.get("restart", (-math.inf, 0, 0))
        self._run_best, self._stall, self.restarts = float(run_best), int(stall), int(restarts)
        self._age = int(age[0]) if age else 0


def network_state(net: Network) -> dict:
    """Every field of a Network as plain values, in insertion order (the draws depend on it)."""
    return {
        "nodes": [[i, list(v)] for i, v in net.nodes.items()],
        "edges": [[a, b, list(v)] for (a, b), v in net.edges.items()],
        "inputs": list(net.inputs),
        "outputs": list(net.outputs),
        "properties": _json_copy(net.properties),
        "network_values": _json_copy(net.network_values),
        "associated_data": _json_copy(net.associated_data),
        "params": net.params.to_dict(),
        "source": net.source,
        "next_id": net.next_id,
    }


def network_from_state(d: dict) -> Network:
    net = Network.__new__(Network)
    net.nodes = {int(i): [int(x) for x in v] for i, v in d["nodes"]}
    net.edges = {(int(a), int(b)): [int(x) for x in v] for a, b, v in d["edges"]}
    net.inputs, net.outputs = [int(i) for i in d["inputs"]], [int(i) for i in d["outputs"]]
    net.properties = _json_copy(d["properties"])
    net.network_values = _json_copy(d["network_values"])
    net.associated_data = _json_copy(d["associated_data"])
    net.params = CaspianParams.from_dict(d["params"])
    net.source = d["source"]
    net.next_id = int(d["next_id"])
    return net
