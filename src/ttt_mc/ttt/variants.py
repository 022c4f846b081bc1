"""TTT variants that might keep what the policy needs while the encoder adapts.

Masked reconstruction of the robot's own wrist frames can pull the encoder away from the goal, a few pixels inside
one patch. Each variant changes one part of the paper's step; every default is the paper's TTT:

- ``loss_on_visible``: the reconstruction loss on the visible patches too (MAE's is on the masked ones only).
- ``trainable``: which encoder parameters adapt: ``all``; ``norms`` (every LayerNorm's weight and bias);
  ``last_blocks`` (the last ``last_blocks`` transformer blocks and the final norm). The others stay fixed.
- ``anchor``: a pull towards the encoder as it was when the variant was built (the pre-TTT encoder):
  ``weights`` adds ``anchor_weight`` x the summed squared distance of the adapted parameters to their start (an
  L2-SP pull; with SGD keep ``lr x anchor_weight`` well below 1, or the pull itself oscillates); ``features`` adds
  ``anchor_weight`` x the MSE between the adapted and the pre-TTT encoder's cls feature after the final norm on the
  same, unmasked frames (feature distillation; the policy reads that cls token through its own copy of the norm).

:class:`~ttt_mc.ttt.settings.TTTSettings` carries these choices (with their rules); :class:`TTTVariant` applies
them to one encoder: :class:`~ttt_mc.ttt.adaptation.EncoderAdaptation` asks it for the parameters to optimise, the
parameters to keep fixed and the loss of a batch.
"""

from __future__ import annotations

import copy

import torch
import torch.nn.functional as F
from torch import nn

from ttt_mc.models.mae import MaskedAutoencoderViT, ViTEncoder
from ttt_mc.ttt.settings import TRAINABLE, TTTSettings


def adapted_parameter_names(encoder: ViTEncoder, trainable: str, last_blocks: int) -> list[str]:
    """Names (``encoder.named_parameters()`` order) of the trainable encoder parameters that ``trainable`` adapts.

    Parameters that never train (``requires_grad=False``: the fixed sin-cos position embedding) are left out.
    """
    if trainable == "all":
        modules: list[nn.Module] = [encoder]
    elif trainable == "norms":
        modules = [module for module in encoder.modules() if isinstance(module, nn.LayerNorm)]
    elif trainable == "last_blocks":
        depth = len(encoder.blocks)
        if isinstance(last_blocks, bool) or not isinstance(last_blocks, int) or not 1 <= last_blocks <= depth:
            raise ValueError(
                f"TTT last_blocks must be an integer in [1, {depth}] (the encoder's depth), got {last_blocks!r}"
            )
        modules = [*encoder.blocks[depth - last_blocks :], encoder.norm]
    else:
        raise ValueError(f"unknown TTT trainable {trainable!r}; expected one of {TRAINABLE}")
    chosen = {id(p) for module in modules for p in module.parameters()}
    return [name for name, p in encoder.named_parameters() if p.requires_grad and id(p) in chosen]


class TTTVariant:
    """One encoder's TTT variant: the parameters it adapts, those it keeps fixed, and the loss of a batch.

    With an anchor, a frozen copy of the encoder is taken here, once: the reference the pull goes to. It is part of
    :meth:`state_dict`, so a resumed run pulls towards the same encoder as the run left alone.
    """

    def __init__(self, encoder: ViTEncoder, settings: TTTSettings) -> None:
        names = set(adapted_parameter_names(encoder, settings.trainable, settings.last_blocks))
        self.encoder = encoder
        self.loss_on_visible, self.anchor = settings.loss_on_visible, settings.anchor
        self.anchor_weight = float(settings.anchor_weight)
        self.adapted = [(name, p) for name, p in encoder.named_parameters() if name in names]
        self.fixed = [p for name, p in encoder.named_parameters() if p.requires_grad and name not in names]
        self.reference: ViTEncoder | None = None
        if settings.anchor != "none":
            self.reference = copy.deepcopy(encoder).requires_grad_(False)

    def parameters(self) -> list[nn.Parameter]:
        """The encoder parameters the optimizer steps."""
        return [p for _, p in self.adapted]

    def loss(
        self, mae: MaskedAutoencoderViT, images: torch.Tensor, mask_ratio: float, generator: torch.Generator
    ) -> torch.Tensor:
        """The masked-reconstruction loss of ``images`` (normalised), plus the anchor term; fp32."""
        loss, _, _ = mae(images, mask_ratio=mask_ratio, generator=generator, loss_on_visible=self.loss_on_visible)
        if self.anchor == "weights":
            reference = dict(self.reference.named_parameters())
            pull = sum(((p.float() - reference[name].float()) ** 2).sum() for name, p in self.adapted)
            loss = loss + self.anchor_weight * pull
        elif self.anchor == "features":
            with torch.no_grad():
                target = self.reference(images).float()
            loss = loss + self.anchor_weight * F.mse_loss(self.encoder(images).float(), target)
        return loss

    def state_dict(self) -> dict:
        return {} if self.reference is None else {"anchor_reference": self.reference.state_dict()}

    def load_state_dict(self, state_dict: dict) -> None:
        if self.reference is None:
            return
        if "anchor_reference" not in state_dict:
            raise KeyError(
                f"TTT anchor={self.anchor!r} needs its reference encoder, but the saved TTT state has none "
                "(it was written without an anchor)"
            )
        self.reference.load_state_dict(state_dict["anchor_reference"])
