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


if "NUMBA_CACHE_DIR" not in os.environ:
    os.environ["NUMBA_CACHE_DIR"] = str(cache_root() / "numba" / source_key())
    if "numba" in sys.modules:  # imported before us: point its config there too
        import numba

        numba.config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]
