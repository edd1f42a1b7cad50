"""Entropy estimators: closed forms, agreement with scipy, bias on undersampled data, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.stats
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy import integrate
from scipy.special import digamma, gammaln, polygamma

from thomas.information.entropy import ESTIMATORS, EntropyEstimator, entropy, get_estimator

EULER_GAMMA = float(np.euler_gamma)
LN2 = math.log(2.0)

count_vectors = arrays(
    np.int64,
    st.integers(min_value=1, max_value=12),
    elements=st.integers(min_value=0, max_value=40),
).filter(lambda c: c.sum() > 0)


def test_registry_has_every_estimator():
    assert set(ESTIMATORS) == {
        "plugin", "miller_madow", "jackknife", "chao_shen", "grassberger", "nsb",
        "grassberger_1988", "james_stein", "zhang", "bonachela", "chao_wang_jost", "dirichlet", "coverage",
    }
    assert all(isinstance(e, EntropyEstimator) and e.name == name for name, e in ESTIMATORS.items())


def test_unknown_estimator_lists_the_valid_names():
    with pytest.raises(ValueError, match="unknown entropy estimator 'mle'.*chao_shen.*nsb.*plugin"):
        entropy([1, 2], estimator="mle")


@settings(max_examples=200, deadline=None)
@given(count_vectors)
def test_plugin_equals_scipy(counts):
    assert entropy(counts) == pytest.approx(scipy.stats.entropy(counts, base=2), abs=1e-12)
    assert entropy(counts, base=np.e) == pytest.approx(scipy.stats.entropy(counts), abs=1e-12)


@settings(max_examples=60, deadline=None)
@given(count_vectors, st.randoms(use_true_random=False))
def test_every_estimator_is_nonnegative_and_invariant_under_relabelling(counts, random):
    order = list(range(counts.size))
    random.shuffle(order)
    for name in ESTIMATORS:
        value = entropy(counts, name)
        assert value >= 0.0 and math.isfinite(value), name
        assert entropy(counts[order], name) == pytest.approx(value, rel=1e-9, abs=1e-12), name


def test_rows_are_estimated_independently_and_match_one_at_a_time():
    rng = np.random.default_rng(3)
    counts = rng.poisson(2.0, size=(7, 9))
    counts[:, 0] += 1  # every row has an observation
    for name in ESTIMATORS:
        together = entropy(counts, name)
        assert together.shape == (7,)
        alone = np.array([entropy(row, name) for row in counts])
        np.testing.assert_allclose(together, alone, rtol=1e-12, atol=1e-12, err_msg=name)


def test_closed_forms_uniform_and_miller_madow():
    assert entropy([5, 5, 5, 5]) == pytest.approx(2.0, abs=1e-15)
    assert entropy([5, 5, 5, 5], base=np.e) == pytest.approx(math.log(4), abs=1e-15)
    assert entropy([5, 5, 5, 5], "miller_madow") == pytest.approx(2.0 + 3 / 40 / LN2, abs=1e-14)
    # Empty bins do not count towards m̂.
    assert entropy([5, 0, 5, 0], "miller_madow", base=np.e) == pytest.approx(math.log(2) + 1 / 20, abs=1e-14)


def test_jackknife_equals_explicit_leave_one_out():
    rng = np.random.default_rng(0)
    for _ in range(20):
        counts = rng.integers(0, 6, size=rng.integers(2, 8))
        if counts.sum() < 2:
            continue
        samples = np.repeat(np.arange(counts.size), counts)
        n = samples.size
        leave_out = [
            scipy.stats.entropy(np.bincount(np.delete(samples, j), minlength=counts.size)) for j in range(n)
        ]
        expected = n * scipy.stats.entropy(counts) - (n - 1) * np.mean(leave_out)
        assert entropy(counts, "jackknife", base=np.e) == pytest.approx(expected, abs=1e-12)


def test_chao_shen_closed_forms():
    # No singletons: coverage 1, H = -sum p log p / (1 - (1-p)^N); [2, 2]: ln 2 / (1 - 1/16).
    assert entropy([2, 2], "chao_shen", base=np.e) == pytest.approx(LN2 * 16 / 15, abs=1e-14)
    # Only singletons: f1 = N is replaced by N - 1, so C = 1/N and p̃ = 1/N² each.
    n = 3
    p_tilde = 1 / n**2
    expected = -n * p_tilde * math.log(p_tilde) / (1 - (1 - p_tilde) ** n)
    assert entropy([1, 1, 1, 0], "chao_shen", base=np.e) == pytest.approx(expected, abs=1e-12)
    assert entropy([7], "chao_shen") == 0.0


def test_grassberger_closed_forms():
    # G(1) = -γ - ln 2 and G(2) = 2 - γ - ln 2 (digamma at 1, 3/2, 2 in closed form).
    assert entropy([1, 1], "grassberger", base=np.e) == pytest.approx(2 * LN2 + EULER_GAMMA, abs=1e-13)
    assert entropy([2, 2], "grassberger", base=np.e) == pytest.approx(3 * LN2 + EULER_GAMMA - 2, abs=1e-13)


def _nsb_by_quadrature(counts: np.ndarray) -> float:
    """Independent NSB reference: adaptive quadrature in log β of the same posterior."""
    counts = np.asarray(counts, dtype=float)
    k, n = counts.size, counts.sum()

    def log_weight(u):
        b = math.exp(u)
        evidence = gammaln(k * b) - gammaln(n + k * b) + np.sum(gammaln(counts + b) - gammaln(b))
        return evidence + math.log(k * polygamma(1, k * b + 1) - polygamma(1, b + 1)) + u

    def posterior_mean(u):
        b = math.exp(u)
        a = counts + b
        return digamma(n + k * b + 1) - np.sum(a * digamma(a + 1)) / (n + k * b)

    grid = np.linspace(-18, 18, 2001)
    peak = max(log_weight(u) for u in grid)
    weight = lambda u: math.exp(log_weight(u) - peak)  # noqa: E731
    options = dict(limit=400, epsabs=0, epsrel=1e-11, points=[grid[np.argmax([log_weight(u) for u in grid])]])
    numerator = integrate.quad(lambda u: weight(u) * posterior_mean(u), -25, 25, **options)[0]
    denominator = integrate.quad(weight, -25, 25, **options)[0]
    return numerator / denominator


@pytest.mark.parametrize(
    "counts",
    [[3, 1, 0, 0, 0, 0, 0, 0], [1, 1, 1, 1, 1, 0, 0, 0, 0, 0], [40, 30, 20, 10], [2, 0, 0, 0, 0, 0], [5, 5]],
)
def test_nsb_matches_an_independent_quadrature(counts):
    assert entropy(counts, "nsb", base=np.e) == pytest.approx(_nsb_by_quadrature(counts), rel=1e-6, abs=1e-8)


def test_single_bin_is_zero_for_every_estimator_but_grassberger():
    for name in set(ESTIMATORS) - {"grassberger", "grassberger_1988", "bonachela"}:
        assert entropy([9], name) == 0.0, name
    # Grassberger's G(n) alternates around log n: one bin of n counts gives log n - G(n) ~ 1/n
    # nats for odd n (0 after clipping for even n).
    for n in (3, 9, 101):
        assert 0.0 < entropy([n], "grassberger", base=np.e) < 1.5 / n
    assert entropy([10], "grassberger") == 0.0


def test_bias_on_undersampled_uniform():
    """K = 60 equiprobable bins, N = 30: plug-in is badly biased; every correction helps."""
    k, n, reps = 60, 30, 400
    counts = np.random.default_rng(1).multinomial(n, np.full(k, 1 / k), size=reps)
    truth = math.log2(k)
    bias = {name: float(np.mean(entropy(counts, name)) - truth) for name in ESTIMATORS}
    assert bias["plugin"] < bias["miller_madow"] < 0  # MM corrects in the right direction, not enough
    for name in ("miller_madow", "jackknife", "chao_shen", "grassberger", "nsb"):
        assert abs(bias[name]) < abs(bias["plugin"]), (name, bias)
    assert abs(bias["nsb"]) < 0.5 * abs(bias["miller_madow"]), bias  # NSB knows K: far less biased


@pytest.mark.parametrize(
    ("counts", "message"),
    [
        ([], "empty"),
        ([1, -2, 3], r"counts\[1\] = -2 is negative"),
        ([1.0, 2.5], r"counts\[1\] = 2.5 is not an integer"),
        ([1.0, np.nan], r"counts\[1\] is nan"),
        ([[1, 2], [3, -1]], r"counts\[1, 1\] = -1 is negative"),
        ([[1, 2], [0, 0]], "row 1 has no observations"),
        ([0, 0, 0], "no observations"),
        (np.ones((2, 2, 2)), "1-D"),
        (["a", "b"], "numeric"),
    ],
)
def test_bad_counts_raise_a_value_error_saying_what_and_where(counts, message):
    with pytest.raises(ValueError, match=message):
        entropy(counts)


@pytest.mark.parametrize("base", [0, 1, -2, np.inf])
def test_bad_base(base):
    with pytest.raises(ValueError, match="base"):
        entropy([1, 2], base=base)


def test_estimator_instances_pass_through():
    estimator = get_estimator("nsb")
    assert entropy([3, 1, 0], estimator) == entropy([3, 1, 0], "nsb")


def test_trigamma_matches_scipy():
    from scipy.special import polygamma

    from thomas.information.entropy import trigamma

    x = np.geomspace(1e-9, 1e9, 5001)
    np.testing.assert_allclose(trigamma(x), polygamma(1, x), rtol=1e-12)


def test_nsb_ingredients_posterior_mean_and_prior():
    """The two formulas NSB is built on: E[H | n, β] under Dirichlet(n + β) (checked by Monte Carlo)
    and the prior density dξ/dβ = K ψ₁(Kβ + 1) - ψ₁(β + 1) (checked by differentiating ξ)."""
    from thomas.information.entropy import NSBEstimator, trigamma

    counts = np.array([[4.0, 1.0, 0.0, 0.0, 2.0]])
    rng = np.random.default_rng(8)
    for beta in (0.05, 0.5, 3.0):
        draws = rng.dirichlet(counts[0] + beta, size=200_000)
        monte_carlo = scipy.stats.entropy(draws, axis=1)
        formula = NSBEstimator._posterior_mean_entropy(
            (counts, np.ones_like(counts)), counts.shape[1], counts.sum(axis=1)[:, None], np.log([[beta]])
        )[0, 0]
        assert formula == pytest.approx(monte_carlo.mean(), abs=4 * monte_carlo.std() / math.sqrt(monte_carlo.size))
        k, step = counts.shape[1], 1e-6
        xi = lambda b: digamma(k * b + 1) - digamma(b + 1)  # noqa: E731 - the prior mean entropy
        derivative = (xi(beta + step) - xi(beta - step)) / (2 * step)
        assert k * trigamma(k * beta + 1) - trigamma(beta + 1) == pytest.approx(derivative, rel=1e-6)


def test_nsb_fine_grid_resolves_a_narrow_posterior_over_beta():
    # 1000 bins, N = 2000 from a Dirichlet(0.1) distribution: the posterior over log(beta) is narrow,
    # so the fine grid has to zoom on its mode to match the adaptive quadrature to 1e-9
    rng = np.random.default_rng(3)
    counts = rng.multinomial(2000, rng.dirichlet(np.full(1000, 0.1)))
    assert entropy(counts, "nsb", base=np.e) == pytest.approx(_nsb_by_quadrature(counts), rel=1e-9)
