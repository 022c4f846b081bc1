"""Episodes of a policy on a batched env, counted fairly: shared by training (its evaluation rounds) and evaluation."""

from ttt_mc.rollout.episodes import EpisodeResults, ScriptedPolicy, run_episodes, wilson_interval

__all__ = ["EpisodeResults", "ScriptedPolicy", "run_episodes", "wilson_interval"]
