"""Half-change times and their paired lag (thomas.analysis.precedence), against closed forms."""

import numpy as np
import pandas as pd
import pytest
from scipy.special import expit
from scipy.stats import wilcoxon

from thomas.analysis.precedence import half_change_step, half_change_times, precedence
from thomas.analysis.study import MIN_PAIRS, paired_lag
from thomas.errors import InputError


def test_a_step_between_two_samples_is_placed_midway():
    steps = np.arange(1, 101)
    values = (steps > 30).astype(float)  # 0 up to step 30, 1 from step 31
    assert half_change_step(steps, values, direction="rise") == pytest.approx(30.5)
    assert half_change_step(steps, 1 - values, direction="fall") == pytest.approx(30.5)


def test_a_linear_ramp_and_a_sampled_logistic_have_their_closed_form_midpoints():
    steps = np.arange(0.0, 101.0)
    assert half_change_step(steps, 3 * steps - 7, direction="rise") == pytest.approx(50.0)
    # a logistic sampled every 5 steps, midpoint 42.0 (symmetric around it: the interpolated
    # crossing of the samples at 40 and 45 is where the straight line between them crosses 1/2)
    coarse = np.arange(5.0, 101.0, 5.0)
    curve = expit((coarse - 42.0) / 3.0)
    low, high = expit((40 - 42) / 3), expit((45 - 42) / 3)
    level = curve[0] + 0.5 * (curve[-1] - curve[0])
    expected = 40 + (level - low) / (high - low) * 5
    assert half_change_step(coarse, curve, direction="rise") == pytest.approx(expected, abs=1e-9)
    # the fraction is honoured: a ramp reaches 1/4 of its change a quarter of the way
    assert half_change_step(steps, steps, direction="rise", fraction=0.25) == pytest.approx(25.0)


def test_monotone_fit_pools_noise_and_flat_or_wrong_way_runs_have_no_time():
    steps = np.arange(10.0)
    # pool-adjacent-violators by hand: 0, 2, 1, 3 -> 0, 1.5, 1.5, 3; half of 3 = 1.5 reached at 1
    assert half_change_step(steps[:4], [0.0, 2.0, 1.0, 3.0], direction="rise") == pytest.approx(1.0)
    assert np.isnan(half_change_step(steps, np.full(10, 0.3), direction="rise"))
    assert np.isnan(half_change_step(steps, -steps, direction="rise"))
    assert np.isnan(half_change_step([1.0], [0.0], direction="rise"))


def test_bad_input_is_refused():
    with pytest.raises(InputError, match="direction must be one of rise, fall"):
        half_change_step([0, 1], [0, 1], direction="up")
    with pytest.raises(InputError, match="fraction must be in"):
        half_change_step([0, 1], [0, 1], direction="rise", fraction=1.0)
    with pytest.raises(InputError, match="strictly increasing"):
        half_change_step([0, 0], [0, 1], direction="rise")
    with pytest.raises(InputError, match="finite"):
        half_change_step([0, 1], [0, np.nan], direction="rise")


def test_paired_lag_matches_plain_formulas():
    rng = np.random.default_rng(0)
    a = rng.uniform(20, 60, 30)
    b = a + 4 + rng.normal(0, 2, 30)
    out = paired_lag(a, b, np.random.default_rng(1))
    assert out["n_both"] == 30
    assert out["median_lag"] == pytest.approx(np.median(b - a))
    assert out["wilcoxon_p"] == pytest.approx(wilcoxon(b - a).pvalue)
    assert out["lag_ci"][0] < np.median(b - a) < out["lag_ci"][1]
    assert out["spearman_rho"] > 0.9
    short = paired_lag(a[:MIN_PAIRS - 1], b[:MIN_PAIRS - 1], rng)
    assert short["median_lag"] is None and short["n_both"] == MIN_PAIRS - 1


def test_precedence_over_a_sweep_recovers_a_known_lag():
    """Representation (every step) falls 6 steps before behaviour (every 5th step) rises."""
    rng = np.random.default_rng(2)
    rows = []
    for seed in range(40):
        onset = rng.uniform(25, 65)
        for push in range(1, 101):
            row = {"config_id": "c", "seed": seed, "training_pushes": push,
                   "h": 1 - expit((push - onset) / 2) + rng.normal(0, 0.02), "success": np.nan}
            if push % 5 == 0:
                row["success"] = rng.binomial(10, 0.3 + 0.6 * expit((push - onset - 6) / 2)) / 10
            rows.append(row)
    results = pd.DataFrame(rows)
    times = half_change_times(results, metrics={"h": "fall", "success": "rise"}, step="training_pushes")
    assert len(times) == 80 and set(times.loc[times.metric == "success", "n_points"]) == {20}
    table = precedence(times, first="h", second="success", seed=0).iloc[0]
    assert table["n_both"] == 40
    low, high = table["lag_ci"]
    assert low < 6 < high and low > 0  # sampling every 5 steps with binomial noise: CI holds 6
    with pytest.raises(InputError, match="lack column"):
        half_change_times(results, metrics={"auc": "rise"}, step="training_pushes")
