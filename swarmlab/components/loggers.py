"""Loggers receive the run's events: start, one record per epoch, finish.

`none` keeps only the local files. The MLflow logger lives in swarmlab/run/tracking.py.
"""
from __future__ import annotations

from dataclasses import dataclass

from swarmlab.core.contracts import Logger
from swarmlab.core.registry import loggers


@dataclass
class NoLoggerConfig:
    name: str = "none"


@loggers.register("none", NoLoggerConfig)
class NoLogger(Logger):
    """Keeps only the local files (the contract's defaults do nothing)."""
