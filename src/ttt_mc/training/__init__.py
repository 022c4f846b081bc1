"""The PPO loop that joins the PixMC envs, the ViT/MAE models and the TTT hook."""

from ttt_mc.training.interrupt import TrainingInterrupted
from ttt_mc.training.ppo import TrainingDiverged, train
from ttt_mc.training.state import TrainState

__all__ = ["TrainState", "TrainingDiverged", "TrainingInterrupted", "train"]
