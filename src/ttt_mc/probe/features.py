"""Features for probing: a frozen encoder's cls token, mean patch token and all patch tokens side by side (after
its final norm), and the raw pixels averaged down to a coarse grid, the reference of what a linear read-out finds
without an encoder. The patch grid keeps where each token sits, which the cls and the mean may or may not carry."""

from __future__ import annotations

import torch
import torch.nn.functional as F

from ttt_mc.models import ViTEncoder, encoder_autocast, normalize_pixels

FEATURES = ("cls", "mean_patch", "patch_grid")


@torch.no_grad()
def encoder_features(
    encoder: ViTEncoder, pixels: torch.Tensor, batch_size: int = 256, autocast: bool = True
) -> dict[str, torch.Tensor]:
    """uint8 frames (N, 3, H, W) -> {"cls": (N, D), "mean_patch": (N, D), "patch_grid": (N, P * D)} float32, in
    eval mode (P patches in row-major grid order)."""
    was_training = encoder.training
    encoder.eval()
    device = next(encoder.parameters()).device
    out: dict[str, list[torch.Tensor]] = {name: [] for name in FEATURES}
    for chunk in pixels.split(batch_size):
        imgs = normalize_pixels(chunk.to(device))
        with encoder_autocast(device, enabled=autocast):
            tokens = encoder.norm(encoder.forward_tokens(imgs))
        tokens = tokens.float().cpu()
        out["cls"].append(tokens[:, 0])
        out["mean_patch"].append(tokens[:, 1:].mean(1))
        out["patch_grid"].append(tokens[:, 1:].flatten(1))
    encoder.train(was_training)
    return {name: torch.cat(parts) for name, parts in out.items()}


def pixel_features(pixels: torch.Tensor, grid: int = 16) -> torch.Tensor:
    """uint8 frames (N, 3, H, W) -> (N, 3 * grid * grid) float32: each channel averaged over a grid x grid
    partition of the image (the goal sphere, a few pixels wide at 64 px, stays a visible blob)."""
    return F.adaptive_avg_pool2d(pixels.float() / 255.0, grid).flatten(1)
