# @package _global_
# The CPU study: FrankaReach, MVP against TTT-MC, 3 seeds each (6 runs), on this machine's cores: at cpu_long's
# shape (128 envs x 32 steps, 64 px), 250 iterations (1.02 M steps) make the grid about 3 hours on 2 cores.
#   python -m ttt_mc -m +experiment=cpu_reach       # stop it any time; the same command continues it
#   python -m ttt_mc.report sweep=runs/cpu_reach
defaults:
  - override /scale: cpu_long   # STUDY SCALE (1/2): the preset of every run (envs, horizon, image size, workers)

scale:
  iterations: 250   # STUDY SCALE (2/2): the length of every run; raising it later extends a finished grid

hydra:
  sweep:
    dir: runs/cpu_reach
  sweeper:
    params:
      task: franka_reach
      seed: 0,1,2   # before method: the grid runs seed by seed (mvp, ttt, then the next seed), so a grid
      method: mvp,ttt   # stopped half-way still compares the two methods on the same seeds
