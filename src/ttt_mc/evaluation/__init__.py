"""Evaluation of trained policies: episodes with intervals, deployment-time TTT, the typed ``evaluate``."""

from ttt_mc.evaluation.episodes import EpisodeResults, ScriptedPolicy, run_episodes, wilson_interval

__all__ = ["EpisodeResults", "ScriptedPolicy", "run_episodes", "wilson_interval"]
