# ttt-mc collect: python -m ttt_mc.collect sweep=runs/cpu_reach (or ttt-mc-collect ...)
defaults:
  - collect_settings  # the types: ttt_mc.collect.CollectSettings
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled
  - _self_

sweep: ???     # a sweep folder (runs/<experiment>) or any folder holding run folders
out: null      # where to write the CSV; null: SWEEP/results.csv

hydra:         # writes only the CSV: no Hydra output folder
  run:
    dir: .
  output_subdir: null
