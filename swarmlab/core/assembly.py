"""One assembly path: config -> components -> compiled episode.

Every entry point (the run, `swarmlab.tools.evaluate`, `swarmlab.tools.plots`, evaluator workers,
the sweep callback, the benchmarks) builds its components here and nowhere else:

- `compose(overrides)`: Hydra's composition of the config tree (built-in and plugin options);
- `typed_config(cfg)`: the one typed run config (`SwarmlabConfig`), built once from the whole
  composed config: top-level settings checked, every group its validated dataclass instance,
  interpolations resolved across groups (`fitness.window=${world.ticks}`);
- `component_configs(cfg)`: the groups of that typed config, by group name;
- `check_compatible(configs)`: an optimiser and a controller that take the same genomes;
- `build_episode(configs)`: world, dynamics, sensor, encoder, decoder, controller and
  fitness wired into one compiled `Episode`, each built with the components before it as
  its context (`swarmlab.core.contracts`);
- `episode_from_spec(spec)`: the same in a worker process, from a plain-dict spec;
- `load_run(run_dir)`: a finished or interrupted run's config, episode and best genome.
"""
from __future__ import annotations

import dataclasses
import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, ListConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from swarmlab.core import registry
from swarmlab.core.config import SwarmlabConfig
from swarmlab.core.episode import Episode
from swarmlab.core.errors import ConfigError

# the groups whose components make up the compiled episode (the rest drive the run)
EPISODE_GROUPS = ("world", "dynamics", "sensor", "encoder", "decoder", "controller", "fitness", "descriptor")
OPTIONAL_GROUPS = ("descriptor",)  # a config without it (a run from before the group) measures nothing


def compose(overrides=(), config_name: str = "config") -> DictConfig:
    """The composed config for these overrides, exactly as `python -m swarmlab` sees it."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    from swarmlab.core.paths import conf_dir

    registry.load_components()  # built-ins and plugins (their options, their conf/ trees)
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        return hydra_compose(config_name, overrides=list(overrides))


def group_options(group: str) -> list[str]:
    """Every option of a config group: registered components and YAML options, built-in and plugin."""
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from swarmlab.core.paths import conf_dir

    registry.load_components()
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        options = GlobalHydra.instance().config_loader().get_group_options(group)
    return sorted(o for o in options if not o.startswith("base_"))


def typed_config(cfg: DictConfig) -> SwarmlabConfig:
    """The one typed run config of a composed config, built once: a `SwarmlabConfig` whose
    top-level settings are checked and whose group fields hold each group's validated
    dataclass instance (None for a group the config leaves out). Interpolations resolve
    against the whole config (`registry.typed_groups`); a one-line ConfigError names the field."""
    top = {}
    for f in dataclasses.fields(SwarmlabConfig):
        if f.name in registry.REGISTRIES or f.name not in cfg:
            continue
        try:
            value = cfg[f.name]
            if isinstance(value, (DictConfig, ListConfig)):
                value = OmegaConf.to_container(value, resolve=True)
        except OmegaConfBaseException as exc:
            raise ConfigError(registry.one_line(exc, f.name)) from None
        top[f.name] = value
    run = SwarmlabConfig(**top)
    groups = registry.typed_groups(cfg)
    for group in registry.GROUPS:
        setattr(run, group, groups.get(group))
    return run


def component_configs(cfg: DictConfig) -> dict[str, Any]:
    """Typed (validated) dataclass config of every group the config has (`typed_config`'s groups)."""
    run = typed_config(cfg)
    return {g: getattr(run, g) for g in registry.GROUPS if getattr(run, g) is not None}


def check_compatible(configs: dict[str, Any]) -> None:
    """An optimiser evolves one kind of genome; the controller must take that kind."""
    opt = registry.optimizers.entry(configs["optimizer"].name).cls
    ctrl = registry.controllers.entry(configs["controller"].name).cls
    if opt.genome_kind != ctrl.genome_kind:
        raise ConfigError(
            f"optimizer={configs['optimizer'].name}: evolves {opt.genome_kind} genomes, but "
            f"controller={configs['controller'].name} takes {ctrl.genome_kind} genomes; "
            f"pick a matching pair (symbolic+cmaes, snn+eons)"
        )


def build_components(configs: dict[str, Any]) -> dict[str, Any]:
    """The episode's components in the data path's order (`EPISODE_GROUPS`), each built through its
    registry with the components built before it as its context, by group name (a fitness may
    take `world` and `dynamics`; each holds its typed config as `.cfg`). A component gets the
    names its constructor lists, all of them with `**kwargs` (`registry.accepted_context`)."""
    c: dict[str, Any] = {}
    for group in EPISODE_GROUPS:
        if group in OPTIONAL_GROUPS and configs.get(group) is None:
            continue
        c[group] = registry.REGISTRIES[group].build(configs[group], **c)
    return c


def check_episode(configs: dict[str, Any]) -> None:
    """Build the components (their cross-checks run) without compiling anything."""
    build_components(configs)


def build_episode(configs: dict[str, Any]) -> Episode:
    """The compiled episode of these component configs."""
    episode = Episode(**build_components(configs))
    episode.spec = {g: asdict(configs[g]) for g in EPISODE_GROUPS if g in configs}
    return episode


_EPISODES: dict[str, Episode] = {}


def episode_from_spec(spec: dict) -> Episode:
    """Rebuild an episode in a worker process from its plain-dict spec (cached per process)."""
    key = json.dumps(spec, sort_keys=True, default=str)
    if key not in _EPISODES:
        configs = {g: registry.REGISTRIES[g].config_object(dict(v)) for g, v in spec.items()}
        _EPISODES[key] = build_episode(configs)
    return _EPISODES[key]


@dataclass
class LoadedRun:
    run_dir: Path
    cfg: DictConfig  # the run's resolved config (.hydra/config.yaml)
    configs: dict[str, Any]
    episode: Episode
    genome: Any  # the best genome saved so far, or None when none was written yet

    @property
    def fitness_name(self) -> str:
        return self.configs["fitness"].name

    @property
    def spawns(self):
        """The run's spawn sets (`spawns.*`)."""
        return spawns_of(self.cfg)

    @property
    def train_spawns(self) -> list[int]:
        return self.spawns.seeds("train")


def spawns_of(cfg: DictConfig):
    """The checked spawn sets of a composed or saved config (`SpawnsConfig`; defaults where it has none)."""
    from swarmlab.run.spawns import SpawnsConfig

    node = cfg.get("spawns") if isinstance(cfg, DictConfig) else None
    values = OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else {}
    try:
        return SpawnsConfig(**values)
    except TypeError as exc:  # a key of another version
        raise ConfigError(f"spawns: {exc}") from None


def run_config(run_dir: Path) -> DictConfig:
    """The resolved config a run directory was started with."""
    path = Path(run_dir) / ".hydra" / "config.yaml"
    if not path.is_file():
        raise ConfigError(f"{run_dir}: not a run directory (no .hydra/config.yaml)")
    try:
        cfg = OmegaConf.load(path)
    except Exception as exc:
        raise ConfigError(f"{path}: not a readable config ({type(exc).__name__})") from None
    if not isinstance(cfg, DictConfig):
        raise ConfigError(f"{path}: expected a config mapping")
    return cfg


def load_run(run_dir: Path, overrides=()) -> LoadedRun:
    """Rebuild a run from its directory: config (with `key=value` overrides on top), episode, best genome."""
    run_dir = Path(run_dir)
    registry.load_components()
    cfg = run_config(run_dir)
    if overrides:
        cfg = OmegaConf.merge(cfg, OmegaConf.from_dotlist([o.lstrip("+") for o in overrides]))
    configs = component_configs(cfg)
    episode = build_episode(configs)
    genome = None
    genome_file = run_dir / "best_genome.json"
    if genome_file.is_file():
        try:
            data = json.loads(genome_file.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise ConfigError(f"{genome_file}: not valid JSON ({exc})") from None
        genome = episode.controller.genome_from_json(data, source=str(genome_file))
    return LoadedRun(run_dir, cfg, configs, episode, genome)


def episode_for(overrides=()) -> Episode:
    """The Python API in one call: the compiled episode for these command-line overrides."""
    return build_episode(component_configs(compose(overrides)))
