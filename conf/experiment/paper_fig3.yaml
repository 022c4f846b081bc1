# @package _global_
# Fig. 3 at the paper's scale (a GPU cluster): every PixMC task x the three methods x 3 seeds = 72 runs.
#   python -m ttt_mc -m +experiment=paper_fig3 hydra/launcher=slurm
#   python -m ttt_mc.report sweep=runs/paper_fig3
# The paper's encoder is MVP's ViT-S (add encoder=vit_small encoder.checkpoint=/path/to/mae_pretrain_hoi_vit_small.pth).
defaults:
  - override /scale: paper

progress: false     # cluster jobs log to files: no progress bar

hydra:
  sweep:
    dir: runs/paper_fig3
  sweeper:
    params:
      task: franka_reach,franka_cabinet,franka_pick,franka_move,kuka_reach,kuka_cabinet,kuka_pick,kuka_move
      method: oracle,mvp,ttt
      seed: 0,1,2
