# @package _global_
# The 3-bin decoder ablation (v in {-0.2, 0, 0.2} m/s, w in {-2, 0, 2} rad/s) under snn_robust;
# the coarser decoder mills less tightly, so racing starts at 0.90 (its populations stay below
# restart_below = 0.95, so stagnant ones always restart).
defaults:
  - snn_robust
  - override /decoder: rate3

spawns:
  validate_min: 0.90
tags:
  experiment: snn_robust_rate3
