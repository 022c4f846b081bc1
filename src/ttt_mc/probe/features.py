"""Frozen encoder features for probing: the cls token and the mean of the patch tokens, both after the final norm."""

from __future__ import annotations

import torch

from ttt_mc.models import ViTEncoder, encoder_autocast, normalize_pixels

FEATURES = ("cls", "mean_patch")


@torch.no_grad()
def encoder_features(
    encoder: ViTEncoder, pixels: torch.Tensor, batch_size: int = 256, autocast: bool = True
) -> dict[str, torch.Tensor]:
    """uint8 frames (N, 3, H, W) -> {"cls": (N, D), "mean_patch": (N, D)} float32, in eval mode."""
    was_training = encoder.training
    encoder.eval()
    device = next(encoder.parameters()).device
    out: dict[str, list[torch.Tensor]] = {name: [] for name in FEATURES}
    for chunk in pixels.split(batch_size):
        imgs = normalize_pixels(chunk.to(device))
        with encoder_autocast(device, enabled=autocast):
            tokens = encoder.norm(encoder.run_blocks(encoder.prepend_cls(encoder.embed_patches(imgs))))
        tokens = tokens.float().cpu()
        out["cls"].append(tokens[:, 0])
        out["mean_patch"].append(tokens[:, 1:].mean(1))
    encoder.train(was_training)
    return {name: torch.cat(parts) for name, parts in out.items()}
