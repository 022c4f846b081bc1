"""Evaluation of trained policies: episodes with intervals, deployment-time TTT, the ``evaluate`` CLI."""

from ttt_mc.rollout.episodes import EpisodeResults, ScriptedPolicy, run_episodes, wilson_interval

__all__ = ["EpisodeResults", "ScriptedPolicy", "run_episodes", "wilson_interval"]
