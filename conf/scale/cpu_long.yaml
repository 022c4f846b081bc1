# CPU, long: pixel policies given the samples reaching takes (about 1.6 M steps), in under an hour on 2 cores.
# Against `cpu`: 4x the envs (bigger encoder batches run faster per image) and 400 iterations, the cosine
# schedule over all of them; image size, horizon and TTT period as at `cpu`.
name: cpu_long
num_envs: 128
horizon: 32
image_size: 64
iterations: 400
num_workers: 2
physics_threads: 2
checkpoint_every: 10
threads: 2
