"""What a run directory holds, and what running in it again means.

A directory is in one of four states, decided by its files:

- **new**: nothing of a run yet (Hydra's `.hydra/` only): start;
- **finished**: `summary.json` is there: refused in one line (pick a new directory);
  a finished run is never appended to;
- **finishing**: `summary.json` and `.swarmlab.finishing` (the process was killed while its
  reporters closed, e.g. during the final MLflow logging): treated as interrupted, so a
  resume runs the end of the run again from the last checkpoint (no epoch is re-run) and the
  tracked run ends FINISHED instead of staying RUNNING;
- **interrupted**: `checkpoint.npz` and no `summary.json`: resumed from the checkpoint;
  history lines past the checkpoint (and a partial last line) are dropped and re-run, and
  the MLflow run continues from the step after the last one the store holds;
- **abandoned**: run outputs (history, best genome) but no checkpoint: the old outputs are
  moved to `abandoned/<time>/` and the run starts clean; an MLflow run the dead process
  left RUNNING is marked FAILED.

One process at a time owns a directory (a lock file, `.swarmlab.lock`); a second one is
refused in one line.
"""
from __future__ import annotations

import contextlib
import json
import os
import shlex
import time
from pathlib import Path
from typing import Any

from swarmlab.core.errors import ConfigError
from swarmlab.run import checkpoints

CHECKPOINT = checkpoints.NAME
HISTORY = "history.jsonl"
SUMMARY = "summary.json"
LOCK = ".swarmlab.lock"
FINISHING = ".swarmlab.finishing"  # from the summary's write until the reporters have closed
# what a run directory holds that is not the run's output: Hydra's files, the lock, runs set aside
NOT_OUTPUTS = (".hydra", LOCK, FINISHING, "abandoned", "swarmlab.log")
# config keys that may change between the start of a run and its resume
RESUMABLE_KEYS = {"resume", "epochs", "max_episodes", "progress", "figures", "checkpoint_every", "cache_scores", "hydra",
                  "reporter", "evaluator", "check_resources"}


def checkpoint_path(resume: Any) -> Path:
    path = Path(str(resume))
    if path.is_dir() and not (path / CHECKPOINT).exists() and (path / checkpoints.LEGACY).exists():
        return path / checkpoints.LEGACY  # refused by name when read
    return path / CHECKPOINT if path.is_dir() else path


def state(run_dir: Path) -> str:
    run_dir = Path(run_dir)
    if (run_dir / SUMMARY).exists() and not ((run_dir / FINISHING).exists() and checkpoints.exists(run_dir)):
        return "finished"
    if checkpoints.exists(run_dir):
        return "interrupted"
    if any((run_dir / name).exists() for name in (HISTORY, "best_genome.json")):  # written by every run
        return "abandoned"
    return "new"


def check_reusable(run_dir: Path, key: str = "hydra.run.dir") -> str:
    """The state of a directory a plain run is about to use; refuses a finished one in one line."""
    s = state(run_dir)
    if s == "finished":
        raise ConfigError(f"{key}: {run_dir} holds a finished run (summary.json); pick a new directory "
                          f"(or delete this one to run it again)")
    if s == "interrupted":
        checkpoints.load(checkpoint_path(run_dir))
    return s


def set_aside(run_dir: Path) -> Path | None:
    """Move an abandoned run's outputs to abandoned/<time>/, so the new run mixes with nothing."""
    run_dir = Path(run_dir)
    # everything the dead run wrote (its reporters', controller's and optimiser's files alike)
    present = sorted(p for p in run_dir.iterdir() if p.name not in NOT_OUTPUTS)
    if not present:
        return None
    dest = run_dir / "abandoned" / time.strftime("%Y%m%d-%H%M%S")
    k = 1
    while dest.exists():
        k += 1
        dest = dest.with_name(f"{dest.name.split('.')[0]}.{k}")
    dest.mkdir(parents=True)
    for p in present:
        os.replace(p, dest / p.name)
    return dest


def repair_history(path: Path, epochs: int) -> None:
    """Keep the whole, valid lines of epochs 1..epochs (a partial last line and later epochs are dropped)."""
    from swarmlab.core.files import atomic_write_text

    path = Path(path)
    if not path.exists():
        return
    kept = []
    for line in path.read_bytes().decode(errors="replace").split("\n"):
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(rec, dict) and rec.get("epoch") == len(kept) + 1 and len(kept) < epochs:
            kept.append(line)
    atomic_write_text(path, "".join(x + "\n" for x in kept))


def comparable(cfg: dict) -> dict[str, str]:
    """The flattened config a resume must match (keys that may change are left out)."""
    from swarmlab.run.naming import flatten

    return {k: v for k, v in flatten({k: v for k, v in cfg.items() if k not in RESUMABLE_KEYS}).items()}


def check_same_config(saved: dict | None, now: dict, path: Path) -> None:
    if not saved:
        return
    a, b = comparable(saved), comparable(now)
    for k in sorted(set(a) | set(b)):
        if a.get(k) != b.get(k):
            raise ConfigError(f"{k}: the checkpoint {path} was made with {k}={a.get(k, '(unset)')}, this command "
                              f"has {k}={b.get(k, '(unset)')}; resume with the run's own settings")


def check_before_writing(cfg: Any, run_dir: Path) -> None:
    """What the run would refuse in `run_dir` (the directory in use by another process, a
    checkpoint made with other settings), checked before Hydra writes its `.hydra/` files
    there, so a refusal leaves the directory as it was. `cfg` is the composed config (its
    `hydra` node is left out of the comparison). The run checks both again under its lock."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        return
    if (run_dir / LOCK).exists():  # a probe that creates no file: only an existing lock can be held
        from filelock import FileLock, Timeout

        probe = FileLock(str(run_dir / LOCK))
        try:
            probe.acquire(timeout=0)
        except Timeout:
            raise ConfigError(f"{run_dir}: the run directory is in use by another swarmlab process") from None
        probe.release()
    if state(run_dir) != "interrupted":
        return
    ckpt = checkpoint_path(run_dir)
    saved = checkpoints.load(ckpt)
    try:
        from omegaconf import OmegaConf, open_dict

        now = cfg.copy()
        with open_dict(now):
            now.pop("hydra", None)
        now = OmegaConf.to_container(now, resolve=True)
    except Exception:
        return  # a value only the run can resolve: compared by the run itself
    check_same_config(saved.get("config"), now, ckpt)


class DirLock:
    """One process per run directory."""

    def __init__(self, run_dir: Path):
        from filelock import FileLock

        self.path = Path(run_dir) / LOCK
        self.lock = FileLock(str(self.path))

    def __enter__(self) -> DirLock:
        from filelock import Timeout

        try:
            self.lock.acquire(timeout=0)
        except Timeout:
            raise ConfigError(f"{self.path.parent}: the run directory is in use by another swarmlab process") from None
        return self

    def __exit__(self, *exc) -> None:
        self.lock.release()
        if (self.path.parent / SUMMARY).exists():
            # a finished run is never run again (refused whoever holds the lock), so its lock
            # file can go: nothing is left in a finished run but its results
            with contextlib.suppress(OSError):
                self.path.unlink()


def resume_command(run_dir: Path) -> str:
    """The command that continues the run in this directory: its own overrides, same directory."""
    run_dir = Path(run_dir).absolute()
    overrides = []
    path = run_dir / ".hydra" / "overrides.yaml"
    if path.is_file():
        try:
            from omegaconf import OmegaConf

            overrides = [str(o) for o in OmegaConf.load(path)]
        except Exception:
            overrides = []
    overrides = [o for o in overrides if not o.startswith(("hydra.run.dir=", "resume="))]
    return shlex.join(["python", "-m", "swarmlab", *overrides, f"hydra.run.dir={run_dir}"])


HISTORY_KEYS = ("epoch", "train/best", "train/mean", "train/best_so_far")


def read_history(path: Path) -> list[dict]:
    """Every record of a history.jsonl; a one-line ConfigError naming the file and line when one is not
    a whole epoch record (plots and reports read histories only through this)."""
    import math

    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: not found (not a run directory)")
    try:
        text = path.read_bytes().decode()
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot be read as text ({type(exc).__name__})") from None
    records = []
    for k, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as exc:
            raise ConfigError(f"{path}: line {k} is not a JSON record ({exc.msg})") from None
        if not isinstance(rec, dict):
            raise ConfigError(f"{path}: line {k}: expected a JSON object, got {type(rec).__name__}")
        for key in HISTORY_KEYS:
            v = rec.get(key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"{path}: line {k}: '{key}' must be a finite number, got {v!r}")
        fit = rec.get("train/fitness", [])
        if not isinstance(fit, list) or not all(isinstance(f, (int, float)) and not isinstance(f, bool) for f in fit):
            raise ConfigError(f"{path}: line {k}: 'train/fitness' must be a list of numbers")
        records.append(rec)
    if not records:
        raise ConfigError(f"{path}: holds no epoch records")
    sized = ["best_neurons" in r and "best_synapses" in r for r in records]
    if any(sized) and not all(sized):
        raise ConfigError(f"{path}: line {sized.index(False) + 1}: 'best_neurons' / 'best_synapses' missing")
    return records
