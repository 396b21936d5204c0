from hydra import compose, initialize_config_dir

import swarmlab.components  # noqa: F401
from swarmlab import experiment
from swarmlab.paths import conf_dir


def compose_cfg(overrides=()):
    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        return compose("config", overrides=list(overrides))


def episode_for(overrides=()):
    cfg = compose_cfg(overrides)
    return experiment.build_episode(experiment.component_configs(cfg)), cfg
