"""Every group option and every experiment preset composes and builds; bad values fail early."""
from pathlib import Path

import pytest

from helpers import compose_cfg
from swarmlab.core import assembly, registry
from swarmlab.__main__ import precompose
from swarmlab.core.errors import ConfigError
from swarmlab.core.paths import conf_dir


def all_options():
    for group in registry.GROUPS:
        for name in assembly.group_options(group):
            yield group, name


@pytest.mark.parametrize("group,name", list(all_options()))
def test_every_group_option_composes(group, name):
    cfg = compose_cfg([f"{group}={name}"])
    configs = assembly.component_configs(cfg)
    assert group in configs
    if group in registry.LIST_GROUPS:  # the option alone, under its own name
        assert list(configs[group]) == [name] and configs[group][name].name == name
    else:
        registry.REGISTRIES[group].entry(configs[group].name)


PRESETS = sorted(p.stem for p in (conf_dir() / "experiment").glob("*.yaml"))


@pytest.mark.parametrize("preset", PRESETS)
def test_every_experiment_preset_builds_an_episode(preset):
    cfg = compose_cfg([f"experiment={preset}"])
    configs = assembly.component_configs(cfg)
    ep = assembly.build_episode(configs)
    assert ep.controller is not None


def test_defaults_are_the_papers_table_one():
    cfg = compose_cfg()
    c = assembly.component_configs(cfg)
    assert (c["world"].n_agents, c["world"].arena_size, c["world"].ticks) == (10, 1.2, 1000)
    assert c["fitness"].window == 450
    assert c["dynamics"].dt == pytest.approx(1 / 7.5)
    assert (c["dynamics"].v_max, c["dynamics"].w_max) == (0.2, 2.0)
    assert (c["sensor"].range, c["sensor"].fov, c["world"].agent_radius) == (3.6, 0.4, 0.075)
    assert c["optimizer"].popsize == 100 and cfg.epochs == 1000
    assert (c["controller"].name, c["optimizer"].name) == ("symbolic", "cmaes")


def test_typo_fails_at_composition_naming_the_key():
    with pytest.raises(Exception, match="fovv"):
        compose_cfg(["sensor.fovv=1"])
    with pytest.raises(Exception, match="n_agents"):
        compose_cfg(["world.n_agents=many"])


@pytest.mark.parametrize("override,field", [
    ("world.n_agents=-1", "world.n_agents"),
    ("sensor.fov=0", "sensor.fov"),
    ("sensor.fov=6.5", "sensor.fov"),
    ("sensor.mode=eyes", "sensor.mode"),
    ("optimizer.popsize=1", "optimizer.popsize"),
    ("fitness.window=2000", "fitness.window"),
])
def test_bad_values_name_the_field(override, field):
    cfg = compose_cfg([override])
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        assembly.build_episode(assembly.component_configs(cfg))
        registry.optimizers.build(cfg.optimizer, controller=None, seed=0)


def test_unknown_component_lists_the_options():
    with pytest.raises(ConfigError, match=r"controller=nope: unknown controller; available: .*symbolic"):
        precompose(["controller=nope"])
    precompose(["controller=symbolic", "-m", "seed=0,1"])


def test_conf_is_found():
    assert (conf_dir() / "config.yaml").is_file()
    assert Path(conf_dir()).name == "conf"


def test_a_preset_sets_top_level_keys_and_the_command_line_wins():
    assert compose_cfg(["experiment=snn_robust"]).max_episodes == 30000
    assert compose_cfg(["experiment=snn_robust", "max_episodes=7"]).max_episodes == 7
    assert compose_cfg([]).epochs == 1000
