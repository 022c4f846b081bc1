# The same grid as SLURM jobs (pip install "ttt-mc[slurm]"): python -m ttt_mc -m hydra/launcher=slurm ...
# One job per run; a job that hits its time limit is finished by submitting the same grid again (finished runs
# are skipped, cut ones resume from their checkpoint). Set partition/account for your cluster.
defaults:
  - submitit_slurm

timeout_min: 1440
nodes: 1
tasks_per_node: 1
gpus_per_node: 1
cpus_per_task: 16          # render workers: scale.num_workers=auto uses them all
mem_gb: 64
partition: null
account: null
array_parallelism: 64      # runs of the grid in flight at once
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
