"""Checkpoints: the run's state in one file, written and read here alone.

`checkpoint.npz` holds the epoch, the training episodes so far, the optimiser's state (its
generator's included), the score cache, the wall time, every reporter's state (the MLflow run
id) and the resolved config a resume must match. It is written atomically and synced, so a
kill leaves the previous checkpoint or the new one, never half of one.

The file is data only, so a run folder someone hands you cannot run code when it is resumed,
reported or evaluated: a numpy `.npz` read with `allow_pickle=False`, whose member `state`
is the state tree as JSON (with a format name and version) and whose other members are the
tree's arrays. The tree may hold None, bools, ints, floats (NaN and infinities included),
strings, bytes, lists, tuples, dicts with any of these as keys, numpy arrays (not of
objects) and numpy scalars; anything else is a programming error at save time. An old
`checkpoint.pkl` (a pickle) is refused in one line and never unpickled.
"""
from __future__ import annotations

import io
import json
import math
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from swarmlab.core.errors import ConfigError
from swarmlab.core.files import atomic_write_bytes

NAME = "checkpoint.npz"
LEGACY = "checkpoint.pkl"  # the pickle format of earlier versions: refused, never read
FORMAT = "swarmlab-checkpoint"
VERSION = 2
TAG = "$"  # a JSON object with this key is an encoded value, not a plain dict


class _Encoder:
    def __init__(self) -> None:
        self.arrays: list[np.ndarray] = []

    def array(self, a: np.ndarray) -> int:
        if a.dtype.hasobject:
            raise TypeError(f"checkpoint: an array of Python objects ({a.dtype}) is not data")
        self.arrays.append(a)
        return len(self.arrays) - 1

    def __call__(self, v: Any) -> Any:
        if v is None or isinstance(v, (bool, str)):
            return v
        if isinstance(v, int) and type(v) is int:
            return v
        if type(v) is float:
            return v if math.isfinite(v) else {TAG: "float", "v": repr(v)}
        if isinstance(v, np.ndarray):
            return {TAG: "array", "i": self.array(v)}
        if isinstance(v, np.generic):
            return {TAG: "scalar", "i": self.array(np.asarray(v))}
        if type(v) is bytes:
            return {TAG: "bytes", "v": v.hex()}
        if type(v) is list:
            return [self(x) for x in v]
        if type(v) is tuple:
            return {TAG: "tuple", "v": [self(x) for x in v]}
        if type(v) is dict:
            if all(type(k) is str for k in v) and TAG not in v:
                return {k: self(x) for k, x in v.items()}
            return {TAG: "dict", "v": [[self(k), self(x)] for k, x in v.items()]}
        raise TypeError(f"checkpoint: a {type(v).__module__}.{type(v).__qualname__} is not data")


class _Decoder:
    def __init__(self, arrays) -> None:
        self.arrays = arrays

    def array(self, i: Any) -> np.ndarray:
        if type(i) is not int or f"a{i}" not in self.arrays:
            raise ValueError(f"array {i!r} missing")
        return self.arrays[f"a{i}"]

    def __call__(self, v: Any) -> Any:
        if isinstance(v, list):
            return [self(x) for x in v]
        if not isinstance(v, dict):
            return v
        if TAG not in v:
            return {k: self(x) for k, x in v.items()}
        kind = v[TAG]
        if kind == "float":
            if v.get("v") not in ("nan", "inf", "-inf"):
                raise ValueError(f"bad float {v.get('v')!r}")
            return float(v["v"])
        if kind == "array":
            return self.array(v.get("i"))
        if kind == "scalar":
            a = self.array(v.get("i"))
            if a.shape != ():
                raise ValueError(f"scalar of shape {a.shape}")
            return a[()]
        if kind == "bytes":
            return bytes.fromhex(v["v"])
        if kind == "tuple":
            return tuple(self(x) for x in v["v"])
        if kind == "dict":
            return {_hashable(self(k)): self(x) for k, x in v["v"]}
        raise ValueError(f"unknown tag {kind!r}")


def _hashable(k: Any) -> Any:
    hash(k)  # a TypeError for a list or dict posing as a key
    return k


def dumps(state: dict) -> bytes:
    """The checkpoint file's bytes for a state tree (a TypeError names what is not data)."""
    enc = _Encoder()
    tree = {"format": FORMAT, "version": VERSION, "state": enc(state)}
    text = json.dumps(tree, allow_nan=False, separators=(",", ":"))
    members = {"state": np.frombuffer(text.encode(), dtype=np.uint8)}
    members.update({f"a{i}": a for i, a in enumerate(enc.arrays)})
    buf = io.BytesIO()
    np.savez(buf, **members)
    return buf.getvalue()


def loads(data: bytes) -> dict:
    """The state tree of a checkpoint file's bytes; a ValueError when they are not one."""
    if data[:1] == b"\x80":
        raise ValueError("a pickle")
    _check_members(data)
    with np.load(io.BytesIO(data), allow_pickle=False) as npz:
        if "state" not in npz.files:
            raise ValueError("no state member")
        text = npz["state"]
        if text.dtype != np.uint8 or text.ndim != 1:
            raise ValueError("state member is not text")
        tree = json.loads(text.tobytes().decode())
        if not isinstance(tree, dict) or tree.get("format") != FORMAT:
            raise ValueError("not a swarmlab checkpoint")
        if tree.get("version") != VERSION:
            raise ValueError(f"format version {tree.get('version')!r}, this swarmlab reads version {VERSION}")
        arrays = {name: npz[name] for name in npz.files if name != "state"}
    return _Decoder(arrays)(tree["state"])


def _check_members(data: bytes) -> None:
    """Every member stored (not compressed) and no bigger than its header says, so reading a
    crafted file allocates no more than the file's own size."""
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        for info in zf.infolist():
            if info.compress_type != zipfile.ZIP_STORED or info.file_size > len(data):
                raise ValueError(f"member {info.filename!r} is compressed or oversized")
            with zf.open(info) as f:
                fmt = np.lib.format
                version = fmt.read_magic(f)
                if version not in ((1, 0), (2, 0)):
                    raise ValueError(f"member {info.filename!r}: .npy version {version}")
                read = fmt.read_array_header_1_0 if version == (1, 0) else fmt.read_array_header_2_0
                shape, _, dtype = read(f)
                if dtype.hasobject or math.prod(shape) * dtype.itemsize > info.file_size:
                    raise ValueError(f"member {info.filename!r} claims more data than it holds")


def save(path: Path, state: dict) -> None:
    atomic_write_bytes(Path(path), dumps(state), sync=True)


def remove_stale_temporaries(run_dir: Path) -> None:
    """The temporary file of a checkpoint write a kill cut short (called while holding the directory's lock)."""
    for p in Path(run_dir).glob(f".{NAME}.*.tmp"):
        try:
            p.unlink()
        except OSError:
            pass


def load(path: Path) -> dict:
    """The checkpoint's state; a one-line ConfigError when it is missing, a pickle of an older
    version (never unpickled) or unreadable. The file is never touched."""
    path = Path(path)
    if path.name == LEGACY or (not path.exists() and (path.parent / LEGACY).is_file()):
        legacy = path if path.name == LEGACY else path.parent / LEGACY
        raise ConfigError(f"resume: {legacy} is a pickle checkpoint of an older swarmlab; it is not read (loading a "
                          f"pickle can run code); start the run again in a new directory")
    if not path.is_file():
        raise ConfigError(f"resume: checkpoint file {path} not found")
    try:
        data = path.read_bytes()
        if data[:1] == b"\x80":
            raise ConfigError(f"resume: {path} is a pickle, not a swarmlab checkpoint; it is not read (loading a "
                              f"pickle can run code)")
        state = loads(data)
        if not isinstance(state, dict) or "optimizer" not in state:
            raise ValueError("not a checkpoint")
        epoch = state["epoch"]
        if type(epoch) is not int or epoch < 0:
            raise ValueError("bad epoch")
    except ConfigError:
        raise
    except (ValueError, TypeError, KeyError, OSError, EOFError, zipfile.BadZipFile, UnicodeDecodeError,
            RecursionError) as exc:
        raise ConfigError(f"resume: {path} is not a readable swarmlab checkpoint ({type(exc).__name__})") from None
    return state


def exists(run_dir: Path) -> bool:
    """A checkpoint of either format (the old one so that it is refused by name, not ignored)."""
    run_dir = Path(run_dir)
    return (run_dir / NAME).exists() or (run_dir / LEGACY).exists()

