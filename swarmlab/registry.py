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
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Callable

from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf

from swarmlab.errors import ConfigError


@dataclass(frozen=True)
class Entry:
    name: str
    cls: type
    config: type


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
            if name in self._entries and self._entries[name].cls is not cls:
                raise ValueError(f"{self.group}/{name} is already registered by {self._entries[name].cls!r}")
            self._entries[name] = Entry(name, cls, config)
            cs = ConfigStore.instance()
            cs.store(group=self.group, name=name, node=config)
            cs.store(group=self.group, name=f"base_{name}", node=config)
            cls.registry_name = name
            cls.Config = config
            return cls

        return decorate

    def names(self) -> list[str]:
        return sorted(self._entries)

    def entry(self, name: str) -> Entry:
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
        return self.entry(obj.name).cls(obj, **context)


GROUPS = ("world", "dynamics", "sensor", "controller", "encoder", "decoder", "fitness", "optimizer", "evaluator", "logger")
REGISTRIES: dict[str, Registry] = {g: Registry(g) for g in GROUPS}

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
