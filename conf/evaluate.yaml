# ttt-mc evaluation: python -m ttt_mc.evaluate run=RUN_FOLDER [key=value ...] (or ttt-mc-evaluate ...)
# Scene overrides of the run's task go with it: task.env.distractor=size, task.env.lighting=dim, ...
# The types of these settings: ttt_mc.evaluation.settings.EvaluateSettings
defaults:
  - /ttt@adapt: paper   # adapt's TTT settings (conf/ttt/paper.yaml), a few changed below
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled
  - _self_

run: null             # a training run folder (config.yaml + checkpoint.pt), or builtin:NAME (one shipped: builtin:franka_reach_mvp)
checkpoint: null      # or a checkpoint.pt; its folder holds the config
policy: trained       # trained | scripted (the oracle-state controller, for tasks it solves)
task:
  name: null          # with policy=scripted and no run: the task to evaluate on (task=NAME)
  env: {}             # scene overrides on top of the run's own scene: task.env.NAME=VALUE
episodes: 100
deterministic: true   # the policy's mean action; false samples
num_envs: 10          # envs stepped together; each runs episodes/num_envs of the episodes
num_workers: 1        # render processes
seed: 1000            # the evaluation envs' seed (not the training seed: other initial states)
threads: 1            # torch threads
device: cpu           # where the policy runs: cpu | cuda | auto
name: null            # file stem under eval/; default: built from the overrides and the adaptation mode
out: null             # output folder; default RUN_FOLDER/eval
adapt:                # deployment-time TTT: adapt=off | episodic | online | align (short for adapt.mode)
  mode: "off"         # episodic: trained weights at each (synchronous) round of num_envs episodes; online: never reset
  #                     align: feature alignment (adapt.align=recolor|gradient), reset at each round as episodic
  every: 10           # env steps between adaptations
  window: 64          # the last frames (of all envs) it adapts on
  steps: 1            # gradient steps per adaptation
  batch_size: 32      # the rest as method.ttt's: adapt.lr=..., adapt.trainable=norms, adapt.anchor=weights, ...
  moments_episodes: 20  # align on a run folder without feature_moments.pt: plain-scene episodes of its policy give them
  align_reset: round  # align: forget the deployment scene at each round (round) or carry it over (never, as online)
gif:
  enabled: true       # one episode of env 0: wrist view beside the overview camera (gif=false: none)
  size: 128           # pixels per view
  stride: 2           # keep every n-th control step

hydra:                # writes only the evaluation's files: no Hydra output folder
  run:
    dir: .
  output_subdir: null
  help:
    header: "python -m ttt_mc.evaluate run=RUN_FOLDER [key=value ...]: evaluate a trained run (or policy=scripted task=NAME), optionally adapting (adapt=episodic|online), on its scene or with scene overrides (task.env.NAME=VALUE)\n"
    template: "${hydra.help.header}\n== Config ==\nOverride anything in the config (key=value)\n\n$CONFIG\n${hydra.help.footer}"
