# @package _global_
# Tiny settings: a run in seconds, for tests and a first try (`experiment=smoke`).
# One epoch of a 60-tick episode, no test scoring, no figures, no progress bar,
# no tracking; name a value again on the command line to change it (epochs=3 +reporter=mlflow).
defaults:
  - override /reporter: [history, progress, checkpoint, test, figures, animation]

epochs: 1
spawns:
  test: []
progress: false
figures: false
world:
  ticks: 60
fitness:
  window: 30
tags:
  experiment: smoke
