# Linear probes of frozen encoder features: python -m ttt_mc.probe task=franka_reach [encoder.checkpoint=PATH]
defaults:
  - task: franka_reach
  - encoder: vit_tiny
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled
  - _self_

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

ttt:  # the training loop's TTTHook, called `rounds` times on the fitting frames
  rounds: 20
  steps: 16
  batch_size: 64
  lr: 1.0e-3
  optimizer: sgd

hydra:
  run:
    dir: .
  output_subdir: null
