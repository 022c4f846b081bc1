# TTT-MC: pixels + proprio; every K policy iterations the encoder (only) takes masked-reconstruction steps.
name: ttt
pixels: true
ttt:
  enabled: true
  every_k: 20
  steps: epoch       # one pass over the batch just collected: frames / batch_size (16 x 64 at the CPU preset)
  batch_size: 64
  mask_ratio: 0.75
  optimizer: sgd      # sgd (momentum 0.9, as TTT-MAE) | adam | adamw
  lr: 1.0e-3
  # Encoder-only checkpoints (official MAE, MVP) carry no decoder: train one on task frames first, encoder frozen.
  decoder_warmup_steps: 200
  decoder_warmup_frames: 1024
