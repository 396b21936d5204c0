# @package _global_
# Aggregation (plugins/aggregation.py) with the paper's SNN pipeline: Caspian network per
# robot evolved by EONS at the paper's settings.
defaults:
  - paper_snn
  - override /fitness: aggregation

tags:
  experiment: aggregation_snn
