# @package _global_
# The 3-bin decoder ablation (v in {-0.2, 0, 0.2} m/s, w in {-2, 0, 2} rad/s) under snn_refine;
# the coarser decoder mills less tightly, so refining and validation start at 0.90. Its
# populations take longer to get there (46-87 epochs on seeds 0-2 with restarts alone,
# docs/beyond-the-paper.md), so they are not restarted for their age (restart_every: 0): at 35,
# seed 10 restarted for 30,000 episodes without reaching 0.90 (docs/learning-speed.md).
defaults:
  - snn_refine
  - override /decoder: rate3

spawns:
  validate_min: 0.90
optimizer:
  refine_from: 0.90
  restart_below: 0.90
  restart_every: 0
tags:
  experiment: snn_refine_rate3
