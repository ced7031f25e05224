# Slurm through submitit (hydra-submitit-launcher, in hx[cluster]):
#   hx-run -m hydra/launcher=slurm hydra.launcher.partition=<partition> ...
# Every job reads the sweep's MLflow parent run id from the sweep directory, so that directory and
# the tracking store must be reachable from the nodes: a shared file system for the default SQLite
# store, or tracking.uri=http://<server>:<port> for an MLflow server. Try the same path locally
# without a cluster with hydra/launcher=submitit_local.
defaults:
  - submitit_slurm
timeout_min: 720
nodes: 1
tasks_per_node: 1
cpus_per_task: 8
gpus_per_node: 1
mem_gb: 32
# Requeues of a preempted or timed-out job; a requeued job resumes from its last checkpoint into the
# same MLflow run (hx.core.checkpoint: the run saves at its next episode end, then submitit requeues).
max_num_timeout: 0
