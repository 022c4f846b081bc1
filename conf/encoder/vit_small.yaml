# ViT-Small MAE encoder (sizes in ttt_mc.models.mae.SIZES). checkpoint: null (random init), a file path
# (official MAE / MAE-Lite / MVP format).
name: vit_small
checkpoint: null
