"""The checks every tool makes on what it is given, before any work: one line naming the file
or key, exit 2 (through `swarmlab.tools.cli.errors`), nothing written.

A run directory's files that the tools read (`summary.json`, `test.json`, the run's
`.hydra/config.yaml`) must be what a run writes; an output folder or file must be makeable
where it is asked for (not under a file, not a device, fifo or socket, not a file where a
folder goes).
"""
from __future__ import annotations

import json
import math
import stat
from pathlib import Path
from typing import Any

from swarmlab.core.errors import ConfigError

MAX_JSON_BYTES = 256 * 2**20  # a summary or test file is kilobytes; a bigger one is not a run's


def read_json(path: Path, what: str) -> Any:
    """A JSON file's value; a one-line ConfigError naming the file when it is not readable JSON."""
    path = Path(path)
    try:
        info = path.stat()
        if not stat.S_ISREG(info.st_mode):
            raise ConfigError(f"{path}: expected {what} (a JSON file), got a {_kind(info.st_mode)}")
        if info.st_size > MAX_JSON_BYTES:
            raise ConfigError(f"{path}: {info.st_size} bytes, too big for {what}")
        return json.loads(path.read_bytes().decode())
    except ConfigError:
        raise
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot be read ({getattr(exc, 'strerror', None) or type(exc).__name__})") from None
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{path}: not {what} (JSON: {exc.msg}, line {exc.lineno})") from None
    except RecursionError:
        raise ConfigError(f"{path}: not {what} (nested too deeply)") from None


def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "directory"), (stat.S_ISFIFO, "fifo"), (stat.S_ISCHR, "character device"),
                       (stat.S_ISBLK, "block device"), (stat.S_ISSOCK, "socket")):
        if test(mode):
            return name
    return "special file"


def _finite(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def read_summary(run_dir: Path) -> dict | None:
    """A run's summary.json (None when the run has not finished)."""
    path = Path(run_dir) / "summary.json"
    if not path.exists() and not path.is_symlink():
        return None
    summary = read_json(path, "a run summary")
    if not isinstance(summary, dict):
        raise ConfigError(f"{path}: expected a JSON object (a run summary), got {type(summary).__name__}")
    best = summary.get("best")
    if best is not None:
        if not isinstance(best, dict):
            raise ConfigError(f"{path}: 'best' must be a JSON object (the run's best), got {type(best).__name__}")
        for key in ("train", "validation"):
            if best.get(key) is not None and not _finite(best[key]):
                raise ConfigError(f"{path}: 'best.{key}' must be a finite number, got {best[key]!r}")
    for key in ("epochs", "episodes"):
        v = summary.get(key)
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 0):
            raise ConfigError(f"{path}: '{key}' must be a non-negative integer, got {v!r}")
    return summary


def read_scores(path: Path) -> dict:
    """A test (or evaluation) file: {"scores": [finite numbers, ...], "mean": ..., ...}."""
    path = Path(path)
    data = read_json(path, "test scores")
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a JSON object of test scores, got {type(data).__name__}")
    scores = data.get("scores")
    if not isinstance(scores, list) or not scores or not all(_finite(s) for s in scores):
        raise ConfigError(f"{path}: 'scores' must be a non-empty list of finite numbers")
    for key in ("mean", "std"):
        if key in data and not _finite(data[key]):
            raise ConfigError(f"{path}: '{key}' must be a finite number, got {data[key]!r}")
    seeds = data.get("seeds")
    if seeds is not None and (not isinstance(seeds, list) or len(seeds) != len(scores)):
        raise ConfigError(f"{path}: 'seeds' must list one seed per score")
    return data


def test_files(run_dir: Path) -> list[Path]:
    """A run's test.json, when it has one."""
    from swarmlab.run.heldout import TEST_FILE

    path = Path(run_dir) / TEST_FILE
    return [path] if path.exists() or path.is_symlink() else []


def check_run_config(run_dir: Path) -> None:
    """The run's config holds what the tools read of it (a config of another version may not)."""
    from swarmlab.core import registry
    from swarmlab.core.assembly import run_config

    cfg = run_config(run_dir)  # one line when missing or not YAML
    path = Path(run_dir) / ".hydra" / "config.yaml"
    seed = cfg.get("seed")
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ConfigError(f"{path}: 'seed' must be an integer, got {seed!r} (a config of another swarmlab version?)")
    for group in ("world", "fitness", "controller"):
        node = cfg.get(group)
        if not hasattr(node, "get") or node.get("name") is None:
            raise ConfigError(f"{path}: no {group} option (a config of another swarmlab version?)")
    fitness = str(cfg.fitness.name)
    if fitness not in registry.fitnesses.names():
        raise ConfigError(f"{path}: fitness={fitness} is not an available fitness (available: "
                          f"{', '.join(registry.fitnesses.names())}; a plugin missing, or another swarmlab version?)")


def check_run_dir(run_dir: Path) -> None:
    """Every file of a run directory that a tool reads, before the tool reads any."""
    check_run_config(run_dir)
    read_summary(run_dir)
    for path in test_files(run_dir):
        read_scores(path)


def check_out_dir(key: str, path: Path) -> None:
    """`path` is, or can be made as, a folder: no file in its place or above it."""
    from swarmlab.core.files import PSEUDO_FILESYSTEMS, filesystem_type

    path = Path(path)
    for p in (path, *path.parents):
        if p.is_symlink() and not p.exists():
            raise ConfigError(f"{key}: {p} is a dangling symbolic link")
        if p.exists():
            if not p.is_dir():
                where = "" if p == path else f" (above {path})"
                raise ConfigError(f"{key}: {p} is a file, not a directory{where}")
            kind = filesystem_type(p.absolute())
            if kind in PSEUDO_FILESYSTEMS:
                raise ConfigError(f"{key}: {path} cannot be made ({p} is on the {kind} kernel filesystem)")
            return


def check_out_file(key: str, path: Path) -> None:
    """`path` can be written as a regular file: its folder can be made, and what is there is a regular file."""
    path = Path(path)
    if path.exists():
        mode = path.stat().st_mode
        if not stat.S_ISREG(mode):
            raise ConfigError(f"{key}: {path} is a {_kind(mode)}, not a regular file; swarmlab writes only "
                              f"regular files")
    check_out_dir(key, path.parent)
