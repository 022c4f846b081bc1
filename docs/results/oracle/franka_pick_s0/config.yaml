task:
  name: franka_pick
  iterations: 2000
  lr_state: 0.001
  lr_pixels: 0.001
  env:
    episode_length: null
    distractor: null
    object: null
  reward_scales:
    fingertip_dist_reward: 0.08
    lift_bonus_reward: 4.0
    height_dist_reward: 1.28
    height_bonus_reward: 4.0
    action_penalty: 0.01
method:
  name: oracle
  pixels: false
  ttt: null
encoder:
  name: vit_tiny
  checkpoint: builtin
scale:
  name: paper
  num_envs: 256
  horizon: 32
  image_size: 224
  iterations: null
  num_workers: auto
  physics_threads: 1
  checkpoint_every: 50
  threads: 1
seed: 0
device: auto
resume: null
progress: false
autocast: true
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
  hidden_sizes:
  - 256
  - 128
  - 64
  timeout_is_terminal: true
  success_window: 200
eval:
  every: 20
  episodes: 16
logger: csv
