"""ttt_mc.training"""
