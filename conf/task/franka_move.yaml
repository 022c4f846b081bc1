# PixMC franka_move: 2000 PPO iterations in the original (256 envs x 32 steps each).
name: franka_move
iterations: 2000
lr_state: 1.0e-3
lr_pixels: 1.5e-3
env:                 # scene options (make_env); null: the plain task's
  episode_length: null
  distractor: null   # null | color | shape | size
  object: null       # null | cube | box | can | mug | banana
