# ViT-Tiny MAE encoder (sizes in ttt_mc.models.mae.SIZES). checkpoint: null (random init), a file path
# (official MAE / MAE-Lite / MVP format), or "builtin" (the packaged natural-image MAE).
name: vit_tiny
checkpoint: builtin
# Training builds the encoder at the wrist-camera resolution, scale.image_size (pos-embeddings resized).
