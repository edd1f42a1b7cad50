"""Kaplan-Meier estimate, Greenwood band and median against a hand computation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from thomas.analysis.survival import kaplan_meier
from thomas.errors import InputError

Z95 = 1.959963984540054


def test_kaplan_meier_by_hand_with_censored_runs():
    # runs: events at 1, 2, 3, 5; censored at 2 and 4 (kept in the risk sets)
    fit = kaplan_meier([1, 2, 2, 3, 4, 5], [True, True, False, True, False, True])
    np.testing.assert_array_equal(fit.times, [1, 2, 3, 5])
    np.testing.assert_array_equal(fit.at_risk, [6, 5, 3, 1])
    np.testing.assert_array_equal(fit.events, [1, 1, 1, 1])
    np.testing.assert_allclose(fit.survival, [5 / 6, 2 / 3, 4 / 9, 0.0])
    assert fit.median == 3.0
    assert (fit.n_runs, fit.n_censored) == (6, 2)
    # log(-log) band at t = 3: Greenwood sum 1/30 + 1/20 + 1/6 = 1/4
    s, sigma = 4 / 9, 0.5
    spread = Z95 * sigma / abs(math.log(s))
    assert fit.lower[2] == pytest.approx(s ** math.exp(spread), rel=1e-9)
    assert fit.upper[2] == pytest.approx(s ** math.exp(-spread), rel=1e-9)
    # band at t = 2: Greenwood 1/30 + 1/20 = 1/12
    s2 = 2 / 3
    spread2 = Z95 * math.sqrt(1 / 12) / abs(math.log(s2))
    assert fit.lower[1] == pytest.approx(s2 ** math.exp(spread2), rel=1e-9)
    # median interval: S = 1/2 inside the band from the first time the lower limit is <= 1/2
    # to the first time the upper limit is
    s1 = 5 / 6
    lower1 = s1 ** math.exp(Z95 * math.sqrt(1 / 30) / abs(math.log(s1)))
    assert fit.lower[0] == pytest.approx(lower1, rel=1e-9) and lower1 <= 0.5
    assert fit.median_lower == 1.0
    assert fit.upper[2] > 0.5  # 4/9 ** exp(-spread) with spread ~1.2
    assert fit.median_upper == 5.0  # S = 0 there, and the band with it


def test_mostly_censored_has_no_median_and_no_censoring_is_the_empirical_median():
    fit = kaplan_meier([10, 150, 150, 150], [True, False, False, False])
    assert fit.median is None and fit.median_upper is None
    assert fit.median_lower == 10.0  # the band at 10 still contains 1/2
    np.testing.assert_allclose(fit.survival, [0.75])
    times = np.array([10, 25, 25, 50, 100, 150, 25])
    fit = kaplan_meier(times, np.ones(7, dtype=bool))
    # without censoring S is the empirical survival function
    np.testing.assert_allclose(fit.survival, [(times > t).mean() for t in fit.times])
    assert fit.median == 25.0


def test_kaplan_meier_rejects_bad_input():
    with pytest.raises(InputError):
        kaplan_meier([1, 2], [True])
    with pytest.raises(InputError):
        kaplan_meier([1, np.inf], [True, False])


def test_median_interval_covers_the_true_median_with_censoring():
    # exponential event times (median ln 2), independent uniform censoring: ~25 % censored
    rng = np.random.default_rng(5)
    covered, datasets = 0, 300
    for _ in range(datasets):
        event = rng.exponential(1.0, 40)
        censor = rng.uniform(0.0, 4.0, 40)
        fit = kaplan_meier(np.minimum(event, censor), event <= censor)
        low = fit.median_lower if fit.median_lower is not None else np.inf
        high = fit.median_upper if fit.median_upper is not None else np.inf
        covered += low <= math.log(2) <= high
    assert 0.90 <= covered / datasets <= 0.99, covered
