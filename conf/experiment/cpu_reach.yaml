# @package _global_
# The CPU study: FrankaReach, MVP against TTT-MC, 3 seeds each (6 runs), on this machine's cores.
#   python -m ttt_mc -m +experiment=cpu_reach       # stop it any time; the same command continues it
#   python -m ttt_mc.report runs/cpu_reach
defaults:
  - override /scale: cpu   # STUDY SCALE (1/2): the preset of every run (envs, horizon, image size, workers)

scale:
  iterations: 120   # STUDY SCALE (2/2): the length of every run; raising it later extends a finished grid

hydra:
  sweep:
    dir: runs/cpu_reach
  sweeper:
    params:
      task: franka_reach
      method: mvp,ttt
      seed: 0,1,2
