# @package _global_
# The learning-from-scratch baseline (method=scratch_conv: a small ConvNet trained end to end by PPO with random
# shifts, Hansen et al., ICML 2023) on FrankaReach at cpu_long (128 envs x 32 steps, 64 px, 400 iterations = 1.64 M
# steps), 3 seeds, beside +experiment=robust_reach's augmented MVP and TTT-MC. Resumable: stop it any time, the same
# command continues it.
#   python -m ttt_mc -m +experiment=scratch_reach
#   python -m ttt_mc.shift_suite sweep=runs/scratch_reach shifts=first modes=[off] episodes=50
defaults:
  - override /scale: cpu_long

hydra:
  sweep:
    dir: runs/scratch_reach
  sweeper:
    params:
      task: franka_reach
      seed: 0,1,2
      method: scratch_conv
