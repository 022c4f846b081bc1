"""The probe's augmented read-outs: a screen, in minutes, of what ``method.augment`` could buy a frozen encoder's
policy head under a test-time shift before RL hours are spent on it.

A policy trained with augmentation fits its head on clean frames and augmented views of them alike (SVEA's two
losses; DrAC's consistency term pulls the same way). The linear analogue here: the packaged encoder's cls read-out
fitted on the fitting frames and one augmented view of each (the same targets twice; the penalty chosen on the
validation frames and their views), then scored on the plain test frames and, with ``transfer``, on the shifted
ones, beside the read-out fitted on clean frames alone. Augmentation changes only what the head sees; the encoder
is the frozen one (MVP's), so this says nothing of what augmenting TTT-MC's reconstruction would do.
"""

from __future__ import annotations

import torch

from ttt_mc.assembly.from_config import augmentation_from_settings
from ttt_mc.models import ViTEncoder
from ttt_mc.probe.features import encoder_features
from ttt_mc.probe.frames import ProbeFrames
from ttt_mc.probe.settings import ProbeConfig

FITTED_SPLITS = ("fit", "val")


def augmented_row(encoder_row: str, augment: str) -> str:
    return f"{encoder_row}, read-out fitted with {augment} views"


@torch.no_grad()
def augmented_fit_features(
    cfg: ProbeConfig, encoder: ViTEncoder, frames: dict[str, ProbeFrames], clean_cls: dict[str, torch.Tensor]
) -> dict[str, dict[str, torch.Tensor]]:
    """{augment: {"fit": (2N, D), "val": (2M, D)}} for each of ``cfg.augments``: ``clean_cls`` of the split's
    frames, then the cls of one augmented view of each (drawn from ``cfg.seed``; the same order as
    :func:`with_views`)."""
    out = {}
    for augment in cfg.augments:
        augmentation = augmentation_from_settings(augment, cfg.augmentation, cfg.image_size, cfg.seed)
        generator = torch.Generator().manual_seed(cfg.seed)
        out[augment] = {}
        for split in FITTED_SPLITS:
            views = augmentation(frames[split].pixels, generator=generator)
            view_cls = encoder_features(encoder, views, autocast=cfg.autocast)["cls"]
            out[augment][split] = torch.cat([clean_cls[split], view_cls])
    return out


def with_views(frames: dict[str, ProbeFrames]) -> dict[str, ProbeFrames]:
    """The fitted splits' frames twice over (a clean frame, then its augmented view, share their targets), the
    others as they are."""
    return {split: f.repeated(2) if split in FITTED_SPLITS else f for split, f in frames.items()}
