# ttt-mc report: python -m ttt_mc.report sweep=runs/cpu_reach out=docs/results.md (or ttt-mc-report ...)
# The types of these settings: ttt_mc.report.ReportSettings
defaults:
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled
  - _self_

sweep: ???              # a sweep folder (runs/<experiment>) or any folder holding run folders
out: docs/results.md    # the markdown file; figures go beside it (images/<stem>/)
reps: 2000              # bootstrap resamples per interval
seed: 0                 # seed of the bootstrap

hydra:                  # writes only the report: no Hydra output folder
  run:
    dir: .
  output_subdir: null
  help:
    header: "python -m ttt_mc.report sweep=SWEEP_FOLDER [out=docs/results.md]: the results report (markdown and figures) of a sweep\n"
    template: "${hydra.help.header}\n== Config ==\nOverride anything in the config (key=value)\n\n$CONFIG\n${hydra.help.footer}"
