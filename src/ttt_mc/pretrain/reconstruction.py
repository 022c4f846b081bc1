"""Reconstruction figures: original / masked / reconstruction / reconstruction with visible patches.

For a norm-pix MAE the decoder predicts each patch standardised by its own mean and variance, so the
figure puts the *true* patch mean and variance back (as MAE's own visualisations of norm-pix models do);
the reconstruction therefore shows structure, not the masked patches' brightness or contrast.
"""

from __future__ import annotations

import os
from pathlib import Path

import torch
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ttt_mc.models import MaskedAutoencoderViT, denormalize_pixels, normalize_pixels
from ttt_mc.models.mae import NORM_PIX_EPS

COLUMNS = ("original", "masked", "reconstruction", "reconstruction + visible")
MASKED_GRAY = 0.0  # masked patches shown at the ImageNet mean colour (0 after normalisation)
PANEL_INCHES = 1.6


@torch.no_grad()
def reconstruct(
    mae: MaskedAutoencoderViT, images_uint8: torch.Tensor, mask_ratio: float = 0.75, seed: int = 0
) -> dict[str, torch.Tensor]:
    """uint8 images (N, 3, H, W) -> uint8 panels keyed by :data:`COLUMNS`; same seed, same masks."""
    device = next(mae.parameters()).device
    imgs = normalize_pixels(images_uint8.to(device))
    with torch.random.fork_rng(devices=[device] if device.type == "cuda" else []):
        torch.manual_seed(seed)
        _, pred, mask = mae(imgs, mask_ratio)
    target = mae.patchify(imgs)
    pred = pred.float()
    if mae.norm_pix_loss:
        std = (target.var(-1, keepdim=True) + NORM_PIX_EPS) ** 0.5
        pred = pred * std + target.mean(-1, keepdim=True)
    masked = mask.bool().unsqueeze(-1)
    panels = {
        "original": imgs,
        "masked": mae.unpatchify(torch.where(masked, torch.full_like(target, MASKED_GRAY), target)),
        "reconstruction": mae.unpatchify(pred),
        "reconstruction + visible": mae.unpatchify(torch.where(masked, pred, target)),
    }
    return {name: denormalize_pixels(panel).cpu() for name, panel in panels.items()}


@torch.no_grad()
def masked_loss(
    mae: MaskedAutoencoderViT, images_uint8: torch.Tensor, mask_ratio: float = 0.75, seed: int = 0
) -> float:
    """Mean masked-reconstruction loss in eval mode, masks fixed by ``seed`` so two encoders are compared alike."""
    mae.eval()
    device = next(mae.parameters()).device
    imgs = normalize_pixels(images_uint8.to(device))
    with torch.random.fork_rng(devices=[device] if device.type == "cuda" else []):
        torch.manual_seed(seed)
        loss, _, _ = mae(imgs, mask_ratio)
    return loss.item()


def reconstruction_grid(
    mae: MaskedAutoencoderViT,
    images_uint8: torch.Tensor,
    path: str | os.PathLike,
    mask_ratio: float = 0.75,
    seed: int = 0,
    title: str | None = None,
) -> Path:
    """Write a PNG with one row per image and the :data:`COLUMNS` panels; returns the path.

    Call it with the same images and seed for two encoders (e.g. before and after TTT) to compare them
    under identical masks.
    """
    if images_uint8.ndim != 4 or images_uint8.shape[1] != 3 or len(images_uint8) == 0:
        raise ValueError(f"expected uint8 images (N, 3, H, W) with N >= 1, got {tuple(images_uint8.shape)}")
    was_training = mae.training
    mae.eval()
    panels = reconstruct(mae, images_uint8, mask_ratio, seed)
    mae.train(was_training)
    rows = len(images_uint8)
    fig = Figure(figsize=(PANEL_INCHES * len(COLUMNS), PANEL_INCHES * rows + 0.4))
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, len(COLUMNS), squeeze=False)
    for col, name in enumerate(COLUMNS):
        axes[0, col].set_title(name, fontsize=8)
        for row in range(rows):
            axes[row, col].imshow(panels[name][row].permute(1, 2, 0).numpy(), interpolation="nearest")
            axes[row, col].axis("off")
    if title:
        fig.suptitle(title, fontsize=9)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100, bbox_inches="tight")
    return path
