"""Checkpoints: the run's state in one file, written and read here alone.

`checkpoint.pkl` holds the epoch, the training episodes so far, the optimiser's state (its
generator's included), the score cache, the wall time, every reporter's state (the MLflow run
id) and the resolved config a resume must match. It is written atomically and synced, so a
kill leaves the previous checkpoint or the new one, never half of one.
"""
from __future__ import annotations

import pickle
from pathlib import Path

from swarmlab.core.errors import ConfigError
from swarmlab.core.files import atomic_write_bytes

NAME = "checkpoint.pkl"


def save(path: Path, state: dict) -> None:
    atomic_write_bytes(Path(path), pickle.dumps(state), sync=True)


def load(path: Path) -> dict:
    """The checkpoint's state; a one-line ConfigError when it is missing or unreadable (never touched)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"resume: checkpoint file {path} not found")
    try:
        state = pickle.loads(path.read_bytes())
        if not isinstance(state, dict) or "optimizer" not in state:
            raise ValueError("not a checkpoint")
        epoch = int(state["epoch"])
        if epoch < 0:
            raise ValueError("negative epoch")
    except Exception as exc:
        raise ConfigError(f"resume: {path} is not a readable swarmlab checkpoint ({type(exc).__name__})") from None
    return state
