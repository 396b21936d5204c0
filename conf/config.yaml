# swarmlab: the paper's defaults (Zhu et al., Table I). Every group is a registry;
# pick an option with `group=name`, e.g. `controller=snn optimizer=eons`.
# _self_ comes before the groups, so an experiment preset can set top-level keys (epochs, ...).
defaults:
  - swarmlab_schema
  - _self_
  - world: plane
  - dynamics: unicycle
  - sensor: binary_cone
  - controller: symbolic
  - encoder: onehot
  - decoder: rate
  - fitness: circliness
  - descriptor: none  # behaviour measures for quality diversity (docs/discovering.md)
  - optimizer: cmaes
  - evaluator: local
  # list-valued: +reporter=NAME adds one, ~reporter.NAME drops one, reporter=[a,b] picks exactly
  - reporter: [history, progress, checkpoint, test, figures, animation, mlflow]
  - experiment: null
  - override hydra/sweeper: validated  # the basic sweeper; every job validated once, before Hydra starts

seed: 0
epochs: 1000
spawns:  # the spawn sets (swarmlab/run/spawns.py); a set is a list or a range first..last
  train: [0]  # what the optimiser's fitness is computed on, every epoch (the paper's spawn 0)
  validation: []  # what selection reads: the run's best, patience, racing, a sweep's objective
  test: 1..100  # the held-out score of the run's best, at the end; fixed, read by no decision
animate: false  # render the best controller to animation.mp4 at the end
verbose: false  # true: let third-party INFO lines through

hydra:
  callbacks:
    quiet:  # third-party INFO lines off the terminal unless verbose=true
      _target_: swarmlab.run.terminal.Quiet
    warm_kernels:  # compile the episode kernel once before parallel jobs load it
      _target_: swarmlab.run.sweep.WarmKernels
    mlflow_sweep:  # one MLflow parent run per sweep, created before the jobs start
      _target_: swarmlab.run.tracking.SweepCallback
    sweep_summary:  # one line per job at the end of a sweep
      _target_: swarmlab.run.terminal.SweepSummary
  run:
    dir: outputs/runs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${controller.name}_${optimizer.name}_s${seed}
  sweep:
    dir: outputs/sweeps/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}_${swarmlab_dirname:${hydra.job.override_dirname}}  # swarmlab.run.terminal.job_dirname
  help:
    app_name: swarmlab
    header: |-
      swarmlab: evolve local rules that make a robot swarm show an emergent behaviour.
      Pick a component with group=option, override any value with key=value, sweep with
      -m key=a,b,c; reporter is a list (+reporter=NAME adds one, ~reporter.NAME drops one).
    # Hydra's own template, with the groups' options as swarmlab lists them (the base_* schemas
    # that YAML options extend left out; swarmlab.run.terminal.groups_help)
    template: |-
      ${hydra.help.header}
      == Configuration groups ==
      Compose your configuration from those groups (group=option)

      ${swarmlab_groups:}

      == Config ==
      Override anything in the config (foo.bar=value)

      $CONFIG

      ${hydra.help.footer}
  job_logging:
    handlers:
      file:  # swarmlab.log in the run directory, made only when something is logged
        delay: true
  job:
    name: swarmlab
    chdir: false
    config:
      override_dirname:
        exclude_keys: [resume]
