# @package _global_
# The paper's SNN pipeline (Caspian network per robot, one-hot encoder, rate decoder, P = 100)
# with a more robust EONS (README "Beyond the paper"):
# - every epoch trains on spawn 0 plus one spawn drawn afresh from 1000..1999 (the held-out
#   spawns 1..100 stay out), so a network cannot fit one start configuration;
# - a population whose best score has not risen by 1e-3 in 20 epochs restarts from random
#   networks (the best network found so far is kept as the run's result).
# Budget: epochs=150 x 100 networks x 2 spawns = 30,000 episodes (3 x the paper's 100 epochs);
# give `epochs=150` on the command line (the top-level config sets epochs after any preset).
defaults:
  - paper_snn

spawns_per_epoch: 1
optimizer:
  restart_patience: 20
  restart_min_delta: 1.0e-3
tags:
  experiment: snn_robust
