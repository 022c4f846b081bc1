# MAE pre-training: python -m ttt_mc.pretrain [encoder=vit_small] [data.folder=/path/to/images] ...
# Defaults follow MAE-Lite (AdamW 0.9/0.95, wd 0.05, warm-up + cosine, norm-pix loss, mask 0.75,
# RandomResizedCrop 0.08-1 + flip); only the length is short. encoder.checkpoint initialises the MAE.
defaults:
  - encoder: vit_tiny
  - _self_

encoder:
  img_size: 224  # pre-training resolution (training uses scale.image_size)

data:
  folder: null  # ImageNet-style folder (recursive jpg/png); null = scikit-image's sample photographs

train:
  steps: 1000
  batch_size: 256
  base_lr: 1.5e-4  # peak lr = base_lr * batch_size / 256
  min_lr: 0.0
  warmup_steps: 100
  weight_decay: 0.05
  betas: [0.9, 0.95]
  mask_ratio: 0.75
  crop_scale: [0.08, 1.0]
  crop_ratio: [0.75, 1.3333333]
  bf16: true  # bf16 autocast where the hardware supports it (ttt_mc.models.precision)
  seed: 0
  checkpoint_every: 200
  log_every: 10

out_dir: null  # null = Hydra's run directory
resume: null  # a checkpoint written by an earlier run
export: null  # also write the final weights here (decoder included, no optimiser state)
export_dtype: float32  # float16 halves the exported file
threads: null  # torch.set_num_threads; null = torch default. Use 1 on a shared CPU: 2 busy OpenMP threads crawl
device: cpu
