task:
  name: franka_reach
  iterations: 500
  lr_state: 0.001
  lr_pixels: 0.001
  env:
    episode_length: null
  reward_scales:
    dist_reward: 0.08
    bonus_reward: 0.4
    action_penalty: 0.01
method:
  name: mvp
  pixels: true
  ttt: null
  convnet: null
  augment: random_conv
  augmentation:
    consistency: paper
    policy_weight: 0.1
    value_weight: 0.1
    clean_weight: 0.5
    augmented_weight: 0.5
    shift_pad_at_84: 4
    brightness: 0.4
    contrast: 0.4
    saturation: 0.4
    hue: 0.5
    overlay_alpha: 0.5
    overlay_photos: 512
encoder:
  name: vit_tiny
  checkpoint: builtin
scale:
  name: cpu_long
  num_envs: 128
  horizon: 32
  image_size: 64
  iterations: 400
  num_workers: 1
  physics_threads: 1
  checkpoint_every: 10
  threads: 1
seed: 0
device: auto
resume: null
progress: false
autocast: true
perf: fast
feature_moments_frames: 4096
ppo:
  clip_epsilon: 0.1
  gamma: 0.99
  gae_lambda: 0.95
  value_coeff: 2.0
  entropy_coeff: 0.0
  max_grad_norm: 1.0
  epochs: 10
  minibatches: 4
  lr_schedule: cos
  init_log_std: 0.0
  embed_dim: 128
  shared_embedding: true
  image_feature: cls
  joint_input: proprio
  hidden_sizes:
  - 256
  - 128
  - 64
  timeout_is_terminal: true
  success_window: 200
eval:
  every: 20
  episodes: 16
sim:
  backend: mujoco
logger: csv
