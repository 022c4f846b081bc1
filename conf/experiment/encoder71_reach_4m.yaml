# @package _global_
# The best pixel method of the encoder71_reach grid at PixMC's own Reach budget, 4.1 M env steps (PixMC: 500
# iterations x 256 envs x 32 steps; here cpu_long's 128 envs x 32 steps, 1000 iterations, the cosine schedule over
# all of them), one seed; about 4 h alone on 2 cores, resumable.
#   python -m ttt_mc -m +experiment=encoder71_reach_4m    # stop it any time; the same command continues it
# The method is the grid's IQM best so far, over two seeds (TTT-MC with Adam + weight anchor, 80.0 % at 1.64 M
# steps, level with MVP's 79.5 %: docs/results/encoder71_reach.md); when the grid's nine runs are in, its IQM best
# is the one to run.
defaults:
  - override /scale: cpu_long

scale:
  iterations: 1000

hydra:
  sweep:
    dir: runs/encoder71_reach_4m
  sweeper:
    params:
      task: franka_reach
      seed: 0
      method: ttt_adam_anchor
