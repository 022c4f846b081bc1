# ViT-Large MAE encoder (sizes in ttt_mc.models.mae.SIZES). checkpoint: null (random init), a file path
# (official MAE / MAE-Lite / MVP format).
name: vit_large
checkpoint: null
# MVP's vitl-256-mae-egosoup checkpoint loads here too (its 16 x 16 position grid is resized).
