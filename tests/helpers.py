from swarmlab.core import assembly


def compose_cfg(overrides=()):
    return assembly.compose(overrides)


def episode_for(overrides=()):
    cfg = compose_cfg(overrides)
    return assembly.build_episode(assembly.component_configs(cfg)), cfg
