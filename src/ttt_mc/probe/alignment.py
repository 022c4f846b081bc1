"""The transfer probe's alignment rows: the packaged encoder's shifted cls features aligned to the plain fitting
frames' moments (:mod:`ttt_mc.align`), then read by the read-out fitted on the plain scene.

As at deployment, the alignment acts on the cls token before the final norm (what the policy's projector reads),
and the read-out sees it after the norm. The training moments are those of the plain fitting frames (what the
read-out was fitted on); the test moments come from the shifted adaptation frames (the frames the TTT row adapts
on), all at once rather than running over an episode. The gradient variant takes as many steps as the TTT row
(``ttt.rounds`` x ``ttt.steps``), with its optimizer, lr and batch size.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import torch

from ttt_mc.align import FeatureMoments, NormAlignment, Recolor
from ttt_mc.align.gradient import moment_distance
from ttt_mc.models import ViTEncoder, encoder_autocast, normalize_pixels
from ttt_mc.probe.encoders import weight_change
from ttt_mc.probe.settings import ProbeTTTSettings
from ttt_mc.ttt.settings import GRADIENT, RECOLOR_DIAGONAL, RECOLOR_VARIANTS


@torch.no_grad()
def cls_before_norm(encoder: ViTEncoder, pixels: torch.Tensor, batch_size: int = 256, autocast: bool = True):
    """uint8 frames (N, 3, H, W) -> the cls token before the final norm (N, D) float32, in eval mode."""
    was_training = encoder.training
    encoder.eval()
    device = next(encoder.parameters()).device
    out = []
    for chunk in pixels.split(batch_size):
        images = normalize_pixels(chunk.to(device))
        with encoder_autocast(device, enabled=autocast):
            out.append(encoder.forward_features(images).float().cpu())
    encoder.train(was_training)
    return torch.cat(out)


@dataclass(frozen=True)
class AlignmentTrace:
    """TTT++'s distance of the shifted test features' moments to the plain ones, per row, and the gradient
    variant's loss (first -> last step) and how far it moved the encoder's weights (relative L2)."""

    distances: dict[str, float]
    first_loss: float | None
    last_loss: float | None
    weight_change: float | None

    def line(self) -> str:
        distances = ", ".join(f"{name} {value:.4g}" for name, value in self.distances.items())
        line = f"feature alignment: moment distance of the shifted test cls to the plain fitting frames': {distances}"
        if self.first_loss is not None:
            line += (
                f"; gradient: loss {self.first_loss:.4g} (first step) -> {self.last_loss:.4g} (last), encoder "
                f"weights moved {100 * self.weight_change:.2f} % (relative L2)"
            )
        return line


def _distance(features: torch.Tensor, target: FeatureMoments) -> float:
    moments = FeatureMoments.of(features)
    return float(moment_distance(moments.mean, moments.cov, target))


def aligned_test_features(
    encoder: ViTEncoder,
    plain_pixels: torch.Tensor,
    adapt_pixels: torch.Tensor,
    test_pixels: torch.Tensor,
    ttt: ProbeTTTSettings,
    autocast: bool,
    seed: int = 0,
) -> tuple[dict[str, torch.Tensor], AlignmentTrace]:
    """{variant: the shifted test frames' cls after the final norm (N, D)} for recolor, recolor_diagonal and
    (``ttt.rounds`` > 0) the gradient variant, and the trace; ``encoder`` itself is left as it was."""
    target = FeatureMoments.of(cls_before_norm(encoder, plain_pixels, autocast=autocast))
    test = cls_before_norm(encoder, test_pixels, autocast=autocast)
    adapt_cls = cls_before_norm(encoder, adapt_pixels, autocast=autocast)
    rows = {}
    for variant in RECOLOR_VARIANTS:
        recolor = Recolor(target, ttt.align_prior, diagonal=variant == RECOLOR_DIAGONAL)
        recolor.observe(adapt_cls)
        rows[variant] = recolor(test)
    losses, moved = [], None
    if ttt.rounds > 0:
        adapted = copy.deepcopy(encoder)
        alignment = NormAlignment(adapted, target, ttt, ttt.align_queue, autocast)
        generator = torch.Generator().manual_seed(seed)
        batch = min(ttt.batch_size, len(adapt_pixels))
        for _ in range(ttt.rounds * ttt.steps_for(len(adapt_pixels))):
            index = torch.randint(len(adapt_pixels), (batch,), generator=generator)
            losses.append(alignment.step(adapt_pixels[index]))
        rows[GRADIENT] = cls_before_norm(adapted, test_pixels, autocast=autocast)
        moved = weight_change(encoder, adapted)
    distances = {"none": _distance(test, target), **{name: _distance(z, target) for name, z in rows.items()}}
    trace = AlignmentTrace(distances, losses[0] if losses else None, losses[-1] if losses else None, moved)
    with torch.no_grad():
        normed = {name: encoder.norm(z) for name, z in rows.items()}
    return normed, trace
