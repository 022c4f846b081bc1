# ttt-mc training: python -m ttt_mc task=franka_reach method=ttt scale=cpu
defaults:
  - task: franka_reach
  - method: ttt
  - encoder: vit_tiny
  - scale: cpu
  - _self_
  - override hydra/launcher: local   # -m grids: parallel runs on this machine (hydra/launcher=slurm on a cluster)

seed: 0
device: auto          # auto | cpu | cuda | cuda:N
resume: null          # a run folder to continue (it holds config.yaml and checkpoint.pt); only speed settings and scale.iterations may change
progress: true        # tqdm progress bar
autocast: true        # bf16 autocast for the encoder where the hardware multiplies bf16 fast
perf: fast            # fast: lean PPO steps, the encoder compiled (ttt_mc.models.compiled); exact: the reference path, bit for bit
feature_moments_frames: 4096  # the policy's cls feature's mean and covariance over the last N frames collected, saved
#                     with each checkpoint (feature_moments.pt, for adapt=align; after a resume, the frames since it)

ppo:                  # PixMC / MVP defaults (docs/pixmc_spec.md §3)
  clip_epsilon: 0.1
  gamma: 0.99
  gae_lambda: 0.95
  value_coeff: 2.0
  entropy_coeff: 0.0
  max_grad_norm: 1.0
  epochs: 10
  minibatches: 4
  lr_schedule: cos    # cos | constant
  init_log_std: 0.0
  embed_dim: 128      # image projection and joint embedding widths
  shared_embedding: true      # MVP: actor and critic share them (the value loss trains them too); false: one each
  image_feature: cls          # cls (MVP) | patch_grid: every patch token side by side (not MVP's; docs/probe.md)
  joint_input: proprio        # pixel methods' joint embedding reads proprio (MVP) | state: the oracle state, a diagnostic
  hidden_sizes: [256, 128, 64]
  timeout_is_terminal: true   # PixMC does not bootstrap on timeouts
  success_window: 200         # success rate over the last N finished episodes

eval:                 # deterministic evaluation (mean action) on a separate env, re-seeded each time
  every: 20           # iterations between evaluations, and after the last (runs shorter than this: none); 0: never
  episodes: 16        # episodes per evaluation, run in parallel on min(episodes, scale.num_envs) envs
sim:
  backend: mujoco     # mujoco | warp: MuJoCo Warp (pip install ".[warp]"; docs/warp.md says what runs on it)
logger: csv           # csv | tensorboard | wandb | none: TorchRL logger under <run>/logs (metrics.csv always)

hydra:
  run:
    dir: ${resume_or:${resume},runs/${task.name}_${method.name}_${now:%Y%m%d-%H%M%S}}  # a resumed run stays in its folder
  sweep:               # -m: one folder per run, named by its overrides, so re-running a grid skips or resumes
    dir: runs/multirun  # experiment configs name their own (runs/<experiment>)
    subdir: ${ttt_mc.run_folder:${hydra.job.override_dirname}}
  job:
    name: train
    chdir: false
    config:
      override_dirname:
        # the settings a resume may change (ttt_mc.assembly.run_dir.MAY_DIFFER_ON_RESUME) do not name a run folder
        exclude_keys: [experiment, resume, progress, device, perf, scale.threads, scale.num_workers, scale.physics_threads, scale.iterations]
