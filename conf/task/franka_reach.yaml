# PixMC franka_reach: 500 PPO iterations in the original (256 envs x 32 steps each).
name: franka_reach
iterations: 500
lr_state: 1.0e-3
lr_pixels: 1.0e-3
env:                 # scene options (make_env); null: the plain task's
  episode_length: null
reward_scales:   # reward = sum(scale * term), terms named as in the spec; override any subset
  dist_reward: 0.08
  bonus_reward: 0.4
  action_penalty: 0.01
