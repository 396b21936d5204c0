"""The experiment, top to bottom:

config -> components (through the registries) -> compiled episode -> fitness ->
optimiser (ask / tell) -> reporters -> summary.

The loop is ask -> evaluate -> tell -> report; every side effect is a reporter
(`swarmlab.components.reporters`: history, progress, checkpoint, test, figures, animation,
mlflow, and plugins'). Outputs in the run directory (Hydra's output directory under outputs/):
  .hydra/config.yaml   resolved config (written by Hydra)
  history.jsonl        one line per epoch, every score named by its set: train/best, train/mean,
                       train/min, train/max, train/best_so_far, train/fitness (every candidate);
                       with a validation set validation/scored, validation/best, validation/best_so_far;
                       episodes, times
  best_genome.json     the run's best (`Best`) so far
  checkpoint.npz       the run's state, for resume (`swarmlab.run.checkpoints`)
  test.json            the run's best on the test spawns (the `test` reporter)
  summary.json         written last, only when the run ends normally

What running again in a used directory means (finished: refused; interrupted: resumed;
abandoned: set aside and started clean) is `swarmlab.run.rundir`'s. SIGINT and SIGTERM stop
the run at the next safe point (never inside a file or store write): the MLflow run is
marked KILLED and one line names the checkpoint's epoch and the command that resumes.
"""
from __future__ import annotations

import contextlib
import copy
import os
import shutil
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from swarmlab.core import registry
from swarmlab.core.assembly import build_episode, check_compatible, typed_config
from swarmlab.core.errors import ConfigError
from swarmlab.core.files import atomic_write_json
from swarmlab.run import checkpoints, rundir
from swarmlab.run.reporting import ReporterSet
from swarmlab.run.spawns import EpochScores, ScoreCache, max_epoch_episodes, score_epoch


def _epoch_record(epoch: int, train: np.ndarray, train_best: float, times: dict, extra: dict) -> dict:
    """One history line: every score under the name of the set it comes from (`train/...`,
    `validation/...`), the optimiser's numbers, episodes and times, then every candidate's
    training score."""
    return {
        "epoch": epoch,
        "train/best": float(train.max()),
        "train/mean": float(train.mean()),
        "train/min": float(train.min()),
        "train/max": float(train.max()),
        "train/best_so_far": float(train_best),
        **extra,
        **{k: round(v, 6) for k, v in times.items()},
        "train/fitness": [float(f) for f in train],
    }


class Best:
    """The run's best, defined once (README, "The run's best"): where the run has a validation set,
    the candidate with the highest validation score (mean over `spawns.validation`) among those
    validated so far; else the optimiser's best, by the training fitness it was told. Ties keep
    the earlier. Its training and validation scores travel with it; its test score is added at
    the end by the `test` reporter."""

    def __init__(self, validated: bool):
        self.selected_on = "validation" if validated else "train"
        self.genome: Any = None
        self.train = float("-inf")  # its mean over the training spawns of the epoch it was scored in
        self.validation: float | None = None
        self.epoch = 0  # the epoch that found it

    @property
    def score(self) -> float:
        """Its score on the set it was selected on."""
        return self.validation if self.selected_on == "validation" else self.train

    def offer(self, genome, train: float, validation: float | None, epoch: int) -> bool:
        """Take this candidate if it beats the best on the selection set; True if it did."""
        score = validation if self.selected_on == "validation" else train
        if self.genome is not None and not score > self.score:
            return False
        self.genome, self.train, self.validation, self.epoch = copy.deepcopy(genome), float(train), (
            None if validation is None else float(validation)), epoch
        return True

    def record(self) -> dict:
        return {"selected_on": self.selected_on, "epoch": self.epoch, "train": self.train,
                "validation": self.validation}

    def state(self, controller) -> dict | None:
        if self.genome is None:
            return None
        return {**self.record(), "genome": controller.genome_to_json(self.genome)}

    def restore(self, state: dict | None, controller) -> None:
        if state:
            self.genome = controller.genome_from_json(state["genome"], "checkpoint best")
            self.train, self.validation, self.epoch = float(state["train"]), state["validation"], int(state["epoch"])


class Interrupts:
    """SIGINT / SIGTERM handling: a signal raises KeyboardInterrupt only inside `compute()` (ask,
    evaluate, tell: no file or store is being written); anywhere else it is held until the loop
    reaches `check()`, so a checkpoint, a history line or an MLflow write is never cut in half.
    A second signal while one is held raises at once."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self.safe = False
        self.previous: dict[int, Any] = {}

    def _handler(self, signum, frame) -> None:
        held = self.signum is not None
        self.signum = signum
        if self.safe or held:
            self.safe = False
            raise KeyboardInterrupt

    def install(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return  # signals reach the main thread only (a launcher's worker thread cannot install them)
        for sig in (signal.SIGINT, signal.SIGTERM):
            self.previous[sig] = signal.signal(sig, self._handler)

    def restore(self) -> None:
        for sig, old in self.previous.items():
            signal.signal(sig, old)
        self.previous.clear()

    @contextlib.contextmanager
    def compute(self):
        self.check()
        self.safe = True
        try:
            yield
        finally:
            self.safe = False

    def check(self) -> None:
        if self.signum is not None:
            raise KeyboardInterrupt


class Experiment:
    """One optimisation run in one directory."""

    def __init__(self, cfg: DictConfig, run_dir: Path):
        self.cfg = cfg
        self.run_dir = Path(run_dir)
        self.settings = typed_config(cfg)  # the one typed run config; validation happens here, before any compute
        self.configs = {g: getattr(self.settings, g) for g in registry.GROUPS if getattr(self.settings, g) is not None}
        check_compatible(self.configs)
        self.episode = build_episode(self.configs)
        self.evaluator = registry.evaluators.build(self.configs["evaluator"])
        self.score_cache = ScoreCache(self.episode.controller) if self.settings.cache_scores else None
        self.spawns = self.settings.spawns
        self.best = Best(validated=bool(self.spawns.seeds("validation")))
        self.optimizer = registry.optimizers.build(
            self.configs["optimizer"], controller=self.episode.controller, seed=self.settings.seed,
            output_dir=self.run_dir, template=self.episode.controller, descriptor=self.episode.descriptor,
        )
        extra = int(getattr(self.optimizer, "max_extra_spawns", 0) or 0)
        if extra:
            self.spawns.check_pool(extra, f"optimizer.name={self.configs['optimizer'].name} draws up to {extra} "
                                          f"more training spawns an epoch from it")
        # last: the MLflow reporter opens its store in a thread, which must not import alongside
        # the optimiser's guarded import (swarmlab.components.optimizers.cmaes.import_cma)
        self.reporters = ReporterSet(self.configs.get("reporter") or {})
        self.history_path = self.run_dir / rundir.HISTORY
        self.checkpoint_path = self.run_dir / rundir.CHECKPOINT
        self.epoch = 0
        self.episodes = 0  # episodes simulated so far, training and validation (candidates x spawns)
        self.validation_episodes = 0  # of them, on the validation spawns
        self.train_best = float("-inf")  # the best mean training score of any candidate so far
        self.checkpoint_epoch = 0
        self.started = time.perf_counter()
        self.elapsed_before = 0.0
        self.interrupts = Interrupts()
        self.stop_reason: str | None = None  # why the loop ended (None while it runs)

    def config_dict(self) -> dict:
        return OmegaConf.to_container(self.cfg, resolve=True)

    # -- what reporters see ----------------------------------------------------------
    def publish(self, metrics: dict, step: int = 0) -> None:
        """Numbers for every reporter (`on_metrics`), e.g. the test scores for the tracker."""
        self.reporters.metrics(self, metrics, step)

    def artifacts(self) -> list[Path]:
        """The run's files: its config and summary, then every reporter's."""
        own = [self.run_dir / ".hydra" / "config.yaml", self.run_dir / ".hydra" / "overrides.yaml",
               self.run_dir / rundir.SUMMARY]
        return [*own, *self.reporters.artifacts(self)]

    # -- the run's state (written by the checkpoint reporter) --------------------------
    def state(self) -> dict:
        return {
            "epoch": self.epoch,
            "episodes": self.episodes,
            "validation_episodes": self.validation_episodes,
            "train_best": self.train_best,
            "best": self.best.state(self.episode.controller),
            "optimizer": self.optimizer.state(),
            "score_cache": self.score_cache.state() if self.score_cache is not None else None,
            "wall_seconds": self.wall_seconds(),
            "reporters": self.reporters.state(),
            "config": self.config_dict(),
            "stop_reason": self.stop_reason,  # set once the loop has ended: a resume only finishes
        }

    def restore(self, path: Path, state: dict | None = None) -> None:
        path = rundir.checkpoint_path(path)
        state = checkpoints.load(path) if state is None else state
        rundir.check_same_config(state.get("config"), self.config_dict(), path)
        try:
            self.optimizer.restore(state["optimizer"])
        except Exception as exc:
            raise ConfigError(f"resume: {path} is not a readable swarmlab checkpoint ({type(exc).__name__})") from None
        self.epoch = self.checkpoint_epoch = int(state["epoch"])
        self.episodes = int(state.get("episodes", 0))
        self.validation_episodes = int(state.get("validation_episodes", 0))
        self.train_best = float(state.get("train_best", float("-inf")))
        self.best.restore(state.get("best"), self.episode.controller)
        if self.score_cache is not None:
            self.score_cache.restore(state.get("score_cache"))
        self.elapsed_before = float(state.get("wall_seconds", 0.0))
        stop = state.get("stop_reason")
        self.stop_reason = stop if isinstance(stop, str) else None
        reporters = state.get("reporters")
        if reporters is None and state.get("run_id"):  # a checkpoint from before reporters
            reporters = {"mlflow": {"run_id": state["run_id"]}}
        self.reporters.restore(reporters)
        # history past the checkpoint belongs to epochs that will be re-run; a partial last line goes too
        rundir.repair_history(self.history_path, self.epoch)

    def best_genome(self):
        """The genome of the run's best (`Best`), what every reporter shows and the test set scores."""
        return self.best.genome if self.best.genome is not None else self.optimizer.best[0]

    def select(self, genomes, scored) -> None:
        """Offer this epoch's candidates to the run's best: the validated ones by their validation
        score, or (no validation set) the optimiser's best by its training fitness."""
        train = scored.scores.mean(axis=1)
        self.train_best = max(self.train_best, float(train.max()))
        if self.best.selected_on == "validation":
            for i, v in zip(scored.validated, scored.validation):
                self.best.offer(genomes[i], train[i], v, self.epoch)
        else:
            genome, fitness = self.optimizer.best
            self.best.offer(genome, fitness, None, self.epoch)

    def wall_seconds(self) -> float:
        return self.elapsed_before + time.perf_counter() - self.started

    # -- the loop: ask -> evaluate -> tell -> report -------------------------------------
    def run(self) -> dict:
        cfg = self.cfg
        self.interrupts.install()
        status = "FAILED"
        looping = False  # a ConfigError before the first epoch is about the setup, not a stopped run
        try:
            self.reporters.start(self)
            looping = True
            # a run its optimiser stopped, killed while finishing, ends again without another epoch;
            # the budgets (epochs, max_episodes) are the loop's own checks, and a resume may raise them
            stop_reason = self.stop_reason if self.stop_reason not in ("epochs", "max_episodes") else None
            while stop_reason is None and self.epoch < self.settings.epochs:
                with self.interrupts.compute():
                    t0 = time.perf_counter()
                    genomes = self.optimizer.ask()
                    more = int(getattr(self.optimizer, "extra_spawns", 0) or 0)  # more training spawns, this epoch
                    budget = self.settings.max_episodes
                    if budget and self.episodes + max_epoch_episodes(self.spawns, len(genomes), more) > budget:
                        stop_reason = "max_episodes"
                        break
                    t1 = time.perf_counter()
                    if self.score_cache is not None:
                        self.score_cache.next_epoch()
                    scored = self.score(genomes, more)
                    t2 = time.perf_counter()
                    if getattr(self.optimizer, "uses_descriptors", False):  # quality diversity
                        self.optimizer.tell(genomes, scored.fitness, scored.descriptors)
                    else:
                        self.optimizer.tell(genomes, scored.fitness)
                    self.episodes += scored.episodes
                    self.validation_episodes += scored.validation_episodes
                    t3 = time.perf_counter()
                self.epoch += 1
                self.select(genomes, scored)
                extra = {**self.optimizer.epoch_stats(), "episodes": scored.episodes}
                if self.best.selected_on == "validation":
                    extra["validation/scored"] = len(scored.validated)
                    if self.best.genome is not None:
                        extra["validation/best_so_far"] = self.best.score
                    if len(scored.validated):
                        extra["validation/best"] = float(scored.validation.max())
                    extra["validation_episodes"] = scored.validation_episodes
                if self.score_cache is not None:
                    extra["cached"] = self.score_cache.hits  # candidates scored again without simulating
                times = {"sim_seconds": t2 - t1, "opt_seconds": (t1 - t0) + (t3 - t2), "epoch_seconds": t3 - t0,
                         "wall_seconds": self.wall_seconds()}
                record = _epoch_record(self.epoch, scored.scores.mean(axis=1), self.train_best, times, extra)
                stop_reason = self.optimizer.stop()
                patience = self.settings.patience
                if not stop_reason and patience and self.epoch - self.best.epoch >= patience:
                    stop_reason = "patience"
                self.reporters.epoch(self, record)  # history, progress, checkpoint (every checkpoint_every), ...
                self.interrupts.check()
                if stop_reason:
                    break
            self.stop_reason = stop_reason or "epochs"
            summary = self.summary(self.stop_reason)
            self.reporters.finish(self, summary)  # the last checkpoint, the test scores, ...
            summary["wall_seconds"] = round(self.wall_seconds(), 3)
            (self.run_dir / rundir.FINISHING).touch()  # until the reporters have closed (tracking's last write)
            atomic_write_json(self.run_dir / rundir.SUMMARY, summary)
            status = "FINISHED"
            return summary
        except KeyboardInterrupt:
            status = "KILLED"
            raise
        except OSError as exc:  # a full disk, a vanished directory: one line, the checkpoint stays usable
            status = "FAILED"
            where = exc.filename or self.run_dir
            raise ConfigError(f"{where}: cannot write ({exc.strerror or exc}); the run stopped at epoch {self.epoch}, "
                              f"its checkpoint holds epoch {self.checkpoint_epoch}; free space, then resume with: "
                              f"{rundir.resume_command(self.run_dir)}") from None
        except ConfigError as exc:  # the loop's environment failed (a cluster lost all its workers, ...)
            status = "FAILED"
            if not looping:
                raise
            raise ConfigError(f"{exc}; {self.stopped_at()}") from None
        finally:
            try:
                self.evaluator.close()
                self.reporters.close(self, status)  # figures and animation of a finished run; the tracker last
                if status == "FINISHED":
                    (self.run_dir / rundir.FINISHING).unlink(missing_ok=True)
            finally:
                self.interrupts.restore()

    def stopped_at(self) -> str:
        """Where a run that stopped on an error stands: the epoch its checkpoint holds, and the
        command that resumes it from there (the same directory, its own overrides)."""
        command = rundir.resume_command(self.run_dir)
        if not self.checkpoint_path.exists():
            return f"the run stopped at epoch {self.epoch} before its first checkpoint; start it again with: {command}"
        return (f"the run stopped at epoch {self.epoch} and can be resumed from its checkpoint at epoch "
                f"{self.checkpoint_epoch} with: {command}")

    def score(self, genomes, more: int = 0) -> EpochScores:
        """One epoch's scores; a plugin that fails in the episode (a compiled part that raises or
        does not type, a reduction that raises, here or in a worker) or gives non-finite scores
        stops the run in one line naming it. `more`: training spawns the optimiser asks for."""
        try:
            scored = score_epoch(self.evaluator, self.episode, genomes, self.spawns, self.epoch, self.settings.seed,
                                 self.score_cache, more)
        except (ConfigError, OSError):
            raise
        except Exception as exc:
            fault = registry.plugin_fault(exc, self.configs)
            if fault is None:
                raise
            raise fault from None
        scores = np.asarray(scored.scores, dtype=float)
        if not np.isfinite(scores).all():
            bad = scores[~np.isfinite(scores)].flat[0]
            name = self.configs["fitness"].name
            origin = registry.fitnesses.entry(name).origin
            where = "" if origin.startswith("swarmlab") else f" (plugin {origin})"
            raise ConfigError(f"fitness={name}{where}: a non-finite score ({bad}) in epoch {self.epoch + 1}; a "
                              f"fitness's reduce must give finite numbers")
        return scored

    def summary(self, stop_reason: str) -> dict:
        """summary.json: the run's best with the score of each set (the test score is the `test`
        reporter's), the spawn sets, and the objective a sweeper reads (`objective`)."""
        best = self.best.record()
        if self.best.genome is None:  # no candidate reached spawns.validate_min: the optimiser's best
            best.update(selected_on="train", train=float(self.optimizer.best[1]), epoch=None)  # epoch not kept
        name = self.settings.objective
        if name == "auto":
            name = best["selected_on"]
        if name == "validation" and best["validation"] is None:
            name = "train"  # no validation set (or nothing reached validate_min): the training score
        return {
            "best": best,
            "best_genome": self.episode.controller.genome_to_json(self.best_genome()),
            "objective": {"name": name, "value": best[name]},
            "epochs": self.epoch,
            "episodes": self.episodes,
            "validation_episodes": self.validation_episodes,
            "stop_reason": stop_reason,
            "wall_seconds": round(self.wall_seconds(), 3),
            "seed": self.settings.seed,
            "spawns": self.spawns.describe(),
            "components": {g: getattr(c, "name", None) for g, c in self.configs.items() if g != "reporter"},
            "reporters": list(self.reporters.names),
        }


def _configs_of(cfg: DictConfig) -> dict:
    """The typed group configs, for naming a plugin at fault (empty when they do not build)."""
    try:
        settings = typed_config(cfg)
    except Exception:
        return {}
    return {g: getattr(settings, g) for g in registry.GROUPS if getattr(settings, g, None) is not None}


def run(cfg: DictConfig, run_dir: Path) -> dict:
    """Run (or continue) the experiment of `cfg` in `run_dir`, by the rules of `swarmlab.run.rundir`.

    An interrupt (SIGINT, SIGTERM) ends in one line on stderr and SystemExit(128 + signal)."""
    run_dir = Path(run_dir)
    resume = cfg.get("resume")
    if resume:
        ckpt = rundir.checkpoint_path(resume)
        run_dir = ckpt.parent
        key = "resume"
    else:
        ckpt = run_dir / rundir.CHECKPOINT
        key = "hydra.run.dir"
    if not run_dir.is_dir():
        raise ConfigError(f"{key}: {run_dir} is not a directory")
    if not os.access(run_dir, os.W_OK):
        raise ConfigError(f"{run_dir}: output directory is not writable")
    with rundir.DirLock(run_dir):
        s = rundir.check_reusable(run_dir, key)  # finished: refused; interrupted: the checkpoint must read
        if resume and s != "interrupted":
            checkpoints.load(ckpt)  # names the missing checkpoint
        state = checkpoints.load(ckpt) if s == "interrupted" else None
        if state is not None:  # compare the settings before anything is built or written
            rundir.check_same_config(state.get("config"), OmegaConf.to_container(cfg, resolve=True), ckpt)
        if s == "abandoned":
            rundir.set_aside(run_dir)
        checkpoints.remove_stale_temporaries(run_dir)  # a write a kill cut short; no other writer holds the lock
        before = set(os.listdir(run_dir))
        try:
            exp = Experiment(cfg, run_dir)
            if state is not None:
                exp.restore(ckpt, state)
        except Exception as exc:  # refused: take back what building made (pycma's log folder), keep the rest
            fault = exc if isinstance(exc, ConfigError) else registry.plugin_fault(exc, _configs_of(cfg))
            for name in set(os.listdir(run_dir)) - before:
                path = run_dir / name
                shutil.rmtree(path) if path.is_dir() else path.unlink()
            if fault is None or fault is exc:
                raise
            raise fault from None
        try:
            return exp.run()
        except KeyboardInterrupt:
            signum = exp.interrupts.signum or signal.SIGINT
            name = signal.Signals(signum).name
            held = (f"the checkpoint holds epoch {exp.checkpoint_epoch}" if exp.checkpoint_path.exists()
                    else "no checkpoint was written yet")
            if not os.environ.get("SWARMLAB_SWEEP_JOB"):  # a sweep's own line says it for all its jobs
                print(f"swarmlab: interrupted by {name} at epoch {exp.epoch}; {held}; resume with: "
                      f"{rundir.resume_command(run_dir)}", file=sys.stderr)
            raise SystemExit(128 + int(signum)) from None
