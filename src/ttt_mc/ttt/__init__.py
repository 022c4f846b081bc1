"""Test-time training of the vision encoder (TTT-MC): during training (the hook) and at deployment, as the paper
does it or as one of the variants of ``ttt/variants.py`` (loss on visible patches, fewer trainable parameters, an
anchor to the pre-TTT encoder)."""

from ttt_mc.ttt.adaptation import EncoderAdaptation, make_ttt_optimizer
from ttt_mc.ttt.deployment import ADAPT_MODES, DeploymentTTT
from ttt_mc.ttt.hook import TTTHook
from ttt_mc.ttt.settings import OPTIMIZERS, TTTSettings

__all__ = [
    "ADAPT_MODES",
    "OPTIMIZERS",
    "DeploymentTTT",
    "EncoderAdaptation",
    "TTTHook",
    "TTTSettings",
    "make_ttt_optimizer",
]
