"""ttt_mc.pretrain"""
