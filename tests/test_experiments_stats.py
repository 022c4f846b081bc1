"""IQM and the stratified bootstrap against values worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from ttt_mc.experiments.stats import bootstrap_distribution, iqm, stratified_bootstrap_ci


def test_iqm_cuts_a_quarter_from_each_end():
    assert iqm([8, 1, 7, 2, 6, 3, 5, 4]) == pytest.approx(4.5)  # mean of 3, 4, 5, 6
    assert iqm([100, 1, 2, 3, 4]) == pytest.approx(3.0)  # n=5: one cut each end -> mean of 2, 3, 4
    assert iqm([0.0, 0.5, 0.9]) == pytest.approx(1.4 / 3)  # n=3: nothing cut, the mean
    assert iqm([0, 0, 0, 0, 1, 1, 1, 1e9]) == pytest.approx(0.5)  # the outlier does not count
    columns = np.array([[1, 10], [2, 20], [3, 30], [400, 4000]])
    np.testing.assert_allclose(iqm(columns, axis=0), [2.5, 25.0])  # one curve point per column
    with pytest.raises(ValueError, match="empty"):
        iqm([])


def test_bootstrap_of_two_runs_has_the_enumerated_distribution():
    # resampling [0, 1] with replacement: means 0, 0.5, 1 with probabilities 1/4, 1/2, 1/4
    means = bootstrap_distribution(np.array([0.0, 1.0]), statistic=np.mean, reps=20000, seed=1)
    for value, probability in ((0.0, 0.25), (0.5, 0.5), (1.0, 0.25)):
        assert np.mean(means == value) == pytest.approx(probability, abs=0.015)
    low, high = stratified_bootstrap_ci(np.array([0.0, 1.0]), statistic=np.mean, reps=20000)
    assert (low, high) == (0.0, 1.0)


def test_stratification_keeps_each_tasks_share():
    scores = np.array([0.0, 0.0, 1.0, 1.0])
    tasks = ["reach", "reach", "pick", "pick"]
    stratified = bootstrap_distribution(scores, tasks, statistic=np.mean, reps=500)
    np.testing.assert_array_equal(stratified, 0.5)  # two zeros and two ones in every resample
    pooled = bootstrap_distribution(scores, None, statistic=np.mean, reps=500)
    assert pooled.min() < 0.5 < pooled.max()


def test_interval_is_per_curve_point_and_degenerate_for_identical_seeds():
    curves = np.array([[0.0, 0.2, 0.4], [0.0, 0.2, 0.4], [0.0, 0.2, 0.4]])
    low, high = stratified_bootstrap_ci(curves)
    np.testing.assert_allclose(low, [0.0, 0.2, 0.4])
    np.testing.assert_allclose(high, [0.0, 0.2, 0.4])
    spread = np.array([[0.0, 0.0], [0.0, 0.5], [0.0, 1.0]])
    low, high = stratified_bootstrap_ci(spread, reps=4000)
    assert low[0] == high[0] == 0.0 and low[1] == 0.0 and high[1] == 1.0  # all-same and all-different draws


def test_bad_input_names_the_value():
    with pytest.raises(ValueError, match="2 labels for 3 runs"):
        bootstrap_distribution(np.zeros(3), ["a", "b"])
    with pytest.raises(ValueError, match="confidence"):
        stratified_bootstrap_ci(np.zeros(3), confidence=95)


def test_iqm_matches_scipys_trimmed_mean():
    from scipy.stats import trim_mean

    scores = np.random.default_rng(0).normal(size=(11, 4))
    np.testing.assert_allclose(iqm(scores, axis=0), trim_mean(scores, 0.25, axis=0))
