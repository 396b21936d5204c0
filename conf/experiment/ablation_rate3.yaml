# @package _global_
# The paper's 3-bin decoder ablation: SNN + EONS with each output pair decoded to one of
# three values (v in {-0.2, 0, 0.2} m/s, w in {-2, 0, 2} rad/s).
defaults:
  - paper_snn
  - override /decoder: rate3

tags:
  experiment: ablation_rate3
