# @package _global_
# Robustness by training-time augmentation (issue: shifts that break every policy): FrankaReach at cpu_long (128 envs
# x 32 steps, 64 px, 400 iterations = 1.64 M steps), MVP and TTT-MC as in the paper, each trained with photographs
# overlaid on its frames (SVEA's overlay and its two-view PPO loss: the augmentation the probe's screen ranks first,
# docs/probe.md#training-time-augmentation-under-the-transfer-probe) and with random convolution (the second, with
# DrAC's consistency term: PPO on the clean frames), 3 seeds each; the learning-from-scratch
# baseline is its own grid beside it (+experiment=scratch_reach). Resumable: stop it any time, the same command
# continues it.
#   python -m ttt_mc -m +experiment=robust_reach
#   python -m ttt_mc.shift_suite sweep=runs/robust_reach shifts=first modes=[off,align] episodes=50
defaults:
  - override /scale: cpu_long

hydra:
  sweep:
    dir: runs/robust_reach
  sweeper:
    params:
      task: franka_reach
      seed: 0,1,2                  # before method: seed by seed, so a grid stopped half-way compares like with like
      method: mvp,ttt
      method.augment: overlay,random_conv
