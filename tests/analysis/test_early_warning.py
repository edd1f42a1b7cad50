"""Early-warning signals: indicator maths, calibration on trend-free noise, power before a fold."""

import numpy as np
import pytest
from scipy.stats import kendalltau

from thomas.analysis.early_warning import (
    early_warning,
    kendall_tau_trend,
    rolling_autocorrelation,
    rolling_variance,
)
from thomas.analysis.generators import exponential_learning, stochastic_fold
from thomas.analysis.phase import PhaseDetector
from thomas.analysis.skill import estimate_skill, learning_trial


def test_rolling_indicators_match_direct_computation():
    x = np.random.default_rng(0).normal(size=50)
    window = 12
    variance = rolling_variance(x, window)
    autocorrelation = rolling_autocorrelation(x, window)
    for start in (0, 17, 38):
        chunk = x[start:start + window]
        assert variance[start] == pytest.approx(chunk.var(), rel=1e-10)
        assert autocorrelation[start] == pytest.approx(np.corrcoef(chunk[:-1], chunk[1:])[0, 1],
                                                       rel=1e-9)


def test_kendall_tau_matches_scipy():
    y = np.random.default_rng(1).normal(size=40)
    assert kendall_tau_trend(y) == pytest.approx(kendalltau(np.arange(40), y)[0], rel=1e-12)


def test_false_alarm_rate_on_trend_free_noise_is_at_most_nominal():
    rejections = []
    for seed in range(60):
        values, _ = exponential_learning(200, noise="ar1", sd=0.05, phi=0.5, seed=seed)
        result = early_warning(values, n_surrogates=99, seed=seed)
        rejections.append((result.variance_p <= 0.05, result.autocorrelation_p <= 0.05))
    assert np.mean(rejections, axis=0).max() <= 0.1


def test_autocorrelation_rises_before_a_fold():
    p_values = []
    for seed in range(12):
        values, truth = stochastic_fold(300, seed=seed)
        found = PhaseDetector().detect_curve(np.arange(300), values)
        assert found.transition and abs(found.onset - truth.onset) <= 0.02 * 300
        end = int(found.onset - 3 * found.width)
        p_values.append(early_warning(values, end=end, n_surrogates=99, seed=seed)
                        .autocorrelation_p)
    assert np.mean(np.array(p_values) <= 0.05) >= 0.5


def test_unknown_surrogate_and_short_series_rejected():
    with pytest.raises(ValueError, match="ar1, phase"):
        early_warning(np.zeros(50), surrogate="shuffle")
    with pytest.raises(ValueError, match="at least"):
        early_warning(np.zeros(5))
    assert 0 < early_warning(np.random.default_rng(0).normal(size=60), surrogate="phase",
                             n_surrogates=19, seed=0).variance_p <= 1


def test_skill_tracks_probability_and_learning_trial_is_after_the_rise():
    rng = np.random.default_rng(3)
    steps = np.arange(300)
    probability = 0.2 + 0.7 / (1 + np.exp(-(steps - 150) / 8))
    outcomes = rng.binomial(1, probability, (20, 300))
    skill = estimate_skill(outcomes)
    assert np.abs(skill.probability - probability).mean() < 0.08
    inside = (skill.lower <= probability) & (probability <= skill.upper)
    assert inside.mean() > 0.8
    trial = learning_trial(skill.lower, chance=0.2)
    assert np.all((trial > 90) & (trial < 200))  # the rise: p(90) = 0.2001, p(200) = 0.9
    with pytest.raises(ValueError, match="successes <= trials"):
        estimate_skill([0, 2, 1], trials=1)
