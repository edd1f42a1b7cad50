"""Paired comparison: exact small cases, calibration under the null and power on generated data."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy import stats

from thomas.analysis.paired import paired_difference
from thomas.errors import InputError

N_DATASETS = 400
N_SEEDS = 20


def test_exact_sign_flip_p_value_by_enumeration():
    a = np.array([0.3, 0.5, 0.2, 0.9, 0.4])
    b = np.array([0.1, 0.6, 0.0, 0.5, 0.1])
    d = a - b
    flips = [np.mean(np.array(s) * d) for s in itertools.product((-1, 1), repeat=5)]
    expected = np.mean(np.abs(flips) >= abs(d.mean()) - 1e-12)
    result = paired_difference(a, b, n_resamples=100)
    assert result.p_value == pytest.approx(expected)
    assert result.mean == pytest.approx(d.mean())
    assert result.low <= result.mean <= result.high


def test_nan_pairs_are_dropped_and_counted():
    result = paired_difference([1.0, np.nan, 2.0, 3.0], [0.0, 1.0, np.nan, 1.0])
    assert (result.n, result.n_dropped) == (2, 2)
    assert result.mean == pytest.approx(1.5)
    with pytest.raises(InputError):
        paired_difference([1, 2], [1])


def test_calibrated_under_the_null_and_powerful_under_a_shift():
    rng = np.random.default_rng(11)
    rejected_null = rejected_shift = covered = 0
    for k in range(N_DATASETS):
        # skewed, seed-correlated values like per-seed AP: the null is a - b symmetric about 0
        base = rng.beta(2, 5, N_SEEDS)
        a = base + rng.normal(0, 0.1, N_SEEDS)
        b = base + rng.normal(0, 0.1, N_SEEDS)
        null = paired_difference(a, b, n_resamples=2000, seed=k)
        rejected_null += null.p_value < 0.05
        covered += null.low <= 0.0 <= null.high
        shifted = paired_difference(a + 0.1, b, n_resamples=2000, seed=k)  # 0.1 = 0.7 sd of d
        rejected_shift += shifted.p_value < 0.05
    # size: within a 99.9 % binomial interval of 5 %
    low, high = stats.binomtest(rejected_null, N_DATASETS, 0.05).proportion_ci(0.999)
    assert low <= 0.05 <= high, rejected_null
    # the percentile bootstrap under-covers a little at n = 20: at least 90 %
    assert covered / N_DATASETS >= 0.90
    # power of the paired t test at this effect (0.1 / (0.1 sqrt 2) = 0.71 sd, n = 20) is ~0.9
    assert rejected_shift / N_DATASETS >= 0.8
