"""Conditional MI and transfer entropy: plain plug-in formulas, the shifted null, calibration."""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest
import scipy.stats

from thomas.errors import InputError
from thomas.information import entropy
from thomas.information.conditional import (
    conditional_mutual_information,
    conditional_mutual_information_table,
    transfer_entropy,
    transfer_entropy_test,
)
from thomas.information.significance import benjamini_hochberg, holm

ALPHA = 0.05


def plain_cmi_bits(x, y, z) -> float:
    """I(X;Y|Z) = sum p(x,y,z) log2 [p(z) p(x,y,z) / (p(x,z) p(y,z))], by counting tuples."""
    triples = list(zip(x, y, z))
    n = len(triples)
    xyz = Counter(triples)
    xz = Counter((a, c) for a, _, c in triples)
    yz = Counter((b, c) for _, b, c in triples)
    zs = Counter(c for _, _, c in triples)
    return sum(
        count / n * math.log2(zs[c] * count / (xz[(a, c)] * yz[(b, c)])) for (a, b, c), count in xyz.items()
    )


def plain_te_bits(source, target, k, l, delay, source_mask=None, target_mask=None) -> float:
    """T = I(target_t ; (source_{t-delay-l+1}..source_{t-delay}) | (target_{t-k}..target_{t-1}))."""
    n = len(target)
    source_mask = np.ones(n, bool) if source_mask is None else source_mask
    target_mask = np.ones(n, bool) if target_mask is None else target_mask
    xs, ys, zs = [], [], []
    for t in range(max(k, delay + l - 1), n):
        target_indices = [t - i for i in range(0, k + 1)]
        source_indices = [t - delay - j for j in range(l)]
        if all(target_mask[i] for i in target_indices) and all(source_mask[i] for i in source_indices):
            xs.append(int(target[t]))
            ys.append(tuple(int(source[i]) for i in source_indices))
            zs.append(tuple(int(target[t - i]) for i in range(1, k + 1)))
    return max(plain_cmi_bits(xs, ys, zs), 0.0)


def bursty(size: int, rng: np.random.Generator, stay: float = 0.97) -> np.ndarray:
    """Symmetric two-state Markov chain in its stationary law (mean burst ~ 1/(1-stay) frames)."""
    flips = rng.random(size) > stay
    flips[0] = rng.random() < 0.5
    return (np.cumsum(flips) % 2).astype(np.int64)


def command_frames(size: int, rng: np.random.Generator, gaps=(15, 45)) -> np.ndarray:
    """1 in frames where the robot issued a command (renewal, gaps uniform on ``gaps``)."""
    low, high = gaps
    times = rng.integers(0, high) + np.concatenate([[0], np.cumsum(rng.integers(low, high + 1, size // low + 2))])
    out = np.zeros(size, dtype=np.int64)
    out[times[times < size]] = 1
    return out


# --- agreement with the plain formulas --------------------------------------------------------


@pytest.mark.parametrize("seed", range(4))
def test_cmi_equals_the_plain_formula(seed):
    rng = np.random.default_rng(seed)
    n = 500
    z = rng.integers(0, 3, (n, 2))
    x = (z[:, 0] + rng.integers(0, 2, n)) % 3
    y = (x * (rng.random(n) < 0.6) + z[:, 1]) % 4
    expected = plain_cmi_bits(x.tolist(), y.tolist(), [tuple(row) for row in z])
    assert conditional_mutual_information(x, y, z) == pytest.approx(expected, abs=1e-12)
    assert conditional_mutual_information(x, y, z, base=np.e) == pytest.approx(expected * math.log(2), abs=1e-12)
    single = plain_cmi_bits(x.tolist(), y.tolist(), z[:, 0].tolist())
    assert conditional_mutual_information(x, y, z[:, 0]) == pytest.approx(single, abs=1e-12)


def test_cmi_analytic_values_and_estimators():
    x = np.array([0, 0, 1, 1] * 50)
    z = np.array([0, 1, 0, 1] * 50)
    assert conditional_mutual_information(x, x ^ z, z) == pytest.approx(1.0, abs=1e-12)  # XOR
    assert conditional_mutual_information(x, z, x) == 0.0  # Z is X: nothing left
    rng = np.random.default_rng(9)
    x, y, z = rng.integers(0, 2, 300), rng.integers(0, 3, 300), rng.integers(0, 2, 300)
    table = np.zeros((2, 2, 3), dtype=int)
    np.add.at(table, (z, x, y), 1)
    for name in ("miller_madow", "grassberger", "nsb"):
        expected = (
            entropy(table.sum(axis=2).ravel(), name)
            + entropy(table.sum(axis=1).ravel(), name)
            - entropy(table.ravel(), name)
            - entropy(table.sum(axis=(1, 2)), name)
        )
        assert conditional_mutual_information_table(table, estimator=name) == pytest.approx(expected, abs=1e-12)
    stack = np.stack([table, table[:, ::-1], table + 1])
    np.testing.assert_allclose(
        conditional_mutual_information_table(stack),
        [conditional_mutual_information_table(t) for t in stack],
        atol=1e-15,
    )


@pytest.mark.parametrize(("k", "l", "delay"), [(1, 1, 1), (2, 1, 1), (1, 2, 3), (0, 1, 2), (3, 2, 0)])
def test_transfer_entropy_equals_the_plain_formula(k, l, delay):
    rng = np.random.default_rng(k * 100 + l * 10 + delay)
    n = 400
    source = rng.integers(0, 3, n)
    target = np.roll(source, delay + 1) % 2 ^ (rng.random(n) < 0.2)
    expected = plain_te_bits(source, target, k, l, delay)
    assert transfer_entropy(source, target, k, l, delay) == pytest.approx(expected, abs=1e-12)


def test_transfer_entropy_stacks_and_masks():
    rng = np.random.default_rng(3)
    n = 300
    sources = rng.integers(0, 2, (2, n))
    targets = np.stack([np.roll(sources[0], 2), rng.integers(0, 3, n), np.roll(sources[1], 1)])
    source_mask = rng.random((2, n)) > 0.1
    target_mask = rng.random((3, n)) > 0.2
    pairs = transfer_entropy(sources, targets, 1, 2, 1, source_mask=source_mask, target_mask=target_mask)
    assert pairs.shape == (2, 3)
    for s in range(2):
        for f in range(3):
            expected = plain_te_bits(sources[s], targets[f], 1, 2, 1, source_mask[s], target_mask[f])
            assert pairs[s, f] == pytest.approx(expected, abs=1e-12)
    assert transfer_entropy(sources[0], targets).shape == (3,)
    assert transfer_entropy(sources, targets[0]).shape == (2,)


def test_circular_shift_null_equals_explicitly_shifted_sources():
    rng = np.random.default_rng(4)
    n, k, l, delay = 160, 1, 2, 1
    source = rng.integers(0, 2, n)
    target = np.roll(source, 2) ^ (rng.random(n) < 0.3)
    result = transfer_entropy_test(source, target, k, l, delay, min_shift=8)
    start = max(k, delay + l - 1)
    times = np.arange(start, n)
    size = times.size
    history = [tuple(int(source[t - delay - j]) for j in range(l)) for t in times]
    next_value = [int(target[t]) for t in times]
    past = [tuple(int(target[t - i]) for i in range(1, k + 1)) for t in times]
    explicit = []
    for shift in range(8, size - 8 + 1):
        rolled = [history[(i + shift) % size] for i in range(size)]
        explicit.append(max(plain_cmi_bits(next_value, rolled, past), 0.0))
    observed = plain_cmi_bits(next_value, history, past)
    assert result.statistic == pytest.approx(observed, abs=1e-12)
    exceed = sum(value >= observed - 1e-12 for value in explicit)
    plain = transfer_entropy_test(source, target, k, l, delay, min_shift=8, cluster_quantile=None)
    assert plain.p_value == pytest.approx((exceed + 1) / (len(explicit) + 1), abs=1e-15)
    # declustered (default): clusters = runs of consecutive null shifts above the null's 0.9 quantile
    level = np.quantile(explicit, 0.9)
    above = [value > level for value in explicit]
    runs = sum(1 for i, flag in enumerate(above) if flag and (i == 0 or not above[i - 1]))
    cluster = max(1.0, sum(above) / max(runs, 1))
    assert cluster > 1.0  # neighbouring shifts of an autocorrelated source give near-copies
    assert result.p_value == pytest.approx((exceed + cluster) / (len(explicit) + cluster), abs=1e-12)
    assert result.p_value >= plain.p_value
    assert result.n_null == len(explicit)


# --- significance -------------------------------------------------------------------------------


def test_a_driven_target_is_found_and_bh_runs_across_pairs():
    rng = np.random.default_rng(5)
    n = 2000
    commands = np.stack([command_frames(n, rng) for _ in range(2)])
    driven = np.convolve(commands[0], np.ones(6, dtype=int))[:n].clip(0, 1)  # moves 6 frames per command
    driven = np.roll(driven, 3)  # 3 frames after the command
    targets = np.stack([driven, bursty(n, rng), bursty(n, rng)])
    result = transfer_entropy_test(commands, targets, k=1, l=4, delay=1)
    assert result.p_value.shape == (2, 3)
    assert result.reject.tolist() == [[True, False, False], [False, False, False]]
    reject, adjusted = benjamini_hochberg(result.p_value.ravel(), 0.05)
    np.testing.assert_array_equal(result.adjusted.ravel(), adjusted)
    strict = transfer_entropy_test(commands, targets, k=1, l=4, delay=1, correction="holm")
    np.testing.assert_array_equal(strict.adjusted.ravel(), holm(result.p_value.ravel())[1])


def te_null_rejection_rates(simulations: int, seed: int, n: int = 1500, redraws: int = 19):
    """Rejection rates at ALPHA of both TE tests on bursty, independent source and target."""
    rng = np.random.default_rng(seed)
    shift, redraw = [], []
    for _ in range(simulations):
        target = bursty(n, rng)
        source = command_frames(n, rng)
        shift.append(transfer_entropy_test(source, target, k=1, l=3, delay=1).p_value)
        redraw.append(
            transfer_entropy_test(
                source, target, k=1, l=3, delay=1, test="schedule-redraw",
                redraw=lambda generator: command_frames(n, generator), n_redraws=redraws, seed=rng,
            ).p_value
        )
    return np.mean(np.array(shift) <= ALPHA), np.mean(np.array(redraw) <= ALPHA)


def test_te_tests_hold_alpha_on_bursty_independent_data():
    simulations = 200
    shift_rate, redraw_rate = te_null_rejection_rates(simulations, seed=6)
    low, high = scipy.stats.binom.interval(0.99, simulations, ALPHA)
    assert low / simulations <= shift_rate <= high / simulations, shift_rate
    assert low / simulations <= redraw_rate <= high / simulations, redraw_rate


@pytest.mark.slow
def test_te_tests_hold_alpha_within_two_percent_on_bursty_independent_data():
    shift_rate, redraw_rate = te_null_rejection_rates(2000, seed=7)
    assert abs(shift_rate - ALPHA) <= 0.02, shift_rate
    assert abs(redraw_rate - ALPHA) <= 0.02, redraw_rate


def test_bad_input():
    x = np.arange(20) % 2
    with pytest.raises(InputError, match="same length"):
        conditional_mutual_information(x, x[:-1], x)
    with pytest.raises(InputError, match="z must have the length"):
        conditional_mutual_information(x, x, x[:-1])
    with pytest.raises(InputError, match=r"x\[1\] = -1 is negative"):
        conditional_mutual_information(np.where(x == 1, -1, 0), x, x)
    with pytest.raises(InputError, match="k must be an integer >= 0"):
        transfer_entropy(x, x, k=-1)
    with pytest.raises(InputError, match="l must be an integer >= 1"):
        transfer_entropy(x, x, l=0)
    with pytest.raises(InputError, match="need at least 2"):
        transfer_entropy(x[:3], x[:3], k=2)
    with pytest.raises(InputError, match="same length"):
        transfer_entropy(x, x[:-1])
    with pytest.raises(InputError, match="unknown transfer-entropy test 'shuffle'; valid: circular-shift, schedule-redraw"):
        transfer_entropy_test(x, x, test="shuffle")
    with pytest.raises(InputError, match="needs redraw="):
        transfer_entropy_test(x, x, test="schedule-redraw")
    with pytest.raises(InputError, match="unknown correction 'fdr'"):
        transfer_entropy_test(x, x, correction="fdr")
    with pytest.raises(InputError, match=r"cluster_quantile must be in \(0, 1\) or None, got 1.5"):
        transfer_entropy_test(x, x, cluster_quantile=1.5)
    with pytest.raises(InputError, match="target_mask must have the shape"):
        transfer_entropy(x, x, target_mask=np.ones(5, dtype=bool))


def test_empty_samples_are_refused_as_empty():
    with pytest.raises(ValueError, match="is empty: mutual information needs at least one sample"):
        conditional_mutual_information([], [], [])
