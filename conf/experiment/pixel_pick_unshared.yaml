# @package _global_
# FrankaPick from pixels with the critic's embedding its own (ppo.shared_embedding=false; MVP shares one image
# projection and joint embedding between actor and critic, so the value loss trains them too): +experiment=pixel_pick
# otherwise (MVP, cpu_long's sizes, 64 px, seed 0, 2000 iterations = 8.2 M env steps). On Pick the returns reach the
# hundreds and the value loss with them (85-290; Reach 2-40 in its first 0.75 M steps), and the shared run's updates
# move the policy far (approximate KL 0.02-0.11, clip fraction 0.5-0.7, against the oracle's 0.002-0.006 and 0.1-0.3
# with separate actor and critic networks): whether that is what stalls it. Resumable.
#   python -m ttt_mc -m +experiment=pixel_pick_unshared
defaults:
  - override /scale: cpu_long

scale:
  iterations: 2000

hydra:
  sweep:
    dir: runs/pixel_pick_unshared
  sweeper:
    params:
      task: franka_pick
      seed: 0
      method: mvp
      ppo.shared_embedding: "false"
