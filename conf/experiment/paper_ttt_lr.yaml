# @package _global_
# Section 4.1's ablation of the TTT learning rate at the paper's scale: TTT-MC on the four Franka tasks at
# lr 5e-4, 1e-3 (the default) and 5e-3, 3 seeds = 36 runs.
#   python -m ttt_mc -m +experiment=paper_ttt_lr hydra/launcher=slurm
defaults:
  - override /scale: paper

progress: false     # cluster jobs log to files: no progress bar

hydra:
  sweep:
    dir: runs/paper_ttt_lr
  sweeper:
    params:
      task: franka_reach,franka_cabinet,franka_pick,franka_move
      method: ttt
      method.ttt.lr: 5e-4,1e-3,5e-3
      seed: 0,1,2
