# ViT-Tiny MAE encoder (sizes in ttt_mc.models.mae.SIZES). checkpoint: null (random init), a file path
# (official MAE / MAE-Lite / MVP format), or "builtin" (the packaged natural-image MAE).
name: vit_tiny
checkpoint: builtin
img_size: 224  # pre-training resolution; training builds the encoder at scale.image_size
