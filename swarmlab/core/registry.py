"""One registry mechanism for every kind of component.

A component is a class plus a config dataclass. Registering it::

    @controllers.register("symbolic", SymbolicConfig)
    class SymbolicController: ...

puts the class in the group's name -> class table and stores the dataclass in
Hydra's ConfigStore as the option ``controller=symbolic`` (and as the schema
``base_symbolic`` that YAML variants extend). Composition therefore checks keys and
types against the dataclass before any compute. Built-ins and plugins use this
decorator alike; components are always built through ``Registry.build``, never
through ``_target_`` strings.

Registering checks the class against its group's contract (`swarmlab.core.contracts`); the
compiled parts are checked once the registering module has finished importing. The
built-ins and every plugin are loaded in one place, `load_components()`, on the first
lookup, so no entry point can forget the plugins.

A composed config becomes typed once, on the whole of it (`typed_groups`): each group's
dataclass instance resolves its interpolations against every other group, so
`fitness.window=${world.ticks}` and a dataclass default `dt: float = "${dynamics.dt}"` work
on the command line, in presets and in plugins alike.
"""
from __future__ import annotations

import copy
import dataclasses
import inspect
from dataclasses import dataclass
from typing import Any, Callable, Iterable

from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf, open_dict, read_write
from omegaconf.errors import OmegaConfBaseException

from swarmlab.core import contracts
from swarmlab.core.errors import ConfigError


@dataclass(frozen=True)
class Entry:
    name: str
    cls: type
    config: type
    origin: str  # the module that registered it (a plugin's name, for error messages)


class Registry:
    def __init__(self, group: str):
        self.group = group
        self._entries: dict[str, Entry] = {}

    def register(self, name: str, config: type) -> Callable[[type], type]:
        if not dataclasses.is_dataclass(config):
            raise TypeError(f"{self.group}/{name}: config must be a dataclass, got {config!r}")
        fields = {f.name: f for f in dataclasses.fields(config)}
        if "name" not in fields or fields["name"].default != name:
            raise TypeError(f"{self.group}/{name}: {config.__name__} needs a field `name: str = {name!r}`")

        def decorate(cls: type) -> type:
            origin = cls.__module__
            if name in self._entries and self._entries[name].cls is not cls:
                raise ConfigError(f"{origin}: {self.group}={name} is already registered by "
                                  f"{self._entries[name].origin}; pick another name")
            missing = contracts.violations(self.group, cls)
            if missing:
                raise ConfigError(f"{origin}: {self.group}={name} ({cls.__name__}) does not meet the {self.group} "
                                  f"contract: missing {', '.join(missing)} (see swarmlab/core/contracts.py)")
            self._entries[name] = Entry(name, cls, config, origin)
            cs = ConfigStore.instance()
            # a list-valued group (reporter) keeps each chosen option under its own name
            package = f"{self.group}.{name}" if self.group in LIST_GROUPS else None
            cs.store(group=self.group, name=name, node=config, package=package)
            cs.store(group=self.group, name=f"base_{name}", node=config, package=package)
            cls.registry_name = name
            cls.Config = config
            return cls

        return decorate

    def names(self) -> list[str]:
        load_components()
        return sorted(self._entries)

    def entries(self) -> list[Entry]:
        load_components()
        return [self._entries[n] for n in sorted(self._entries)]

    def entry(self, name: str) -> Entry:
        load_components()
        try:
            return self._entries[name]
        except KeyError:
            raise ConfigError(
                f"{self.group}={name}: unknown {self.group}; available: {', '.join(self.names()) or '(none)'}"
            ) from None

    def config_object(self, cfg: Any) -> Any:
        """The typed dataclass instance of one group's config (runs its validation). The group of a
        composed config resolves against the whole config it belongs to (`typed_groups`); a
        mapping on its own resolves against itself alone."""
        if isinstance(cfg, DictConfig) and self.group in LIST_GROUPS:  # one option of a list-valued group
            key = str(cfg.get("name"))
            obj = typed_groups(OmegaConf.create({self.group: {key: cfg}}), [self.group])[self.group][key]
        elif isinstance(cfg, DictConfig):
            parent = cfg._get_parent()
            if not (isinstance(parent, DictConfig) and cfg._key() == self.group):
                parent = OmegaConf.create({self.group: cfg})
            obj = typed_groups(parent, [self.group])[self.group]
        elif dataclasses.is_dataclass(cfg):
            obj = cfg
        elif isinstance(cfg, dict):
            entry = self.entry(str(cfg.get("name")))
            obj = entry.config(**cfg)
        else:
            raise ConfigError(f"{self.group}: expected a config mapping, got {type(cfg).__name__}")
        return obj

    def build(self, cfg: Any, **context: Any) -> Any:
        obj = self.config_object(cfg)
        entry = self.entry(obj.name)
        component = entry.cls(obj, **accepted_context(entry.cls, context))
        missing = [a for a in contracts.CONTRACTS[self.group].provides if not hasattr(component, a)]
        if missing:
            raise ConfigError(f"{entry.origin}: {self.group}={entry.name} ({entry.cls.__name__}) does not set "
                              f"{', '.join(missing)} (see the {self.group} contract in swarmlab/core/contracts.py)")
        n = getattr(component, "n_features", 1)
        if self.group == "fitness" and (isinstance(n, bool) or not isinstance(n, int) or n < 1):  # a score needs a feature
            raise ConfigError(f"{entry.origin}: {self.group}={entry.name} ({entry.cls.__name__}): n_features must be "
                              f"a positive integer (the numbers its tick writes per tick), got {n!r}")
        return component

    def check_kernel_parts(self, origin: str) -> None:
        """Every component registered by module `origin` defines its compiled parts."""
        import importlib

        for e in list(self._entries.values()):
            if e.origin != origin or not contracts.kernel_functions(self.group, e.cls):
                continue
            module_name = getattr(e.cls, "kernel_module", None)
            try:
                module = importlib.import_module(module_name)
            except Exception as exc:
                raise ConfigError(f"{origin}: {self.group}={e.name}: kernel_module {module_name!r} does not import "
                                  f"({type(exc).__name__}: {exc})") from None
            missing = [f for f in contracts.kernel_functions(self.group, e.cls) if not callable(getattr(module, f, None))]
            if missing:
                raise ConfigError(f"{origin}: {self.group}={e.name}: kernel_module {module_name} does not define "
                                  f"{', '.join(missing)} (see the compiled parts in swarmlab/core/contracts.py)")
            for f in contracts.kernel_functions(self.group, e.cls):
                want = contracts.KERNEL_ARITY.get((self.group, f))
                try:
                    params = inspect.signature(getattr(getattr(module, f), "py_func", getattr(module, f))).parameters
                except (TypeError, ValueError):
                    continue
                if want is not None and len(params) != want and not any(
                        p.kind is inspect.Parameter.VAR_POSITIONAL for p in params.values()):
                    raise ConfigError(f"{origin}: {self.group}={e.name}: {module_name}.{f}({', '.join(params)}) takes "
                                      f"{len(params)} arguments, expected {want} (see the compiled parts in "
                                      f"swarmlab/core/contracts.py)")

    def origins(self) -> set[str]:
        """The modules that registered this group's options (no loading)."""
        return {e.origin for e in self._entries.values()}

    def forget(self, origin: str) -> None:
        """Drop what module `origin` registered (a plugin that failed its checks)."""
        for name in [n for n, e in self._entries.items() if e.origin == origin]:
            del self._entries[name]


GROUPS = tuple(contracts.CONTRACTS)
LIST_GROUPS = ("reporter",)  # groups of which a config picks any number of options
REGISTRIES: dict[str, Registry] = {g: Registry(g) for g in GROUPS}


def accepted_context(cls: type, context: dict[str, Any]) -> dict[str, Any]:
    """The part of the builder's context a component's constructor takes: all of it when it
    accepts `**kwargs`, else the names it lists (so offering more context breaks no component)."""
    try:
        params = inspect.signature(cls).parameters
    except (TypeError, ValueError):
        return context
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return context
    return {k: v for k, v in context.items() if k in params}


def one_line(exc: BaseException, group: str = "") -> str:
    """An OmegaConf error in one line naming the field: `fitness.window: Interpolation key ... not found`."""
    lines = [ln.strip() for ln in str(exc).strip().splitlines() if ln.strip()]
    if not lines:
        return f"{group}: {type(exc).__name__}" if group else type(exc).__name__
    key = next((ln.split(":", 1)[1].strip() for ln in lines[1:] if ln.startswith("full_key:")), "")
    if group and not (key == group or key.startswith(group + ".")):
        key = f"{group}.{key}" if key else group  # a key of the group's own dataclass
    return f"{key}: {lines[0]}" if key else lines[0]


def typed_groups(cfg: DictConfig, groups: Iterable[str] | None = None) -> dict[str, Any]:
    """Each group of a composed config (every group it has, or those named) as its dataclass
    instance, converted once on the whole config: interpolations resolve against every group
    (`${world.ticks}`), dataclass defaults included (`dt: float = "${dynamics.dt}"`), and each
    dataclass runs its validation. A group that is not typed yet (a YAML option without a
    schema, a config read back from a run directory) is first laid over its dataclass's
    defaults, in a copy of the whole config; `cfg` itself is never changed. Raises a one-line
    ConfigError naming the field."""
    load_components()
    names = [g for g in (GROUPS if groups is None else groups) if g in cfg]
    # (group, key): the node cfg[group] of a group, cfg[group][key] of a list-valued group's option
    entries: dict[tuple[str, str | None], Entry] = {}
    for g in names:
        try:
            node = cfg[g]
            if node is None:
                continue
            if not isinstance(node, DictConfig):
                raise ConfigError(f"{g}: expected a config mapping, got {type(node).__name__}")
            options = [(k, node[k]) for k in node] if g in LIST_GROUPS else [(None, node)]
            for k, option in options:
                if not isinstance(option, DictConfig):
                    raise ConfigError(f"{g}.{k}: expected a {g} option, got {type(option).__name__}")
                entries[(g, k)] = REGISTRIES[g].entry(str(option.get("name")))
        except OmegaConfBaseException as exc:
            raise ConfigError(one_line(exc, g)) from None

    def at(root, g, k):
        return root[g] if k is None else root[g][k]

    def where(g, k):
        return g if k is None else f"{g}.{k}"

    root = cfg
    untyped = [(g, k) for (g, k), e in entries.items() if OmegaConf.get_type(at(cfg, g, k)) is not e.config]
    if untyped:
        root = copy.deepcopy(cfg)
        with read_write(root), open_dict(root):
            for g, k in untyped:
                try:
                    typed = OmegaConf.merge(OmegaConf.structured(entries[(g, k)].config), at(root, g, k))
                    if k is None:
                        root[g] = typed
                    else:
                        with open_dict(root[g]):
                            root[g][k] = typed
                except OmegaConfBaseException as exc:
                    raise ConfigError(one_line(exc, where(g, k))) from None
    out: dict[str, Any] = {g: {} for g in names if g in LIST_GROUPS and cfg[g] is not None}
    for g, k in entries:
        try:
            obj = OmegaConf.to_object(at(root, g, k))
        except OmegaConfBaseException as exc:
            raise ConfigError(one_line(exc, where(g, k))) from None
        if k is None:
            out[g] = obj
        else:
            out[g][str(k)] = obj
    return out


_LOADING = False


def load_components() -> None:
    """Import the built-ins, then every plugin, once per process (on the first lookup)."""
    global _LOADING
    if _LOADING:
        return
    _LOADING = True  # set first: the imports below register through this module
    import swarmlab.components  # noqa: F401
    from swarmlab.core.plugins import load_plugins

    check_kernel_parts("swarmlab")
    load_plugins()


def plugin_fault(exc: BaseException, configs: dict[str, Any]) -> ConfigError | None:
    """A one-line error naming the plugin component that `exc` came from, or None when no plugin
    of `configs` is involved (then it is swarmlab's own error). Evidence: the plugin's file in a
    traceback or a message of the exception's chain, its compiled function named (numba's
    typing errors), or an exception out of the compiled episode (built-in compiled parts do not
    raise) when plugins put compiled parts into it."""
    import sys
    import traceback

    chain, e = [], exc
    while e is not None and e not in chain and len(chain) < 10:
        chain.append(e)
        e = e.__cause__ or e.__context__
    files = {f.filename for e in chain for f in traceback.extract_tb(e.__traceback__)}
    text = " ".join(str(e) for e in chain)
    from_episode = any(f.replace("\\", "/").endswith("swarmlab/core/episode.py") for f in files)
    named, compiled = [], []
    for group in GROUPS:
        options = configs.get(group)
        for cfg in ((options or {}).values() if group in LIST_GROUPS else [options]):
            name = getattr(cfg, "name", None)
            entry = REGISTRIES[group]._entries.get(str(name)) if name is not None else None
            if entry is None or entry.origin.startswith("swarmlab"):
                continue
            module = sys.modules.get(getattr(entry.cls, "kernel_module", None) or entry.origin)
            path = str(getattr(module, "__file__", "") or "")
            parts = [getattr(module, f, None) for f in contracts.kernel_functions(group, entry.cls)] if module else []
            if (any(p is not None and repr(getattr(p, "py_func", p)) in text for p in parts)
                    or (path and (path in files or path in text)) or f"{entry.origin}." in text):
                named.append((group, entry))
            elif any(p is not None for p in parts):
                compiled.append((group, entry))
    blamed = named or (compiled if from_episode else [])
    if not blamed:
        return None
    # the original error (numba wraps one raised in a parallel region; joblib chains the worker's
    # formatted traceback, _RemoteTraceback, below the re-raised original)
    own = [e for e in chain if type(e).__name__ != "_RemoteTraceback"]
    first = own[-1] if own else chain[0]
    detail = " ".join(str(first).split())
    detail = detail if len(detail) <= 300 else detail[:297] + "..."
    who = ", ".join(f"{g}={e.name} (plugin {e.origin})" for g, e in blamed)
    how = "" if named else "its compiled part raised in the episode: "
    return ConfigError(f"{who}: {how}{type(first).__name__}" + (f": {detail}" if detail else ""))


def check_kernel_parts(origin_prefix: str) -> None:
    origins = {e.origin for r in REGISTRIES.values() for e in r._entries.values()}
    for origin in sorted(o for o in origins if o == origin_prefix or o.startswith(origin_prefix + ".")):
        for r in REGISTRIES.values():
            r.check_kernel_parts(origin)

worlds = REGISTRIES["world"]
dynamics = REGISTRIES["dynamics"]
sensors = REGISTRIES["sensor"]
controllers = REGISTRIES["controller"]
encoders = REGISTRIES["encoder"]
decoders = REGISTRIES["decoder"]
fitnesses = REGISTRIES["fitness"]
descriptors = REGISTRIES["descriptor"]
optimizers = REGISTRIES["optimizer"]
evaluators = REGISTRIES["evaluator"]
reporters = REGISTRIES["reporter"]
