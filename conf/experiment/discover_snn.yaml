# @package _global_
# Discover what a spiking controller can do (docs/discovering.md): MAP-Elites whose variation is
# EONS's mutations fills the same archive as discover_symbolic, over Brown et al.'s swarm
# measures, each cell keeping its most circular network. 100 epochs x 100 networks = 10,000 episodes.
defaults:
  - override /controller: snn
  - override /descriptor: swarm
  - override /optimizer: map_elites_eons
  - override /reporter: [history, progress, checkpoint, test, figures, animation, mlflow, archive]

epochs: 100
descriptor:
  window: ${fitness.window}  # the behaviour over the ticks the fitness reads
  measures: [average_speed, scatter, group_rotation]
optimizer:
  bins: [10, 20, 20]
  batch_size: 100
  mutations: 1
tags:
  experiment: discover_snn
