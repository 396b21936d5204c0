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
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Callable

from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf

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
            cs.store(group=self.group, name=name, node=config)
            cs.store(group=self.group, name=f"base_{name}", node=config)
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
        """The typed dataclass instance of a composed group config (runs its validation)."""
        if isinstance(cfg, DictConfig):
            entry = self.entry(str(cfg.get("name")))
            obj = OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(entry.config), cfg))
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
        component = entry.cls(obj, **context)
        missing = [a for a in contracts.CONTRACTS[self.group].provides if not hasattr(component, a)]
        if missing:
            raise ConfigError(f"{entry.origin}: {self.group}={entry.name} ({entry.cls.__name__}) does not set "
                              f"{', '.join(missing)} (see the {self.group} contract in swarmlab/core/contracts.py)")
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

    def forget(self, origin: str) -> None:
        """Drop what module `origin` registered (a plugin that failed its checks)."""
        for name in [n for n, e in self._entries.items() if e.origin == origin]:
            del self._entries[name]


GROUPS = tuple(contracts.CONTRACTS)
REGISTRIES: dict[str, Registry] = {g: Registry(g) for g in GROUPS}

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
optimizers = REGISTRIES["optimizer"]
evaluators = REGISTRIES["evaluator"]
loggers = REGISTRIES["logger"]
