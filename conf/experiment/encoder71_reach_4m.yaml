# @package _global_
# The best pixel method of the encoder71_reach grid at PixMC's own Reach budget, 4.1 M env steps (PixMC: 500
# iterations x 256 envs x 32 steps; here cpu_long's 128 envs x 32 steps, 1000 iterations, the cosine schedule over
# all of them), one seed; about 2.5 h alone on 2 cores (8-9 s an iteration), resumable.
#   python -m ttt_mc -m +experiment=encoder71_reach_4m    # stop it any time; the same command continues it
# The method is the grid's IQM best over three seeds: MVP, 84.2 % at 1.64 M steps (TTT-MC 76.2 %, TTT-MC with
# Adam + weight anchor 66.0 %: docs/results/encoder71_reach.md).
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
      method: mvp
