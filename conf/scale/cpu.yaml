# CPU default: a full run on 2 cores in at most ~10 minutes (small images, few envs, fewer iterations).
name: cpu
num_envs: 32
horizon: 32
image_size: 64
iterations: 120
num_workers: 2        # render worker processes (auto: one per available core)
physics_threads: 2    # MuJoCo threads stepping the batch while the render workers wait (auto: all cores)
checkpoint_every: 10
threads: 2            # torch threads: they spin briefly, then sleep, while the render workers draw (GOMP_SPINCOUNT, set by the CLI)
