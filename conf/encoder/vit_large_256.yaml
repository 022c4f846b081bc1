# ViT-Large at 256 px, the layout of MVP's vitl-256-mae-egosoup checkpoint.
name: vit_large
checkpoint: null
img_size: 256
