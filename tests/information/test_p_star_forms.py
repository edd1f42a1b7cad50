"""p*(n, a, form="proposal"): the proposal's printed formula, exactly; the corrected bound stays the
default; the old name form="proposal" still works, with a DeprecationWarning."""

from __future__ import annotations

import decimal
import math

import numpy as np
import pytest

from thomas.errors import InputError
from thomas.information import p_star
from thomas.information.bounds import P_STAR_FORMS, mi_difference_bound


def proposal_formula(n: int, a_bits: float) -> float:
    """As printed in the proposal: 6 exp(-N (a/3)^2 / (2 log2(N)^2)), a in bits."""
    return 6.0 * math.exp(-n * (a_bits / 3.0) ** 2 / (2.0 * math.log2(n) ** 2))


def corrected_formula(n: int, a_bits: float, n_x: int, n_y: int) -> float:
    """exp(-2 (a - b_N)^2 / (N (2 c_N)^2)) in nats, 1 for a <= b_N."""
    a = a_bits * math.log(2)
    bias = math.log(1 + (n_x * n_y - 1) / n)
    with decimal.localcontext() as context:  # 50 digits: n log n - (n-1) log(n-1) cancels
        context.prec = 50
        big = decimal.Decimal(n)
        c_n = float((big * big.ln() - (big - 1) * (big - 1).ln()) / big)
    return 1.0 if a <= bias else math.exp(-2 * (a - bias) ** 2 / (n * (2 * c_n) ** 2))


@pytest.mark.parametrize(("n", "a"), [(2, 0.3), (100, 0.5), (10_000, 0.05), (10**6, 0.02), (10**7, 0.3)])
def test_proposal_form_is_the_printed_formula(n, a):
    assert p_star(n, a, form="proposal") == proposal_formula(n, a)  # exactly, uncapped
    assert p_star(n, a * math.log(2), form="proposal", base=np.e) == pytest.approx(proposal_formula(n, a), rel=1e-14)
    assert p_star(n, a, n_x=2, n_y=8, form="proposal") == proposal_formula(n, a)  # ignores the alphabets
    values = p_star(n, np.array([a, 2 * a]), form="proposal")
    np.testing.assert_allclose(values, [proposal_formula(n, a), proposal_formula(n, 2 * a)], rtol=1e-15)


def test_default_is_the_corrected_bound():
    for n, a in [(1000, 0.3), (10**5, 0.1), (10**5, 1e-6)]:
        assert p_star(n, a, n_y=8) == p_star(n, a, n_y=8, form="corrected")
        assert p_star(n, a, n_y=8) == pytest.approx(corrected_formula(n, a, 2, 8), rel=1e-12)
    assert mi_difference_bound(10) > 0


def test_which_form_is_tighter_where():
    """Small tables (2x2, 2x8): the corrected bound is below the proposal's wherever the proposal's
    is below 1, at every N from 10^3 to 10^7. Large tables, where the bias b_N of the plug-in MI is
    a sizeable part of a: the proposal's can be smaller, because it treats E[Î] as 0."""
    for n in (10**3, 10**4, 10**5, 10**6, 10**7):
        for n_y in (2, 8):
            a = np.linspace(1e-4, 1.0, 2000)
            printed, corrected = p_star(n, a, n_y=n_y, form="proposal"), p_star(n, a, n_y=n_y)
            informative = (printed > 0) & (printed < 1)
            assert np.all(corrected[informative] < printed[informative]), (n, n_y)
            assert np.all(corrected <= np.minimum(printed, 1.0))
    n, k, a = 10**5, 300, 1.0  # b_N = log2(1 + (300^2 - 1)/10^5) = 0.93 bits
    assert p_star(n, a, n_x=k, n_y=k, form="proposal") < 1e-7 < 0.4 < p_star(n, a, n_x=k, n_y=k)


def test_bad_form_and_n():
    assert P_STAR_FORMS == ("corrected", "proposal")
    with pytest.raises(InputError, match="unknown p\\* form 'printed'; valid: corrected, proposal"):
        p_star(100, 0.1, form="printed")
    with pytest.raises(InputError, match="needs N >= 2"):
        p_star(1, 0.1, form="proposal")


def test_the_old_form_name_still_works_and_says_so():
    with pytest.warns(DeprecationWarning, match="form='seed'.* is now form='proposal'"):
        old = p_star(1000, 0.3, form="seed")
    assert old == p_star(1000, 0.3, form="proposal") == proposal_formula(1000, 0.3)
