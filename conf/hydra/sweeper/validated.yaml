# Hydra's basic sweeper (lists, range(), glob()), without composing each job a second time:
# `python -m swarmlab` has composed and validated every job before Hydra starts
# (hydra_plugins/swarmlab_sweeper). The default sweeper of conf/config.yaml.
_target_: hydra_plugins.swarmlab_sweeper.ValidatedBasicSweeper
max_batch_size: null
params: null
