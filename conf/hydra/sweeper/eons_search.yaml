# Optuna search over a few EONS settings (hydra-optuna-sweeper; `pip install -e ".[optuna]"`):
#   python -m swarmlab -m experiment=paper_snn epochs=50 hydra/sweeper=eons_search
# Each trial is one run (a child MLflow run of the sweep's parent); Optuna maximises the
# run's `objective` (auto: its best's validation score where it has spawns.validation, else its
# training score; never a test score), which the task returns. The parent run holds the study. Add `hydra.sweeper.n_trials=...` to change the budget.
defaults:
  - optuna
  - _self_

direction: maximize
study_name: eons_search
n_trials: 30
n_jobs: 1
sampler:
  seed: 0
params:
  optimizer.crossover_rate: interval(0.0, 1.0)
  optimizer.mutation_rate: interval(0.3, 1.0)
  optimizer.random_factor: choice(0.0, 0.05, 0.1, 0.2, 0.3)
  optimizer.num_best: range(1, 10)
