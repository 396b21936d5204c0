"""Quality diversity: an archive of the best controller of every behaviour, on pyribs.

Where CMA-ES and EONS climb one fitness, these fill a grid over the behaviour descriptors
(`swarmlab.components.descriptors`): each cell keeps the fittest candidate whose descriptors
fall in it. The experiment loop drives them through the same ask / tell as every optimiser;
`uses_descriptors` makes it pass each candidate's descriptors to `tell`.

pyribs does the work (`ribs.archives`, `ribs.emitters`, `ribs.schedulers.Scheduler`); an option
here only picks its archive and emitters:

    map_elites       GridArchive + GaussianEmitter (Mouret & Clune's MAP-Elites, Vassiliades's
                     isotropic Gaussian variation), seeded by a uniform random first batch
    cma_me           GridArchive + EvolutionStrategyEmitter, ranker 2imp (Fontaine et al., CMA-ME)
    cma_mae          GridArchive with a learning rate (soft thresholds) + EvolutionStrategyEmitter,
                     ranker imp, and a plain result archive (Fontaine & Nikolaidis, CMA-MAE)
    novelty          ProximityArchive (novelty search: a candidate joins when it lies farther than
                     `novelty_threshold` from its k nearest neighbours in behaviour space) +
                     GaussianEmitter; the result is also kept on a grid, for the same report
    map_elites_eons  MAP-Elites over spiking networks: the variation is EONS's mutations
    novelty_eons     novelty search over spiking networks, likewise

For networks the archive's solution is a number naming the network (pyribs stores arrays);
the networks themselves live beside it. The state of a checkpoint is plain data: pyribs'
objects are walked attribute by attribute (arrays, numbers, generator states), and a resume
lays them back over freshly built objects of the same config, so it continues bit for bit.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from swarmlab.core.contracts import Optimizer
from swarmlab.core.errors import ConfigError, check, check_finite
from swarmlab.core.registry import optimizers


def check_bins(bins: list, where: str = "optimizer.bins") -> None:
    check(len(bins) >= 1 and all(isinstance(b, int) and not isinstance(b, bool) and b >= 1 for b in bins), where,
          "one positive number of cells per descriptor dimension (or one for all)", list(bins))


@dataclass
class QDConfig:
    name: str = "map_elites"
    bins: list[int] = field(default_factory=lambda: [20, 20])  # cells per descriptor dimension; one number: every one
    batch_size: int = 100  # candidates per epoch, all emitters together
    emitters: int = 1  # pyribs emitters, batch_size // emitters candidates each
    lower: float = 0.0  # genes' bounds (vector genomes)
    upper: float = 1.0

    def __post_init__(self) -> None:
        check_bins(self.bins)
        check(not isinstance(self.emitters, bool) and self.emitters >= 1, "optimizer.emitters", "an integer >= 1",
              self.emitters)
        check(not isinstance(self.batch_size, bool) and self.batch_size >= self.emitters, "optimizer.batch_size",
              f"an integer >= optimizer.emitters = {self.emitters}", self.batch_size)
        check(self.batch_size % self.emitters == 0, "optimizer.batch_size",
              f"a multiple of optimizer.emitters = {self.emitters}", self.batch_size)
        check_finite("optimizer.lower", self.lower, "a finite bound", None)
        check_finite("optimizer.upper", self.upper, "a finite bound", None)
        check(self.lower < self.upper, "optimizer.lower", f"less than optimizer.upper = {self.upper}", self.lower)


@dataclass
class MapElitesConfig(QDConfig):
    name: str = "map_elites"
    sigma: float = 0.1  # Gaussian variation, in gene units

    def __post_init__(self) -> None:
        super().__post_init__()
        check_finite("optimizer.sigma", self.sigma, "a positive finite step", 0, low_open=True)


@dataclass
class CMAMEConfig(QDConfig):
    name: str = "cma_me"
    emitters: int = 5
    sigma0: float = 0.2  # each emitter's initial step size
    x0: float = 0.5  # each emitter's first mean, every gene (later restarts start from a random elite)

    def __post_init__(self) -> None:
        super().__post_init__()
        check_finite("optimizer.sigma0", self.sigma0, "a positive finite step size", 0, low_open=True)
        check_finite("optimizer.x0", self.x0, f"a mean in [{self.lower}, {self.upper}]", self.lower, self.upper)


@dataclass
class CMAMAEConfig(CMAMEConfig):
    name: str = "cma_mae"
    learning_rate: float = 0.01  # alpha: how fast a cell's threshold follows its elites
    threshold_min: float = 0.0  # a cell's first threshold: the lowest fitness worth keeping

    def __post_init__(self) -> None:
        super().__post_init__()
        check_finite("optimizer.learning_rate", self.learning_rate, "a rate in (0, 1]", 0, 1, low_open=True)
        check_finite("optimizer.threshold_min", self.threshold_min, "a finite fitness", None)


def check_novelty(cfg) -> None:
    """The novelty settings shared by the vector and the network novelty searches."""
    check(not isinstance(cfg.k_neighbors, bool) and cfg.k_neighbors >= 1, "optimizer.k_neighbors",
          "an integer >= 1", cfg.k_neighbors)
    check_finite("optimizer.novelty_threshold", cfg.novelty_threshold, "a positive finite distance", 0,
                 low_open=True)


@dataclass
class NoveltyConfig(MapElitesConfig):
    name: str = "novelty"
    k_neighbors: int = 15  # novelty: mean distance to the k nearest archived behaviours
    novelty_threshold: float = 0.05  # a candidate this novel joins the novelty archive (descriptor units)

    def __post_init__(self) -> None:
        super().__post_init__()
        check_novelty(self)


# ------------------------------------------------------------------------------ plain state
# pyribs' archives, emitters and schedulers as plain data: every attribute, recursively, with
# arrays copied, generators as their bit generator's state and callables left to the constructor
_SKIP = "__skip__"
_CODE = ("function", "method", "builtin_function_or_method", "partial", "module")


def capture(obj: Any, seen: set | None = None) -> Any:
    seen = set() if seen is None else seen
    if obj is None or isinstance(obj, (bool, int, float, str, np.generic)):
        return obj
    if isinstance(obj, np.ndarray):
        if obj.dtype == object:
            raise TypeError("an object array is not plain data")
        return obj.copy()
    if isinstance(obj, np.random.Generator):
        return {"__generator__": obj.bit_generator.state}
    if isinstance(obj, np.random.RandomState):
        return {"__randomstate__": list(obj.get_state())}
    if isinstance(obj, type) or type(obj).__name__ in _CODE or (callable(obj) and not hasattr(obj, "__dict__")):
        return _SKIP  # code, not state: the constructor makes it again
    if type(obj).__name__ in ("KDTree", "cKDTree"):
        return _SKIP  # derived from the archive's measures; rebuilt on restore (NoveltyMixin)
    if getattr(obj, "_not_captured", False):
        return _SKIP  # a swarmlab object an emitter points back to: it keeps its own state
    if id(obj) in seen:
        return _SKIP  # shared (an emitter's archive is the scheduler's): restored where first met
    if isinstance(obj, (list, tuple)):
        seen.add(id(obj))
        return {"__list__": [capture(x, seen) for x in obj]}
    if isinstance(obj, dict):
        seen.add(id(obj))
        return {"__map__": [[capture(k, seen), capture(v, seen)] for k, v in obj.items()]}
    attrs = getattr(obj, "__dict__", None)
    if attrs is None:
        return _SKIP
    seen.add(id(obj))
    return {"__object__": {k: capture(v, seen) for k, v in attrs.items()}}


def _restored(current: Any, saved: Any) -> Any:
    """`saved` laid over `current` (the same attribute of a freshly built object)."""
    if isinstance(saved, str) and saved == _SKIP:
        return current
    if isinstance(saved, dict):
        if "__generator__" in saved:
            current.bit_generator.state = saved["__generator__"]
            return current
        if "__randomstate__" in saved:
            current.set_state(tuple(saved["__randomstate__"]))
            return current
        if "__list__" in saved:
            items = saved["__list__"]
            old = list(current) if isinstance(current, (list, tuple)) and len(current) == len(items) else [None] * len(items)
            new = [_restored(o, s) for o, s in zip(old, items)]
            if isinstance(current, list):
                current[:] = new
                return current
            return type(current)(new) if isinstance(current, tuple) else new
        if "__map__" in saved:
            pairs = saved["__map__"]
            old = current if isinstance(current, dict) else {}
            out = {}
            for k, v in pairs:
                out[k if not isinstance(k, dict) else tuple(k["__list__"])] = _restored(old.get(k), v)
            if isinstance(current, dict):
                current.clear()
                current.update(out)
                return current
            return out
        if "__object__" in saved:
            restore_into(current, saved)
            return current
    if isinstance(saved, np.ndarray):
        return saved.copy()
    return saved


def restore_into(obj: Any, saved: dict) -> None:
    for k, v in saved["__object__"].items():
        setattr(obj, k, _restored(getattr(obj, k, None), v))


# ------------------------------------------------------------------------------ the optimisers
def _seeds(seed: int, k: int) -> list[int]:
    return [int(s) for s in np.random.SeedSequence(int(seed)).generate_state(k)]


class RibsQD(Optimizer):
    """One pyribs scheduler over an archive of the descriptor's grid (the base of every option)."""

    genome_kind = "vector"
    uses_descriptors = True

    def __init__(self, cfg: QDConfig, controller=None, seed: int = 0, descriptor=None, output_dir: Path | None = None,
                 **_):
        if descriptor is None or not getattr(descriptor, "names", ()):
            raise ConfigError(f"optimizer={cfg.name}: files candidates by their behaviour; pick a descriptor "
                              f"with measures (descriptor=swarm), not descriptor=none")
        try:
            import ribs  # noqa: F401  only when used
        except ImportError:
            raise ConfigError(f"optimizer={cfg.name}: needs pyribs, which is not installed; "
                              f"pip install 'swarmlab[qd]' (or: pip install ribs)") from None
        self.cfg = cfg
        self.names = tuple(descriptor.names)
        self.ranges = [tuple(map(float, r)) for r in descriptor.ranges]
        bins = list(cfg.bins)
        if len(bins) == 1:
            bins = bins * len(self.names)
        if len(bins) != len(self.names):
            raise ConfigError(f"optimizer.bins: expected one number of cells per descriptor dimension "
                              f"({len(self.names)}: {', '.join(self.names)}) or one for all, got {list(cfg.bins)}")
        self.bins = bins
        self.seed = int(seed)
        self.controller = controller
        self.epoch = 0
        self._build()
        self._asked: list = []

    # -- what each option builds (the same on a resume, before its state is laid over it) --
    def solution_dim(self) -> int:
        return int(self.controller.n_genes)

    def grid(self, seed: int, **kw):
        from ribs.archives import GridArchive

        return GridArchive(solution_dim=self.solution_dim(), dims=self.bins, ranges=self.ranges, seed=seed, **kw)

    def make_archive(self, seed: int):
        return self.grid(seed)

    def make_result_archive(self, seed: int):
        return None

    def make_emitters(self, archive, seeds: list[int]) -> list:
        raise NotImplementedError

    def _build(self) -> None:
        from ribs.schedulers import Scheduler

        seeds = _seeds(self.seed, self.cfg.emitters + 2)
        self.archive = self.make_archive(seeds[0])
        self.result_archive = self.make_result_archive(seeds[1])
        self.emitters = self.make_emitters(self.archive, seeds[2:])
        self.scheduler = Scheduler(self.archive, self.emitters, result_archive=self.result_archive)

    @property
    def result(self):
        """The archive a run reports: the result archive where the search keeps another."""
        return self.result_archive if self.result_archive is not None else self.archive

    # -- ask / tell ------------------------------------------------------------------
    def ask(self) -> list:
        solutions = self.scheduler.ask()
        return [self.genome_of(s) for s in solutions]

    def genome_of(self, solution: np.ndarray) -> Any:
        return np.array(solution, dtype=float)

    def tell(self, genomes, fitness, descriptors=None) -> None:
        fitness = np.asarray(fitness, dtype=float)
        if descriptors is None:
            raise ConfigError(f"optimizer={self.cfg.name}: the episode measured no descriptors (descriptor=none)")
        descriptors = np.asarray(descriptors, dtype=float)
        if descriptors.shape != (len(fitness), len(self.names)):
            raise ValueError(f"{self.cfg.name}.tell: descriptors of shape {descriptors.shape}, expected "
                             f"{(len(fitness), len(self.names))}")
        self.scheduler.tell(fitness, descriptors)
        self.epoch += 1
        self.after_tell()

    def after_tell(self) -> None:
        pass

    def stop(self) -> str | None:
        return None  # the experiment loop owns the epoch budget

    @property
    def best(self) -> tuple[Any, float] | None:
        elite = self.result.best_elite
        if elite is None:
            return None
        return self.genome_of(elite["solution"]), float(elite["objective"])

    def epoch_stats(self) -> dict:
        s = self.result.stats
        return {"archive_elites": int(s.num_elites), "archive_coverage": float(s.coverage),
                "qd_score": float(s.qd_score)}

    # -- the archive as a result ----------------------------------------------------------
    def archive_table(self) -> dict:
        """The result archive's elites: genomes (as JSON), fitness, descriptors and cells."""
        data = self.result.data(["solution", "objective", "measures", "index"])
        order = np.argsort(data["index"], kind="stable")
        return {
            "names": list(self.names), "ranges": [list(r) for r in self.ranges], "bins": list(self.bins),
            "fitness": np.asarray(data["objective"], dtype=float)[order],
            "descriptors": np.asarray(data["measures"], dtype=float)[order].reshape(len(order), len(self.names)),
            "cells": np.asarray(data["index"], dtype=np.int64)[order],
            "genomes": [self.controller.genome_to_json(self.genome_of(data["solution"][i])) for i in order],
        }

    # -- checkpoint: plain data --------------------------------------------------------
    def state(self) -> dict:
        return {"format": f"swarmlab-qd-1:{self.cfg.name}", "epoch": self.epoch,
                "scheduler": capture(self.scheduler), **self.extra_state()}

    def extra_state(self) -> dict:
        return {}

    def restore(self, state: dict) -> None:
        if state.get("format") != f"swarmlab-qd-1:{self.cfg.name}":
            raise ValueError(f"{self.cfg.name}.restore: not this optimiser's state (format {state.get('format')!r})")
        self._build()
        restore_into(self.scheduler, state["scheduler"])
        self.epoch = int(state["epoch"])
        self.restore_extra(state)

    def restore_extra(self, state: dict) -> None:
        pass


def _gaussian(archive, cfg, seeds, lower, upper, x0, initial=None):
    from ribs.emitters import GaussianEmitter

    per = cfg.batch_size // cfg.emitters
    bounds = [(lower, upper)] * len(x0)
    return [GaussianEmitter(archive, sigma=cfg.sigma, x0=x0 if initial is None else None,
                            initial_solutions=None if initial is None else initial[k],
                            bounds=bounds, batch_size=per, seed=s) for k, s in enumerate(seeds)]


@optimizers.register("map_elites", MapElitesConfig)
class MapElites(RibsQD):
    def make_emitters(self, archive, seeds):
        n = self.solution_dim()
        rng = np.random.default_rng(seeds[0])
        per = self.cfg.batch_size // self.cfg.emitters
        # the first batch is uniform over the genes' box, as MAP-Elites starts
        initial = rng.uniform(self.cfg.lower, self.cfg.upper, size=(self.cfg.emitters, per, n))
        return _gaussian(archive, self.cfg, seeds, self.cfg.lower, self.cfg.upper,
                         np.full(n, (self.cfg.lower + self.cfg.upper) / 2), initial)


@optimizers.register("cma_me", CMAMEConfig)
class CMAME(RibsQD):
    ranker = "2imp"
    selection_rule = "filter"
    restart_rule = "no_improvement"

    def make_emitters(self, archive, seeds):
        from ribs.emitters import EvolutionStrategyEmitter

        n = self.solution_dim()
        per = self.cfg.batch_size // self.cfg.emitters
        return [EvolutionStrategyEmitter(archive, x0=np.full(n, self.cfg.x0), sigma0=self.cfg.sigma0, ranker=self.ranker,
                                         selection_rule=self.selection_rule, restart_rule=self.restart_rule,
                                         bounds=[(self.cfg.lower, self.cfg.upper)] * n, batch_size=per, seed=s)
                for s in seeds]


@optimizers.register("cma_mae", CMAMAEConfig)
class CMAMAE(CMAME):
    ranker = "imp"
    selection_rule = "mu"
    restart_rule = "basic"

    def make_archive(self, seed):
        return self.grid(seed, learning_rate=self.cfg.learning_rate, threshold_min=self.cfg.threshold_min)

    def make_result_archive(self, seed):
        return self.grid(seed)


class NoveltyMixin:
    def make_archive(self, seed):
        from ribs.archives import ProximityArchive

        return ProximityArchive(solution_dim=self.solution_dim(), measure_dim=len(self.names),
                                k_neighbors=self.cfg.k_neighbors, novelty_threshold=self.cfg.novelty_threshold,
                                seed=seed)

    def make_result_archive(self, seed):
        return self.grid(seed)

    def epoch_stats(self) -> dict:
        return {**super().epoch_stats(), "novelty_archive": int(len(self.archive))}

    def restore(self, state: dict) -> None:
        from scipy.spatial import KDTree

        super().restore(state)
        # the neighbour tree is derived from the archived measures: built again as pyribs builds it
        a = self.archive
        a._cur_kd_tree = KDTree(a._store.data("measures"), **a._kdtree_kwargs)


@optimizers.register("novelty", NoveltyConfig)
class Novelty(NoveltyMixin, MapElites):
    pass


# ------------------------------------------------------------------------------ networks
@dataclass
class NetworkQDConfig:
    name: str = "map_elites_eons"
    bins: list[int] = field(default_factory=lambda: [20, 20])
    batch_size: int = 100
    emitters: int = 1
    mutations: int = 1  # EONS mutations applied to a copy of a sampled elite to make a child
    # EONS's operators and their rates (optimizer=eons's settings: starting network, mutation weights)
    eons: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_bins(self.bins)
        check(not isinstance(self.emitters, bool) and self.emitters >= 1, "optimizer.emitters", "an integer >= 1",
              self.emitters)
        check(not isinstance(self.batch_size, bool) and self.batch_size >= self.emitters
              and self.batch_size % self.emitters == 0, "optimizer.batch_size",
              f"a positive multiple of optimizer.emitters = {self.emitters}", self.batch_size)
        check(not isinstance(self.mutations, bool) and self.mutations >= 1, "optimizer.mutations", "an integer >= 1",
              self.mutations)
        from swarmlab.components.optimizers.eons import EONSConfig

        try:
            EONSConfig(**dict(self.eons))
        except TypeError as exc:
            raise ConfigError(f"optimizer.eons: {exc}") from None


@dataclass
class NetworkNoveltyConfig(NetworkQDConfig):
    name: str = "novelty_eons"
    k_neighbors: int = 15
    novelty_threshold: float = 0.05

    def __post_init__(self) -> None:
        super().__post_init__()
        check_novelty(self)


def _eons_emitter_class():
    from ribs.emitters import EmitterBase

    class EONSEmitter(EmitterBase):
        """EONS's variation as a pyribs emitter: a child is a copy of a uniformly sampled elite
        with `mutations` EONS mutations; while the archive is empty, EONS's random networks."""

        def __init__(self, archive, owner, batch_size: int, seed: int):
            super().__init__(archive, solution_dim=1, bounds=None, lower_bounds=None, upper_bounds=None)
            self.owner = owner
            self.batch_size = batch_size
            self.rng = np.random.default_rng(seed)

        def ask(self):
            from swarmlab.components.optimizers.eons import clone, mutate, random_network

            o = self.owner
            if self.archive.empty:
                nets = [random_network(o.template, self.rng, o.eons_cfg, o.params) for _ in range(self.batch_size)]
            else:
                parents = self.archive.sample_elites(self.batch_size)["solution"][:, 0]
                nets = []
                for p in parents:
                    child = clone(o.networks[int(p)])
                    for _ in range(o.cfg.mutations):
                        mutate(child, self.rng, o.eons_cfg, o.params)
                    nets.append(child)
            return np.array([[o.keep(n)] for n in nets], dtype=float)

        def tell(self, solution, objective, measures, add_info, **fields):
            pass

    return EONSEmitter


class NetworkQD(RibsQD):
    """The archive's solution is a network's number; the networks live in `networks`."""

    genome_kind = "network"
    _not_captured = True  # the emitters point back here (`capture`)

    def __init__(self, cfg, controller=None, seed: int = 0, descriptor=None, template=None, **kw):
        from swarmlab.components.optimizers.eons import EONSConfig, _template_network

        self.eons_cfg = EONSConfig(**dict(cfg.eons))
        self.template = _template_network(template, controller)
        self.params = self.template.params
        self.networks: dict[int, Any] = {}
        self.next_id = 0
        super().__init__(cfg, controller=controller, seed=seed, descriptor=descriptor, **kw)

    def solution_dim(self) -> int:
        return 1

    def keep(self, net) -> int:
        i = self.next_id
        self.networks[i] = net
        self.next_id += 1
        return i

    def make_emitters(self, archive, seeds):
        cls = _eons_emitter_class()
        per = self.cfg.batch_size // self.cfg.emitters
        return [cls(archive, self, per, s) for s in seeds]

    def genome_of(self, solution):
        return self.networks[int(np.asarray(solution).reshape(-1)[0])]

    def after_tell(self) -> None:
        # only archived networks can be parents or results: forget the rest
        alive = {int(i) for a in (self.archive, self.result) for i in a.data("solution")[:, 0]}
        self.networks = {i: n for i, n in self.networks.items() if i in alive}

    def extra_state(self) -> dict:
        from swarmlab.components.optimizers.eons import network_state

        return {"networks": [[i, network_state(n)] for i, n in self.networks.items()], "next_id": self.next_id}

    def restore_extra(self, state: dict) -> None:
        from swarmlab.components.optimizers.eons import network_from_state

        self.networks = {int(i): network_from_state(d) for i, d in state["networks"]}
        self.next_id = int(state["next_id"])

    def restore(self, state: dict) -> None:
        self.networks, self.next_id = {}, 0
        super().restore(state)
        for e in self.emitters:  # the emitters' owner is this optimiser, not a saved copy
            e.owner = self


@optimizers.register("map_elites_eons", NetworkQDConfig)
class MapElitesEONS(NetworkQD):
    pass


@optimizers.register("novelty_eons", NetworkNoveltyConfig)
class NoveltyEONS(NoveltyMixin, NetworkQD):
    pass
