# @package _global_
# The paper's SNN pipeline (Caspian network per robot, one-hot encoder, rate decoder, P = 100,
# training spawn 0) with a more robust EONS (README "Beyond the paper"):
# - racing: each epoch the 10 best networks on spawn 0 are also scored on 9 fixed pool spawns
#   (1000..1999, apart from the held-out 1..100) and ranked by their mean over all 10; the rest
#   rank below them, so an elite (and the run's result) never mills on spawn 0 alone;
# - restarts: a population whose best score has not risen by more than 1e-3 in 20 epochs
#   restarts from random networks; the best network found so far stays the run's result.
# Budget: 157 epochs x (100 networks x 1 spawn + 10 x 9 racing spawns) = 29,830 episodes,
# within 3 x the paper's 100-epoch run (30,000).
defaults:
  - paper_snn

epochs: 157
race_top: 10
race_spawns: 9
race_fixed: true

optimizer:
  restart_patience: 20
  restart_min_delta: 1.0e-3
tags:
  experiment: snn_robust
