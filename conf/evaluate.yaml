# ttt-mc evaluation: python -m ttt_mc.evaluate run=RUN_FOLDER [key=value ...]
# Scene overrides of the run's task go with it: task.env.distractor=size, task.env.lighting=dim, ...
run: null             # a training run folder (config.yaml + checkpoint.pt)
checkpoint: null      # or a checkpoint.pt; its folder holds the config
policy: trained       # trained | scripted (the oracle-state controller, for tasks it solves)
task: null            # with policy=scripted and no run: the task to evaluate on
episodes: 100
deterministic: true   # the policy's mean action; false samples
num_envs: 10          # envs stepped together; each runs episodes/num_envs of the episodes
num_workers: 1        # render processes
seed: 1000            # the evaluation envs' seed (not the training seed: other initial states)
threads: 1            # torch threads
device: cpu           # where the policy runs: cpu | cuda | auto
name: null            # file stem under eval/; default: built from the overrides and the adaptation mode
out: null             # output folder; default RUN_FOLDER/eval
adapt:                # deployment-time TTT: adapt=off | episodic | online
  mode: "off"         # episodic: trained weights at each (synchronous) round of num_envs episodes; online: never reset
  every: 10           # env steps between adaptations
  window: 64          # the last frames (of all envs) it adapts on
  steps: 1            # gradient steps per adaptation
  batch_size: 32
  mask_ratio: 0.75
  optimizer: sgd      # sgd | adam | adamw
  lr: 1.0e-3
  loss_on_visible: false  # TTT variants as method.ttt's (conf/method/ttt.yaml); defaults: the paper's TTT
  trainable: all      # all | norms | last_blocks
  last_blocks: 2
  anchor: none        # none | weights | features: a pull to the trained encoder
  anchor_weight: 1.0
gif:
  enabled: true       # one episode of env 0: wrist view beside the overview camera
  size: 128           # pixels per view
  stride: 2           # keep every n-th control step
