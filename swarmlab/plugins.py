"""Plugin discovery: user components register themselves on import.

Sources, in order: the `swarmlab.plugins` entry-point group of installed packages,
every module or package in `./plugins/`, and each directory in $SWARMLAB_PLUGINS
(os.pathsep-separated). A plugin directory is put on sys.path, so its modules import
by plain name in every process (compiled episode kernels import them too). A plugin
directory may hold a `conf/` tree of YAML options; it is added to Hydra's search path.
"""
from __future__ import annotations

import importlib
import os
import sys
from importlib.metadata import entry_points
from pathlib import Path

from swarmlab.errors import ConfigError

_LOADED: set[str] = set()


def plugin_dirs() -> list[Path]:
    dirs = [Path.cwd() / "plugins"]
    dirs += [Path(p) for p in os.environ.get("SWARMLAB_PLUGINS", "").split(os.pathsep) if p]
    seen, out = set(), []
    for d in dirs:
        r = d.resolve()
        if r not in seen and r.is_dir():
            seen.add(r)
            out.append(r)
    return out


def load_plugins() -> list[str]:
    """Import every plugin once; returns the module names loaded."""
    for ep in entry_points(group="swarmlab.plugins"):
        if ep.value not in _LOADED:
            ep.load()
            _LOADED.add(ep.value)
    for d in plugin_dirs():
        if str(d) not in sys.path:
            sys.path.insert(0, str(d))
        for item in sorted(d.iterdir()):
            if item.name.startswith(("_", ".")) or item.name == "conf":
                continue
            if item.suffix == ".py" or (item / "__init__.py").is_file():
                name = item.stem
                if name in _LOADED:
                    continue
                try:
                    importlib.import_module(name)
                except Exception as exc:
                    raise ConfigError(f"{item}: plugin failed to import: {type(exc).__name__}: {exc}") from exc
                _LOADED.add(name)
    return sorted(_LOADED)


def plugin_conf_dirs() -> list[Path]:
    return [d / "conf" for d in plugin_dirs() if (d / "conf").is_dir()]
