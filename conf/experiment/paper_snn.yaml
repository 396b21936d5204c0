# @package _global_
# The paper's SNN pipeline: a Caspian spiking network per robot, structure and weights
# evolved by EONS (Table II), one-hot encoder, rate decoder, P = 100.
defaults:
  - override /controller: snn
  - override /encoder: onehot
  - override /decoder: rate
  - override /optimizer: eons

epochs: 1000
controller:
  pre: 3
tags:
  experiment: paper_snn
