# @package _global_
# The paper's SNN pipeline (Caspian network per robot, one-hot encoder, rate decoder, P = 100,
# training spawn 0) with a more robust EONS (docs/beyond-the-paper.md):
# - racing: each epoch the 10 best networks on spawn 0, if they score at least 0.95 there, are
#   also scored on 9 fixed pool spawns (1000..1999, apart from the held-out 1..100) and ranked by
#   their mean over all 10; the rest rank below them, so an elite (and the run's result) never
#   mills on spawn 0 alone;
# - restarts: a population whose best score has not risen by more than 1e-3 in 20 epochs, and
#   that does not mill yet (best below 0.95), restarts from random networks; one that mills is
#   refined instead. The best network found so far stays the run's result.
# Budget: 30,000 simulated episodes (3 x the paper's 100-epoch run), racing included; an epoch
# costs 100 episodes, up to 190 with racing.
defaults:
  - paper_snn

max_episodes: 30000
race_top: 10
race_spawns: 9
race_fixed: true
race_min: 0.95

optimizer:
  restart_patience: 20
  restart_min_delta: 1.0e-3
  restart_below: 0.95
tags:
  experiment: snn_robust
