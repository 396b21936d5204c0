# @package _global_
# The paper's SNN pipeline (Caspian network per robot, one-hot encoder, rate decoder, P = 100,
# training spawn 0) with a more robust EONS (README "Beyond the paper"): a population whose
# best score has not risen by more than 1e-3 in 20 epochs restarts from random networks; the
# best network found so far stays the run's result.
# Budget: epochs=300 x 100 networks x 1 spawn = 30,000 episodes (3 x the paper's 100 epochs).
defaults:
  - paper_snn

epochs: 300

optimizer:
  restart_patience: 20
  restart_min_delta: 1.0e-3
tags:
  experiment: snn_robust
