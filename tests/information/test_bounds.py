"""The proposal's Appendix: each result checked exactly (enumeration) or by simulation with fixed seeds."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import scipy.stats

from thomas.information.bounds import (
    chi_square_divergence,
    concentration_tail,
    entropy_difference_bound,
    expected_chi_square,
    mi_bias_bound,
    mi_difference_bound,
    miller_madow_asymptotic_bias,
    miller_madow_bias_bound,
    min_certifiable_mi,
    mle_bias_bound,
    n_for_p_star,
    p_star,
    plugin_error_decomposition,
)
from thomas.information.entropy import entropy
from thomas.information.mutual_information import mutual_information, mutual_information_table

DISTRIBUTIONS = [
    np.full(4, 0.25),
    np.array([0.7, 0.2, 0.05, 0.05]),
    np.array([0.5, 0.3, 0.2]),
    np.array([0.97, 0.01, 0.01, 0.01]),
]


def all_count_vectors(n: int, m: int) -> np.ndarray:
    """Every vector of m non-negative integers summing to n; shape (C(n+m-1, m-1), m)."""
    bars = np.array(list(itertools.combinations(range(n + m - 1), m - 1)))
    edges = np.hstack([np.full((len(bars), 1), -1), bars, np.full((len(bars), 1), n + m - 1)])
    return np.diff(edges, axis=1) - 1


def exact_expectation(values_of_counts, n: int, p: np.ndarray) -> float:
    counts = all_count_vectors(n, p.size)
    weights = scipy.stats.multinomial.pmf(counts, n, p)
    assert weights.sum() == pytest.approx(1.0, abs=1e-10)
    return float(np.sum(weights * values_of_counts(counts)))


def true_entropy(p: np.ndarray, base: float = 2.0) -> float:
    return float(scipy.stats.entropy(p, base=base))


def test_enumeration_helper():
    counts = all_count_vectors(4, 3)
    assert len(counts) == math.comb(6, 2) and np.all(counts.sum(axis=1) == 4) and len(np.unique(counts, axis=0)) == 15


# --- Prop. 2 and Property 1 -------------------------------------------------------------------


@pytest.mark.parametrize("p", DISTRIBUTIONS)
def test_prop2_plugin_error_is_linear_term_minus_kl(p):
    rng = np.random.default_rng(0)
    n = 25
    counts = rng.multinomial(n, p, size=3000)
    linear, remainder = plugin_error_decomposition(counts, p)
    error = entropy(counts) - true_entropy(p)
    np.testing.assert_allclose(linear + remainder, error, atol=1e-12)
    kl = scipy.stats.entropy(counts / n, np.broadcast_to(p, counts.shape), base=2, axis=1)
    np.testing.assert_allclose(remainder, -kl, atol=1e-12)
    assert abs(linear.mean()) < 4 * linear.std() / math.sqrt(linear.size) + 1e-12  # zero mean
    # and exactly: E[linear] = 0
    assert exact_expectation(lambda c: plugin_error_decomposition(c, p)[0], 6, p) == pytest.approx(0, abs=1e-12)


@pytest.mark.parametrize("p", DISTRIBUTIONS)
@pytest.mark.parametrize("n", [3, 10, 40])
def test_property1_expected_chi_square(p, n):
    m = int(np.count_nonzero(p))
    exact = exact_expectation(lambda c: chi_square_divergence(c, p), n, p)
    assert exact == pytest.approx(expected_chi_square(n, m), rel=1e-9)
    draws = chi_square_divergence(np.random.default_rng(n).multinomial(n, p, size=20_000), p)
    assert abs(draws.mean() - (m - 1) / n) < 4 * draws.std() / math.sqrt(draws.size)


# --- Props. 3 and 4: bias bounds --------------------------------------------------------------


@pytest.mark.parametrize("p", DISTRIBUTIONS)
@pytest.mark.parametrize("n", [1, 3, 10, 30])
def test_prop3_mle_bias_bound_holds_exactly(p, n):
    bias = exact_expectation(lambda c: entropy(c), n, p) - true_entropy(p)
    lower, upper = mle_bias_bound(n, p.size)
    assert upper == 0.0
    assert lower - 1e-12 <= bias <= upper + 1e-12
    lower_nats, _ = mle_bias_bound(n, p.size, base=np.e)
    assert lower_nats == pytest.approx(lower * math.log(2))


def test_prop3_lower_bound_is_not_vacuous():
    """For a uniform p, the bound's leading term (m-1)/N matches the true bias up to a factor 2."""
    p, n = np.full(4, 0.25), 40
    bias = exact_expectation(lambda c: entropy(c, base=np.e), n, p) - math.log(4)
    lower, _ = mle_bias_bound(n, 4, base=np.e)
    assert lower < bias < lower / 2.2


@pytest.mark.parametrize("p", DISTRIBUTIONS)
@pytest.mark.parametrize("n", [2, 5, 20, 60])
def test_prop4_miller_madow_bias_bounds_hold_exactly(p, n):
    bias = exact_expectation(lambda c: entropy(c, "miller_madow"), n, p) - true_entropy(p)
    free_lower, free_upper = miller_madow_bias_bound(n, p.size)
    lower, upper = miller_madow_bias_bound(n, p.size, p=p)
    assert free_lower - 1e-12 <= lower - 1e-12 <= bias <= upper + 1e-12 <= free_upper + 2e-12


def test_prop4_miller_madow_asymptotic_bias():
    p, n = np.array([0.5, 0.3, 0.2]), 150
    bias = exact_expectation(lambda c: entropy(c, "miller_madow", base=np.e), n, p) - true_entropy(p, np.e)
    plugin_bias = exact_expectation(lambda c: entropy(c, base=np.e), n, p) - true_entropy(p, np.e)
    predicted = miller_madow_asymptotic_bias(p, n, base=np.e)
    assert bias == pytest.approx(predicted, rel=0.2)
    assert abs(bias) < abs(plugin_bias) / 20  # O(1/N²) instead of O(1/N)


def test_mi_bias_bound_holds_exactly_for_independent_and_dependent_pairs():
    for joint in (np.outer([0.3, 0.7], [0.2, 0.5, 0.3]), np.array([[0.4, 0.05, 0.05], [0.05, 0.05, 0.4]])):
        n = 12
        truth = float(mutual_information_table(joint * 1e6))  # exact proportions
        expected = exact_expectation(lambda c: mutual_information_table(c.reshape(-1, 2, 3)), n, joint.ravel())
        lower, upper = mi_bias_bound(n, 2, 3)
        assert lower <= expected - truth <= upper


# --- bounded differences and Prop. 6 -----------------------------------------------------------


def _all_single_changes(x: np.ndarray, y: np.ndarray, k_x: int, k_y: int):
    for t in range(x.size):
        for a in range(k_x):
            for b in range(k_y):
                if (a, b) != (x[t], y[t]):
                    x2, y2 = x.copy(), y.copy()
                    x2[t], y2[t] = a, b
                    yield x2, y2


def test_entropy_and_mi_bounded_differences_by_brute_force():
    rng = np.random.default_rng(3)
    n = 12
    worst_entropy, worst_mi = 0.0, 0.0
    datasets = [rng.integers(0, 3, (2, n)) for _ in range(40)]
    # near the worst case for MI: n_a. = N/2, n_.b = N/2 + 1, n_ab = 1; moving that sample to a
    # new cell (2, 2) changes Î by 1.6 c_N at N = 12 (-> 2 c_N as N grows)
    half = n // 2
    datasets.append(np.array([[0] * half + [1] * half, [0] + [1] * (half - 1) + [0] * half]))
    datasets.append(np.zeros((2, n), dtype=int))  # all in one cell: the entropy's worst case
    for x, y in datasets:
        h, mi = entropy(np.bincount(x, minlength=3)), mutual_information(x, y)
        for x2, y2 in _all_single_changes(x, y, 3, 3):
            worst_entropy = max(worst_entropy, abs(entropy(np.bincount(x2, minlength=3)) - h))
            worst_mi = max(worst_mi, abs(mutual_information(x2, y2) - mi))
    c = entropy_difference_bound(n)
    assert worst_entropy == pytest.approx(c, rel=1e-12)  # attained
    assert worst_mi <= mi_difference_bound(n) + 1e-12
    assert worst_mi > 1.6 * c  # so the constant for MI really must exceed c_N


def test_entropy_difference_constant_versus_the_seed_form():
    for n in (3, 10, 100, 10**4, 10**8):
        c = entropy_difference_bound(n, base=np.e)
        assert math.log(n) / n < c < (math.log(n) + 1) / n
        assert c <= 2 * math.log(n) / n
    assert entropy_difference_bound(1) == 0.0


@pytest.mark.parametrize("statistic", ["entropy", "mutual_information"])
def test_prop6_concentration_tail_bounds_simulated_deviations(statistic):
    rng = np.random.default_rng(4)
    n = 200
    joint = np.array([[0.3, 0.1, 0.1], [0.1, 0.1, 0.3]])
    tables = rng.multinomial(n, joint.ravel(), size=20_000)
    if statistic == "entropy":
        values = entropy(tables)
    else:
        values = mutual_information_table(tables.reshape(-1, 2, 3))
    deviation = np.abs(values - values.mean())
    for epsilon in np.linspace(0.0, 0.5, 11):
        assert np.mean(deviation >= epsilon) <= concentration_tail(n, epsilon, statistic=statistic)
    one_sided = concentration_tail(n, 1.5, statistic=statistic, two_sided=False)
    assert 0 < one_sided == pytest.approx(concentration_tail(n, 1.5, statistic=statistic) / 2)
    assert concentration_tail(n, 0.3, base=np.e) == pytest.approx(concentration_tail(n, 0.3 / math.log(2)))


def test_concentration_tail_bad_arguments():
    with pytest.raises(ValueError, match="unknown statistic"):
        concentration_tail(10, 0.1, statistic="variance")
    with pytest.raises(ValueError, match="epsilon"):
        concentration_tail(10, -0.1)
    with pytest.raises(ValueError, match="n: must be an integer >= 1"):
        concentration_tail(0, 0.1)


# --- Prop. 7: p* and its inverses -------------------------------------------------------------


def test_p_star_is_monotone():
    a = np.linspace(0.0, 1.0, 201)
    values = p_star(10_000, a)
    assert np.all(np.diff(values) <= 0) and values[0] == 1.0 and values[-1] < 1e-6
    sizes = np.unique(np.geomspace(3, 10**7, 200).astype(int))
    over_n = np.array([p_star(int(n), 0.05) for n in sizes])
    assert np.all(np.diff(over_n) <= 1e-15)


@pytest.mark.parametrize(("a", "alpha", "n_y"), [(0.05, 0.05, 2), (0.2, 0.01, 8), (0.5, 0.05, 4)])
def test_inverses_are_consistent(a, alpha, n_y):
    n = n_for_p_star(a, alpha, n_y=n_y)
    assert p_star(n, a, n_y=n_y) < alpha <= p_star(n - 1, a, n_y=n_y)
    threshold = min_certifiable_mi(n, alpha, n_y=n_y)
    assert threshold <= a < min_certifiable_mi(n - 1, alpha, n_y=n_y)
    assert p_star(n, threshold, n_y=n_y) == pytest.approx(alpha, rel=1e-9)
    assert p_star(n, threshold * (1 + 1e-9), n_y=n_y) < alpha
    # units: the same question asked in nats gives the same n
    assert n_for_p_star(a * math.log(2), alpha, n_y=n_y, base=np.e) == n


def test_inverses_are_monotone():
    sizes = [n_for_p_star(a, 0.05) for a in (0.02, 0.05, 0.1, 0.3)]
    assert sizes == sorted(sizes, reverse=True)
    assert n_for_p_star(0.1, 0.001) > n_for_p_star(0.1, 0.05)
    thresholds = [min_certifiable_mi(n, 0.05) for n in (10**3, 10**4, 10**5, 10**6)]
    assert thresholds == sorted(thresholds, reverse=True)


def test_p_star_is_conservative_on_simulated_independent_data():
    rng = np.random.default_rng(5)
    for n, k_y in ((50, 2), (400, 4), (2000, 8)):
        joint = np.outer([0.5, 0.5], np.full(k_y, 1 / k_y))
        values = mutual_information_table(rng.multinomial(n, joint.ravel(), size=20_000).reshape(-1, 2, k_y))
        for a in np.quantile(values, [0.5, 0.9, 0.99, 0.999]):
            assert np.mean(values >= a) <= p_star(n, a, n_x=2, n_y=k_y)


def test_p_star_detects_a_dependent_pair_at_the_predicted_sample_size():
    """A self-like pair with I = 0.25 bits: at n_for_p_star(0.8 I) the observed MI is certified
    (p* < alpha) in >= 95 % of simulated datasets; at a tenth of that n almost never."""
    joint = np.array([[0.4, 0.1], [0.1, 0.4]]) * np.array([[1.0, 1.0], [1.0, 1.0]])
    truth = float(mutual_information_table(joint * 1e6))
    n = n_for_p_star(0.8 * truth, 0.05)
    rng = np.random.default_rng(6)
    for size, low, high in ((n, 0.95, 1.0), (n // 10, 0.0, 0.05)):
        observed = mutual_information_table(rng.multinomial(size, joint.ravel(), size=2000).reshape(-1, 2, 2))
        certified = np.mean(p_star(size, observed) < 0.05)
        assert low <= certified <= high, (size, certified)


def test_bound_arguments_are_checked():
    with pytest.raises(ValueError, match="a: must be a finite number > 0, got 0.0"):
        n_for_p_star(0.0, 0.05)
    with pytest.raises(ValueError, match="alpha"):
        min_certifiable_mi(100, 1.5)
    with pytest.raises(ValueError, match="n_y: must be an integer >= 1"):
        p_star(100, 0.1, n_y=0)
    with pytest.raises(ValueError, match="probability vector"):
        miller_madow_bias_bound(10, 2, p=[0.5, 0.6])


def test_mi_bias_bound_values_are_the_closed_form():
    # Prop. 3 on H(X), H(Y), H(X,Y): -ln(1+2/100) - ln(1+3/100) <= bias <= ln(1 + 11/100), in bits
    lower, upper = mi_bias_bound(100, 3, 4)
    assert upper == pytest.approx(math.log(1.11) / math.log(2), rel=1e-14)
    assert lower == pytest.approx(-(math.log(1.02) + math.log(1.03)) / math.log(2), rel=1e-14)
    assert mi_bias_bound(100, 3, 4, base=np.e)[1] == pytest.approx(math.log(1.11), rel=1e-14)


def test_miller_madow_asymptotic_bias_ignores_zero_probability_bins():
    # (1 - sum 1/p_i)/(12 N^2) - sum (1 - p_i)^N / (2N) over the p_i > 0, by hand in nats
    n = 50
    by_hand = (1 - (2 + 1 / 0.3 + 5)) / (12 * n**2) - (0.5**n + 0.7**n + 0.8**n) / (2 * n)
    assert miller_madow_asymptotic_bias([0.5, 0.3, 0.2], n, base=np.e) == pytest.approx(by_hand, rel=1e-12)
    assert miller_madow_asymptotic_bias([0.5, 0.0, 0.3, 0.2, 0.0], n, base=np.e) == pytest.approx(by_hand, rel=1e-12)
