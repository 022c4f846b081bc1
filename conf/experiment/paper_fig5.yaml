# @package _global_
# Fig. 5's object suite at the paper's scale: Pick and Move with each object in place of the cube (box, can,
# mug, banana), MVP against TTT-MC, 3 seeds = 96 runs. Evaluated as paper_fig4 is.
#   python -m ttt_mc -m +experiment=paper_fig5 hydra/launcher=slurm
defaults:
  - override /scale: paper

progress: false     # cluster jobs log to files: no progress bar

hydra:
  sweep:
    dir: runs/paper_fig5
  sweeper:
    params:
      task: franka_pick,franka_move,kuka_pick,kuka_move
      task.env.object: box,can,mug,banana
      method: mvp,ttt
      seed: 0,1,2
