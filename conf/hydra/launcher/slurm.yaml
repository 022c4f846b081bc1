# The same grid as SLURM jobs (pip install "ttt-mc[slurm]"): python -m ttt_mc -m hydra/launcher=slurm ...
# One job per run. A job that reaches its time limit is requeued (max_num_timeout times) and resumes from its
# last checkpoint; submitting the same grid again does the same for anything left (finished runs are skipped).
# Set partition/account for your cluster.
defaults:
  - submitit_slurm

timeout_min: 1440
max_num_timeout: 5         # requeues after a time limit: each resumes the run from its checkpoint
nodes: 1
tasks_per_node: 1
gpus_per_node: 1
cpus_per_task: 16          # for the render workers (scale.num_workers) and torch
mem_gb: 64
partition: null
account: null
array_parallelism: 64      # runs of the grid in flight at once
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
