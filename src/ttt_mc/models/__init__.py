"""ttt_mc.models"""
