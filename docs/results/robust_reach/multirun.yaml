hydra:
  run:
    dir: ${resume_or:${resume},runs/${task.name}_${method.name}_${now:%Y%m%d-%H%M%S}}
  sweep:
    dir: runs/robust_reach
    subdir: ${ttt_mc.run_folder:${hydra.job.override_dirname}}
  launcher:
    _target_: hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher
    n_jobs: 1
    backend: null
    prefer: processes
    require: null
    verbose: 0
    timeout: null
    pre_dispatch: 2*n_jobs
    batch_size: auto
    temp_folder: null
    max_nbytes: null
    mmap_mode: r
  sweeper:
    _target_: hydra._internal.core_plugins.basic_sweeper.BasicSweeper
    max_batch_size: null
    params:
      task: franka_reach
      seed: 0,1,2
      method: mvp,ttt
      method.augment: overlay,random_conv
  help:
    app_name: ${hydra.job.name}
    header: '${hydra.help.app_name} is powered by Hydra.

      '
    footer: 'Powered by Hydra (https://hydra.cc)

      Use --hydra-help to view Hydra specific help

      '
    template: '${hydra.help.header}

      == Configuration groups ==

      Compose your configuration from those groups (group=option)


      $APP_CONFIG_GROUPS


      == Config ==

      Override anything in the config (foo.bar=value)


      $CONFIG


      ${hydra.help.footer}

      '
  hydra_help:
    template: 'Hydra (${hydra.runtime.version})

      See https://hydra.cc for more info.


      == Flags ==

      $FLAGS_HELP


      == Configuration groups ==

      Compose your configuration from those groups (For example, append hydra/job_logging=disabled
      to command line)


      $HYDRA_CONFIG_GROUPS


      Use ''--cfg hydra'' to Show the Hydra config.

      '
    hydra_help: ???
  hydra_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][HYDRA] %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
    root:
      level: INFO
      handlers:
      - console
    loggers:
      logging_example:
        level: DEBUG
    disable_existing_loggers: false
  job_logging:
    version: 1
    formatters:
      simple:
        format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
    handlers:
      console:
        class: logging.StreamHandler
        formatter: simple
        stream: ext://sys.stdout
      file:
        class: logging.FileHandler
        formatter: simple
        filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
    root:
      level: INFO
      handlers:
      - console
      - file
    disable_existing_loggers: false
  env: {}
  mode: MULTIRUN
  searchpath: []
  callbacks: {}
  output_subdir: .hydra
  overrides:
    hydra:
    - hydra.launcher.n_jobs=1
    - hydra.mode=MULTIRUN
    task:
    - +experiment=robust_reach
    - method=ttt
    - seed=0
    - method.augment=random_conv
    - scale.threads=1
    - scale.physics_threads=1
    - scale.num_workers=1
    - progress=false
  job:
    name: train
    chdir: false
    override_dirname: method.augment=random_conv,method=ttt,seed=0
    id: ???
    num: ???
    config_name: config
    env_set: {}
    env_copy: []
    config:
      override_dirname:
        kv_sep: '='
        item_sep: ','
        exclude_keys:
        - experiment
        - resume
        - progress
        - device
        - perf
        - scale.threads
        - scale.num_workers
        - scale.physics_threads
        - scale.iterations
  runtime:
    version: 1.3.8
    version_base: '1.3'
    cwd: /work/main
    config_sources:
    - path: hydra.conf
      schema: pkg
      provider: hydra
    - path: /work/main/conf
      schema: file
      provider: main
    - path: ''
      schema: structured
      provider: schema
    output_dir: ???
    choices:
      experiment: robust_reach
      scale: cpu_long
      encoder: vit_tiny
      method: ttt
      augmentation@method.augmentation: default
      ttt@method.ttt: paper
      task: franka_reach
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: default
      hydra/hydra_logging: default
      hydra/hydra_help: default
      hydra/help: default
      hydra/sweeper: basic
      hydra/launcher: local
      hydra/output: default
  verbose: false
task:
  name: franka_reach
  iterations: 500
  lr_state: 0.001
  lr_pixels: 0.001
  env:
    episode_length: null
  reward_scales:
    dist_reward: 0.08
    bonus_reward: 0.4
    action_penalty: 0.01
method:
  ttt:
    every_k: 20
    steps: epoch
    batch_size: 64
    mask_ratio: 0.75
    optimizer: sgd
    lr: 0.001
    decoder_warmup_steps: 200
    decoder_warmup_frames: 1024
    loss_on_visible: false
    trainable: all
    last_blocks: 2
    anchor: none
    anchor_weight: 1.0
    align: recolor
    align_prior: 256
    align_queue: 256
  augmentation:
    consistency: paper
    policy_weight: 0.1
    value_weight: 0.1
    clean_weight: 0.5
    augmented_weight: 0.5
    shift_pad_at_84: 4
    brightness: 0.4
    contrast: 0.4
    saturation: 0.4
    hue: 0.5
    overlay_alpha: 0.5
    overlay_photos: 512
  name: ttt
  pixels: true
  convnet: null
  augment: random_conv
encoder:
  name: vit_tiny
  checkpoint: builtin
scale:
  name: cpu_long
  num_envs: 128
  horizon: 32
  image_size: 64
  iterations: 400
  num_workers: 1
  physics_threads: 1
  checkpoint_every: 10
  threads: 1
seed: 0
device: auto
resume: null
progress: false
autocast: true
perf: fast
feature_moments_frames: 4096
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
  image_feature: cls
  joint_input: proprio
  hidden_sizes:
  - 256
  - 128
  - 64
  timeout_is_terminal: true
  success_window: 200
eval:
  every: 20
  episodes: 16
sim:
  backend: mujoco
logger: csv
