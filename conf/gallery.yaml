# Picture gallery of every task and variant: python -m ttt_mc.envs.gallery [out=docs/images] [shifts=true]
#   (or ttt-mc-gallery ...). The types of these settings: ttt_mc.envs.gallery.GallerySettings
defaults:
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled
  - _self_

out: docs/images  # the output folder
size: 224         # image size in pixels
seed: 0           # reset seed
tasks: []         # a subset of the task names, e.g. tasks=[franka_pick] (empty: all)
shifts: false     # true: only the test-time shifts, on franka_reach (and their sheet shifts.png)

hydra:            # writes only the pictures: no Hydra output folder
  run:
    dir: .
  output_subdir: null
  help:
    header: "python -m ttt_mc.envs.gallery [out=docs/images] [size=224] [tasks=[franka_pick]] [shifts=true]: pictures of every task and variant\n"
    template: "${hydra.help.header}\n== Config ==\nOverride anything in the config (key=value)\n\n$CONFIG\n${hydra.help.footer}"
