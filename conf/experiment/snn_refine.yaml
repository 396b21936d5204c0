# @package _global_
# The paper's SNN pipeline (Caspian network per robot, one-hot encoder, rate decoder, training
# spawn 0), trained in two phases (docs/learning-speed.md): EONS with the paper's settings
# (P = 100) and restarts of a population that does not mill yet, until a network scores
# optimizer.refine_from on spawn 0; then CMA-ES on that network's parameters, structure fixed,
# each candidate scored on spawn 0 plus optimizer.refine_spawns spawns drawn afresh each epoch
# from 1000..1999. Each epoch the best candidate by training score (at least 0.95) is scored on
# the 20 validation spawns 2000..2019; the run's result is the one with the best validation
# score. Budget: 30,000 simulated episodes, validation included.
# Tuned on seeds 10-19 by their validation scores (docs/learning-speed.md).
defaults:
  - paper_snn
  - override /optimizer: eons_cma

max_episodes: 30000
spawns:
  validation: 2000..2019
  validate_top: 1
  validate_min: 0.95

optimizer:
  restart_patience: 20
  restart_min_delta: 1.0e-3
  restart_below: 0.95
  refine_from: 0.95
  refine_spawns: 5
tags:
  experiment: snn_refine
