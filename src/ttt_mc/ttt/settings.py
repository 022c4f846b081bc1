"""TTT's settings, one type for training's ``method.ttt``, deployment's ``adapt``, the probe's and the reconstruction
demo's ``ttt``: their YAML is ``conf/ttt/paper.yaml``, which each command's config composes (Hydra's defaults list)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from omegaconf import OmegaConf

from ttt_mc._paths import config_dir
from ttt_mc.typed_config import count, count_or, learning_rate, one_of, setting, typed_config, unit_interval

OPTIMIZERS = ("sgd", "adam", "adamw")
TRAINABLE = ("all", "norms", "last_blocks")
ANCHORS = ("none", "weights", "features")
# feature alignment (ttt_mc.align): gradient-free (the full covariance, or the variances alone), or TTT++'s loss
RECOLOR, RECOLOR_DIAGONAL, GRADIENT = "recolor", "recolor_diagonal", "gradient"
RECOLOR_VARIANTS = (RECOLOR, RECOLOR_DIAGONAL)  # the gradient-free ones (ttt_mc.align.recolor)
ALIGN_VARIANTS = (*RECOLOR_VARIANTS, GRADIENT)
MAX_ANCHOR_WEIGHT = 1e6  # an anchor_weight beyond this is a typo
EPOCH = "epoch"  # steps: one pass over the frames a round trains on


@dataclass(kw_only=True)
class TTTSettings:
    """``conf/ttt/paper.yaml``: what a TTT round trains on and with, and the TTT variant.

    ``every_k`` paces training's hook (policy iterations between rounds); deployment paces itself in env steps.
    ``steps`` is a count or ``epoch``, one pass over the round's frames (:meth:`steps_for`: training's batch,
    deployment's window, the probe's and the demo's frames). The decoder warm-up trains a decoder for an
    encoder-only checkpoint before the first round. The next five choose a TTT variant (:mod:`ttt_mc.ttt.variants`;
    ``last_blocks`` is checked against the encoder's depth when the variant is built). The ``align*`` settings are
    feature alignment's (:mod:`ttt_mc.align`: deployment's ``adapt=align``, the transfer probe's alignment rows),
    which steps with the same optimizer, lr, steps and batch size.
    """

    every_k: int = count()
    steps: int | str = count_or(EPOCH)
    batch_size: int = count()
    mask_ratio: float = unit_interval(high_open=True)
    optimizer: str = one_of(OPTIMIZERS)  # sgd: momentum 0.9, as TTT-MAE
    lr: float = learning_rate()
    decoder_warmup_steps: int = count(minimum=0)
    decoder_warmup_frames: int = count()
    loss_on_visible: bool
    trainable: str = one_of(TRAINABLE)
    last_blocks: int = count()  # at most the encoder's depth
    anchor: str = one_of(ANCHORS)
    anchor_weight: float = setting(
        f"a number in (0, {MAX_ANCHOR_WEIGHT:g}]", lambda value: 0 < value <= MAX_ANCHOR_WEIGHT
    )
    align: str = one_of(ALIGN_VARIANTS)
    align_prior: int = count(minimum=0)  # recolor: frames the training moments count as in the test estimates
    align_queue: int = count()  # gradient: earlier features beside each batch's in its moments

    @classmethod
    def paper(cls, **changes: Any) -> TTTSettings:
        """The paper's TTT (``conf/ttt/paper.yaml``) with ``changes``, checked as a command's settings are."""
        paper = OmegaConf.to_container(OmegaConf.load(config_dir() / "ttt" / "paper.yaml"))
        return typed_config(TTTSettings, {**paper, **changes})

    def steps_for(self, frames: int) -> int:
        """Gradient steps of a round on ``frames`` frames: ``steps``, or ``epoch`` = ceil(frames / batch_size)
        (16 x 64 images at the CPU preset's batch, 128 x 64 at PixMC's scale: the paper's round over o^pix)."""
        return math.ceil(frames / self.batch_size) if self.steps == EPOCH else int(self.steps)
