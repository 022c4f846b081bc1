# @package _global_
# Fig. 4's distractor suite at the paper's scale: Pick and Move with each distractor (colour, shape, size),
# MVP against TTT-MC, 3 seeds = 72 runs. Evaluate each policy with and without deployment-time TTT
# (python -m ttt_mc.evaluate run=RUN adapt=off|episodic) and the report draws the bars per distractor;
# policies of paper_fig3 evaluated under task.env.distractor=... land in the same figure.
#   python -m ttt_mc -m +experiment=paper_fig4 hydra/launcher=slurm
defaults:
  - override /scale: paper

progress: false     # cluster jobs log to files: no progress bar

hydra:
  sweep:
    dir: runs/paper_fig4
  sweeper:
    params:
      task: franka_pick,franka_move,kuka_pick,kuka_move
      task.env.distractor: color,shape,size
      method: mvp,ttt
      seed: 0,1,2
