"""Training spawns per epoch, and the fitness an optimiser sees.

By default (the paper's) every epoch trains on the fixed `world.spawn_seeds`. With
`spawns_per_epoch = k > 0` each epoch adds k spawn seeds drawn without replacement from the
pool `spawn_pool_start .. spawn_pool_start + spawn_pool_size - 1`; the draw depends only on
(run seed, epoch), so a resumed run sees the same spawns. The pool starts at 1000 so the
training spawns stay apart from the held-out spawns 1..100 of `swarmlab.tools.evaluate`.

Racing (`race_top = q`, `race_spawns = r`, both > 0): after every candidate is scored on the
epoch's spawns, the q best are scored on r more spawns from the same pool (apart from the
epoch's; drawn afresh each epoch, or the same every epoch with `race_fixed`), and their fitness
becomes the mean over all their spawns; the others rank below them. With `race_min` only those
of the q that score at least race_min on the epoch's spawns are raced. Only the candidates that
could become elites pay for the extra spawns, so a network that mills on the training spawn
alone loses its rank without the whole population paying r extra episodes each.

Episodes are deterministic, so a candidate the kernel would see exactly as one scored in this
epoch or the one before (an elite, an unmutated copy, a genome that rounds to the same actions)
on the same spawns gets that score again instead of a second simulation (`ScoreCache`,
`cache_scores`; the key is the candidate's own kernel parameters). Episode counts and budgets
still count every evaluation, so a run's course and results are the same with or without it.
"""
from __future__ import annotations

import hashlib
from types import SimpleNamespace
from typing import NamedTuple

import numpy as np

POOL_START, POOL_SIZE = 1000, 1000
_EPOCH_SALT, _RACE_SALT = 0x5BA1, 0x12ACE


def _draw(exclude: list[int], k: int, salt: int, seed: int, epoch: int, pool_start: int, pool_size: int,
          field: str) -> list[int]:
    pool = [s for s in range(pool_start, pool_start + pool_size) if s not in exclude]
    if k > len(pool):
        raise ValueError(f"{field} = {k} exceeds the {len(pool)} spawns of the pool")
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([int(seed), int(epoch), salt])))
    return [pool[i] for i in sorted(rng.choice(len(pool), size=k, replace=False))]


def epoch_spawns(base, epoch: int, seed: int, per_epoch: int = 0, pool_start: int = POOL_START,
                 pool_size: int = POOL_SIZE) -> list[int]:
    """The spawn seeds of this epoch: base (a list, or a world config with spawn_seeds) plus the draw."""
    base = [int(s) for s in getattr(base, "spawn_seeds", base)]
    if per_epoch <= 0:
        return base
    return base + _draw(base, per_epoch, _EPOCH_SALT, seed, epoch, pool_start, pool_size, "spawns_per_epoch")


def race_spawns(spawns: list[int], epoch: int, seed: int, k: int, pool_start: int = POOL_START,
                pool_size: int = POOL_SIZE) -> list[int]:
    """The racing spawns of this epoch: k pool spawns outside the epoch's own `spawns`."""
    return _draw(list(spawns), k, _RACE_SALT, seed, epoch, pool_start, pool_size, "race_spawns")


def max_epoch_episodes(cfg, n_candidates: int) -> int:
    """The most episodes one epoch of n candidates can cost (racing may score fewer)."""
    spawns = len(list(cfg.world.spawn_seeds)) + int(cfg.get("spawns_per_epoch", 0))
    top, extra = int(cfg.get("race_top", 0)), int(cfg.get("race_spawns", 0))
    return n_candidates * spawns + (min(top, n_candidates) * extra if top > 0 and extra > 0 else 0)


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
    episodes: int  # evaluated episodes this epoch (candidates x spawns, racing included; cached ones too)
    spawns: list[int]  # the spawns every candidate was scored on
    scores: np.ndarray  # [C, len(spawns)] the scores on them
    raced: np.ndarray  # indices of the candidates also scored on the racing spawns
    descriptors: np.ndarray | None = None  # [C, D] behaviour descriptors, mean over `spawns` (None: not measured)


def score_epoch(evaluator, episode, genomes, cfg, epoch: int, cache: ScoreCache | None = None) -> EpochScores:
    """Score one epoch's candidates as the run config asks (training spawns, then racing)."""
    spawns = epoch_spawns(cfg.world, epoch, int(cfg.seed), int(cfg.get("spawns_per_epoch", 0)))
    result = _evaluate(cache, evaluator, episode, genomes, spawns)
    fitness = np.asarray(result.fitness, dtype=float).copy()
    episodes = len(genomes) * len(spawns)
    top, extra = int(cfg.get("race_top", 0)), int(cfg.get("race_spawns", 0))
    raced = np.zeros(0, np.int64)
    if top > 0 and extra > 0:
        raced = np.argsort(-fitness, kind="stable")[:top]
        # race_min: a population that does not mill yet pays nothing for racing
        raced = raced[fitness[raced] >= float(cfg.get("race_min", 0.0))]
    if len(raced):
        # race_fixed: the same racing spawns every epoch (a fixed validation set, no lucky draws)
        more = race_spawns(spawns, 0 if cfg.get("race_fixed", False) else epoch, int(cfg.seed), extra)
        second = _evaluate(cache, evaluator, episode, [genomes[i] for i in raced], more)
        fitness[raced] = (result.scores[raced].sum(axis=1) + second.scores.sum(axis=1)) / (len(spawns) + len(more))
        # An unraced candidate never outranks a raced one (else an elite, or the run's best, could be a
        # network never scored beyond the training spawns): the unraced scores shift down together,
        # their order kept, until the best of them ties the worst raced fitness.
        rest = np.setdiff1d(np.arange(len(genomes)), raced)
        if len(rest):
            fitness[rest] -= max(0.0, fitness[rest].max() - fitness[raced].min())
        episodes += len(raced) * len(more)
    described = getattr(result, "descriptors", None)
    descriptors = None if described is None else np.asarray(described, dtype=float).mean(axis=1)
    return EpochScores(fitness, episodes, spawns, result.scores, raced, descriptors)
