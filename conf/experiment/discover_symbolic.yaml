# @package _global_
# Discover the binary controller's behaviours (docs/discovering.md): CMA-MAE (pyribs) fills an
# archive over Brown et al.'s swarm measures, each cell keeping its most circular controller.
# The budget of one paper run: 100 epochs x 100 candidates = 10,000 episodes.
defaults:
  - override /controller: symbolic
  - override /descriptor: swarm
  - override /optimizer: cma_mae
  - override /reporter: [history, progress, checkpoint, test, figures, animation, mlflow, archive]

epochs: 100
descriptor:
  window: ${fitness.window}  # the behaviour over the ticks the fitness reads
  measures: [average_speed, scatter, group_rotation]
optimizer:
  bins: [10, 20, 20]
  batch_size: 100
  emitters: 5
tags:
  experiment: discover_symbolic
