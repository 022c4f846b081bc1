# PixMC franka_move: 2000 PPO iterations in the original (256 envs x 32 steps each).
name: franka_move
iterations: 2000
lr_state: 1.0e-3
lr_pixels: 1.5e-3
env:                 # scene options (make_env); null: the plain task's
  episode_length: null
  distractor: null   # null | color | shape | size
  object: null       # null | cube | box | can | mug | banana
reward_scales:   # reward = sum(scale * term), terms named as in the spec; override any subset
  fingertip_dist_reward: 0.08
  lift_bonus_reward: 4.0
  height_dist_reward: 1.28
  height_bonus_reward: 4.0
  action_penalty: 0.01
