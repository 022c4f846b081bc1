# PixMC kuka_cabinet: 1000 PPO iterations in the original (256 envs x 32 steps each).
name: kuka_cabinet
iterations: 1000
lr_state: 5.0e-4
lr_pixels: 5.0e-4
env:                 # scene options (make_env); null: the plain task's
  episode_length: null
