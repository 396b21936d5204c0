# @package _global_
# The 3-bin decoder ablation (v in {-0.2, 0, 0.2} m/s, w in {-2, 0, 2} rad/s) under snn_refine;
# the coarser decoder mills less tightly, so refining and validation start at 0.90.
defaults:
  - snn_refine
  - override /decoder: rate3

spawns:
  validate_min: 0.90
optimizer:
  refine_from: 0.90
  restart_below: 0.90
tags:
  experiment: snn_refine_rate3
