"""One row of ``metrics.csv`` per iteration, the progress-bar summary of it, and its copy to a TorchRL logger.

Columns: counters (iteration, frames, episodes); timings (:data:`TIMING_COLUMNS`, the only ones that differ
between two runs with the same seed; ``wall_time_s`` and ``fps`` count training only: collection, update and
TTT, not the evaluation's ``eval_s`` nor run-folder writes); the training policy's reward, return and success
rate over the last finished episodes; the PPO losses and the diagnostics CleanRL logs (approximate KL, clip
fraction, entropy, explained variance); the learning rate; the TTT loss; the deterministic evaluation
(``eval_*``, blank between evaluations); and, when the env reports them, one ``reward/<term>`` mean per reward
term and the number of env steps that ended in a physics instability (``unstable_resets``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from tensordict import TensorDictBase
from torchrl.record.loggers import Logger

TIMING_COLUMNS = ("wall_time_s", "fps", "collect_s", "update_s", "ttt_s", "eval_s")
EVAL_COLUMNS = ("eval_success_rate", "eval_return")
REWARD_TERMS_KEY = ("next", "reward_terms")
UNSTABLE_KEY = ("next", "unstable")


def reward_term_means(batch: TensorDictBase) -> dict[str, float]:
    """``reward/<name>``: the batch mean of each scaled reward term the env writes (none if it writes none)."""
    if REWARD_TERMS_KEY not in batch.keys(include_nested=True):
        return {}
    terms = batch[REWARD_TERMS_KEY]
    return {f"reward/{name}": terms[name].float().mean().item() for name in sorted(terms.keys())}


def unstable_resets(batch: TensorDictBase) -> dict[str, int]:
    """``unstable_resets``: env steps of the batch that ended in a physics instability (when the env flags them)."""
    if UNSTABLE_KEY not in batch.keys(include_nested=True):
        return {}
    return {"unstable_resets": int(batch[UNSTABLE_KEY].sum().item())}


def iteration_row(
    *,
    iteration: int,
    frames: int,
    elapsed: float,
    timings: Mapping[str, float],
    batch: TensorDictBase,
    episodes,
    ppo: Mapping[str, float],
    ttt_loss: float | None,
    evaluation: Mapping[str, float],
) -> dict:
    """The metrics row of one finished iteration (``episodes``: the run's :class:`EpisodeWindows`)."""
    return {
        "iteration": iteration,
        "frames": frames,
        "wall_time_s": round(elapsed, 3),
        "fps": round(frames / max(elapsed, 1e-9), 1),
        **{name: round(seconds, 3) for name, seconds in timings.items()},
        "reward_mean": batch["next", "reward"].mean().item(),
        "episode_return": episodes.mean_return,
        "success_rate": episodes.success_rate,
        "episodes": len(episodes.successes),
        **ppo,
        "ttt_loss": "" if ttt_loss is None else ttt_loss,
        **{column: evaluation.get(column, "") for column in EVAL_COLUMNS},
        **reward_term_means(batch),
        **unstable_resets(batch),
    }


def progress_postfix(row: Mapping) -> dict[str, str]:
    """What the progress bar shows of a row: speed, reward, success, PPO diagnostics, TTT and eval results."""
    postfix = {
        "fps": f"{row['fps']:.0f}",
        "reward": f"{row['reward_mean']:.3f}",
        "success": f"{100 * row['success_rate']:.0f}%",
        "kl": f"{row['kl_approx']:.4f}",
        "clip": f"{row['clip_fraction']:.2f}",
        "ev": f"{row['explained_variance']:.2f}",
    }
    if row["ttt_loss"] != "":
        postfix["ttt_loss"] = f"{row['ttt_loss']:.3f}"
    if row["eval_success_rate"] != "":
        postfix["eval"] = f"{100 * row['eval_success_rate']:.0f}%"
    return postfix


def log_row(logger: Logger | None, row: Mapping) -> None:
    """Every numeric, finite column of ``row`` (but the step counters) as a scalar at step = environment frames."""
    if logger is None:
        return
    for name, value in row.items():
        if name in ("iteration", "frames"):
            continue
        if isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value):
            logger.log_scalar(name, value, step=row["frames"])
