"""ttt_mc.ttt"""
