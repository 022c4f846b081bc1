# ttt-mc collect: python -m ttt_mc.collect sweep=runs/cpu_reach (or ttt-mc-collect ...)
# The types of these settings: ttt_mc.collect.CollectSettings
defaults:
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled
  - _self_

sweep: ???     # a sweep folder (runs/<experiment>) or any folder holding run folders
out: null      # where to write the CSV; null: SWEEP/results.csv

hydra:         # writes only the CSV: no Hydra output folder
  run:
    dir: .
  output_subdir: null
  help:
    header: "python -m ttt_mc.collect sweep=SWEEP_FOLDER [out=CSV]: every run's metrics and evaluations in one tidy CSV\n"
    template: "${hydra.help.header}\n== Config ==\nOverride anything in the config (key=value)\n\n$CONFIG\n${hydra.help.footer}"
