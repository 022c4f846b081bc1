# @package _global_
# FrankaPick from pixels with PixMC's minibatch (ppo.minibatches=2: 2 minibatches of 2,048 steps, 20 gradient steps an
# iteration), +experiment=pixel_pick otherwise (MVP, cpu_long's 128 envs x 32 steps, 64 px, seed 0, 2000 iterations =
# 8.2 M env steps). PixMC collects 256 envs x 32 steps and takes 10 epochs of 4 minibatches of 2,048; at half its
# envs, 4 minibatches take minibatches of 1,024 and twice PixMC's gradient steps per env step, and the pixel runs'
# updates move the policy 5-20x further than the oracle's (approximate KL, docs/results/pixel_pick.md). Whether that
# is what stalls it. Resumable.
#   python -m ttt_mc -m +experiment=pixel_pick_minibatch
defaults:
  - override /scale: cpu_long

scale:
  iterations: 2000

hydra:
  sweep:
    dir: runs/pixel_pick_minibatch
  sweeper:
    params:
      task: franka_pick
      seed: 0
      method: mvp
      ppo.minibatches: 2
