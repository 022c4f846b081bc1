"""Test-time training of the vision encoder (TTT-MC): during training (the hook) and at deployment."""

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
