"""The experiment, top to bottom:

config -> components (through the registries) -> compiled episode -> fitness ->
optimiser (ask / tell) -> history, checkpoints, logger -> summary.

Outputs in the run directory (Hydra's output directory under outputs/):
  .hydra/config.yaml   resolved config (written by Hydra)
  history.jsonl        one line per epoch: best / mean / min / max, every fitness, times
  best_genome.json     the best controller found so far
  checkpoint.pkl       optimiser + generator state, for resume (atomic)
  summary.json         written last, only when the run ends normally
"""
from __future__ import annotations

import json
import os
import pickle
import time
from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from swarmlab import registry
from swarmlab.animate import animate_run
from swarmlab.assembly import build_episode, check_compatible, component_configs
from swarmlab.errors import ConfigError
from swarmlab.files import atomic_write_json, atomic_write_text
from swarmlab.heldout import score_run

def _epoch_record(epoch: int, fitness: np.ndarray, best_so_far: float, times: dict, extra: dict) -> dict:
    return {
        "epoch": epoch,
        "best": float(fitness.max()),
        "mean": float(fitness.mean()),
        "min": float(fitness.min()),
        "max": float(fitness.max()),
        "best_so_far": float(best_so_far),
        **extra,
        **{k: round(v, 6) for k, v in times.items()},
        "fitness": [float(f) for f in fitness],
    }


class Experiment:
    """One optimisation run in one directory."""

    def __init__(self, cfg: DictConfig, run_dir: Path):
        self.cfg = cfg
        self.run_dir = Path(run_dir)
        self.configs = component_configs(cfg)  # validation happens here, before any compute
        check_compatible(self.configs)
        self.logger = registry.loggers.build(self.configs["logger"]) if "logger" in self.configs else None
        self.episode = build_episode(self.configs)
        self.evaluator = registry.evaluators.build(self.configs["evaluator"])
        self.optimizer = registry.optimizers.build(
            self.configs["optimizer"], controller=self.episode.controller, seed=int(cfg.seed),
            output_dir=self.run_dir, template=self.episode.controller,
        )
        self.history_path = self.run_dir / "history.jsonl"
        self.checkpoint_path = self.run_dir / "checkpoint.pkl"
        self.epoch = 0
        self.started = time.perf_counter()
        self.elapsed_before = 0.0
        self.run_id = None

    # -- checkpoints ---------------------------------------------------------------
    def save_checkpoint(self) -> None:
        state = {
            "epoch": self.epoch,
            "optimizer": self.optimizer.state(),
            "wall_seconds": self.wall_seconds(),
            "run_id": self.run_id,
        }
        tmp = self.checkpoint_path.with_name(f".checkpoint.{os.getpid()}.tmp")
        tmp.write_bytes(pickle.dumps(state))
        os.replace(tmp, self.checkpoint_path)

    def restore(self, path: Path) -> None:
        path = Path(path)
        if path.is_dir():
            path = path / "checkpoint.pkl"
        if not path.is_file():
            raise ConfigError(f"resume: checkpoint file {path} not found")
        try:
            state = pickle.loads(path.read_bytes())
            self.optimizer.restore(state["optimizer"])
            epoch = int(state["epoch"])
        except Exception as exc:
            raise ConfigError(f"resume: {path} is not a readable swarmlab checkpoint ({type(exc).__name__})") from None
        self.epoch = epoch
        self.elapsed_before = float(state.get("wall_seconds", 0.0))
        self.run_id = state.get("run_id")
        # history past the checkpoint belongs to epochs that will be re-run
        if self.history_path.exists():
            lines = self.history_path.read_text().splitlines()[:epoch]
            atomic_write_text(self.history_path, "".join(line + "\n" for line in lines))

    def wall_seconds(self) -> float:
        return self.elapsed_before + time.perf_counter() - self.started

    # -- the loop ----------------------------------------------------------------------
    def run(self) -> dict:
        from tqdm import tqdm

        cfg = self.cfg
        if self.logger is not None:
            self.run_id = self.logger.start(self.cfg, self.run_dir, self.configs, run_id=self.run_id)
        stop_reason = None
        status = "FAILED"
        bar = tqdm(total=int(cfg.epochs), initial=self.epoch, disable=not cfg.progress, unit="epoch",
                   dynamic_ncols=True, desc=self.configs["controller"].name)
        try:
            with open(self.history_path, "a") as history:
                while self.epoch < int(cfg.epochs):
                    t0 = time.perf_counter()
                    genomes = self.optimizer.ask()
                    t1 = time.perf_counter()
                    result = self.evaluator.evaluate(self.episode, genomes)
                    t2 = time.perf_counter()
                    self.optimizer.tell(genomes, result.fitness)
                    t3 = time.perf_counter()
                    self.epoch += 1
                    best_genome, best_fitness = self.optimizer.best
                    extra = self.optimizer.epoch_stats()
                    times = {"sim_seconds": t2 - t1, "opt_seconds": (t1 - t0) + (t3 - t2), "epoch_seconds": t3 - t0,
                             "wall_seconds": self.wall_seconds()}
                    record = _epoch_record(self.epoch, result.fitness, best_fitness, times, extra)
                    history.write(json.dumps(record) + "\n")
                    history.flush()
                    if self.logger is not None:
                        self.logger.log_epoch(self.epoch, record)
                    bar.set_postfix(best=f"{best_fitness:.4f}", refresh=False)
                    bar.update(1)
                    stop_reason = self.optimizer.stop()
                    every = int(cfg.checkpoint_every)
                    if every and self.epoch % every == 0:
                        self.write_best()
                        self.save_checkpoint()
                    if stop_reason:
                        break
            bar.close()
            if stop_reason is None:
                stop_reason = "epochs"
            self.write_best()
            self.save_checkpoint()
            if cfg.get("figures", True):
                self.write_figures()
            heldout = score_run(self)  # eval_seeds held-out spawns (swarmlab.heldout)
            if cfg.get("animate", False):
                animate_run(self)  # the best controller to animation.mp4 (swarmlab.animate)
            summary = self.write_summary(stop_reason, heldout)
            status = "FINISHED"
            return summary
        except KeyboardInterrupt:
            status = "KILLED"
            raise
        finally:
            bar.close()
            self.evaluator.close()
            if self.logger is not None:
                self.logger.finish(status, self.run_dir)

    def write_best(self) -> None:
        genome, _ = self.optimizer.best
        controller = self.episode.controller
        atomic_write_json(self.run_dir / "best_genome.json", controller.genome_to_json(genome))
        controller.save_extra(genome, self.run_dir)

    def write_figures(self) -> None:
        import warnings

        from swarmlab.plots import write_figures

        try:
            genome, _ = self.optimizer.best
            write_figures(self.run_dir, self.episode, genome, self.configs["world"].spawn_seeds[0])
        except Exception as exc:  # figures are a convenience: never lose a finished run over them
            warnings.warn(f"figures not written: {type(exc).__name__}: {exc}", stacklevel=1)

    def write_summary(self, stop_reason: str, heldout: dict | None = None) -> dict:
        genome, fitness = self.optimizer.best
        summary = {
            "best_fitness": float(fitness),
            "best_genome": self.episode.controller.genome_to_json(genome),
            "epochs": self.epoch,
            "stop_reason": stop_reason,
            "wall_seconds": round(self.wall_seconds(), 3),
            "seed": int(self.cfg.seed),
            "spawn_seeds": list(self.configs["world"].spawn_seeds),
            "components": {g: getattr(c, "name", None) for g, c in self.configs.items()},
        }
        if heldout is not None:
            summary["heldout"] = heldout
        atomic_write_json(self.run_dir / "summary.json", summary)
        return summary


def run(cfg: DictConfig, run_dir: Path) -> dict:
    run_dir = Path(run_dir)
    resume = cfg.get("resume")
    if resume:
        resume_path = Path(str(resume))
        run_dir = resume_path if resume_path.is_dir() else resume_path.parent
    elif (run_dir / "checkpoint.pkl").is_file() and not (run_dir / "summary.json").is_file():
        resume = str(run_dir)  # same command, same directory: continue
    run_dir.mkdir(parents=True, exist_ok=True)
    if not os.access(run_dir, os.W_OK):
        raise ConfigError(f"{run_dir}: output directory is not writable")
    exp = Experiment(cfg, run_dir)
    if resume:
        exp.restore(Path(str(resume)))
    return exp.run()
