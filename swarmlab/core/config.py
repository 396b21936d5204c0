"""The top-level config schema and the set-up shared by every entry point."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING

from swarmlab.core.errors import check


@dataclass
class SwarmlabConfig:
    """The run's schema (top of `conf/config.yaml`) and its one typed config: `assembly.typed_config`
    builds an instance from the whole composed config, once, with every group field holding that
    group's validated dataclass instance and every interpolation resolved across groups."""

    seed: int = 0  # optimiser seed (spawn seeds live in world.spawn_seeds)
    epochs: int = 1000  # at most this many epochs
    max_episodes: int = 0  # stop before an epoch that could take the run past this many training episodes (0: no limit)
    progress: bool = True  # progress bar per epoch
    figures: bool = True  # write figures/ at the end of the run
    checkpoint_every: int = 10  # epochs between checkpoints (0: only at the end)
    resume: Any = None  # path of a checkpoint / run directory to continue from
    spawns_per_epoch: int = 0  # extra training spawns drawn afresh each epoch (swarmlab/run/spawns.py); 0: none
    race_top: int = 0  # racing: the q best candidates of an epoch ... (swarmlab/run/spawns.py); 0: off
    race_spawns: int = 0  # ... are also scored on this many more pool spawns; 0: off
    race_min: float = 0.0  # only candidates scoring at least this on the training spawns are raced
    race_fixed: bool = False  # the same racing spawns every epoch (else drawn afresh per epoch)
    cache_scores: bool = True  # reuse the scores of candidates the kernel sees identically (swarmlab/run/spawns.py)
    eval_seeds: int = 100  # held-out spawn seeds the best controller is scored on at the end (0: off)
    animate: bool = False  # render the best controller to animation.mp4 at the end
    verbose: bool = False  # let third-party INFO lines through to the terminal
    world: Any = MISSING
    dynamics: Any = MISSING
    sensor: Any = MISSING
    controller: Any = MISSING
    encoder: Any = MISSING
    decoder: Any = MISSING
    fitness: Any = MISSING
    descriptor: Any = None  # behaviour descriptors (quality diversity); `none` measures nothing
    optimizer: Any = MISSING
    evaluator: Any = MISSING
    reporter: Any = field(default_factory=dict)  # list-valued group: name -> config (conf/config.yaml)
    tags: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        check(self.seed >= 0, "seed", "a non-negative integer", self.seed)
        check(self.epochs >= 1, "epochs", "a positive integer", self.epochs)
        check(self.max_episodes >= 0, "max_episodes", "a non-negative integer (0: no limit)", self.max_episodes)
        check(self.spawns_per_epoch >= 0, "spawns_per_epoch", "a non-negative integer", self.spawns_per_epoch)
        check(self.race_top >= 0, "race_top", "a non-negative integer (0: off)", self.race_top)
        check(isinstance(self.race_min, (int, float)) and math.isfinite(self.race_min), "race_min", "a finite number",
              self.race_min)
        check(self.race_spawns >= 0, "race_spawns", "a non-negative integer (0: off)", self.race_spawns)
        from swarmlab.run.spawns import POOL_SIZE

        check(self.spawns_per_epoch <= POOL_SIZE, "spawns_per_epoch", f"at most the {POOL_SIZE} spawns of the pool",
              self.spawns_per_epoch)
        check(self.spawns_per_epoch + self.race_spawns <= POOL_SIZE, "race_spawns",
              f"at most {POOL_SIZE} - spawns_per_epoch spawns (the pool holds {POOL_SIZE})", self.race_spawns)
        check(self.eval_seeds >= 0, "eval_seeds", "a non-negative integer (0: off)", self.eval_seeds)
        check(self.checkpoint_every >= 0, "checkpoint_every", "a non-negative integer", self.checkpoint_every)
        check(self.resume is None or (isinstance(self.resume, (str, int)) and not isinstance(self.resume, bool)
                                      and str(self.resume).strip() != ""), "resume",
              "the path of a run directory or checkpoint file", self.resume)


ConfigStore.instance().store(name="swarmlab_schema", node=SwarmlabConfig)
