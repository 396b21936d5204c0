# Sweeps on a SLURM cluster: one job per sweep point, all in one job array (one sbatch).
#   pip install -e ".[slurm]"
#   python -m swarmlab -m hydra/launcher=slurm hydra.launcher.partition=gpu seed=0,1,2,3,4 experiment=paper_snn
# submitit submits the array; each job carries only its overrides and composes its config on
# the node (hydra_plugins/swarmlab_launcher), so 10,000 jobs are submitted in seconds. The
# settings are hydra-submitit-launcher's (submitit_slurm). Each job evaluates its population
# on the node's cores (evaluator=local). A job that reaches its time limit (or is preempted) is
# requeued by submitit (up to max_num_timeout times), into the same job directory, where the
# run resumes from its last checkpoint (checkpoint_every epochs). The numba cache is keyed by
# the node's CPU model (swarmlab.cpu_key) and the kernel is compiled on the nodes, not on the
# login node: put SWARMLAB_CACHE_DIR on a shared filesystem and the first job of each CPU model
# compiles while the others beside it wait (swarmlab/run/sweep.py).
defaults:
  - submitit_slurm

_target_: hydra_plugins.swarmlab_launcher.SlurmLauncher
timeout_min: 240
cpus_per_task: 8
tasks_per_node: 1
mem_gb: 8
nodes: 1
partition: null
array_parallelism: 64
max_num_timeout: 3  # requeues on a time limit (the run resumes from its checkpoint)
setup:  # the job's environment, set explicitly (not inherited from the login node)
  - export NUMBA_NUM_THREADS=${hydra.launcher.cpus_per_task}
  - export SWARMLAB_PLUGINS=${oc.env:SWARMLAB_PLUGINS,""}
