"""The PPO loop that joins the PixMC envs, the ViT/MAE models and the TTT hook."""

from ttt_mc.training.ppo import TrainingDiverged, train

__all__ = ["TrainingDiverged", "train"]
