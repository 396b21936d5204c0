"""EONS, then CMA-ES on the parameters of the structure it found (`optimizer=eons_cma`).

EONS finds a network that mills; its parameters are integers redrawn or stepped one at a
time, so polishing a network that already mills is slow, and a score on one training spawn
says little about the others (docs/learning-speed.md). This optimiser runs in two phases:

  explore  EONS (every field of `EONSConfig`), on the run's training spawns, until a network's
           fitness reaches `refine_from`;
  refine   the structure of the best network so far is fixed and pycma's CMA-ES searches its
           live parameters (neuron thresholds and leaks, synapse weights and delays, as
           chosen by `refine_props`) as one vector in the processor's integer units, each
           rounded and clipped to its range. Every candidate of a refining epoch is scored on
           `refine_spawns` more training spawns drawn afresh each epoch from
           `spawns.train_pool` (`Optimizer.extra_spawns`), so CMA-ES ranks the candidates by
           their mean over several spawns instead of spawn 0 alone; the rounded mean of the
           search distribution is scored as one more candidate, since the mean of a converging
           CMA-ES is usually better than any of its samples.

After `refine_epochs` refining epochs it explores again, from EONS's population with the
refined centre in it, for at least as many epochs, then refines the best network EONS has
then: structure search and parameter search take turns. When pycma stops first (its step
sizes or the fitness stopped changing) the search starts again around its centre with the
first step size; `refinements` counts the starts.
The run's best is chosen as for any optimiser: on the validation spawns where there are any
(`spawns.validation`), so a candidate that is lucky on one epoch's draw is not the result.

Every random choice comes from the EONS generator or pycma's (seeded from the run seed and
the refinement's number), and `state()` holds both, so a resumed run continues exactly.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from swarmlab.components.optimizers.cmaes import es_state, import_cma, pycma_seed, restore_es
from swarmlab.components.optimizers.eons import (
    EDGE_PROPS,
    EONS,
    NODE_PROPS,
    EONSConfig,
    _network_stats,
    clone,
    network_from_state,
    network_state,
)
from swarmlab.core.contracts import Optimizer
from swarmlab.core.errors import check
from swarmlab.core.registry import optimizers
from swarmlab.snn.network import Network

PROPS = ("Threshold", "Leak", "Weight", "Delay")  # neuron Threshold, Leak; synapse Weight, Delay


@dataclass
class EONSCMAConfig(EONSConfig):
    """EONS's fields (the explore phase), then the refine phase's."""

    name: str = "eons_cma"
    refine_from: float = 0.95  # a network's fitness that ends exploring (the training spawns' mean)
    refine_sigma: float = 0.03  # CMA-ES's first step size, as a share of each property's range
    refine_popsize: int = 0  # CMA-ES candidates an epoch (0: pycma's default, 4 + 3 ln n), plus the mean
    refine_spawns: int = 5  # more training spawns each refining epoch, fresh from spawns.train_pool
    # 0: refine to the end of the run. n > 0: after n refining epochs go back to exploring (the
    #   refined mean joins EONS's population) for at least n epochs, then refine again, and so on
    refine_epochs: int = 30
    # the parameters refined: neuron Threshold / Leak, synapse Weight / Delay (Delay: the synapse's)
    refine_props: list[str] = field(default_factory=lambda: ["Threshold", "Leak", "Weight", "Delay"])

    def __post_init__(self) -> None:
        super().__post_init__()
        check(isinstance(self.refine_from, (int, float)) and not isinstance(self.refine_from, bool)
              and math.isfinite(self.refine_from), "optimizer.refine_from", "a finite fitness", self.refine_from)
        check(isinstance(self.refine_sigma, (int, float)) and 0 < self.refine_sigma <= 1, "optimizer.refine_sigma",
              "a share of each range in (0, 1]", self.refine_sigma)
        for f in ("refine_popsize", "refine_spawns", "refine_epochs"):
            v = getattr(self, f)
            check(isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 10_000, f"optimizer.{f}",
                  "an integer in [0, 10000]", v)
        check(self.refine_popsize != 1, "optimizer.refine_popsize", "0 (pycma's default) or at least 2",
              self.refine_popsize)
        props = list(self.refine_props)
        check(props and set(props) <= set(PROPS) and len(set(props)) == len(props), "optimizer.refine_props",
              f"distinct names among {list(PROPS)}", props)


class _Layout:
    """Where each refined parameter of one network lives: (neuron or synapse key, position)."""

    def __init__(self, net: Network, props: list[str]):
        nodes, edges = net.live_graph()
        nr, er = net.params.node_ranges(), net.params.edge_ranges()
        self.slots: list[tuple[str, Any, int]] = []
        lo, hi = [], []
        for prop in props:
            if prop in ("Threshold", "Leak"):
                k, (a, b) = NODE_PROPS.index(prop), nr[prop]
                keys = [("node", nid) for nid in sorted(nodes)]
            else:
                k, (a, b) = EDGE_PROPS.index(prop), er[prop]
                keys = [("edge", pair) for pair in sorted(edges)]
            if b <= a:  # a fixed property (e.g. Caspian's axon delay) has nothing to search
                continue
            for kind, key in keys:
                self.slots.append((kind, key, k))
                lo.append(a)
                hi.append(b)
        self.lo, self.hi = np.array(lo, dtype=float), np.array(hi, dtype=float)

    def values(self, net: Network) -> np.ndarray:
        return np.array([(net.nodes[key] if kind == "node" else net.edges[key])[k] for kind, key, k in self.slots],
                        dtype=float)

    def network(self, base: Network, x) -> Network:
        """`base` with the refined parameters set from x, rounded and clipped to their ranges."""
        v = np.clip(np.rint(np.asarray(x, dtype=float)), self.lo, self.hi).astype(np.int64).tolist()
        net = clone(base)
        for (kind, key, k), value in zip(self.slots, v):
            (net.nodes[key] if kind == "node" else net.edges[key])[k] = int(value)
        return net


@optimizers.register("eons_cma", EONSCMAConfig)
class EONSCMA(Optimizer):
    """ask() -> EONS's population, or CMA-ES's candidates on the fixed structure plus its mean."""

    genome_kind = "network"

    def __init__(self, cfg: EONSCMAConfig, controller: Any = None, seed: int = 0, output_dir: Path | None = None,
                 template: Any = None, **_):
        self.cfg = cfg
        self.seed = int(seed)
        self.eons = EONS(cfg, controller=controller, seed=seed, template=template)
        self.max_extra_spawns = int(cfg.refine_spawns)
        self.phase = "explore"
        self.refinements = 0  # CMA-ES starts so far
        self._phase_epochs = 0  # epochs in the current phase
        self.base: Network | None = None  # the structure being refined (its parameters: the start)
        self.layout: _Layout | None = None
        self.es = None
        self._asked: list[np.ndarray] = []
        self._best: tuple[Network, float] | None = None  # the best refined network so far (raw fitness)
        self._epoch_sigma = math.nan
        self._epoch_best: tuple[Network, float] | None = None  # this refining epoch's best candidate

    # -- the refine phase's search ----------------------------------------------------------
    def _options(self) -> dict:
        lay = self.layout
        opts = {
            "bounds": [list(lay.lo - 0.5), list(lay.hi + 0.5)],  # each integer value gets a unit-wide share
            "CMA_stds": list(lay.hi - lay.lo),  # a step size of refine_sigma of each range
            "integer_variables": list(range(len(lay.slots))),  # pycma keeps a rounding-scale step for them
            "seed": pycma_seed(self.seed * 1000 + self.refinements),
            "verbose": -9,
            "verb_log": 0,
            "maxiter": np.inf,  # the experiment loop owns the budget
        }
        if self.cfg.refine_popsize:
            opts["popsize"] = self.cfg.refine_popsize
        return opts

    def _start(self, base: Network) -> None:
        """A fresh CMA-ES around base's parameters."""
        cma = import_cma()
        self.base = clone(base)
        self.layout = _Layout(self.base, list(self.cfg.refine_props))
        self.refinements += 1
        self.phase, self._phase_epochs = "refine", 0
        # base's own values are the first mean, scored as a refining candidate: its explore
        # fitness (fewer spawns) is not compared with refined ones
        if not self.layout.slots:  # nothing to refine (no live synapse): keep exploring
            self.phase, self.es = "explore", None
            return
        self.es = cma.CMAEvolutionStrategy(list(self.layout.values(self.base)), float(self.cfg.refine_sigma),
                                           self._options())

    @property
    def extra_spawns(self) -> int:
        return self.cfg.refine_spawns if self.phase == "refine" else 0

    def ask(self) -> list[Network]:
        if self.phase == "explore":
            return self.eons.ask()
        self._asked = [np.asarray(x, dtype=float) for x in self.es.ask()]
        return [self.layout.network(self.base, x) for x in self._asked] + [
            self.layout.network(self.base, self.es.mean)]

    def tell(self, networks: list[Network], fitness) -> None:
        fitness = np.asarray(fitness, dtype=float)
        if self.phase == "explore":
            self.eons.tell(networks, fitness)
            self._phase_epochs += 1
            i = int(np.nanargmax(fitness)) if np.isfinite(fitness).any() else 0
            self._epoch_sigma = math.nan
            explored = self.refinements == 0 or self._phase_epochs >= self.cfg.refine_epochs
            if fitness[i] >= self.cfg.refine_from and explored:
                self._epoch_best = None  # this epoch explored: its history line is EONS's
                self._start(networks[i])
            return
        n = len(self._asked)
        if len(networks) != n + 1 or len(fitness) != n + 1:
            raise ValueError(f"eons_cma.tell: {len(networks)} networks for {n} CMA-ES candidates and their mean")
        # pycma minimises; a non-finite score (a failed episode) ranks last
        told = np.where(np.isfinite(fitness[:n]), -fitness[:n], np.inf)
        self.es.tell(self._asked, list(told))
        self._epoch_sigma = float(self.es.sigma)
        self.eons.epoch += 1
        i = int(np.nanargmax(fitness)) if np.isfinite(fitness).any() else 0
        self._epoch_best = (networks[i], float(fitness[i]))
        if self._best is None or fitness[i] > self._best[1]:
            self._best = (clone(networks[i]), float(fitness[i]))
        self._phase_epochs += 1
        mean = networks[-1]  # the distribution's centre: the search's estimate, not a lucky draw
        if self.cfg.refine_epochs and self._phase_epochs >= self.cfg.refine_epochs:
            # back to structure search, from EONS's population with the refined network in it
            self.eons.population[-1] = clone(mean)
            self.phase, self._phase_epochs, self.es = "explore", 0, None
        elif self.es.stop():  # converged or flat: start again around the centre with the first step size
            self._start(mean)

    def stop(self) -> str | None:
        return None  # the experiment loop owns the budget

    @property
    def best(self) -> tuple[Network, float] | None:
        """(network, raw fitness): the best refined network, else EONS's best.

        Refining epochs score on more spawns than exploring ones, so fitness values of the two
        phases are not compared: once refining has started its best is the result."""
        return self._best if self._best is not None else self.eons.best

    def epoch_stats(self) -> dict:
        refining = self.phase == "refine" and self._epoch_best is not None
        out = {} if refining else dict(self.eons.epoch_stats())
        if refining:  # the epoch's and the run's best are refined networks, with EONS's keys
            pen = self.cfg.penalty
            for prefix, (net, fit) in (("best", self._epoch_best), ("best_so_far", self._best)):
                out.update(_network_stats(prefix, net, fit, fit - pen[0] * net.num_neurons - pen[1] * net.num_synapses))
        out["refining"] = int(refining)
        out["refinements"] = self.refinements
        if refining:
            out["refine_sigma"] = self._epoch_sigma
            out["refined_parameters"] = len(self.layout.slots)
        return out

    # -- resume ---------------------------------------------------------------------------------
    def state(self) -> dict:
        return {
            "format": "swarmlab-eons-cma-1",
            "eons": self.eons.state(),
            "phase": self.phase,
            "refinements": self.refinements,
            "phase_epochs": self._phase_epochs,
            "base": None if self.base is None else network_state(self.base),
            "es": None if self.es is None else es_state(self.es),
            "np_global": np.random.get_state(),  # pycma samples through numpy's global generator
            "best": None if self._best is None else (network_state(self._best[0]), self._best[1]),
            "epoch_sigma": self._epoch_sigma,
            "epoch_best": None if self._epoch_best is None else (network_state(self._epoch_best[0]),
                                                                 self._epoch_best[1]),
        }

    def restore(self, state: dict) -> None:
        if state.get("format") != "swarmlab-eons-cma-1":
            raise ValueError(f"eons_cma.restore: not an EONS-CMA state (format {state.get('format')!r})")
        self.eons.restore(state["eons"])
        self.phase = str(state["phase"])
        best = state["best"]
        self._best = None if best is None else (network_from_state(best[0]), float(best[1]))
        self._epoch_sigma = float(state["epoch_sigma"])
        self.es, self.base, self.layout = None, None, None
        if state["base"] is not None:
            # rebuild the strategy this refinement started with, then read the saved one onto it
            self.refinements = int(state["refinements"]) - 1
            self._start(network_from_state(state["base"]))
            self._best = None if best is None else (network_from_state(best[0]), float(best[1]))
            self.phase = str(state["phase"])
            if state["es"] is not None:
                self.es = restore_es(self.es, state["es"])
        self.refinements = int(state["refinements"])
        self._phase_epochs = int(state["phase_epochs"])
        eb = state["epoch_best"]
        self._epoch_best = None if eb is None else (network_from_state(eb[0]), float(eb[1]))
        np.random.set_state(state["np_global"])
