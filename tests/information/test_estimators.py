"""The estimators added for issue 15, each against an independent source: the paper's formula
coded plainly, exact enumeration of every multinomial outcome, quadrature, Monte Carlo."""

from __future__ import annotations

import decimal
import itertools
import math

import numpy as np
import pytest
import scipy.integrate
import scipy.special
import scipy.stats

from thomas.errors import InputError
from thomas.information import entropy
from thomas.information.entropy import DIRICHLET_PRIORS, CoverageEstimator, DirichletEstimator

HISTOGRAMS = [
    [3, 1, 1, 0, 2, 5],
    [1, 1, 1, 1, 1, 2],
    [10, 0, 0, 1],
    [4, 4, 4],
    [1, 2, 3, 4, 5, 6, 7, 1, 1, 2, 0, 0],
    [50, 20, 7, 3, 1, 1, 1, 2, 2, 1, 0, 0, 0],
    [1, 1, 1, 5, 0],
    [1, 1, 1, 1],
]


def nats(counts, name, **options):
    return entropy(counts, name, base=np.e, **options)


# --- the papers' formulas, coded plainly --------------------------------------------------------


def james_stein_by_formula(counts):
    """Hausser & Strimmer 2009, eqs. (5), (8): shrink towards 1/K with the estimated intensity."""
    k, n = len(counts), sum(counts)
    u = [c / n for c in counts]
    target = 1 / k
    if n == 1:
        intensity = 1.0
    else:
        numerator = (1 - sum(p * p for p in u)) / (n - 1)
        denominator = sum((target - p) ** 2 for p in u)
        intensity = 1.0 if denominator == 0 else max(0.0, min(1.0, numerator / denominator))
    shrunk = [intensity * target + (1 - intensity) * p for p in u]
    return -sum(p * math.log(p) for p in shrunk if p > 0)


def zhang_by_formula(counts):
    """Zhang 2012, eq. (3)/(4): sum_v 1/v Z_v with Z_v = N^{v+1}(N-v-1)!/N! sum_k p_k prod_j (1 - p_k - j/N)."""
    n = sum(counts)
    total = 0.0
    for v in range(1, n):
        factor = math.exp((v + 1) * math.log(n) + math.lgamma(n - v) - math.lgamma(n + 1))
        inner = 0.0
        for c in counts:
            p = c / n
            product = 1.0
            for j in range(v):
                product *= 1 - p - j / n
            inner += p * product
        total += factor * inner / v
    return total


def bonachela_by_formula(counts):
    """Bonachela et al. 2008, eq. (12): 1/(N+2) sum_i (n_i+1) sum_{j=n_i+2}^{N+2} 1/j."""
    n = sum(counts)
    return sum((c + 1) * sum(1 / j for j in range(c + 2, n + 3)) for c in counts) / (n + 2)


def chao_wang_jost_by_formula(counts, digits: int = 80):
    """Chao, Wang & Jost 2013, eq. (7), in 80-digit decimal arithmetic (no overflow, no cancellation)."""
    with decimal.localcontext() as context:
        context.prec = digits
        n = sum(counts)
        f1 = sum(1 for c in counts if c == 1)
        f2 = sum(1 for c in counts if c == 2)
        harmonic = [decimal.Decimal(0)]  # harmonic[m] = sum_{k=1}^{m} 1/k, so psi(N) - psi(c) = H_{N-1} - H_{c-1}
        for k in range(1, n):
            harmonic.append(harmonic[-1] + decimal.Decimal(1) / k)
        first = sum(decimal.Decimal(c) / n * (harmonic[n - 1] - harmonic[c - 1]) for c in counts if 1 <= c <= n - 1)
        if f2 > 0:
            a = decimal.Decimal(2 * f2) / ((n - 1) * f1 + 2 * f2)
        elif f1 > 0:
            a = decimal.Decimal(2) / ((n - 1) * (f1 - 1) + 2)
        else:
            a = decimal.Decimal(1)
        if a == 1 or f1 == 0:
            return float(first)
        b = 1 - a
        tail = -a.ln() - sum(b**r / r for r in range(1, n))
        return float(first + decimal.Decimal(f1) / n * b ** (1 - n) * tail)


def grassberger_1988_by_formula(counts):
    """Grassberger 1988: log N - 1/N sum n_i [psi(n_i) + (-1)^{n_i} / (n_i + 1)]."""
    n = sum(counts)
    value = math.log(n) - sum(c * (scipy.special.digamma(c) + (-1) ** c / (c + 1)) for c in counts if c) / n
    return max(value, 0.0)


def dirichlet_by_formula(counts, a):
    n, k = sum(counts), len(counts)
    return -sum((c + a) / (n + k * a) * math.log((c + a) / (n + k * a)) for c in counts if c + a > 0)


@pytest.mark.parametrize("counts", HISTOGRAMS)
def test_each_estimator_is_its_papers_formula(counts):
    assert nats(counts, "james_stein") == pytest.approx(james_stein_by_formula(counts), abs=1e-12)
    assert nats(counts, "zhang") == pytest.approx(zhang_by_formula(counts), abs=1e-10)
    assert nats(counts, "bonachela") == pytest.approx(bonachela_by_formula(counts), abs=1e-12)
    assert nats(counts, "chao_wang_jost") == pytest.approx(chao_wang_jost_by_formula(counts), abs=1e-12)
    assert nats(counts, "grassberger_1988") == pytest.approx(grassberger_1988_by_formula(counts), abs=1e-12)
    n, k = sum(counts), len(counts)
    for prior, a in [("jeffreys", 0.5), ("laplace", 1.0), ("perks", 1 / k), ("schurmann_grassberger", 1 / k),
                     ("minimax", math.sqrt(n) / k), (0.3, 0.3), (0.0, 0.0)]:
        assert nats(counts, "dirichlet", prior=prior) == pytest.approx(dirichlet_by_formula(counts, a), abs=1e-12)


def test_chao_wang_jost_at_large_n_where_the_printed_form_overflows():
    rng = np.random.default_rng(0)
    for _ in range(3):
        counts = rng.multinomial(3000, rng.dirichlet(np.full(2000, 0.3))).tolist()
        assert nats(counts, "chao_wang_jost") == pytest.approx(chao_wang_jost_by_formula(counts), rel=1e-12)


def test_dirichlet_zero_prior_is_the_plug_in_and_named_priors():
    assert entropy([3, 1, 0, 2], "dirichlet", prior=0.0) == pytest.approx(entropy([3, 1, 0, 2]), abs=1e-15)
    assert set(DIRICHLET_PRIORS) == {"jeffreys", "laplace", "perks", "schurmann_grassberger", "minimax"}
    assert entropy([3, 1], "dirichlet") == entropy([3, 1], DirichletEstimator(prior="jeffreys"))
    with pytest.raises(InputError, match="unknown Dirichlet prior 'jeffrey'; valid: jeffreys, laplace"):
        entropy([3, 1], "dirichlet", prior="jeffrey")
    with pytest.raises(InputError, match="pseudocount must be a finite number >= 0"):
        entropy([3, 1], "dirichlet", prior=-1.0)
    with pytest.raises(InputError, match="takes no options"):
        entropy([3, 1], "zhang", prior=1.0)


# --- exact enumeration and quadrature ------------------------------------------------------------


def multinomial_outcomes(n: int, p: np.ndarray):
    """Every count vector of n draws on len(p) bins with its probability."""
    for cut in itertools.combinations(range(n + len(p) - 1), len(p) - 1):
        counts = np.diff(np.concatenate([[-1], cut, [n + len(p) - 1]])) - 1
        yield counts, scipy.stats.multinomial.pmf(counts, n, p)


@pytest.mark.parametrize(("n", "p"), [(7, [0.5, 0.3, 0.2]), (9, [0.7, 0.1, 0.1, 0.1])])
def test_zhang_mean_is_the_truncated_entropy_series(n, p):
    """Zhang's estimator is unbiased for sum_{v=1}^{N-1} (1/v) sum_k p_k (1 - p_k)^v (its Thm 1);
    checked over every multinomial outcome."""
    p = np.asarray(p)
    outcomes = list(multinomial_outcomes(n, p))
    mean = sum(probability * nats(counts, "zhang") for counts, probability in outcomes)
    truncated = sum(float(np.sum(p * (1 - p) ** v)) / v for v in range(1, n))
    assert sum(probability for _, probability in outcomes) == pytest.approx(1.0, abs=1e-12)
    assert mean == pytest.approx(truncated, abs=1e-12)


@pytest.mark.parametrize("counts", [[3, 5], [0, 7], [1, 1], [12, 2]])
def test_bonachela_on_two_bins_is_the_laplace_posterior_mean_entropy(counts):
    """With K = 2 the formula is E[H(p)] under the Beta(n_1 + 1, n_2 + 1) posterior of a uniform
    prior, an integral done here by quadrature."""
    a, b = counts[0] + 1, counts[1] + 1

    def integrand(p):
        return -scipy.special.xlogy(p, p) - scipy.special.xlogy(1 - p, 1 - p)

    mean, _ = scipy.integrate.quad(lambda p: integrand(p) * scipy.stats.beta.pdf(p, a, b), 0, 1, epsabs=1e-13)
    assert nats(counts, "bonachela") == pytest.approx(mean, abs=1e-10)


# --- Simple Good-Turing ------------------------------------------------------------------------


def test_coverage_gives_the_unseen_mass_f1_over_n_and_turing_counts_where_they_differ():
    counts = np.array([1] * 12 + [2] * 6 + [3] * 2 + [5, 9] + [0] * 4)
    n = counts.sum()
    values, adjusted = CoverageEstimator.adjusted_counts(counts)
    assert values.tolist() == [1, 2, 3, 5, 9]
    # r = 1: Turing's 2 N_2 / N_1 = 1, unless the smoothed value is within 1.96 sd of it
    smoothed_slope = np.polyfit(np.log(values), np.log([12 / 1.0, 6 / 1.0, 2 / 1.5, 1 / 3.0, 1 / 4.0]), 1)[0]
    smoothed_1 = 2 * 2**smoothed_slope
    sd_1 = math.sqrt(4 * 6 / 144 * (1 + 6 / 12))
    assert adjusted[0] == pytest.approx(1.0 if abs(1.0 - smoothed_1) > 1.96 * sd_1 else smoothed_1, rel=1e-12)
    # the entropy: (1 - f1/N) renormalised over the seen bins, f1/N shared by the 4 empty ones
    frequencies = np.array([12, 6, 2, 1, 1])
    seen = (1 - 12 / n) * adjusted / np.sum(frequencies * adjusted)
    expected = -np.sum(frequencies * seen * np.log(seen)) - 12 / n * math.log(12 / n / 4)
    assert nats(counts, "coverage") == pytest.approx(expected, abs=1e-12)
    # without empty bins the unseen mass is dropped
    assert nats(counts[counts > 0], "coverage") == pytest.approx(
        -np.sum(frequencies * (adjusted / np.sum(frequencies * adjusted)) * np.log(adjusted / np.sum(frequencies * adjusted))),
        abs=1e-12,
    )


# --- Monte Carlo bias on known distributions ---------------------------------------------------


def test_new_estimators_reduce_the_plug_in_bias_where_their_papers_say():
    rng = np.random.default_rng(11)
    k, n, reps = 50, 50, 2000
    p = rng.dirichlet(np.ones(k))
    truth = float(-np.sum(p * np.log(p)))
    counts = rng.multinomial(n, p, size=reps)
    bias = {name: float(np.mean(nats(counts, name)) - truth)
            for name in ("plugin", "zhang", "chao_wang_jost", "james_stein", "grassberger_1988", "coverage")}
    for name in ("zhang", "chao_wang_jost", "grassberger_1988", "coverage"):
        assert abs(bias[name]) < 0.5 * abs(bias["plugin"]), bias
    assert abs(bias["chao_wang_jost"]) < abs(bias["zhang"])  # CWJ adds the unseen-species term
    # James-Stein shrinks towards the uniform: on these uneven draws it overshoots ...
    assert bias["james_stein"] > 0
    # ... and on the uniform itself it is far better than the plug-in (Hausser & Strimmer, Fig. 1)
    uniform = rng.multinomial(n, np.full(k, 1 / k), size=reps)
    assert abs(np.mean(nats(uniform, "james_stein")) - math.log(k)) < 0.2 * abs(np.mean(nats(uniform, "plugin")) - math.log(k))
    # Zhang's bias is the tail of its series, sum_{v >= N} (1/v) sum_k p_k (1 - p_k)^v, which is
    # positive: it underestimates by exactly that (up to Monte Carlo error)
    tail = sum(float(np.sum(p * (1 - p) ** v)) / v for v in range(n, 20000))
    standard_error = float(np.std(nats(counts, "zhang")) / math.sqrt(reps))
    assert abs(bias["zhang"] + tail) < 4 * standard_error


def test_simple_good_turing_keeps_turing_while_it_differs_by_more_than_1_96_sd():
    # N_1 = 9, N_2 = 16, N_3 = 5, N_8 = 1. At r = 1 Turing's 2 N_2/N_1 = 32/9 and the smoothed
    # 2 S(2)/S(1) differ by more than 1.96 sd = 1.96 sqrt(4 N_2/N_1^2 (1 + N_2/N_1)) (but by less than
    # it would be with 2 + N_2/N_1 inside the root), so Gale and Sampson keep Turing's value at r = 1.
    counts = np.array([1] * 9 + [2] * 16 + [3] * 5 + [8] + [0] * 3)
    values, adjusted = CoverageEstimator.adjusted_counts(counts)
    assert values.tolist() == [1, 2, 3, 8]
    z = [9 / 1.0, 16 / 1.0, 5 / 3.0, 1 / 5.0]  # N_r / (0.5 (t - q)), the last with t = 2 * 8 - 3
    slope = np.polyfit(np.log([1, 2, 3, 8]), np.log(z), 1)[0]
    gap = abs(32 / 9 - 2 * 2**slope)
    assert 1.96 * math.sqrt(4 * 16 / 81 * (1 + 16 / 9)) < gap < 1.96 * math.sqrt(4 * 16 / 81 * (2 + 16 / 9))
    assert adjusted[0] == pytest.approx(32 / 9, rel=1e-14)
    # r = 2: Turing's 3 N_3/N_2 = 15/16 against the smoothed 3 (3/2)^b, by the same rule
    smoothed_2 = 3 * 1.5**slope
    keep = abs(15 / 16 - smoothed_2) > 1.96 * math.sqrt(9 * 5 / 256 * (1 + 5 / 16))
    assert adjusted[1] == pytest.approx(15 / 16 if keep else smoothed_2, rel=1e-12)
