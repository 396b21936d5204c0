# @package _global_
# The paper's SNN pipeline (Caspian network per robot, one-hot encoder, rate decoder, training
# spawn 0), trained in two kinds of phase (docs/learning-speed.md): EONS with the paper's
# settings (P = 100) and restarts of a population that does not mill yet (stagnant for 20
# epochs, or 35 epochs old), until a network scores optimizer.refine_from on spawn 0; then
# 30 epochs of CMA-ES on that network's parameters, structure fixed, each candidate scored on
# spawn 0 plus optimizer.refine_spawns spawns drawn afresh each epoch from 1000..1999; then
# EONS again, and so on. Each epoch the best candidate by training score (at least 0.95) is scored on
# the 20 validation spawns 2000..2019; the run's result is the one with the best validation
# score. Budget: 30,000 simulated episodes, validation included.
# Chosen among five variants on seeds 10-14 by their validation scores, at a 15,000-episode
# budget, with no test scoring (docs/learning-speed.md).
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
  restart_every: 35
  refine_from: 0.95
  refine_sigma: 0.03
  refine_spawns: 5
  refine_epochs: 30
tags:
  experiment: snn_refine
