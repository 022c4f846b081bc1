"""Train a randomly initialised MAE decoder behind a frozen encoder (for encoder-only checkpoints).

MVP and the official ``mae_pretrain_vit_*.pth`` files ship no decoder, but test-time training needs one
that already reconstructs: otherwise the first TTT gradients mostly repair the decoder's ignorance and
push the encoder around. A short decoder-only warm-up on task images fixes that without touching the
encoder the policy relies on.
"""

from __future__ import annotations

import warnings

import torch

from ttt_mc.models import MaskedAutoencoderViT, encoder_autocast, normalize_pixels

DEFAULT_WARMUP_LR = 1e-3
DEFAULT_WARMUP_BATCH = 64


def warmup_decoder(
    mae: MaskedAutoencoderViT,
    images: torch.Tensor,
    steps: int,
    lr: float = DEFAULT_WARMUP_LR,
    batch_size: int = DEFAULT_WARMUP_BATCH,
    mask_ratio: float = 0.75,
    seed: int = 0,
    bf16: bool = True,
    reason: str = "requested",
) -> list[float]:
    """AdamW on ``mae.decoder_parameters()`` only, for ``steps`` steps on random minibatches of ``images``.

    ``images`` are uint8 (or float 0..255) pixels (N, 3, H, W) at the encoder's image size. The encoder
    runs without gradients, so its weights are unchanged; ``reason`` goes into the warning that the warm-up
    runs. Returns the per-step losses.
    """
    if steps <= 0 or batch_size <= 0 or lr <= 0:
        raise ValueError(f"steps, batch_size and lr must be positive, got {steps}, {batch_size}, {lr}")
    if images.ndim != 4 or len(images) == 0:
        raise ValueError(f"expected a non-empty image batch (N, 3, H, W), got shape {tuple(images.shape)}")
    warnings.warn(
        f"warming up the MAE decoder ({reason}): {steps} decoder-only steps on {len(images)} images, encoder frozen",
        stacklevel=2,
    )
    device = next(mae.parameters()).device
    params = [p for p in mae.decoder_parameters() if p.requires_grad]
    optimizer = torch.optim.AdamW(params, lr=lr, betas=(0.9, 0.95), weight_decay=0.0)
    generator = torch.Generator().manual_seed(seed)
    losses = []
    for _ in range(steps):
        index = torch.randint(0, len(images), (min(batch_size, len(images)),), generator=generator)
        imgs = normalize_pixels(images[index].to(device))
        with encoder_autocast(device, enabled=bf16):
            with torch.no_grad():
                latent, mask, ids_restore = mae.forward_encoder(imgs, mask_ratio)
            pred = mae.forward_decoder(latent, ids_restore)
        loss = mae.forward_loss(imgs, pred, mask)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    return losses
