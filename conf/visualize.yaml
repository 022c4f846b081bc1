# MAE reconstructions as a PNG grid: python -m ttt_mc.pretrain.visualize [heldout=true] [num_images=4]
#   [out=docs/images/mae_heldout.png] (or ttt-mc-visualize ...). The types: ttt_mc.pretrain.visualize.VisualizeSettings
defaults:
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled
  - _self_

encoder: vit_tiny              # size name (ttt_mc.models.SIZES)
checkpoint: builtin            # an MAE checkpoint with its decoder, or builtin
img_size: 64                   # image size in pixels
folder: null                   # an image folder; null: the bundled training photographs
heldout: false                 # true: fixed crops of the held-out photographs instead
num_images: 6                  # rows of the grid
mask_ratio: 0.75               # share of the patches masked
seed: 0                        # seed of the masks
out: mae_reconstruction.png    # the PNG

hydra:                         # writes only the PNG: no Hydra output folder
  run:
    dir: .
  output_subdir: null
  help:
    header: "python -m ttt_mc.pretrain.visualize [heldout=true] [num_images=6] [out=mae_reconstruction.png]: MAE reconstructions as a PNG grid\n"
    template: "${hydra.help.header}\n== Config ==\nOverride anything in the config (key=value)\n\n$CONFIG\n${hydra.help.footer}"
