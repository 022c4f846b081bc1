"""Evaluation of trained policies: the typed ``evaluate`` (CSV, JSON, GIF) with deployment-time TTT; the episodes
and their intervals come from ``ttt_mc.rollout`` (re-exported here)."""

from ttt_mc.rollout.episodes import EpisodeResults, ScriptedPolicy, run_episodes, wilson_interval

__all__ = ["EpisodeResults", "ScriptedPolicy", "run_episodes", "wilson_interval"]
