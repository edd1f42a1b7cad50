"""Multiple-testing corrections: each against its definition coded as a plain loop, the registry."""

from __future__ import annotations

import numpy as np
import pytest

from thomas.errors import InputError
from thomas.information.significance import (
    CORRECTIONS,
    available_corrections,
    benjamini_hochberg,
    benjamini_yekutieli,
    bonferroni,
    correct,
    holm,
)


def holm_by_definition(p, alpha):
    """Holm 1979: walk up the sorted p-values, reject while p_(i) <= alpha / (m - i + 1)."""
    m = len(p)
    order = sorted(range(m), key=lambda i: p[i])
    reject = [False] * m
    for rank, index in enumerate(order):
        if p[index] <= alpha / (m - rank):
            reject[index] = True
        else:
            break
    return reject


def step_up_by_definition(p, alpha, harmonic=False):
    """BH 1995 (BY 2001 with harmonic=True): reject the k smallest, k the largest rank with
    p_(k) <= k alpha / (m c)."""
    m = len(p)
    c = sum(1.0 / i for i in range(1, m + 1)) if harmonic else 1.0
    order = sorted(range(m), key=lambda i: p[i])
    largest = 0
    for rank, index in enumerate(order, start=1):
        if p[index] <= rank * alpha / (m * c):
            largest = rank
    reject = [False] * m
    for index in order[:largest]:
        reject[index] = True
    return reject


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("alpha", [0.01, 0.05, 0.2])
def test_corrections_reject_what_their_definitions_reject(seed, alpha):
    rng = np.random.default_rng(seed)
    m = int(rng.integers(1, 30))
    p = np.where(rng.random(m) < 0.4, rng.random(m) * 0.01, rng.random(m))
    assert holm(p, alpha)[0].tolist() == holm_by_definition(p.tolist(), alpha)
    assert benjamini_hochberg(p, alpha)[0].tolist() == step_up_by_definition(p.tolist(), alpha)
    assert benjamini_yekutieli(p, alpha)[0].tolist() == step_up_by_definition(p.tolist(), alpha, harmonic=True)
    assert bonferroni(p, alpha)[0].tolist() == [value <= alpha / m for value in p]
    for name, procedure in CORRECTIONS.items():
        reject, adjusted = correct(p, name, alpha)
        assert reject.tolist() == procedure(p, alpha)[0].tolist()
        assert np.all((adjusted >= p - 1e-15) & (adjusted <= 1.0))
        # the adjusted p-value is the smallest level at which the hypothesis is rejected
        for index in range(m):
            level = adjusted[index]
            if level < 1.0:
                assert procedure(p, min(level * (1 + 1e-9), 0.999999))[0][index]


def test_holm_hand_example():
    p = [0.01, 0.012, 0.02, 0.04, 0.5]
    reject, adjusted = holm(p, 0.05)
    assert reject.tolist() == [True, True, False, False, False]  # 0.012 * 4 <= 0.05 < 0.02 * 3
    np.testing.assert_allclose(adjusted, [0.05, 0.05, 0.06, 0.08, 0.5])


def test_registry_and_bad_input():
    assert available_corrections() == ("bh", "bonferroni", "by", "holm")
    with pytest.raises(InputError, match="unknown correction 'fdr'; valid: bh, bonferroni, by, holm"):
        correct([0.1], "fdr")
    for name in available_corrections():
        assert correct([], name)[0].shape == (0,)
        with pytest.raises(InputError, match=r"p_values\[1\] = 1.5 is not a probability"):
            correct([0.1, 1.5], name)
        with pytest.raises(InputError, match=r"alpha: must be a finite number in \(0, 1\), got 1.0"):
            correct([0.1], name, alpha=1.0)


def test_holm_controls_the_family_wise_error_under_strong_dependence():
    """Equicorrelated one-sided z-tests under the global null: P(any rejection) <= alpha."""
    from scipy.stats import binom, norm

    rng = np.random.default_rng(7)
    simulations, m, rho = 4000, 10, 0.8
    shared = rng.standard_normal((simulations, 1))
    z = np.sqrt(rho) * shared + np.sqrt(1 - rho) * rng.standard_normal((simulations, m))
    p = norm.sf(z)
    any_holm = np.mean([holm(row, 0.05)[0].any() for row in p])
    any_by = np.mean([benjamini_yekutieli(row, 0.05)[0].any() for row in p])
    upper = binom.ppf(0.995, simulations, 0.05) / simulations
    assert any_holm <= upper and any_by <= upper


def step_up_adjusted_by_definition(p, harmonic=False):
    """q_i = min over the ranks j >= rank(i) of c m p_(j) / j, clipped to 1 (plain loops)."""
    m = len(p)
    c = sum(1.0 / i for i in range(1, m + 1)) if harmonic else 1.0
    order = sorted(range(m), key=lambda i: p[i])
    q = [0.0] * m
    for rank, index in enumerate(order, start=1):
        q[index] = min(1.0, min(c * m * p[order[j - 1]] / j for j in range(rank, m + 1)))
    return q


@pytest.mark.parametrize("seed", range(4))
def test_fdr_adjusted_values_are_scipys_and_the_definition(seed):
    """BH and BY are scipy.stats.false_discovery_control, on continuous p-values and on the tied
    grid (k + 1) / (n + 1) of resampling p-values; both match the definition coded as loops."""
    from scipy.stats import false_discovery_control

    rng = np.random.default_rng(seed)
    m = int(rng.integers(2, 40))
    continuous = np.where(rng.random(m) < 0.3, rng.random(m) * 0.01, rng.random(m))
    tied = (rng.integers(0, 20, size=m) + 1) / 200.0
    for p in (continuous, tied):
        for procedure, method, harmonic in ((benjamini_hochberg, "bh", False),
                                            (benjamini_yekutieli, "by", True)):
            reject, adjusted = procedure(p, 0.05)
            np.testing.assert_array_equal(adjusted, false_discovery_control(p, method=method))
            np.testing.assert_allclose(adjusted, step_up_adjusted_by_definition(p.tolist(), harmonic),
                                       rtol=1e-12)
            assert reject.tolist() == step_up_by_definition(p.tolist(), 0.05, harmonic=harmonic)


def test_empty_p_values_give_empty_results():
    for name in available_corrections():
        reject, adjusted = correct([], name, 0.05)
        assert reject.shape == adjusted.shape == (0,) and reject.dtype == bool
