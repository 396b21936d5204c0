# The paper's 3-bin ablation: each output pair decodes to one of three values,
# v in {-0.2, 0, 0.2} m/s and w in {-2, 0, 2} rad/s.
defaults:
  - base_rate
  - _self_
levels: 3
