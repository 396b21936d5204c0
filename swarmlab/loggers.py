"""Loggers receive the run's events: start, one record per epoch, finish.

`none` keeps only the local files. The MLflow logger lives in swarmlab/tracking.py.
"""
from __future__ import annotations

from dataclasses import dataclass

from swarmlab.registry import loggers


@dataclass
class NoLoggerConfig:
    name: str = "none"


@loggers.register("none", NoLoggerConfig)
class NoLogger:
    def __init__(self, cfg: NoLoggerConfig, **_):
        self.cfg = cfg

    def start(self, cfg, run_dir, configs, run_id=None):
        return run_id

    def log_epoch(self, epoch: int, record: dict) -> None:
        pass

    def finish(self, status: str, run_dir) -> None:
        pass
