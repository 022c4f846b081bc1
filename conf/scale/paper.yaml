# The original PixMC numbers, for a GPU: 256 envs x 32 steps, 224 px, the task's own iteration count.
name: paper
num_envs: 256
horizon: 32
image_size: 224
iterations: null      # null: the task's PixMC iteration count (500 for Reach)
num_workers: auto     # render worker processes: one per available core
physics_threads: auto # MuJoCo threads stepping the batch
checkpoint_every: 50
threads: null         # torch's default
