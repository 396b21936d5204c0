# swarmlab: the paper's defaults (Zhu et al., Table I). Every group is a registry;
# pick an option with `group=name`, e.g. `controller=snn optimizer=eons`.
defaults:
  - swarmlab_schema
  - world: plane
  - dynamics: unicycle
  - sensor: binary_cone
  - controller: symbolic
  - encoder: onehot
  - decoder: rate
  - fitness: circliness
  - optimizer: cmaes
  - evaluator: local
  - logger: mlflow
  - experiment: null
  - _self_

seed: 0
epochs: 1000

hydra:
  callbacks:
    mlflow_sweep:  # one MLflow parent run per sweep, created before the jobs start
      _target_: swarmlab.tracking.SweepCallback
  run:
    dir: outputs/runs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${controller.name}_${optimizer.name}_s${seed}
  sweep:
    dir: outputs/sweeps/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}_${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:
        exclude_keys: [resume]
