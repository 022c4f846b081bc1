"""Test-time training of the vision encoder (TTT-MC)."""

from ttt_mc.ttt.hook import TTTHook, make_ttt_optimizer

__all__ = ["TTTHook", "make_ttt_optimizer"]
