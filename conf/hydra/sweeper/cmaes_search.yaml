# Optuna search over CMA-ES settings (hydra-optuna-sweeper; `pip install -e ".[optuna]"`):
#   python -m swarmlab -m hydra/sweeper=cmaes_search epochs=50
# Each trial is one run (a child MLflow run of the sweep's parent); Optuna maximises the
# run's `objective` (auto: its best's validation score where it has spawns.validation, else its
# training score; never a test score), which the task returns. The parent run holds the study.
defaults:
  - optuna
  - _self_

direction: maximize
study_name: cmaes_search
n_trials: 20
n_jobs: 1
sampler:
  seed: 0
params:
  optimizer.sigma0: interval(0.05, 0.5)
  optimizer.popsize: choice(10, 20, 50, 100)
