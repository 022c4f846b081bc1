"""Aggregate metrics across seeds as rliable reports them: interquartile mean and stratified-bootstrap intervals.

rliable itself is not a dependency: it pulls arch, statsmodels, pandas and seaborn for these few lines, and
rliable 1.2 only works with arch < 8 and pandas < 3. Compared with it once on 5 runs x 4 tasks: the same IQM,
and 95 % intervals within bootstrap noise of each other (20,000 resamples each).
Conventions follow it: the IQM is scipy's ``trim_mean(x, 0.25)`` (``floor(n / 4)`` scores cut from each
end, so with 3 seeds it is the plain mean), and the interval is the percentile interval of the statistic over
bootstrap resamples drawn within each stratum (task) separately, so every resample keeps each task's number
of runs.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

Statistic = Callable[..., np.ndarray]


def iqm(scores: np.ndarray, axis: int = 0) -> np.ndarray:
    """Interquartile mean along ``axis``: the mean of what is left after ``floor(n / 4)`` scores are cut from
    each end of the sorted scores (scipy's ``trim_mean(scores, 0.25, axis)``)."""
    scores = np.sort(np.asarray(scores, dtype=float), axis=axis)
    n = scores.shape[axis]
    if n == 0:
        raise ValueError("iqm of an empty set of scores")
    cut = n // 4
    return np.take(scores, np.arange(cut, n - cut), axis=axis).mean(axis=axis)


def bootstrap_distribution(
    scores: np.ndarray,
    strata: Sequence[object] | None = None,
    statistic: Statistic = iqm,
    reps: int = 2000,
    seed: int = 0,
) -> np.ndarray:
    """``statistic`` of ``reps`` resamples of the runs (rows of ``scores``), drawn with replacement within each
    stratum; ``scores`` is (runs,) or (runs, points), the result (reps,) or (reps, points)."""
    scores = np.asarray(scores, dtype=float)
    if scores.ndim not in (1, 2) or scores.shape[0] == 0:
        raise ValueError(f"scores must be (runs,) or (runs, points) with at least one run, got {scores.shape}")
    labels = np.zeros(len(scores), dtype=int) if strata is None else np.asarray(strata)
    if len(labels) != len(scores):
        raise ValueError(f"strata has {len(labels)} labels for {len(scores)} runs")
    if reps <= 0:
        raise ValueError(f"reps must be a positive number of resamples, got {reps!r}")
    rng = np.random.default_rng(seed)
    columns = []
    for label in np.unique(labels):
        members = np.flatnonzero(labels == label)
        columns.append(members[rng.integers(0, len(members), size=(reps, len(members)))])
    resampled = scores[np.concatenate(columns, axis=1)]  # (reps, runs[, points])
    return statistic(resampled, axis=1)


def stratified_bootstrap_ci(
    scores: np.ndarray,
    strata: Sequence[object] | None = None,
    statistic: Statistic = iqm,
    confidence: float = 0.95,
    reps: int = 2000,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """The percentile interval (``confidence``, two-sided) of ``statistic`` under the stratified bootstrap."""
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    distribution = bootstrap_distribution(scores, strata, statistic, reps, seed)
    tail = 100.0 * (1.0 - confidence) / 2.0
    low, high = np.percentile(distribution, [tail, 100.0 - tail], axis=0)
    return low, high
