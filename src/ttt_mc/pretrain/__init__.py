"""ttt_mc.pretrain: MAE pre-training (`python -m ttt_mc.pretrain`), decoder warm-up, reconstruction grids."""

from ttt_mc.pretrain.decoder_warmup import warmup_decoder
from ttt_mc.pretrain.reconstruction import reconstruction_grid
from ttt_mc.pretrain.train import PretrainResult, PretrainSettings, pretrain

__all__ = ["PretrainResult", "PretrainSettings", "pretrain", "reconstruction_grid", "warmup_decoder"]
