# @package _global_
# Aggregation (plugins/aggregation.py) with the paper's symbolic pipeline: 4-gene binary
# controller tuned by CMA-ES at the paper's settings.
defaults:
  - paper_symbolic
  - override /fitness: aggregation

tags:
  experiment: aggregation_symbolic
