"""Significance tests: exactness of the fast nulls, calibration (iid and bursty), power, BH-FDR."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.stats

from thomas.errors import InputError
from thomas.information.mutual_information import contingency_table, mutual_information
from thomas.information.significance import (
    TestResult,
    benjamini_hochberg,
    circular_shift_mi,
    circular_shift_p_values,
    circular_shift_test,
    g_test,
    iid_null_tables,
    iid_permutation_test,
    ScheduleRedrawNull,
    resampling_p_value,
    resampling_p_values,
    schedule_redraw_test,
)

ALPHA = 0.05
FPR_TOLERANCE = 0.02  # the acceptance criterion: false-positive rate within alpha ± 2 %

# Bursty world: a feature that moves in long bursts (independent of the robot), and a robot that
# sends commands every 15-45 frames; D = frames since the last command in bins of 5, capped.
STAY_PROBABILITY = 0.97  # mean burst length ~ 33 frames
COMMAND_GAP_FRAMES = (15, 45)
DELAY_BIN_FRAMES = 5
DELAY_BINS = 8
BURSTY_FRAMES = 1500


def bursty_moved(size: int, rng: np.random.Generator, stay: float = STAY_PROBABILITY) -> np.ndarray:
    """Symmetric two-state Markov chain started in its stationary law; (size,) of 0/1."""
    flips = rng.random(size) > stay
    flips[0] = rng.random() < 0.5
    return (np.cumsum(flips) % 2).astype(np.int64)


def command_schedule(size: int, rng: np.random.Generator) -> np.ndarray:
    """Command frames: a uniform first offset, then gaps uniform on COMMAND_GAP_FRAMES."""
    low, high = COMMAND_GAP_FRAMES
    gaps = rng.integers(low, high + 1, size=size // low + 2)
    times = rng.integers(0, high) + np.concatenate([[0], np.cumsum(gaps)])
    return times[times < size]


def delay_bins(schedule: np.ndarray, size: int) -> np.ndarray:
    """D_t: frames since the most recent command at or before t, binned and capped; frames before
    the first command get the top bin."""
    marker = np.full(size, -1)
    marker[schedule] = schedule
    last = np.maximum.accumulate(marker)
    delay = np.where(last >= 0, np.arange(size) - last, DELAY_BIN_FRAMES * DELAY_BINS)
    return np.minimum(delay // DELAY_BIN_FRAMES, DELAY_BINS - 1)


def rejection_rate(p_values) -> float:
    return float(np.mean(np.asarray(p_values) <= ALPHA))


# --- the fast nulls are exactly what they claim ---------------------------------------------


@pytest.mark.parametrize(("k_x", "k_y"), [(2, 5), (4, 3), (1, 3), (3, 3)])
def test_circular_shift_mi_equals_explicit_shifts(k_x, k_y):
    rng = np.random.default_rng(k_x * 10 + k_y)
    size = 97
    x = rng.integers(0, k_x, size)
    y = (x + rng.integers(0, 2, size)) % k_y
    expected = [mutual_information(x, np.roll(y, -shift)) for shift in range(size)]
    np.testing.assert_allclose(circular_shift_mi(x, y), expected, atol=1e-12)


def test_circular_shift_mi_respects_units_and_declared_categories():
    rng = np.random.default_rng(0)
    x, y = rng.integers(0, 2, 64), rng.integers(0, 3, 64)
    bits = circular_shift_mi(x, y)
    np.testing.assert_allclose(circular_shift_mi(x, y, base=np.e), bits * np.log(2), atol=1e-13)
    np.testing.assert_allclose(circular_shift_mi(x, y, n_x=4, n_y=5), bits, atol=1e-13)


@pytest.mark.parametrize("shape", [(2, 4), (3, 4), (5, 2)])
def test_iid_null_tables_follow_the_permutation_law(shape):
    rng = np.random.default_rng(7)
    x = rng.integers(0, shape[0], 60)
    y = rng.integers(0, shape[1], 60)
    table = contingency_table(x, y, *shape)
    draws = iid_null_tables(table, 20_000, seed=1)
    assert draws.shape == (20_000, *shape) and draws.dtype == np.int64
    np.testing.assert_array_equal(draws.sum(axis=2), np.broadcast_to(table.sum(axis=1), (20_000, shape[0])))
    np.testing.assert_array_equal(draws.sum(axis=1), np.broadcast_to(table.sum(axis=0), (20_000, shape[1])))
    # Every cell is hypergeometric(N, column total, row total): check mean and variance.
    total, rows, columns = table.sum(), table.sum(axis=1), table.sum(axis=0)
    law = scipy.stats.hypergeom(total, columns[None, :], rows[:, None])
    standard_error = np.sqrt(law.var() / draws.shape[0])
    assert np.all(np.abs(draws.mean(axis=0) - law.mean()) < 5 * standard_error + 1e-12)
    np.testing.assert_allclose(draws.var(axis=0), law.var(), rtol=0.05, atol=1e-12)
    # And the MI null matches explicit random permutations (two-sample KS, fixed seeds).
    shuffled = np.array([mutual_information(x, rng.permutation(y)) for _ in range(2000)])
    fast = iid_permutation_test(x, y, n_permutations=2000, seed=2).null
    assert scipy.stats.ks_2samp(shuffled, fast).pvalue > 0.01


def test_resampling_p_value_counts_ties_as_exceedances():
    assert resampling_p_value(1.0, np.array([0.5, 1.0, 2.0])) == 3 / 4
    assert resampling_p_value(3.0, np.array([0.5, 1.0, 2.0])) == 1 / 4
    assert resampling_p_value(1.0, np.array([1.0 - 1e-14])) == 1.0


def test_g_test_statistic_df_and_williams():
    table = np.array([[20, 5, 0, 3], [4, 18, 0, 7]])
    result = g_test(table)
    assert isinstance(result, TestResult) and result.n_null == 0 and result.null is None
    observed = table[:, [0, 1, 3]]  # the empty column carries no degrees of freedom
    expected_g, expected_p, df, _ = scipy.stats.chi2_contingency(observed, correction=False, lambda_="log-likelihood")
    assert df == 2
    assert result.statistic == pytest.approx(expected_g, rel=1e-12)
    assert result.p_value == pytest.approx(expected_p, rel=1e-9)
    assert result.statistic == pytest.approx(2 * table.sum() * mutual_information(*_samples(table), base=np.e))
    williams = g_test(table, williams=True)
    assert williams.statistic < result.statistic and williams.p_value > result.p_value
    single = g_test([[3, 0], [5, 0]])
    assert single.p_value == 1.0 and single.statistic == 0.0


def _samples(table: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    rows, columns = np.indices(table.shape)
    counts = table.ravel()
    return np.repeat(rows.ravel(), counts), np.repeat(columns.ravel(), counts)


# --- calibration on iid data ----------------------------------------------------------------


def _iid_tables(count: int, size: int, rng: np.random.Generator) -> np.ndarray:
    p_x = np.array([0.4, 0.6])
    p_y = np.array([0.1, 0.2, 0.3, 0.4])
    return rng.multinomial(size, np.outer(p_x, p_y).ravel(), size=count).reshape(count, 2, 4)


def test_g_test_is_calibrated_on_iid_data():
    tables = _iid_tables(3000, 400, np.random.default_rng(11))
    for williams in (False, True):
        rate = rejection_rate([g_test(t, williams=williams).p_value for t in tables])
        assert abs(rate - ALPHA) <= FPR_TOLERANCE, (williams, rate)


def test_iid_permutation_and_circular_shift_are_calibrated_on_iid_data():
    rng = np.random.default_rng(12)
    tables = _iid_tables(1000, 300, rng)
    permutation, circular = [], []
    for table in tables:
        x, y = _samples(table)
        order = rng.permutation(x.size)  # iid data in random time order
        x, y = x[order], y[order]
        permutation.append(iid_permutation_test(x, y, n_permutations=199, seed=rng).p_value)
        circular.append(circular_shift_test(x, y).p_value)
    assert abs(rejection_rate(permutation) - ALPHA) <= FPR_TOLERANCE
    assert abs(rejection_rate(circular) - ALPHA) <= FPR_TOLERANCE


# --- bursty, autocorrelated but independent series --------------------------------------------


def test_on_bursty_independent_series_shift_and_redraw_stay_calibrated_but_g_test_does_not():
    rng = np.random.default_rng(13)
    simulations, redraws = 1000, 19  # with 19 redraws P(p <= 0.05) = 1/20 exactly under the null
    g_values, shift_values, redraw_values = [], [], []
    for _ in range(simulations):
        moved = bursty_moved(BURSTY_FRAMES, rng)
        schedule = command_schedule(BURSTY_FRAMES, rng)
        delay = delay_bins(schedule, BURSTY_FRAMES)
        g_values.append(g_test(contingency_table(moved, delay, 2, DELAY_BINS)).p_value)
        shift_values.append(circular_shift_test(moved, delay).p_value)

        def statistic(commands, moved=moved):
            return mutual_information(moved, delay_bins(commands, BURSTY_FRAMES))

        redraw_values.append(
            schedule_redraw_test(
                statistic,
                lambda generator: command_schedule(BURSTY_FRAMES, generator),
                n_redraws=redraws,
                seed=rng,
                observed=schedule,
            ).p_value
        )
    g_rate = rejection_rate(g_values)
    assert g_rate > 6 * ALPHA, g_rate  # the iid test is badly anti-conservative here
    assert abs(rejection_rate(shift_values) - ALPHA) <= FPR_TOLERANCE
    assert abs(rejection_rate(redraw_values) - ALPHA) <= FPR_TOLERANCE


# --- power ------------------------------------------------------------------------------------


def test_g_test_power_matches_the_noncentral_chi_square_prediction():
    """A weakly dependent 2×4 pair: G ~ noncentral χ²(3, λ = 2 N I) predicts the sample size for
    80 % power; the empirical power at that N is within ±4 %."""
    shift = 0.05
    p_y_given_x = np.array([[0.25 + shift, 0.25, 0.25, 0.25 - shift], [0.25 - shift, 0.25, 0.25, 0.25 + shift]])
    joint = 0.5 * p_y_given_x
    marginal_y = joint.sum(axis=0)
    mi_nats = float(np.sum(joint * np.log(joint / (0.5 * marginal_y))))
    df = 3
    critical = scipy.stats.chi2.isf(ALPHA, df)

    def power(n):
        return scipy.stats.ncx2.sf(critical, df, 2 * n * mi_nats)

    size = int(next(n for n in range(10, 100_000, 5) if power(n) >= 0.8))
    tables = np.random.default_rng(14).multinomial(size, joint.ravel(), size=2000).reshape(-1, 2, 4)
    empirical = rejection_rate([g_test(t).p_value for t in tables])
    assert abs(empirical - power(size)) <= 0.04, (size, empirical, power(size))
    smaller = np.random.default_rng(15).multinomial(size // 4, joint.ravel(), size=2000).reshape(-1, 2, 4)
    assert rejection_rate([g_test(t).p_value for t in smaller]) < 0.45


def test_iid_permutation_test_has_the_power_of_the_g_test():
    """MI and G = 2N·MI order tables identically, so at the G-test's predicted 80 % sample size the
    exact permutation test has about the same power."""
    joint = 0.5 * np.array([[0.3, 0.25, 0.25, 0.2], [0.2, 0.25, 0.25, 0.3]])
    marginal_y = joint.sum(axis=0)
    mi_nats = float(np.sum(joint * np.log(joint / (0.5 * marginal_y))))
    critical = scipy.stats.chi2.isf(ALPHA, 3)
    size = next(n for n in range(10, 100_000, 5) if scipy.stats.ncx2.sf(critical, 3, 2 * n * mi_nats) >= 0.8)
    rng = np.random.default_rng(18)
    tables = rng.multinomial(size, joint.ravel(), size=600).reshape(-1, 2, 4)
    p_values = [iid_permutation_test(*_samples(t), n_permutations=199, seed=rng).p_value for t in tables]
    assert abs(rejection_rate(p_values) - 0.8) <= 0.06


def test_circular_shift_and_schedule_redraw_detect_a_self_feature():
    """A feature that moves for 5-15 frames after each command (plus 5 % jitter) is 'self'."""
    rng = np.random.default_rng(16)
    detected_shift, detected_redraw = 0, 0
    trials = 30
    for _ in range(trials):
        schedule = command_schedule(BURSTY_FRAMES, rng)
        delay = delay_bins(schedule, BURSTY_FRAMES)
        moved = (((delay >= 1) & (delay <= 2)) | (rng.random(BURSTY_FRAMES) < 0.05)).astype(int)
        detected_shift += circular_shift_test(moved, delay).p_value <= ALPHA
        result = schedule_redraw_test(
            lambda commands: mutual_information(moved, delay_bins(commands, BURSTY_FRAMES)),
            lambda generator: command_schedule(BURSTY_FRAMES, generator),
            n_redraws=39,
            seed=rng,
            observed=schedule,
        )
        detected_redraw += result.p_value <= ALPHA
        assert result.p_value == 1 / 40 or result.p_value > ALPHA
    assert detected_shift == trials and detected_redraw >= trials - 1


# --- Benjamini–Hochberg ---------------------------------------------------------------------


def test_benjamini_hochberg_hand_example():
    p = [0.01, 0.04, 0.03, 0.005, 0.5]
    reject, q = benjamini_hochberg(p, alpha=0.05)
    # sorted: 0.005, 0.01, 0.03, 0.04, 0.5 -> scaled 0.025, 0.025, 0.05, 0.05, 0.5
    np.testing.assert_allclose(q, [0.025, 0.05, 0.05, 0.025, 0.5])
    np.testing.assert_array_equal(reject, [True, True, True, True, False])
    reject, _ = benjamini_hochberg(p, alpha=0.04)
    np.testing.assert_array_equal(reject, [True, False, False, True, False])
    empty_reject, empty_q = benjamini_hochberg([])
    assert empty_reject.shape == (0,) and empty_q.shape == (0,)


def test_benjamini_hochberg_controls_the_false_discovery_rate():
    rng = np.random.default_rng(17)
    hypotheses, signals, sims = 40, 10, 2000
    false_fraction = []
    for _ in range(sims):
        p = np.concatenate([rng.beta(0.05, 1.0, signals), rng.random(hypotheses - signals)])
        reject, _ = benjamini_hochberg(p, alpha=ALPHA)
        false_fraction.append(reject[signals:].sum() / max(reject.sum(), 1))
    fdr = float(np.mean(false_fraction))
    expected = ALPHA * (hypotheses - signals) / hypotheses  # BH's exact FDR for independent nulls
    assert abs(fdr - expected) < 0.01, fdr


@pytest.mark.parametrize(
    ("p", "message"), [([0.1, 1.5], r"p_values\[1\] = 1.5"), ([np.nan], r"p_values\[0\]"), ([[0.1]], "1-D")]
)
def test_benjamini_hochberg_bad_input(p, message):
    with pytest.raises(ValueError, match=message):
        benjamini_hochberg(p)


def test_bad_arguments():
    x, y = np.arange(10) % 2, np.arange(10) % 3
    with pytest.raises(ValueError, match="leaves no shifts"):
        circular_shift_test(x, y, min_shift=6)
    with pytest.raises(ValueError, match="same length"):
        circular_shift_mi(x, y[:-1])
    with pytest.raises(ValueError, match="n_permutations: must be an integer >= 1, got 0"):
        iid_permutation_test(x, y, n_permutations=0)
    with pytest.raises(ValueError, match="re-drawn schedule 0"):
        schedule_redraw_test(lambda s: s, lambda rng: float("nan"), n_redraws=3, observed=1.0)
    with pytest.raises(TypeError):
        schedule_redraw_test(lambda s: s, lambda rng: 0.0, 3)  # observed= is required


def test_circular_shift_for_many_features_at_once():
    rng = np.random.default_rng(21)
    delay = rng.integers(0, 6, 300)
    features = np.stack([(delay == 2).astype(int), rng.integers(0, 2, 300), np.zeros(300, dtype=int)])
    many = circular_shift_mi(features, delay, n_x=2)
    assert many.shape == (3, 300)
    for row, feature in zip(many, features):
        np.testing.assert_allclose(row, circular_shift_mi(feature, delay, n_x=2), atol=1e-12)
    observed, p_values = circular_shift_p_values(many)
    for value, p, feature in zip(observed, p_values, features):
        single = circular_shift_test(feature, delay)
        assert value == pytest.approx(single.statistic) and p == pytest.approx(single.p_value)
    assert p_values[0] == 1 / (300 - 2 * 15 + 2) and p_values[2] == 1.0


def test_circular_shift_chunked_inverse_ffts(monkeypatch):
    import thomas.information.significance as significance

    rng = np.random.default_rng(22)
    x, y = rng.integers(0, 3, 200), rng.integers(0, 7, 200)
    whole = circular_shift_mi(x, y)
    monkeypatch.setattr(significance, "FFT_CHUNK_VALUES", 400)  # two columns per chunk
    np.testing.assert_allclose(circular_shift_mi(x, y), whole, atol=1e-12)


# --- masked circular shift: frames where either variable is undefined drop out ----------------


def explicit_masked_shift_mi_bits(x, x_mask, y, y_mask, shift: int) -> float:
    """Plain counting: pair x_t with y_{(t+shift) mod N}, keep the pairs with both defined."""
    size = len(y)
    partner = (np.arange(size) + shift) % size
    keep = x_mask & y_mask[partner]
    if not keep.any():
        return 0.0
    xs, ys = x[keep], y[partner][keep]
    total = keep.sum()
    mi = 0.0
    for i in np.unique(xs):
        for j in np.unique(ys):
            joint = np.sum((xs == i) & (ys == j))
            if joint:
                mi += joint / total * np.log2(joint * total / (np.sum(xs == i) * np.sum(ys == j)))
    return max(mi, 0.0)


@pytest.mark.parametrize(("k_x", "k_y", "seed"), [(2, 5, 0), (4, 3, 1), (1, 3, 2), (3, 3, 3)])
def test_masked_circular_shift_mi_equals_explicit_shifts(k_x, k_y, seed):
    rng = np.random.default_rng(seed)
    size = 83
    x = rng.integers(0, k_x, size)
    y = (x + rng.integers(0, 2, size)) % k_y
    x_mask = rng.random(size) > 0.3
    y_mask = rng.random(size) > 0.2
    y_mask[:10] = False  # e.g. no command yet
    x_coded = np.where(x_mask, x, -1)  # undefined entries may hold any value
    y_coded = np.where(y_mask, y, -1)
    expected = [explicit_masked_shift_mi_bits(x, x_mask, y, y_mask, shift) for shift in range(size)]
    got = circular_shift_mi(x_coded, y_coded, x_mask=x_mask, y_mask=y_mask)
    np.testing.assert_allclose(got, expected, atol=1e-12)


def test_masked_circular_shift_many_features_nats_and_all_defined():
    rng = np.random.default_rng(30)
    size = 120
    y = rng.integers(0, 6, size)
    features = np.stack([(y == 2).astype(int), rng.integers(0, 2, size), np.zeros(size, dtype=int)])
    masks = rng.random(features.shape) > 0.25
    masks[2] = False  # a feature never seen: MI 0 at every shift
    many = circular_shift_mi(features, y, x_mask=masks, y_mask=np.ones(size, dtype=bool), base=np.e)
    assert many.shape == (3, size)
    for row, feature, mask in zip(many, features, masks):
        expected = [explicit_masked_shift_mi_bits(feature, mask, y, np.ones(size, bool), s) for s in range(size)]
        np.testing.assert_allclose(row, np.array(expected) * np.log(2), atol=1e-12)
    np.testing.assert_array_equal(many[2], 0.0)
    everywhere = np.ones(size, dtype=bool)
    np.testing.assert_allclose(
        circular_shift_mi(features[0], y, x_mask=everywhere, y_mask=everywhere), circular_shift_mi(features[0], y), atol=1e-12
    )


def test_masked_circular_shift_test_uses_the_masked_null():
    rng = np.random.default_rng(31)
    size = 400
    y = rng.integers(0, 4, size)
    x = (y == 1).astype(int)
    x_mask = rng.random(size) > 0.5
    result = circular_shift_test(np.where(x_mask, x, -1), y, x_mask=x_mask)
    shifted = circular_shift_mi(np.where(x_mask, x, -1), y, x_mask=x_mask)
    assert result.statistic == pytest.approx(explicit_masked_shift_mi_bits(x, x_mask, y, np.ones(size, bool), 0), abs=1e-12)
    np.testing.assert_array_equal(result.null, shifted[20:381])
    assert result.p_value == 1 / 362  # a deterministic dependence beats every shift


def test_masked_circular_shift_bad_masks():
    x, y = np.arange(10) % 2, np.arange(10) % 3
    with pytest.raises(ValueError, match="x_mask must have shape"):
        circular_shift_mi(x, y, x_mask=np.ones(9, dtype=bool))
    with pytest.raises(ValueError, match="y_mask must be a boolean array"):
        circular_shift_mi(x, y, y_mask=np.ones(10))
    with pytest.raises(ValueError, match=r"x\[3\] = -1 is negative"):
        circular_shift_mi(np.where(np.arange(10) == 3, -1, x), y, y_mask=np.ones(10, dtype=bool))


def test_masked_circular_shift_stays_calibrated_on_bursty_data_with_dropouts():
    rng = np.random.default_rng(32)
    simulations = 300
    p_values = []
    for _ in range(simulations):
        moved = bursty_moved(BURSTY_FRAMES, rng)
        seen = bursty_moved(BURSTY_FRAMES, rng, stay=0.99).astype(bool) | (rng.random(BURSTY_FRAMES) < 0.5)
        schedule = command_schedule(BURSTY_FRAMES, rng)
        delay = delay_bins(schedule, BURSTY_FRAMES)
        commanded = np.arange(BURSTY_FRAMES) >= schedule[0]
        p_values.append(circular_shift_test(moved, delay, x_mask=seen, y_mask=commanded).p_value)
    rate = rejection_rate(p_values)
    # two-sided 99 % binomial interval around alpha for 300 draws
    low, high = scipy.stats.binom.interval(0.99, simulations, ALPHA)
    assert low / simulations <= rate <= high / simulations, rate


# --- resampling p-values for many statistics, schedule redraw for a stream ---------------------


def test_resampling_p_values_match_the_scalar_form_and_the_gamma_tail():
    rng = np.random.default_rng(40)
    null = rng.gamma(2.0, 0.5, size=(3, 50))
    observed = np.array([0.5, 2.0, 100.0])
    p = resampling_p_values(observed, null)
    assert p.tolist() == [resampling_p_value(o, n) for o, n in zip(observed, null)]
    tailed = resampling_p_values(observed, null, extrapolate_tail=True)
    mean, variance = null[2].mean(), null[2].var()
    expected = scipy.stats.gamma.sf(100.0, mean**2 / variance, scale=variance / mean)
    assert tailed[2] == pytest.approx(min(1 / 51, expected), rel=1e-12)
    assert tailed[:2].tolist() == p[:2].tolist()  # only beyond the largest null value
    with pytest.raises(ValueError, match="null must have shape"):
        resampling_p_values(observed, null[:2])


def test_schedule_redraw_null_many_features_equals_one_test_per_feature():
    rng = np.random.default_rng(41)
    moved = np.stack([bursty_moved(BURSTY_FRAMES, rng) for _ in range(3)])
    schedule = command_schedule(BURSTY_FRAMES, rng)
    moved[0] = delay_bins(schedule, BURSTY_FRAMES) == 1  # a self feature

    def many(commands):
        delay = delay_bins(commands, BURSTY_FRAMES)
        return [mutual_information(row, delay) for row in moved]

    def draw(generator):
        return command_schedule(BURSTY_FRAMES, generator)

    null = ScheduleRedrawNull(draw, n_redraws=19, seed=5)
    observed, p, values = null.p_values(many, observed=schedule)
    assert values.shape == (19, 3) and observed.shape == (3,)
    for k in range(3):
        single = schedule_redraw_test(lambda c, k=k: many(c)[k], draw, n_redraws=19, seed=5, observed=schedule)
        assert single.statistic == observed[k] and single.p_value == p[k]
    assert p[0] == 1 / 20
    # extend continues the same generator: 10 + 9 draws are the 19 draws
    grown = ScheduleRedrawNull(draw, n_redraws=10, seed=5).extend(9)
    assert grown.n_redraws == 19
    for a, b in zip(grown.schedules, null.schedules):
        np.testing.assert_array_equal(a, b)


def test_schedule_redraw_null_is_exact_at_every_look_of_a_stream():
    """The same draws, truncated at each look: P(p <= alpha) = alpha at every look (19 redraws)."""
    rng = np.random.default_rng(42)
    simulations, looks = 600, (300, 700, BURSTY_FRAMES)
    rejections = np.zeros(len(looks))
    for _ in range(simulations):
        moved = bursty_moved(BURSTY_FRAMES, rng)
        schedule = command_schedule(BURSTY_FRAMES, rng)
        null = ScheduleRedrawNull(lambda g: command_schedule(BURSTY_FRAMES, g), n_redraws=19, seed=rng)
        for index, n in enumerate(looks):

            def prefix_statistic(commands, n=n):
                return mutual_information(moved[:n], delay_bins(commands[commands < n], n))

            rejections[index] += null.p_values(prefix_statistic, observed=schedule)[1] <= ALPHA
    low, high = scipy.stats.binom.interval(0.99, simulations, ALPHA)
    assert np.all((rejections >= low) & (rejections <= high)), rejections


def test_schedule_redraw_null_bad_input():
    with pytest.raises(ValueError, match="n_redraws: must be an integer >= 1, got 0"):
        ScheduleRedrawNull(lambda g: 0.0, n_redraws=0)
    with pytest.raises(ValueError, match="redraw must be a callable"):
        ScheduleRedrawNull(3)
    null = ScheduleRedrawNull(lambda g: g.random(), n_redraws=3, seed=0)
    with pytest.raises(ValueError, match=r"returned nan\[1\] for re-drawn schedule 0"):
        null.p_values(lambda s: [s, float("nan")] if s < 1 else [s, s], observed=2.0)
    with pytest.raises(ValueError, match="shape"):
        null.p_values(lambda s: [s] if s < 1 else [s, s], observed=2.0)


# ---------------------------------------------------------------- declustered circular shift


def _blocked_null(n_blocks: int, width: int) -> np.ndarray:
    """Null profile of ``n_blocks`` runs of ``width`` equal shifts, the top tenth never adjacent."""
    top = n_blocks // 10
    low = list(range(n_blocks - top))
    order = []
    for i, high in enumerate(range(n_blocks - top, n_blocks)):
        order += [low[i], high]
    order += low[top:]
    return np.repeat(np.array(order, dtype=np.float64), width)


@pytest.mark.parametrize("observed", [-1.0, 10.5, 44.5, 47.0, 49.5, 100.0])
def test_declustered_p_value_is_the_rank_among_clusters(observed):
    from thomas.information.significance import declustered_p_values, exceedance_cluster_size

    n_blocks, width = 50, 4
    null = _blocked_null(n_blocks, width)[None, :]
    assert exceedance_cluster_size(null)[0] == width
    # oracle: rank of the observed value among the 50 distinct block values
    blocks_at_or_above = sum(v >= observed for v in range(n_blocks))
    expected = (1 + blocks_at_or_above) / (1 + n_blocks)
    assert declustered_p_values(np.array([observed]), null)[0] == pytest.approx(expected, rel=1e-12)


def test_declustered_p_value_never_below_the_plain_one_and_equal_without_clusters():
    from thomas.information.significance import declustered_p_values, resampling_p_values

    rng = np.random.default_rng(3)
    null = np.cumsum(rng.normal(size=(20, 500)), axis=1)  # smooth profiles: long clusters
    observed = rng.normal(0, 20, size=20)
    plain = resampling_p_values(observed, null)
    assert np.all(declustered_p_values(observed, null) >= plain - 1e-15)
    assert np.mean(declustered_p_values(observed, null) > plain) > 0.5
    isolated = _blocked_null(50, 1)[None, :]  # every value above the 0.9 quantile stands alone
    for value in (-1.0, 30.5, 48.5, 60.0):
        assert declustered_p_values(np.array([value]), isolated)[0] == resampling_p_values(
            np.array([value]), isolated
        )[0]


def test_declustered_quantile_outside_the_unit_interval_is_refused():
    from thomas.information.significance import declustered_p_values

    with pytest.raises(InputError, match="quantile must be in"):
        declustered_p_values(np.array([1.0]), np.zeros((1, 5)), quantile=0.0)


def test_the_null_window_is_the_shifts_min_shift_to_n_minus_min_shift():
    from thomas.information.significance import min_shift_for, shift_null

    shifts = np.arange(20.0)[None, :] + np.array([[0.0], [100.0]])  # value = shift (+ 100 per row)
    np.testing.assert_array_equal(shift_null(shifts, 3)[0], [s for s in range(20) if 3 <= s <= 17])
    np.testing.assert_array_equal(shift_null(shifts, 3)[1], [100.0 + s for s in range(3, 18)])
    assert min_shift_for(20) == 1 and min_shift_for(200) == 10 and min_shift_for(20, 10) == 10
    with pytest.raises(InputError, match="leaves no shifts"):
        min_shift_for(20, 11)
    with pytest.raises(InputError, match="min_shift: must be an integer >= 1, got 0"):
        min_shift_for(20, 0)


def test_seconds_become_frames_by_one_rule():
    from thomas.information.significance import min_shift_from_seconds

    times = np.arange(301) / 30.0  # 301 frames at 30 Hz: 10 s
    assert min_shift_from_seconds(times, 4.0) == 120  # ceil(4 s x 30 Hz)
    assert min_shift_from_seconds(times, 0.01) == 1  # ceil(0.3)
    assert min_shift_from_seconds(times, 0.1, fraction=0.05) == 15  # floor(0.05 x 301) beats ceil(3)
    assert min_shift_from_seconds(np.zeros(5), 4.0) == 1  # no time elapsed: no rate
    assert min_shift_from_seconds(np.array([0.0]), 4.0) == 1
