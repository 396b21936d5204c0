"""The spawn sets: which spawns a run is trained on, selected on and judged on (`spawns.*`).

One place for every spawn a run simulates, each set a list of spawn seeds or an inclusive
range written `first..last`:

  spawns.train       the fixed training spawns, every epoch ([0], the paper's); the fitness the
                     optimiser is told is the candidate's mean over the epoch's training spawns
  spawns.per_epoch   k > 0: each epoch also trains on k spawns drawn afresh, without replacement,
                     from `spawns.train_pool` (1000..1999); the draw depends only on (run seed,
                     epoch), so a resumed run sees the same spawns
  spawns.validation  the selection spawns (none by default: then selection uses the training
                     score). Each epoch the `validate_top` best candidates by training score
                     (those of them scoring at least `validate_min`) are scored on every
                     validation spawn; the run's best is the candidate with the highest
                     validation score, and `patience`, a sweep's objective and racing read it
  spawns.race        racing: the validated candidates are ranked by their mean over the
                     training and validation spawns, the others below them, so an elite never
                     mills on the training spawns alone
  spawns.test        the held-out spawns (1..100): scored once, at the end, on the run's best.
                     Fixed: it does not move with the training spawns, and nothing inside a
                     run or a sweep reads it. Empty: no test scoring

Sets that share a spawn are refused in one line naming both (the pool counts as training).

Episodes are deterministic, so a candidate the kernel would see exactly as one scored in this
epoch or the one before (an elite, an unmutated copy, a genome that rounds to the same actions)
on the same spawns gets that score again instead of a second simulation (`ScoreCache`,
`cache_scores`; the key is the candidate's own kernel parameters). Episode counts and budgets
still count every evaluation, so a run's course and results are the same with or without it.
"""
from __future__ import annotations

import hashlib
import math
import re
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any, NamedTuple

import numpy as np

from swarmlab.core.errors import ConfigError, check

SETS = ("train", "train_pool", "validation", "test")
MAX_SET = 100_000  # spawns in one set: each is one episode per scored candidate
_EPOCH_SALT = 0x5BA1
_RANGE = re.compile(r"^\s*(\d+)\s*\.\.\s*(\d+)\s*$")
# keys of earlier versions, and where their meaning lives now
MOVED = {"world.spawn_seeds": "spawns.train", "spawns.race_top": "spawns.validate_top with spawns.race=true",
         "spawns.race_min": "spawns.validate_min", "spawns.race_spawns": "spawns.validation (a set)", "spawns_per_epoch": "spawns.per_epoch",
         "eval_seeds": "spawns.test (a set: 1..100)", "race_top": "spawns.validate_top with spawns.race=true",
         "race_min": "spawns.validate_min", "race_spawns": "spawns.validation (a set)",
         "race_fixed": "spawns.validation (always fixed)"}


def spawn_set(value: Any, key: str) -> list[int]:
    """The spawn seeds of a set as written in the config: a list, one seed, `first..last`, or empty."""
    if value is None or value == "" or (isinstance(value, (list, tuple)) and not value):
        return []
    if isinstance(value, str):
        m = _RANGE.match(value)
        if not m:
            raise ConfigError(f"{key}: expected a list of spawn seeds or a range first..last, got {value!r}")
        first, last = int(m.group(1)), int(m.group(2))
        check(first <= last, key, "a range first..last with first <= last", value)
        check(last < 2**63, key, "spawn seeds in [0, 2**63)", value)
        check(last - first + 1 <= MAX_SET, key, f"at most {MAX_SET} spawns", value)
        return list(range(first, last + 1))
    items = list(value) if isinstance(value, (list, tuple)) else [value]
    ok = all(not isinstance(s, bool) and isinstance(s, (int, float)) and math.isfinite(s) and s == int(s)
             and 0 <= s < 2**63 for s in items)
    check(ok, key, "spawn seeds: integers in [0, 2**63), a list or a range first..last", value)
    check(len(items) <= MAX_SET, key, f"at most {MAX_SET} spawns", f"{len(items)} spawns")
    seeds = [int(s) for s in items]
    check(len(set(seeds)) == len(seeds), key, "distinct spawn seeds", value)
    return seeds


def _refuse_overlaps(sets: dict[str, list[int]], pairs: list[tuple[str, str]], why: str = "") -> None:
    for a, b in pairs:
        shared = sorted(set(sets[a]) & set(sets[b]))
        if shared:
            more = f" and {len(shared) - 1} more" if len(shared) > 1 else ""
            raise ConfigError(f"spawns.{a} and spawns.{b} overlap (both hold spawn {shared[0]}{more}){why}; "
                              f"a spawn belongs to one set")


def _brief(seeds: list[int]) -> str:
    if len(seeds) > 2 and seeds == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}..{seeds[-1]}"
    return ",".join(str(s) for s in seeds)


@dataclass
class SpawnsConfig:
    """`spawns` in conf/config.yaml: the training, validation and test sets (module docstring)."""

    train: Any = field(default_factory=lambda: [0])
    per_epoch: int = 0
    train_pool: Any = "1000..1999"
    validation: Any = field(default_factory=list)
    validate_top: int = 1
    validate_min: float = 0.0
    race: bool = False
    test: Any = "1..100"

    def __post_init__(self) -> None:
        sets = {name: spawn_set(getattr(self, name), f"spawns.{name}") for name in SETS}
        check(len(sets["train"]) >= 1, "spawns.train", "at least one training spawn", self.train)
        check(isinstance(self.per_epoch, int) and self.per_epoch >= 0, "spawns.per_epoch",
              "a non-negative integer", self.per_epoch)
        check(isinstance(self.validate_top, int) and self.validate_top >= 1, "spawns.validate_top",
              "a positive integer", self.validate_top)
        check(isinstance(self.validate_min, (int, float)) and math.isfinite(self.validate_min), "spawns.validate_min",
              "a finite number", self.validate_min)
        free = len(set(sets["train_pool"]) - set(sets["train"]))
        check(self.per_epoch <= free, "spawns.per_epoch",
              f"at most the {free} spawns of spawns.train_pool outside spawns.train", self.per_epoch)
        check(not self.race or sets["validation"], "spawns.race", "a validation set to race on (spawns.validation)",
              self.race)
        pairs = [("train", "validation"), ("train", "test"), ("validation", "test")]
        if self.per_epoch:
            pairs += [("train_pool", "validation"), ("train_pool", "test")]
        _refuse_overlaps(sets, pairs)
        self._sets = sets

    def check_pool(self, extra: int, why: str) -> None:
        """An optimiser that draws `extra` more training spawns per epoch from the pool
        (`Optimizer.max_extra_spawns`) needs the pool apart from the validation and test sets."""
        sets = {n: self.seeds(n) for n in SETS}
        _refuse_overlaps(sets, [("train_pool", "validation"), ("train_pool", "test")], f" ({why})")
        free = len(set(sets["train_pool"]) - set(sets["train"]))
        check(self.per_epoch + extra <= free, "spawns.train_pool",
              f"at least spawns.per_epoch + {extra} = {self.per_epoch + extra} spawns outside spawns.train ({why})",
              f"{free} spawns")

    def seeds(self, name: str) -> list[int]:
        """The spawn seeds of one set (`train`, `train_pool`, `validation`, `test`)."""
        sets = getattr(self, "_sets", None) or {n: spawn_set(getattr(self, n), f"spawns.{n}") for n in SETS}
        return list(sets[name])

    def describe(self) -> dict:
        """The sets as a record names them (summary.json, MLflow params)."""
        return {"train": _brief(self.seeds("train")), "per_epoch": self.per_epoch,
                "validation": _brief(self.seeds("validation")) if self.seeds("validation") else None,
                "test": _brief(self.seeds("test")) if self.seeds("test") else None}


def _draw(pool: list[int], exclude: list[int], k: int, salt: int, seed: int, epoch: int) -> list[int]:
    excluded = set(exclude)
    pool = [s for s in pool if s not in excluded]
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([int(seed), int(epoch), salt])))
    return [pool[i] for i in sorted(rng.choice(len(pool), size=k, replace=False))]


def epoch_spawns(spawns: SpawnsConfig, epoch: int, seed: int, extra: int = 0) -> list[int]:
    """The training spawns of this epoch: `spawns.train` plus the epoch's draw from the pool of
    `spawns.per_epoch` spawns and the `extra` ones the optimiser asks for (`Optimizer.extra_spawns`)."""
    train = spawns.seeds("train")
    k = spawns.per_epoch + int(extra)
    if k <= 0:
        return train
    return train + _draw(spawns.seeds("train_pool"), train, k, _EPOCH_SALT, seed, epoch)


def max_epoch_episodes(spawns: SpawnsConfig, n_candidates: int, extra: int = 0) -> int:
    """The most episodes one epoch of n candidates can cost, validation included."""
    train = len(spawns.seeds("train")) + spawns.per_epoch + int(extra)
    return n_candidates * train + min(spawns.validate_top, n_candidates) * len(spawns.seeds("validation"))


class ScoreCache:
    """Scores of the candidates simulated in this epoch and the epoch before, by what the kernel
    sees of each (`Controller.genome_key`, hashed) and the spawns; `evaluate` simulates only the
    others. Two epochs are kept: elites and unmutated children come from the previous one."""

    def __init__(self, controller):
        self.controller = controller
        self.current: dict[tuple, np.ndarray] = {}
        self.previous: dict[tuple, np.ndarray] = {}
        self.hits = 0  # candidates served from the cache this epoch

    def state(self) -> dict:
        """This epoch's entries, for the checkpoint (a resumed run then serves the same hits)."""
        return {"current": dict(self.current)}

    def restore(self, state: dict | None) -> None:
        self.current, self.previous, self.hits = dict((state or {}).get("current", {})), {}, 0

    def next_epoch(self) -> None:
        self.previous, self.current = self.current, {}
        self.hits = 0

    def key(self, genome) -> bytes:
        return hashlib.blake2b(self.controller.genome_key(genome), digest_size=16).digest()

    def evaluate(self, evaluator, episode, genomes, spawns):
        """`evaluator.evaluate(episode, genomes, spawn_seeds=spawns)`'s scores [C, S], simulating
        each distinct unseen candidate once."""
        spawns = tuple(int(s) for s in spawns)
        keys = [(self.key(g), spawns) for g in genomes]
        todo: dict[tuple, int] = {}  # key -> first candidate with it, for the keys not stored
        for i, k in enumerate(keys):
            if k not in self.current and k not in self.previous and k not in todo:
                todo[k] = i
        if todo:
            result = evaluator.evaluate(episode, [genomes[i] for i in todo.values()], spawn_seeds=list(spawns))
            fresh = np.asarray(result.scores, dtype=float)
            # an entry is the scores [S], or (scores, descriptors [S, D]) where the episode measures behaviour
            described = getattr(result, "descriptors", None)
            for n, (k, row) in enumerate(zip(todo, fresh)):
                self.current[k] = row if described is None else (row, np.asarray(described[n], dtype=float))
        scores = np.empty((len(genomes), len(spawns)))
        rows = []
        for i, k in enumerate(keys):
            row = self.current.get(k)
            if row is None:
                row = self.current[k] = self.previous[k]
            rows.append(row)
            scores[i] = row[0] if isinstance(row, tuple) else row
        self.hits += len(genomes) - len(todo)
        descriptors = np.stack([r[1] for r in rows]) if rows and all(isinstance(r, tuple) for r in rows) else None
        return SimpleNamespace(scores=scores, fitness=scores.mean(axis=1), descriptors=descriptors)


def _evaluate(cache, evaluator, episode, genomes, spawns):
    if cache is None:
        return evaluator.evaluate(episode, genomes, spawn_seeds=spawns)
    return cache.evaluate(evaluator, episode, genomes, spawns)


class EpochScores(NamedTuple):
    fitness: np.ndarray  # [C] what the optimiser is told
    episodes: int  # evaluated episodes this epoch, training and validation (cached ones too)
    spawns: list[int]  # the training spawns every candidate was scored on
    scores: np.ndarray  # [C, len(spawns)] the training scores
    validated: np.ndarray  # indices of the candidates also scored on the validation spawns
    validation: np.ndarray  # [len(validated)] their mean validation scores
    validation_episodes: int  # of `episodes`, those on validation spawns
    descriptors: np.ndarray | None = None  # [C, D] behaviour descriptors, mean over `spawns` (None: not measured)


def score_epoch(evaluator, episode, genomes, spawns: SpawnsConfig, epoch: int, seed: int,
                cache: ScoreCache | None = None, extra: int = 0) -> EpochScores:
    """Score one epoch's candidates on the training spawns (with `extra` more drawn from the
    pool), then the best of them on the validation set."""
    train = epoch_spawns(spawns, epoch, seed, extra)
    result = _evaluate(cache, evaluator, episode, genomes, train)
    fitness = np.asarray(result.fitness, dtype=float).copy()
    episodes = len(genomes) * len(train)
    validation = spawns.seeds("validation")
    validated, means = np.zeros(0, np.int64), np.zeros(0)
    if validation:
        validated = np.argsort(-fitness, kind="stable")[:spawns.validate_top]
        # validate_min: a population that does not mill yet pays nothing for validation
        validated = validated[fitness[validated] >= spawns.validate_min]
    if len(validated):
        second = _evaluate(cache, evaluator, episode, [genomes[i] for i in validated], validation)
        means = np.asarray(second.scores, dtype=float).mean(axis=1)
        episodes += len(validated) * len(validation)
        if spawns.race:
            fitness[validated] = (result.scores[validated].sum(axis=1) + second.scores.sum(axis=1)) / (
                len(train) + len(validation))
            # An unraced candidate never outranks a raced one (else an elite could be a network never
            # scored beyond the training spawns): the unraced scores shift down together, their order
            # kept, until the best of them ties the worst raced fitness.
            rest = np.setdiff1d(np.arange(len(genomes)), validated)
            if len(rest):
                fitness[rest] -= max(0.0, fitness[rest].max() - fitness[validated].min())
    described = getattr(result, "descriptors", None)  # the training spawns' behaviour (quality diversity)
    descriptors = None if described is None else np.asarray(described, dtype=float).mean(axis=1)
    return EpochScores(fitness, episodes, train, np.asarray(result.scores, dtype=float), validated, means,
                       len(validated) * len(validation), descriptors)
