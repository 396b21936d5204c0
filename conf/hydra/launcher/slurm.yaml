# Sweeps on a SLURM cluster (hydra-submitit-launcher): one job per sweep point.
#   pip install -e ".[slurm]"
#   python -m swarmlab -m hydra/launcher=slurm hydra.launcher.partition=gpu seed=0,1,2,3,4 experiment=paper_snn
# Each job evaluates its population on the node's cores (evaluator=local); a preempted job
# is requeued by submitit into the same output directory and resumes from its checkpoint.
defaults:
  - submitit_slurm

timeout_min: 240
cpus_per_task: 8
tasks_per_node: 1
mem_gb: 8
nodes: 1
partition: null
array_parallelism: 64
setup:
  - export NUMBA_NUM_THREADS=${hydra.launcher.cpus_per_task}
