# @package _global_
# The paper's symbolic baseline: 4-parameter binary controller tuned by CMA-ES.
defaults:
  - override /controller: symbolic
  - override /optimizer: cmaes

epochs: 1000
optimizer:
  popsize: 100
  sigma0: 0.2
tags:
  experiment: paper_symbolic
