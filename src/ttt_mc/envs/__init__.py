"""ttt_mc.envs"""
