"""The built-in reporters: every side effect of a run, one reporter each (contract:
`swarmlab.core.contracts.Reporter`). The default list is `reporter` in conf/config.yaml:

  history     history.jsonl, one line per epoch (durable before every checkpoint)
  progress    the progress bar (`progress=false` hides it) and the first-compile line
  checkpoint  best_genome.json (+ the controller's extra files) and checkpoint.npz every
              `checkpoint_every` epochs and at the end (`swarmlab.run.checkpoints`); last of all
  test        the run's best on the test spawns (`spawns.test`, once, at the end): test.json,
              summary.json's `best.test`, published as test/mean ... test/max
  figures     figures/ at the end (`figures=false` turns it off; `swarmlab.tools.plots`)
  animation   animation.mp4 at the end when `animate=true` (`swarmlab.tools.animate`)
  mlflow      the MLflow run: params, tags, metrics per epoch, artifacts, status (last)

A plugin adds its own with `@reporters.register(name, Config)` and `+reporter=name`.
"""
from __future__ import annotations

import json
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarmlab.core.contracts import Reporter
from swarmlab.core.registry import reporters
from swarmlab.run import tracking
from swarmlab.run.tracking import MlflowConfig


@dataclass
class HistoryConfig:
    name: str = "history"


@reporters.register("history", HistoryConfig)
class History(Reporter):
    """history.jsonl: one JSON line per epoch, appended (a resume repaired it to the checkpoint's epoch)."""

    order = 10

    def __init__(self, cfg, **_):
        super().__init__(cfg)
        self.log = None

    def on_start(self, run) -> None:
        from swarmlab.core.files import LineLog

        self.log = LineLog(run.history_path)

    def on_epoch(self, run, record: dict) -> None:
        self.log.write(json.dumps(record))

    def on_flush(self, run) -> None:
        self.log.sync()

    def on_finish(self, run, summary: dict) -> None:
        self.log.sync()

    def on_close(self, run, status: str) -> None:
        if self.log is not None:
            self.log.close()
            self.log = None

    def artifacts(self, run) -> list[Path]:
        return [run.history_path]


@dataclass
class ProgressConfig:
    name: str = "progress"


@reporters.register("progress", ProgressConfig)
class Progress(Reporter):
    """A tqdm bar per epoch with the best score so far; hidden with `progress=false`."""

    order = 20

    def __init__(self, cfg, **_):
        super().__init__(cfg)
        self.bar = None

    def on_start(self, run) -> None:
        from tqdm import tqdm

        shown = run.settings.progress
        if shown and not run.episode.kernel_cached():
            print("swarmlab: compiling the episode kernel (first run only) ...", file=sys.stderr, flush=True)
        self.bar = tqdm(total=run.settings.epochs, initial=run.epoch, disable=not shown, unit="epoch",
                        dynamic_ncols=True, desc=run.configs["controller"].name)

    def on_epoch(self, run, record: dict) -> None:
        shown = "validation" if "validation/best_so_far" in record else "train"
        self.bar.set_postfix({shown: f"{record[shown + '/best_so_far']:.4f}"}, refresh=False)
        self.bar.update(1)

    def on_finish(self, run, summary: dict) -> None:
        self.on_close(run, "FINISHED")

    def on_close(self, run, status: str) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


@dataclass
class CheckpointConfig:
    name: str = "checkpoint"


@reporters.register("checkpoint", CheckpointConfig)
class Checkpoint(Reporter):
    """The best genome and the run's state, every `checkpoint_every` epochs and at the end; what
    `resume=DIR` continues from. Last in every epoch, after every reporter has taken the epoch
    and been flushed: nothing a checkpoint counts as done is missing after a crash (a tracker
    holds every epoch up to the checkpoint's, and a resume re-runs only later ones)."""

    order = 100

    def __init__(self, cfg, **_):
        super().__init__(cfg)
        self.extra: list[Path] = []

    def save(self, run) -> None:
        from swarmlab.core.files import atomic_write_json
        from swarmlab.run import checkpoints

        run.reporters.flush(run)
        genome = run.best_genome()
        controller = run.episode.controller
        atomic_write_json(run.run_dir / "best_genome.json", controller.genome_to_json(genome))
        self.extra = [Path(p) for p in controller.save_extra(genome, run.run_dir) or []]
        checkpoints.save(run.checkpoint_path, run.state())
        run.checkpoint_epoch = run.epoch

    def on_epoch(self, run, record: dict) -> None:
        every = run.settings.checkpoint_every
        if every and run.epoch % every == 0:
            self.save(run)

    def on_finish(self, run, summary: dict) -> None:
        self.save(run)

    def artifacts(self, run) -> list[Path]:
        return [run.run_dir / "best_genome.json", *self.extra]


@dataclass
class HeldOutConfig:
    name: str = "test"


@reporters.register("test", HeldOutConfig)
class HeldOut(Reporter):
    """The run's best scored on the test spawns (`spawns.test`; empty: off) once the run ends:
    test.json, summary.json's `best.test`, metrics test/mean ... test/max. Nothing in the run
    reads the result: it is the last score the run computes."""

    order = 40

    def __init__(self, cfg, **_):
        super().__init__(cfg)
        self.path: Path | None = None

    def on_finish(self, run, summary: dict) -> None:
        from swarmlab.core.files import atomic_write_json
        from swarmlab.run import heldout

        seeds = run.spawns.seeds("test")
        if not seeds:
            return
        report = heldout.score(run.episode, run.best_genome(), seeds, run.evaluator)
        self.path = Path(run.run_dir) / heldout.TEST_FILE
        atomic_write_json(self.path, report)
        run.publish({f"test/{k}": report[k] for k in heldout.STATS})
        summary["best"]["test"] = heldout.brief(report)

    def artifacts(self, run) -> list[Path]:
        return [self.path] if self.path is not None else []


@dataclass
class FiguresConfig:
    name: str = "figures"


@reporters.register("figures", FiguresConfig)
class Figures(Reporter):
    """figures/ of a finished run (`swarmlab.tools.plots`), after summary.json: a convenience,
    outside the run's time; a figure that fails warns and never fails the run."""

    order = 60

    def __init__(self, cfg, **_):
        super().__init__(cfg)
        self.made: list[Path] = []

    def on_close(self, run, status: str) -> None:
        if status != "FINISHED" or not run.settings.figures:
            return
        from swarmlab.tools.plots import write_figures

        try:
            spawn = run.spawns.seeds("train")[0]
            self.made = list(write_figures(run.run_dir, run.episode, run.best_genome(), spawn))
        except Exception as exc:
            warnings.warn(f"figures not written: {type(exc).__name__}: {exc}", stacklevel=1)

    def artifacts(self, run) -> list[Path]:
        return self.made


@dataclass
class AnimationConfig:
    name: str = "animation"


@reporters.register("animation", AnimationConfig)
class Animation(Reporter):
    """animation.mp4 of the best controller on the first training spawn, when `animate=true`."""

    order = 70

    def __init__(self, cfg, **_):
        super().__init__(cfg)
        self.path: Path | None = None

    def on_close(self, run, status: str) -> None:
        if status != "FINISHED" or not run.settings.animate:
            return
        from swarmlab.tools.animate import record, render

        try:
            path = Path(run.run_dir) / "animation.mp4"
            render(record(run.episode, run.best_genome(), run.spawns.seeds("train")[0]), path)
            self.path = path
        except Exception as exc:  # a convenience, like the figures: never lose a finished run over it
            warnings.warn(f"animation not written: {type(exc).__name__}: {exc}", stacklevel=1)

    def artifacts(self, run) -> list[Path]:
        return [self.path] if self.path is not None else []


@reporters.register("mlflow", MlflowConfig)
class Mlflow(Reporter):
    """The run in MLflow (`swarmlab.run.tracking`): tags and params at the start, every epoch's
    numbers in one batch, published metrics, every reporter's artifacts and the final status
    at the close. Its run id is kept in the checkpoint, so a resume continues the same run."""

    order = 90

    def __init__(self, cfg: MlflowConfig, **_):
        super().__init__(cfg)
        self.tracker = tracking.Tracker(cfg)  # opens the store in a thread while the kernel loads
        self.run_id: str | None = None

    @classmethod
    def check(cls, cfg: MlflowConfig) -> None:
        tracking.check_store(cfg)

    def on_start(self, run) -> None:
        self.run_id = self.tracker.start(run.cfg, run.run_dir, run.configs, run_id=self.run_id)

    def on_epoch(self, run, record: dict) -> None:
        self.tracker.log_epoch(run.epoch, record)

    def on_metrics(self, run, metrics: dict, step: int) -> None:
        self.tracker.log_metrics(metrics, step)

    def on_finish(self, run, summary: dict) -> None:
        # the run's best under the name of each set, and what a sweeper was given (`objective`)
        best, objective = summary["best"], summary["objective"]
        self.tracker.log_metrics({f"best/{k}": best[k] for k in ("train", "validation") if best[k] is not None}
                                 | {"objective": objective["value"]}, run.epoch)
        self.tracker.set_tags({"objective": objective["name"], "best.selected_on": best["selected_on"]})

    def on_close(self, run, status: str) -> None:
        self.tracker.finish(status, run.run_dir, run.artifacts())

    def state(self) -> Any:
        return {"run_id": self.run_id}

    def restore(self, state: Any) -> None:
        self.run_id = (state or {}).get("run_id")
