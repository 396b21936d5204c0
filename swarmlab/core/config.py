"""The top-level config schema and the set-up shared by every entry point."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING

from swarmlab.core.errors import ConfigError, check
from swarmlab.run.spawns import SpawnsConfig

OBJECTIVES = ("auto", "validation", "train")


@dataclass
class SwarmlabConfig:
    """The run's schema (top of `conf/config.yaml`) and its one typed config: `assembly.typed_config`
    builds an instance from the whole composed config, once, with every group field holding that
    group's validated dataclass instance and every interpolation resolved across groups."""

    seed: int = 0  # optimiser seed (the spawns are `spawns.*`)
    epochs: int = 1000  # at most this many epochs
    max_episodes: int = 0  # stop before an epoch that could take the run past this many episodes, validation included (0: no limit)
    progress: bool = True  # progress bar per epoch
    figures: bool = True  # write figures/ at the end of the run
    checkpoint_every: int = 10  # epochs between checkpoints (0: only at the end)
    resume: Any = None  # path of a checkpoint / run directory to continue from
    cache_scores: bool = True  # reuse the scores of candidates the kernel sees identically (swarmlab/run/spawns.py)
    spawns: SpawnsConfig = field(default_factory=SpawnsConfig)  # the train / validation / test sets (swarmlab/run/spawns.py)
    patience: int = 0  # stop once the run's best has not improved for this many epochs (0: never)
    objective: str = "auto"  # what the run returns to a sweeper: validation, train, or auto (validation if any)
    animate: bool = False  # render the best controller to animation.mp4 at the end
    verbose: bool = False  # let third-party INFO lines through to the terminal
    check_resources: bool = True  # refuse an epoch that cannot fit where it runs (swarmlab/run/validate.py)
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
        if isinstance(self.spawns, dict):
            import dataclasses

            known = {f.name for f in dataclasses.fields(SpawnsConfig)}
            for key in self.spawns:
                if key not in known:  # `+spawns.KEY`: Hydra's struct check lets an added key through
                    raise ConfigError(f"spawns.{key}: unknown key; spawns has {', '.join(sorted(known))}")
            self.spawns = SpawnsConfig(**self.spawns)
        check(self.patience >= 0, "patience", "a non-negative number of epochs (0: never)", self.patience)
        check(self.objective in OBJECTIVES, "objective",
              f"one of {', '.join(OBJECTIVES)} (a sweep never optimises the test set)", self.objective)
        check(self.checkpoint_every >= 0, "checkpoint_every", "a non-negative integer", self.checkpoint_every)
        check(self.resume is None or (isinstance(self.resume, (str, int)) and not isinstance(self.resume, bool)
                                      and str(self.resume).strip() != ""), "resume",
              "the path of a run directory or checkpoint file", self.resume)


ConfigStore.instance().store(name="swarmlab_schema", node=SwarmlabConfig)
