# The SLURM launcher's jobs (hydra_plugins/swarmlab_launcher) run by submitit's local executor,
# as processes on this machine: to try a SLURM sweep, its requeue and resume, without SLURM.
#   python -m swarmlab -m hydra/launcher=slurm_local seed=0,1 experiment=smoke
# submitit's local executor sends the time-out signal (USR2) signal_delay_s seconds before
# timeout_min (minutes, a float here); the job is requeued up to max_num_timeout times and
# resumes from its checkpoint. hydra-submitit-launcher's submitit_local settings, plus those two.
_target_: hydra_plugins.swarmlab_launcher.LocalLauncher
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
timeout_min: 60
cpus_per_task: null
gpus_per_node: null
tasks_per_node: 1
mem_gb: null
nodes: 1
name: ${hydra.job.name}
stderr_to_stdout: false
signal_delay_s: 30
max_num_timeout: 3
