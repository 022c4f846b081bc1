# Linear probes of frozen encoder features: python -m ttt_mc.probe task=franka_pick [encoder.checkpoint=PATH]
defaults:
  - task: franka_reach
  - encoder: vit_tiny
  - /ttt@ttt: paper  # ttt: TTT's settings (conf/ttt/paper.yaml), rounds and steps set below
  - /augmentation@augmentation: default  # the settings of augments (training's, conf/augmentation/default.yaml)
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled
  - _self_

target: null  # what to find in the frames, one of the task's view targets; null: its object (Reach: goal, Pick and
#   Move: object, Cabinet: handle); Move has goal too
image_size: 64
num_envs: 16
episode_length: 64  # short episodes: many goal positions per rollout
every: 4  # one frame per env every this many steps (consecutive frames are near-duplicates)
scripted_prob: 0.5  # per env and step: scripted reaching action with this probability, else uniform random
frames: 2048  # fitting frames (the last quarter of the envs: validation split for the ridge penalty)
test_frames: 1024  # scored frames, from other episodes (another env seed)
seed: 0
autocast: true  # bf16 autocast for the encoder where the hardware multiplies bf16 fast
threads: 1  # torch.set_num_threads; null = torch default
pixel_grid: 16  # the raw-pixel reference row: each channel averaged over a pixel_grid x pixel_grid grid
run: null  # a training run folder: adds the encoder it ended with (method=ttt: after its TTT rounds)
transfer: {}  # scene options (+transfer.lighting=dim): a second table, read-outs fitted on the task's scene scored on this one
augments: []  # training-time augmentations (shift, color_jitter, random_conv, overlay): for each, a cls read-out of the
#   packaged encoder fitted on the fitting frames and one augmented view of each, scored as the others (a screen of
#   what augmenting a frozen encoder's head buys under transfer's shift)
json: null  # a file: the tables written there as JSON too (what ttt_mc.probe.figure draws); null: print only

# The training loop's TTTHook (every_k=1), called `rounds` times on the fitting frames. Every other key is a
# method.ttt option of the same name (conf/ttt/paper.yaml), so one command probes one TTT variant, e.g.
#   python -m ttt_mc.probe ttt.rounds=20 ttt.steps=64 ttt.trainable=norms
# As many TTT steps as a scale=cpu_long run takes: 400 iterations / every_k 20 = 20 rounds, each of steps=epoch =
# 128 envs x 32 steps / batch_size 64 = 64 steps: ttt.rounds=20 ttt.steps=64 (at the scale=cpu preset, 120 / 20 = 6
# rounds of 32 x 32 / 64 = 16 steps: ttt.rounds=6 ttt.steps=16).
ttt:
  rounds: 20
  steps: 16

hydra:
  run:
    dir: .
  output_subdir: null
