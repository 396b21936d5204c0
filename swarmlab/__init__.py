"""swarmlab: discover local rules that make swarms of simple robots show an emergent behaviour."""
from __future__ import annotations

import functools
import hashlib
import os
import sys
from pathlib import Path

__version__ = "0.1.0"


def cache_root() -> Path:
    return Path(os.environ.get("SWARMLAB_CACHE_DIR") or Path.home() / ".cache" / "swarmlab")


@functools.cache
def source_key() -> str:
    """Digest of every swarmlab source file.

    numba's on-disk cache only checks the timestamp of the file that holds a function,
    not of the functions it inlines from other files; keying the cache directory by the
    whole package's sources makes any edit give fresh machine code instead of stale code.
    """
    h = hashlib.sha256()
    root = Path(__file__).resolve().parent
    for p in sorted(root.rglob("*.py")):
        h.update(str(p.relative_to(root)).encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


@functools.cache
def cpu_key() -> str:
    """This machine's CPU model and instruction-set flags, as a folder name. numba compiles for
    the host CPU; on a filesystem shared by nodes of several CPU models each model gets a cache
    folder of its own, so nodes neither load machine code built for another CPU nor rewrite
    one index side by side."""
    import platform
    import re

    model, flags = platform.machine() or "cpu", ""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                key, _, value = line.partition(":")
                key = key.strip()
                if key in ("model name", "Model", "cpu model") and model == (platform.machine() or "cpu"):
                    model = value.strip()
                elif key in ("flags", "Features") and not flags:
                    flags = " ".join(sorted(value.split()))
    except OSError:
        model = platform.processor() or model
    slug = re.sub(r"[^A-Za-z0-9]+", "-", model).strip("-")[:48] or "cpu"
    return f"{slug}-{hashlib.sha256(flags.encode()).hexdigest()[:8]}"


if "NUMBA_CACHE_DIR" not in os.environ:
    os.environ["NUMBA_CACHE_DIR"] = str(cache_root() / "numba" / source_key() / cpu_key())
    if "numba" in sys.modules:  # imported before us: point its config there too
        import numba

        numba.config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]
