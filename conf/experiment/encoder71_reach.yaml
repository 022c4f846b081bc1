# @package _global_
# Pixel reaching with the 71-photo encoder: FrankaReach at cpu_long (128 envs x 32 steps, 64 px, 400 iterations =
# 1.64 M steps), MVP, TTT-MC as in the paper and TTT-MC with Adam and a weight anchor (of the variants that adapt,
# the one the probe ranks first: docs/probe.md), 3 seeds each: 9 runs of about 85 min alone on 2 cores, one at a
# time (with scale.threads=1 scale.physics_threads=1 scale.num_workers=1 two at a time), spread over sessions.
#   python -m ttt_mc -m +experiment=encoder71_reach    # stop it any time; the same command continues it
#   python -m ttt_mc.report sweep=docs/results/encoder71_reach out=docs/results/encoder71_reach_report.md  (the finished runs, copied there)
defaults:
  - override /scale: cpu_long

hydra:
  sweep:
    dir: runs/encoder71_reach
  sweeper:
    params:
      task: franka_reach
      seed: 0,1,2                  # before method: seed by seed, so a grid stopped half-way compares like with like
      method: mvp,ttt,ttt_adam_anchor
