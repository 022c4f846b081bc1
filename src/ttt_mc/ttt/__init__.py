"""Test-time training of the vision encoder (TTT-MC): during training (the hook) and at deployment."""

from ttt_mc.ttt.adaptation import EncoderAdaptation, make_ttt_optimizer
from ttt_mc.ttt.deployment import ADAPT_MODES, DeploymentTTT
from ttt_mc.ttt.hook import TTTHook

__all__ = ["ADAPT_MODES", "DeploymentTTT", "EncoderAdaptation", "TTTHook", "make_ttt_optimizer"]
