# PixMC kuka_cabinet: 1000 PPO iterations in the original (256 envs x 32 steps each).
name: kuka_cabinet
iterations: 1000
lr_state: 5.0e-4
lr_pixels: 5.0e-4
env:                 # scene options (make_env); null: the plain task's
  episode_length: null
reward_scales:   # reward = sum(scale * term), terms named as in the spec; override any subset
  finger_dist_reward: 0.04
  thumb_dist_reward: 0.08
  around_handle_reward: 0.0
  open_bonus_reward: 2.0
  goal_dist_reward: 6.0
  open_pose_reward: 0.0
  goal_bonus_reward: 2.0
  action_penalty: 0.01
