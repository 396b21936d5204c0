"""Test plugins (optimizer, evaluator, reporter): a fixed-genome optimiser, an evaluator that
records its batch sizes, a reporter that writes its events to a file."""
import json
from dataclasses import dataclass

import numpy as np

from swarmlab.core.contracts import Evaluator, Optimizer, Reporter
from swarmlab.core.registry import evaluators, optimizers, reporters


@dataclass
class FixedConfig:
    name: str = "fixed"
    popsize: int = 3


@optimizers.register("fixed", FixedConfig)
class Fixed(Optimizer):
    genome_kind = "vector"

    def __init__(self, cfg, controller=None, **_):
        self.cfg = cfg
        self.n = controller.n_genes
        self._best = None
        self.told = 0

    def ask(self):
        return [np.full(self.n, 0.5) for _ in range(self.cfg.popsize)]

    def tell(self, genomes, fitness):
        self.told += 1
        i = int(np.argmax(fitness))
        self._best = (genomes[i], float(fitness[i]))

    def stop(self):
        return "fixed done" if self.told >= 2 else None

    @property
    def best(self):
        return self._best

    def state(self):
        return {"told": self.told, "best": self._best}

    def restore(self, state):
        self.told, self._best = state["told"], state["best"]


@dataclass
class RecordingConfig:
    name: str = "recording"
    path: str = "evaluations.txt"


@evaluators.register("recording", RecordingConfig)
class Recording(Evaluator):
    def evaluate(self, episode, genomes, spawn_seeds=None, record=False):
        with open(self.cfg.path, "a") as f:
            f.write(f"{len(genomes)}\n")
        return episode.run(genomes, spawn_seeds, record=record)


@dataclass
class EventsConfig:
    name: str = "events"
    path: str = "events.jsonl"


@reporters.register("events", EventsConfig)
class Events(Reporter):
    def _write(self, **record):
        with open(self.cfg.path, "a") as f:
            f.write(json.dumps(record) + "\n")

    def on_start(self, run):
        self._write(event="start", seed=int(run.cfg.seed))

    def on_epoch(self, run, record):
        self._write(event="epoch", epoch=run.epoch, best=record["train/best"])

    def on_finish(self, run, summary):
        self._write(event="finish", epochs=summary["epochs"])

    def on_close(self, run, status):
        self._write(event="close", status=status)
