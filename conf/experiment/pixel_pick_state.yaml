# @package _global_
# What limits FrankaPick from pixels: MVP as +experiment=pixel_pick runs it (cpu_long's sizes, 64 px, seed 0), its
# joint embedding given the whole oracle state instead of the proprioception (ppo.joint_input=state: the cube's
# position and its offsets from the fingers, beside the frozen encoder's cls feature). If it learns as the oracle
# does (80 % from 1.78 M steps, docs/results/oracle.md), the pixel policy lacks what the features do not give; if it
# does not, the limit is elsewhere (the image pathway, the batch). 500 iterations = 2.05 M env steps. Resumable.
#   python -m ttt_mc -m +experiment=pixel_pick_state
defaults:
  - override /scale: cpu_long

scale:
  iterations: 500

hydra:
  sweep:
    dir: runs/pixel_pick_state
  sweeper:
    params:
      task: franka_pick
      seed: 0
      method: mvp
      ppo.joint_input: state
