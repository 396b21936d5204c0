"""Output files are written whole or not at all: write a temporary file, then rename.

Files get the usual permissions (0666 less the umask, like any other file the user makes),
and a failed write (a full disk) leaves neither a partial file nor the temporary one. A
device node, fifo or socket in the file's place is refused, never replaced.
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from swarmlab.core.errors import ConfigError


def atomic_write_bytes(path: Path, data: bytes, sync: bool = False) -> None:
    import stat

    path = Path(path)
    if path.exists() and not stat.S_ISREG(path.stat().st_mode):  # a device, fifo or socket is never replaced
        raise ConfigError(f"{path}: not a regular file; swarmlab replaces only regular files")
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            if sync:
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def atomic_write_text(path: Path, text: str, sync: bool = False) -> None:
    atomic_write_bytes(path, text.encode(), sync=sync)


def atomic_write_json(path: Path, data: Any, sort_keys: bool = False) -> None:
    atomic_write_text(path, json.dumps(data, indent=2, sort_keys=sort_keys) + "\n")


class LineLog:
    """An append-only file of whole lines: a line that cannot be written completely is taken back."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.file = open(self.path, "ab", buffering=0)  # unbuffered: nothing left over to fail at close

    def write(self, line: str) -> None:
        data = (line.rstrip("\n") + "\n").encode()
        offset = self.file.seek(0, os.SEEK_END)
        try:
            view = memoryview(data)
            while view:
                view = view[self.file.write(view):]
        except OSError:
            try:  # take the partial line back, so the file holds whole lines only
                self.file.truncate(offset)
                self.file.seek(offset)
            except OSError:
                pass
            raise

    def sync(self) -> None:
        os.fsync(self.file.fileno())

    def close(self) -> None:
        try:
            self.file.close()
        except OSError:
            pass

    def __enter__(self) -> LineLog:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _first_existing(path: Path) -> Path:
    p = path
    while not p.exists() and not p.is_symlink() and p != p.parent:
        p = p.parent
    return p


# kernel filesystems: no file can be made there, though access() grants root write permission
PSEUDO_FILESYSTEMS = ("proc", "sysfs", "devtmpfs", "devpts", "cgroup", "cgroup2", "debugfs", "tracefs", "securityfs",
                      "configfs", "pstore", "bpf", "efivarfs", "fusectl", "hugetlbfs", "mqueue", "binfmt_misc")


def filesystem_type(path: Path, mounts: str | None = None) -> str | None:
    """The type of the filesystem `path` lies on (the longest mount point above it in
    /proc/mounts), or None where that cannot be read."""
    if mounts is None:
        try:
            mounts = Path("/proc/mounts").read_text()
        except OSError:
            return None
    target = str(Path(os.path.abspath(path)))
    best, kind = "", None
    for line in mounts.splitlines():
        parts = line.split()
        if len(parts) < 3:
            continue
        point = parts[1].replace("\\040", " ")
        if (target == point or target.startswith(point.rstrip("/") + "/")) and len(point) >= len(best):
            best, kind = point, parts[2]
    return kind


def check_creatable(field: str, directory: Path, what: str) -> None:
    """`directory` exists as a writable directory, or could be made (no file in the way, writable parent)."""
    directory = Path(directory).absolute()
    base = _first_existing(directory)
    if base.is_symlink() and not base.exists():
        raise ConfigError(f"{field}: {what} {directory}: {base} is a dangling symbolic link")
    kind = filesystem_type(base)
    if kind in PSEUDO_FILESYSTEMS:
        raise ConfigError(f"{field}: cannot create {what} {directory} ({base} is on the {kind} kernel filesystem)")
    if not base.is_dir():
        raise ConfigError(f"{field}: {what} {directory} lies under {base}, which is a file, not a directory")
    if not os.access(base, os.W_OK | os.X_OK):
        raise ConfigError(f"{field}: cannot create {what} {directory} ({base} is not writable)")
