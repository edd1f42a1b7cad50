"""The proposal's Appendix: bias and concentration of plug-in entropy and MI, and the p-value bound p*.

Notation: ``N`` iid samples from a distribution ``p`` on ``m`` categories (the support size, or an
upper bound on it); ``p̂`` the empirical distribution; ``Ĥ = H(p̂)`` the plug-in entropy;
``Î = Ĥ(X) + Ĥ(Y) - Ĥ(X,Y)`` the plug-in MI of ``N`` iid pairs on ``k_x × k_y`` categories.

The results are numbered as in the proposal (whose text is not in this repository; they are
reconstructed here from the cited literature, with proofs sketched in the docstrings and in
``docs/information.md``):

- Prop. 2: ``Ĥ - H = L - D_KL(p̂‖p)`` with ``E[L] = 0`` -- :func:`plugin_error_decomposition`.
- Property 1: ``E[χ²(p̂, p)] = (m-1)/N`` -- :func:`chi_square_divergence`,
  :func:`expected_chi_square`.
- Prop. 3: ``-log(1 + (m-1)/N) <= E[Ĥ] - H <= 0`` -- :func:`mle_bias_bound` (and
  :func:`mi_bias_bound` for the plug-in MI).
- Prop. 4: Miller–Madow bias bounds -- :func:`miller_madow_bias_bound`,
  :func:`miller_madow_asymptotic_bias`.
- Prop. 6: McDiarmid tail of ``Ĥ`` (and of ``Î``) -- :func:`concentration_tail`, with the
  bounded differences :func:`entropy_difference_bound` and :func:`mi_difference_bound`.
- Prop. 7: ``P(Î >= a) <= p*(n, a)`` for independent X, Y -- :func:`p_star`,
  :func:`n_for_p_star`, :func:`min_certifiable_mi`.

All bounds assume **iid samples**. Functions take and return values in units of ``base``
(2: bits, the default; ``numpy.e``: nats); internally everything is in nats.

References
----------
.. [Paninski2003] L. Paninski, "Estimation of entropy and mutual information", *Neural Comput.*
   15 (2003) 1191-1253 (Prop. 1: MLE bias bound; Sec. 3: McDiarmid concentration).
.. [AntosKontoyiannis2001] A. Antos and I. Kontoyiannis, "Convergence properties of functional
   estimates for discrete distributions", *Random Struct. Algorithms* 19 (2001) 163-193.
.. [McDiarmid1989] C. McDiarmid, "On the method of bounded differences", *Surveys in
   Combinatorics* 141 (1989) 148-188.
.. [Miller1955] G. A. Miller, "Note on the bias of information estimates", in *Information
   Theory in Psychology*, Free Press, 1955.
.. [Harris1975] B. Harris, "The statistical estimation of entropy in the non-parametric case",
   in *Topics in Information Theory*, Colloq. Math. Soc. János Bolyai 16 (1975) 323-355.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import rel_entr

from thomas.errors import InputError
from thomas.information.entropy import _check_base, validate_counts
from thomas.params import LEVEL, Integer, Real, check

__all__ = [
    "plugin_error_decomposition",
    "chi_square_divergence",
    "expected_chi_square",
    "mle_bias_bound",
    "mi_bias_bound",
    "miller_madow_bias_bound",
    "miller_madow_asymptotic_bias",
    "entropy_difference_bound",
    "mi_difference_bound",
    "concentration_tail",
    "P_STAR_FORMS",
    "p_star",
    "n_for_p_star",
    "min_certifiable_mi",
]

MI_DIFFERENCE_FACTOR = 2.0
"""Changing one of N pairs moves the plug-in MI by at most this many times
:func:`entropy_difference_bound` (derived in :func:`mi_difference_bound`)."""

_N_SEARCH_START = 3  # p* is non-increasing in n from here on (N c_N^2 decreases for N > e)
_N_SEARCH_LIMIT = 2**62


def _probabilities(p, bins: int) -> np.ndarray:
    p = np.asarray(p, dtype=float)
    if p.ndim != 1 or p.size != bins:
        raise InputError(f"p must be 1-D with one probability per bin ({bins}), got shape {p.shape}")
    if not np.all(np.isfinite(p)) or np.any(p < 0) or abs(p.sum() - 1.0) > 1e-9:
        raise InputError("p must be a probability vector: finite, non-negative, summing to 1")
    return p


def plugin_error_decomposition(counts, p, base: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    """Prop. 2: the two parts of the plug-in entropy error ``Ĥ - H = L - D_KL(p̂‖p)``.

    ``Ĥ + sum_i p̂_i log p_i = -D_KL(p̂‖p)``, so ``Ĥ - H = -D_KL(p̂‖p) - sum_i (p̂_i - p_i) log p_i``.
    The second (linear) term ``L`` has mean zero because ``E[p̂] = p``; hence
    ``E[Ĥ] - H = -E[D_KL(p̂‖p)] <= 0`` [Paninski2003]_, the starting point of Prop. 3.

    Parameters
    ----------
    counts : array_like, shape (k,) or (n, k)
        Observed counts (one sample of size N per row).
    p : array_like, shape (k,)
        The true distribution; must be positive wherever a count is.
    base : float
        Units (2: bits).

    Returns
    -------
    linear : numpy.ndarray, shape (n,)
        ``-sum_i (p̂_i - p_i) log p_i``.
    remainder : numpy.ndarray, shape (n,)
        ``-D_KL(p̂‖p)``, computed directly from its definition.
    """
    values = validate_counts(counts)
    p = _probabilities(p, values.shape[1])
    if np.any((values > 0) & (p[None, :] == 0)):
        raise InputError("p is zero in a bin with a positive count: D_KL(p̂‖p) is infinite")
    p_hat = values / values.sum(axis=1, keepdims=True)
    log_p = np.log(np.where(p > 0, p, 1.0))
    linear = -((p_hat - p) * log_p).sum(axis=1)
    remainder = -rel_entr(p_hat, p).sum(axis=1)
    scale = math.log(_check_base(base))
    return linear / scale, remainder / scale


def chi_square_divergence(counts, p) -> np.ndarray:
    """χ² divergence ``sum_i (p̂_i - p_i)² / p_i`` of the empirical distribution from ``p``.

    Parameters
    ----------
    counts : array_like, shape (k,) or (n, k)
        Observed counts, one sample per row.
    p : array_like, shape (k,)
        Positive probabilities (bins with ``p_i = 0`` must have zero counts and are skipped).

    Returns
    -------
    numpy.ndarray, shape (n,)
        Dimensionless.
    """
    values = validate_counts(counts)
    p = _probabilities(p, values.shape[1])
    if np.any((values > 0) & (p[None, :] == 0)):
        raise InputError("p is zero in a bin with a positive count: χ² divergence is infinite")
    p_hat = values / values.sum(axis=1, keepdims=True)
    support = p > 0
    return ((p_hat[:, support] - p[support]) ** 2 / p[support]).sum(axis=1)


def expected_chi_square(n, m):
    """Property 1: ``E[χ²(p̂, p)] = (m - 1) / N`` for any ``p`` with ``m`` positive probabilities.

    Each ``N p̂_i`` is binomial(N, p_i), so ``E[(p̂_i - p_i)²] / p_i = (1 - p_i) / N``; summing over
    the ``m`` bins gives ``(m - 1) / N`` exactly (not only asymptotically).
    """
    n = check("n", n, Integer(1))
    m = check("m", m, Integer(1))
    return (m - 1) / n


def mle_bias_bound(n, m, base: float = 2.0) -> tuple[float, float]:
    """Prop. 3: ``-log(1 + (m-1)/N) <= E[Ĥ] - H <= 0`` for the plug-in entropy.

    [Paninski2003]_, Prop. 1. Proof: by Prop. 2, ``E[Ĥ] - H = -E[D_KL(p̂‖p)]``. Jensen's inequality
    gives ``D_KL(p̂‖p) = E_p̂[log(p̂/p)] <= log E_p̂[p̂/p] = log(1 + χ²(p̂, p))``, and again
    ``E[log(1 + χ²)] <= log(1 + E[χ²]) = log(1 + (m-1)/N)`` by Property 1.

    Parameters
    ----------
    n : int
        Sample size N (iid).
    m : int
        Number of categories with positive probability (an upper bound is fine).
    base : float
        Units of the result (2: bits).

    Returns
    -------
    (lower, upper) : tuple of float
        Bounds on the bias ``E[Ĥ] - H`` in units of ``base``; ``upper`` is 0.
    """
    n = check("n", n, Integer(1))
    m = check("m", m, Integer(1))
    return -math.log1p((m - 1) / n) / math.log(_check_base(base)), 0.0


def mi_bias_bound(n, n_x, n_y, base: float = 2.0) -> tuple[float, float]:
    """Bias of the plug-in MI from Prop. 3 applied to ``Ĥ(X)``, ``Ĥ(Y)`` and ``Ĥ(X,Y)``.

    ``E[Î] - I = (E[Ĥ(X)] - H(X)) + (E[Ĥ(Y)] - H(Y)) - (E[Ĥ(X,Y)] - H(X,Y))``, so
    ``-log(1+(k_x-1)/N) - log(1+(k_y-1)/N) <= E[Î] - I <= log(1 + (k_x k_y - 1)/N)``.

    Returns
    -------
    (lower, upper) : tuple of float
        In units of ``base``. Under independence ``I = 0`` and ``E[Î] <= upper``.
    """
    n = check("n", n, Integer(1))
    n_x = check("n_x", n_x, Integer(1))
    n_y = check("n_y", n_y, Integer(1))
    scale = math.log(_check_base(base))
    lower = -(math.log1p((n_x - 1) / n) + math.log1p((n_y - 1) / n))
    return lower / scale, math.log1p((n_x * n_y - 1) / n) / scale


def miller_madow_bias_bound(n, m, p=None, base: float = 2.0) -> tuple[float, float]:
    """Prop. 4: bounds on the bias of the Miller–Madow estimator ``Ĥ_MM = Ĥ + (m̂ - 1)/(2N)``.

    ``m̂`` is the number of non-empty bins. Exactly, ``E[Ĥ_MM] - H = (E[Ĥ] - H) + (E[m̂] - 1)/(2N)``,
    and Prop. 3 bounds the first term. This gives, with no assumption on ``p`` beyond ``m``
    categories,

    ``-log(1 + (m-1)/N) <= E[Ĥ_MM] - H <= (min(m, N) - 1) / (2N)``,

    and, when ``p`` is known (so that ``E[m̂] = sum_i (1 - (1 - p_i)^N)`` is),

    ``-log(1 + (m-1)/N) + (E[m̂]-1)/(2N) <= E[Ĥ_MM] - H <= (E[m̂]-1)/(2N)``.

    These are honest finite-N bounds; they are not sharp. The reason to use Miller–Madow is the
    asymptotic result of [Miller1955]_ and [Harris1975]_: if every ``p_i > 0`` is fixed and
    ``N → ∞``, ``E[Ĥ] - H = -(m-1)/(2N) + (1 - sum_i 1/p_i)/(12 N²) + O(N⁻³)``, so the correction
    cancels the ``1/N`` term and the bias is ``O(1/N²)`` (:func:`miller_madow_asymptotic_bias`).
    That needs ``N p_min >> 1``; in the undersampled regime (``N ≲ m``) only the bounds above hold
    and Miller–Madow can still be biased by ``O(log(1 + m/N))``.

    Parameters
    ----------
    n : int
        Sample size N (iid).
    m : int
        Number of categories (support size, or an upper bound; with ``p`` given it is ``len(p)``).
    p : array_like, shape (m,), optional
        The true distribution, for the tighter bounds.
    base : float
        Units (2: bits).

    Returns
    -------
    (lower, upper) : tuple of float
        Bounds on ``E[Ĥ_MM] - H`` in units of ``base``.
    """
    n = check("n", n, Integer(1))
    m = check("m", m, Integer(1))
    scale = math.log(_check_base(base))
    mle_lower = -math.log1p((m - 1) / n)
    if p is None:
        return mle_lower / scale, (min(m, n) - 1) / (2 * n) / scale
    p = _probabilities(p, m)
    expected_bins = float(np.sum(-np.expm1(n * np.log1p(-np.minimum(p, 1.0 - 1e-300)))))
    expected_bins = max(expected_bins, 1.0)
    correction = (expected_bins - 1.0) / (2 * n)
    return (mle_lower + correction) / scale, correction / scale


def miller_madow_asymptotic_bias(p, n, base: float = 2.0) -> float:
    """Leading-order bias of Miller–Madow for fixed ``p`` and large N ([Harris1975]_).

    ``E[Ĥ_MM] - H ≈ (1 - sum_i 1/p_i) / (12 N²) - sum_i (1 - p_i)^N / (2N)`` over the bins with
    ``p_i > 0``; the second term is the expected number of unseen bins, which vanishes
    exponentially. Valid only when ``N p_min >> 1``.
    """
    n = check("n", n, Integer(1))
    p = np.asarray(p, dtype=float)
    p = _probabilities(p, p.size)
    p = p[p > 0]
    unseen = float(np.sum(np.exp(n * np.log1p(-np.minimum(p, 1.0 - 1e-300)))))
    value = (1.0 - np.sum(1.0 / p)) / (12.0 * n**2) - unseen / (2.0 * n)
    return float(value) / math.log(_check_base(base))


def entropy_difference_bound(n, base: float = 2.0) -> float:
    """Largest change of the plug-in entropy when one of N samples is changed.

    Moving one sample from bin ``a`` to bin ``b`` changes ``N Ĥ = N log N - sum_i f(n_i)``
    (``f(n) = n log n``) by ``g(n_a - 1) - g(n_b)``, with ``g(k) = f(k+1) - f(k)`` increasing and
    ``0 <= n_a - 1, n_b <= N - 1``. So

    ``c_N = g(N-1)/N = (N log N - (N-1) log(N-1)) / N = (log N + (N-1) log(N/(N-1))) / N``,

    attained when all samples are in one bin. ``c_N < (log N + 1)/N``, and ``c_N <= 2 log(N)/N``
    for ``N >= 3`` — the constant of [AntosKontoyiannis2001]_. It is *larger* than ``log(N)/N``,
    so a McDiarmid tail written with ``(log N)²`` alone is not justified at finite N.

    Returns
    -------
    float
        ``c_N`` in units of ``base``.
    """
    n = check("n", n, Integer(1))
    if n == 1:
        return 0.0
    value = (math.log(n) + (n - 1) * math.log1p(1.0 / (n - 1))) / n  # no cancellation at large N
    return value / math.log(_check_base(base))


def mi_difference_bound(n, base: float = 2.0) -> float:
    """Largest change of the plug-in MI when one of N pairs is changed: ``2 c_N``.

    With ``f``, ``g`` as in :func:`entropy_difference_bound`,
    ``N Î = sum_ij f(n_ij) - sum_i f(n_i.) - sum_j f(n_.j) + f(N)``. Changing the pair ``(a, b)`` to
    ``(a', b')`` with ``a != a'`` and ``b != b'`` changes ``N Î`` by

    ``[g(n_a.-1) - g(n_ab-1)] + g(n_.b-1) + [g(n_a'b') - g(n_a'.)] - g(n_.b')``.

    Since ``n_ab <= n_a.`` and ``n_a'b' <= n_a'.``, the first bracket is in ``[0, g(N-1)]``, the
    third in ``[-g(N-1), 0]``, and the lone terms in ``[0, g(N-1)]`` and ``[-g(N-1), 0]``; so the
    change lies in ``[-2 g(N-1), 2 g(N-1)]``. If only one coordinate changes (say ``a = a'``)
    the change is ``[g(n_.b-1) - g(n_ab-1)] + [g(n_ab') - g(n_.b')]``, within ``±g(N-1)``. Hence
    ``|ΔÎ| <= 2 c_N`` (the factor :data:`MI_DIFFERENCE_FACTOR`), better than the ``3 c_N`` of
    bounding the three entropies separately, and asymptotically tight (``n_a. ≈ n_.b ≈ N/2``,
    ``n_ab = 1`` gives ``≈ 2 log(N)/N``).

    Returns
    -------
    float
        ``2 c_N`` in units of ``base``.
    """
    return MI_DIFFERENCE_FACTOR * entropy_difference_bound(n, base)


_DIFFERENCE_FACTORS = {"entropy": 1.0, "mutual_information": MI_DIFFERENCE_FACTOR}


def concentration_tail(n, epsilon, base: float = 2.0, statistic: str = "entropy", two_sided: bool = True):
    """Prop. 6: McDiarmid's tail bound for the plug-in entropy (or MI) around its mean.

    ``P(|Ĥ - E[Ĥ]| >= ε) <= 2 exp(-2 ε² / (N c²))`` [McDiarmid1989]_, [AntosKontoyiannis2001]_,
    [Paninski2003]_, with ``c`` the bounded difference: ``c_N``
    (:func:`entropy_difference_bound`) for ``Ĥ`` and ``2 c_N`` (:func:`mi_difference_bound`)
    for ``Î``. Since ``c_N ≈ (log N + 1)/N`` the exponent is ``≈ -2 N ε² / (log N + 1)²``; the
    proposal's ``-2 N ε² / (log N)²`` is its large-N form (see :func:`entropy_difference_bound`).
    Distribution-free (any ``p``, any number of bins), iid samples.

    Parameters
    ----------
    n : int
        Sample size N.
    epsilon : float or array_like
        Deviation, in units of ``base``.
    base : float
        Units of ``epsilon`` (2: bits).
    statistic : {"entropy", "mutual_information"}
        Which plug-in estimate.
    two_sided : bool
        ``P(|Ĥ - EĤ| >= ε)`` (factor 2) or one-sided ``P(Ĥ - EĤ >= ε)``.

    Returns
    -------
    float or numpy.ndarray
        The bound, capped at 1.
    """
    n = check("n", n, Integer(1))
    try:
        factor = _DIFFERENCE_FACTORS[statistic]
    except KeyError:
        raise ValueError(f"unknown statistic {statistic!r}; valid: {', '.join(_DIFFERENCE_FACTORS)}") from None
    eps = np.asarray(epsilon, dtype=float) * math.log(_check_base(base))
    if np.any(~np.isfinite(eps)) or np.any(eps < 0):
        raise InputError(f"epsilon must be finite and >= 0, got {epsilon!r}")
    c = factor * entropy_difference_bound(n, base=math.e)
    with np.errstate(divide="ignore"):
        exponent = np.where(eps > 0, -2.0 * eps**2 / (n * c**2) if c > 0 else -np.inf, 0.0)
    value = np.minimum((2.0 if two_sided else 1.0) * np.exp(exponent), 1.0)
    return float(value) if value.ndim == 0 else value


def _p_star_nats(n: int, a_nats: np.ndarray, n_x: int, n_y: int) -> np.ndarray:
    bias = math.log1p((n_x * n_y - 1) / n)
    c = mi_difference_bound(n, base=math.e)
    excess = a_nats - bias
    if c == 0:
        return np.where(excess > 0, 0.0, 1.0)
    return np.where(excess > 0, np.exp(-2.0 * np.maximum(excess, 0.0) ** 2 / (n * c**2)), 1.0)


P_STAR_FORMS = ("corrected", "proposal")
"""Forms of :func:`p_star`: ``"corrected"`` (default, derived here) and ``"proposal"`` (as the
proposal this project started from printed it)."""
DEPRECATED_P_STAR_FORMS = {"seed": "proposal"}
"""Old names of :data:`P_STAR_FORMS`, still accepted with a :class:`DeprecationWarning`."""


def _p_star_proposal(n: int, a_bits: np.ndarray) -> np.ndarray:
    """The proposal's printed ``6 exp(-N (a/3)² / (2 log₂² N))`` with ``a`` in bits, uncapped."""
    if a_bits.ndim == 0:  # the scalar through math.exp, bit for bit the printed formula
        return np.asarray(6.0 * math.exp(-n * (float(a_bits) / 3.0) ** 2 / (2.0 * math.log2(n) ** 2)))
    return 6.0 * np.exp(-n * (a_bits / 3.0) ** 2 / (2.0 * math.log2(n) ** 2))


def p_star(n, a, n_x: int = 2, n_y: int = 2, base: float = 2.0, form: str = "corrected"):
    """Prop. 7: bound on ``P(Î >= a)`` for the plug-in MI of N iid pairs of *independent* X, Y.

    Under independence ``I = 0``, so by :func:`mi_bias_bound` (Prop. 3 for the three entropies)
    ``E[Î] <= b_N = log(1 + (k_x k_y - 1)/N)``. ``Î`` has bounded differences ``2 c_N``
    (:func:`mi_difference_bound`), and McDiarmid's one-sided inequality gives, for ``a > b_N``,

    ``P(Î >= a) <= P(Î - E[Î] >= a - b_N) <= exp(-2 (a - b_N)² / (N (2 c_N)²)) = p*(n, a)``,

    and ``p* = 1`` for ``a <= b_N``. So ``p*(N, Î_observed)`` is a valid (very conservative)
    p-value for independence. Assumptions: iid pairs — **not valid for autocorrelated frame data**
    unless N is replaced by an effective sample size; ``k_x``, ``k_y`` the numbers of categories.

    Parameters
    ----------
    n : int
        Sample size N.
    a : float or array_like
        Observed plug-in MI, in units of ``base``.
    n_x, n_y : int
        Category counts of the two variables (default 2 × 2: pass the real ones, e.g. 2 for
        "moved" and the number of delay bins; too small a value makes p* anti-conservative).
    base : float
        Units of ``a`` (2: bits).
    form : {"corrected", "proposal"}
        ``"corrected"`` (default): the bound above. ``"proposal"`` (formerly ``"seed"``, still
        accepted with a :class:`DeprecationWarning`): the proposal's printed
        ``6 exp(-N (a/3)² / (2 log₂² N))`` (``a`` in bits, ``N >= 2``), returned exactly, *not*
        capped at 1. It splits ``a`` equally over the three entropies of ``Î`` (union bound, a
        two-sided McDiarmid tail each, factor ``3 × 2``) with the constant ``2 log₂(N)/N`` and
        treats ``E[Î]`` as 0; under independence ``0 <= E[Î] <= b_N``, so near ``a ≈ b_N`` it
        can be below the true tail probability. It ignores ``n_x`` and ``n_y``. Compared side by
        side in ``docs/information.md``.

    Returns
    -------
    float or numpy.ndarray
        ``p*``: in [0, 1] for the corrected form; the proposal's form can exceed 1.

    Raises
    ------
    InputError
        For an unknown ``form`` (the message lists the valid ones), ``n < 2`` with the
        proposal's form, non-finite ``a``.
    """
    if form in DEPRECATED_P_STAR_FORMS:
        import warnings

        warnings.warn(f"p_star(form={form!r}) is now form={DEPRECATED_P_STAR_FORMS[form]!r}",
                      DeprecationWarning, stacklevel=2)
        form = DEPRECATED_P_STAR_FORMS[form]
    if form not in P_STAR_FORMS:
        raise InputError(f"unknown p* form {form!r}; valid: {', '.join(P_STAR_FORMS)}")
    n = check("n", n, Integer(1))
    n_x = check("n_x", n_x, Integer(1))
    n_y = check("n_y", n_y, Integer(1))
    a_nats = np.asarray(a, dtype=float) * math.log(_check_base(base))
    if np.any(~np.isfinite(a_nats)):
        raise InputError(f"a must be finite, got {a!r}")
    if form == "proposal":
        if n < 2:
            raise InputError(f"the proposal's p* divides by log2(N)^2 and needs N >= 2, got {n}")
        value = _p_star_proposal(n, np.asarray(a, dtype=float) * (math.log(_check_base(base)) / math.log(2.0)))
    else:
        value = _p_star_nats(n, a_nats, n_x, n_y)
    return float(value) if value.ndim == 0 else value


def n_for_p_star(a, alpha, n_x: int = 2, n_y: int = 2, base: float = 2.0) -> int:
    """Smallest sample size N with ``p*(N, a) < alpha`` (:func:`p_star`, Prop. 7).

    ``p*`` is non-increasing in N for ``N >= 3`` (both ``b_N`` and ``N c_N²`` decrease), so the
    answer is found by doubling and then bisection; ``N = 1, 2`` are checked directly.

    Parameters
    ----------
    a : float
        MI to certify, ``> 0``, in units of ``base``.
    alpha : float
        Significance level in (0, 1).
    n_x, n_y, base
        As in :func:`p_star`.

    Returns
    -------
    int
        The sample size.
    """
    a = check("a", a, Real(0.0, None, closed="neither"))
    alpha = check("alpha", alpha, LEVEL)
    n_x = check("n_x", n_x, Integer(1))
    n_y = check("n_y", n_y, Integer(1))
    a_nats = float(a) * math.log(_check_base(base))

    def certified(n: int) -> bool:
        return float(_p_star_nats(n, np.asarray(a_nats), n_x, n_y)) < alpha

    for n in range(1, _N_SEARCH_START):
        if certified(n):
            return n
    low, high = _N_SEARCH_START - 1, _N_SEARCH_START  # certified(low) is False
    while not certified(high):
        low, high = high, 2 * high
        if high > _N_SEARCH_LIMIT:
            raise ValueError(f"no sample size below 2**62 certifies a = {a} at alpha = {alpha}")
    while high - low > 1:
        middle = (low + high) // 2
        if certified(middle):
            high = middle
        else:
            low = middle
    return high


def min_certifiable_mi(n, alpha, n_x: int = 2, n_y: int = 2, base: float = 2.0) -> float:
    """Smallest observed plug-in MI that ``p*`` (Prop. 7) certifies at level ``alpha`` with N pairs.

    Solving ``p*(N, a) = alpha`` gives ``a = b_N + 2 c_N sqrt(N log(1/alpha) / 2)``; any larger
    ``a`` has ``p* < alpha``. Values above ``log min(k_x, k_y)`` (the largest possible MI) mean
    that N is too small to certify anything.

    Returns
    -------
    float
        The threshold in units of ``base``.
    """
    n = check("n", n, Integer(1))
    alpha = check("alpha", alpha, LEVEL)
    n_x = check("n_x", n_x, Integer(1))
    n_y = check("n_y", n_y, Integer(1))
    bias = math.log1p((n_x * n_y - 1) / n)
    c = mi_difference_bound(n, base=math.e)
    threshold = bias + c * math.sqrt(n * math.log(1.0 / alpha) / 2.0)
    return threshold / math.log(_check_base(base))
