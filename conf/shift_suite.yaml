# ttt-mc shift suite: python -m ttt_mc.shift_suite sweep=runs/cpu_reach [shifts=first] [modes=[off,episodic]]
#   [evaluation setting=value ...] (or ttt-mc-shift-suite ...). The types: ttt_mc.experiments.shift_suite
defaults:
  - evaluate          # every evaluation's settings (conf/evaluate.yaml); the suite sets run, adapt.mode, task.env
  - _self_

sweep: ???                   # a sweep folder: its runs whose checkpoint reached their last iteration are evaluated
shifts: all                  # all: every named value of each shift; first: only the first of each
modes: ["off", episodic]     # the adapt modes each condition is evaluated with (runs without an encoder: off)

hydra:
  help:
    header: "python -m ttt_mc.shift_suite sweep=SWEEP_FOLDER [shifts=all|first] [modes=[off,episodic]] [evaluation setting=value ...]: every finished run of a sweep under each test-time shift\n"
