"""Plugin discovery: user components register themselves on import.

Sources, in order: the `swarmlab.plugins` entry-point group of installed packages,
every module or package in `./plugins/`, and each directory in $SWARMLAB_PLUGINS
(os.pathsep-separated; a directory that does not exist is an error). A plugin directory
is appended to sys.path and to $PYTHONPATH, so its modules import by plain name in every
process, workers and cluster jobs included (compiled episode kernels import them too). A
plugin never replaces an installed module: a plugin file named like one (`plugins/cma.py`)
is refused in one line naming both, before it is imported. A module that registers no
component is reported on stderr (a helper module can be named `_name.py`, which discovery
skips).
A plugin directory may hold a `conf/` tree of YAML options (`conf/<group>/<option>.yaml`,
`conf/experiment/<preset>.yaml`); Hydra finds it through swarmlab's search-path plugin
(`SwarmlabSearchPath`, below), so those options work exactly like built-ins.

A plugin that fails to import, registers a taken name, breaks its group's contract or
ships an unreadable YAML is refused in one line naming it and the problem.
"""
from __future__ import annotations

import importlib
import os
import sys
from importlib.metadata import entry_points
from pathlib import Path

from hydra.core.config_search_path import ConfigSearchPath
from hydra.core.plugins import Plugins
from hydra.plugins.search_path_plugin import SearchPathPlugin

from swarmlab.core.errors import ConfigError

ENV = "SWARMLAB_PLUGINS"
_LOADED: dict[str, str] = {}  # module name -> where it came from


def plugin_dirs() -> list[Path]:
    """./plugins (when present) and every directory named in $SWARMLAB_PLUGINS."""
    dirs = [Path.cwd() / "plugins"] if (Path.cwd() / "plugins").is_dir() else []
    for p in os.environ.get(ENV, "").split(os.pathsep):
        if not p:
            continue
        if not Path(p).is_dir():
            raise ConfigError(f"${ENV}: plugin directory {p} does not exist")
        dirs.append(Path(p))
    seen, out = set(), []
    for d in dirs:
        r = d.resolve()
        if r not in seen:
            seen.add(r)
            out.append(r)
    return out


def _export(dirs: list[Path]) -> None:
    """Make the plugin directories importable here and in every child process."""
    for d in dirs:  # last, in discovery order (also when inherited through $PYTHONPATH): an installed
        while str(d) in sys.path:  # module is never shadowed by a plugin's
            sys.path.remove(str(d))
        sys.path.append(str(d))
    for var in ("PYTHONPATH", ENV):
        parts = [p for p in os.environ.get(var, "").split(os.pathsep) if p]
        for d in dirs:
            if str(d) not in parts:
                parts.append(str(d))
        if parts:
            os.environ[var] = os.pathsep.join(parts)


def _taken_by(name: str, item: Path, dirs: list[Path]) -> str | None:
    """Where an installed (or built-in) module of the plugin's name lives, when not in the plugin's folder."""
    import importlib.util

    if name in sys.builtin_module_names:
        return "a built-in module"
    try:
        mod = sys.modules.get(name)
        origin = getattr(mod, "__file__", None) if mod is not None else None
        if mod is None:
            spec = importlib.util.find_spec(name)  # the plugin folders come last on sys.path
            origin = None if spec is None else (spec.origin or next(iter(spec.submodule_search_locations or []), None))
        elif origin is None:
            return f"the module {name} already imported"
    except (ImportError, ValueError):
        return None
    if origin is None or origin in ("built-in", "frozen"):
        return None if origin is None else f"a {origin} module"
    where = Path(origin).resolve()
    if any(where.is_relative_to(d) for d in [item.resolve().parent, *dirs]):
        return None  # a plugin folder's own (two folders with one name: the first one found is used)
    return origin


def _report_empty(name: str, source: str) -> None:
    """A plugin module that registered nothing: said once (child processes inherit the note)."""
    from swarmlab.core import registry

    if any(o == name or o.startswith(name + ".") for r in registry.REGISTRIES.values() for o in r.origins()):
        return
    said = [p for p in os.environ.get("SWARMLAB_PLUGINS_REPORTED", "").split(os.pathsep) if p]
    if source in said:
        return
    print(f"swarmlab: {source}: registers no component (not a plugin? a helper module can be named "
          f"_{name}.py, which plugin discovery skips)", file=sys.stderr)
    os.environ["SWARMLAB_PLUGINS_REPORTED"] = os.pathsep.join([*said, source])


def _import(name: str, source: str, load) -> None:
    from swarmlab.core import registry

    if name in _LOADED:
        return
    try:
        load()
    except ConfigError:
        for r in registry.REGISTRIES.values():
            r.forget(name)
        raise
    except (Exception, SystemExit, KeyboardInterrupt) as exc:  # a plugin may not end or interrupt the command
        for r in registry.REGISTRIES.values():
            r.forget(name)
        if isinstance(exc, SystemExit):
            what = f"called sys.exit({exc.code!r}) at import"
        else:
            text = " ".join(str(exc).split())[:300]
            what = f"failed to import: {type(exc).__name__}" + (f": {text}" if text else "")
        raise ConfigError(f"{source}: plugin {what}") from None
    _LOADED[name] = source
    try:
        registry.check_kernel_parts(name)
    except ConfigError:
        for r in registry.REGISTRIES.values():
            r.forget(name)
        raise


def load_plugins() -> list[str]:
    """Import every plugin once; returns the module names loaded."""
    register_search_path()
    for ep in entry_points(group="swarmlab.plugins"):
        _import(ep.value.split(":")[0], f"entry point {ep.name} ({ep.value})", ep.load)
    dirs = plugin_dirs()
    _export(dirs)
    for d in dirs:
        check_conf(d / "conf")
        load_dir(d, dirs)
    return sorted(_LOADED)


def load_dir(d: Path, dirs: list[Path] | None = None) -> list[str]:
    """Import the plugins of one more directory (also a dask worker's copy of the submitting
    process's plugins: `swarmlab.components.dask_workers.ShipPlugins`); a module of a name
    already loaded is kept, one named like an installed module is refused."""
    d = Path(d).resolve()
    _export([d])
    for item in sorted(d.iterdir()):
        if item.name.startswith(("_", ".")) or item.name == "conf":
            continue
        if item.suffix == ".py" or (item / "__init__.py").is_file():
            name = item.stem
            if name not in _LOADED:
                taken = _taken_by(name, item, dirs if dirs is not None else [d])
                if taken is not None:
                    raise ConfigError(f"{item}: a plugin may not be named like the installed module {name} "
                                      f"({taken}); rename the plugin")
            _import(name, str(item), lambda name=name: importlib.import_module(name))
            _report_empty(name, str(item))
    return sorted(_LOADED)


def check_conf(conf: Path) -> None:
    """Every YAML option a plugin ships must parse."""
    if not conf.is_dir():
        return
    from omegaconf import OmegaConf

    for path in sorted(conf.rglob("*.yaml")):
        try:
            OmegaConf.load(path)
        except Exception as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise ConfigError(f"{path}: not a valid YAML option ({first})") from None


def plugin_conf_dirs() -> list[Path]:
    return [d / "conf" for d in plugin_dirs() if (d / "conf").is_dir()]



class SwarmlabSearchPath(SearchPathPlugin):
    """Plugin directories' `conf/` trees join swarmlab's config tree."""

    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        for d in plugin_conf_dirs():
            search_path.append(provider="swarmlab-plugin", path=f"file://{d}")


def register_search_path() -> None:
    """The plugins' conf/ trees and swarmlab's sweeper, for Hydra: YAML only, no plugin's code runs
    (what `--help` needs to list every option)."""
    Plugins.instance().register(SwarmlabSearchPath)  # idempotent
    # the default sweeper (conf/hydra/sweeper/validated.yaml), named here rather than left to
    # Hydra's scan of the hydra_plugins namespace, which an editable install can hide
    from hydra_plugins.swarmlab_launcher import LocalLauncher, SlurmLauncher
    from hydra_plugins.swarmlab_sweeper import ValidatedBasicSweeper

    Plugins.instance().register(ValidatedBasicSweeper)
    Plugins.instance().register(SlurmLauncher)  # hydra/launcher=slurm, slurm_local (conf/hydra/launcher/)
    Plugins.instance().register(LocalLauncher)
