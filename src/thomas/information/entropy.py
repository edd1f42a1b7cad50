"""Entropy estimators on count vectors (histograms), one histogram or many at once.

Every estimator works on a 2-D array of counts, one histogram per row, without a Python loop over
rows: a self-detector estimates the entropies of many features and of all circular shifts at once.
:func:`entropy` is the entry point; estimators are looked up by name in :data:`ESTIMATORS`.

Notation: a histogram has ``K`` bins (the row length) with counts ``n_i`` summing to ``N``;
``p̂_i = n_i / N``; ``m̂`` is the number of non-empty bins. All estimators compute in nats;
:func:`entropy` converts to the requested ``base`` (bits by default).

References
----------
.. [Miller1955] G. A. Miller, "Note on the bias of information estimates", in *Information Theory
   in Psychology*, Free Press, 1955, pp. 95-100.
.. [Efron1981] B. Efron and C. Stein, "The jackknife estimate of variance", *Ann. Statist.* 9
   (1981) 586-596; for entropy: S. Zahl, *Ecology* 58 (1977) 907-913.
.. [ChaoShen2003] A. Chao and T.-J. Shen, "Nonparametric estimation of Shannon's index of
   diversity when there are unseen species in sample", *Environ. Ecol. Stat.* 10 (2003) 429-443.
.. [Grassberger2003] P. Grassberger, "Entropy estimates from insufficient samplings",
   arXiv:physics/0307138 (2003, rev. 2008), eq. (35).
.. [NSB2002] I. Nemenman, F. Shafee and W. Bialek, "Entropy and inference, revisited", *NIPS 14*
   (2002); I. Nemenman, W. Bialek and R. de Ruyter van Steveninck, *Phys. Rev. E* 69 (2004) 056111.
.. [Grassberger1988] P. Grassberger, "Finite sample corrections to entropy and dimension
   estimates", *Phys. Lett. A* 128 (1988) 369-373.
.. [HausserStrimmer2009] J. Hausser and K. Strimmer, "Entropy inference and the James-Stein
   estimator, with application to nonlinear gene association networks", *J. Mach. Learn. Res.*
   10 (2009) 1469-1484.
.. [Zhang2012] Z. Zhang, "Entropy estimation in Turing's perspective", *Neural Comput.* 24
   (2012) 1368-1389; the identity with ``ψ(N) - (1/N) sum n_i ψ(n_i)``: T. Schürmann, "A note on
   entropy estimation", *Neural Comput.* 27 (2015) 2097-2106.
.. [Bonachela2008] J. A. Bonachela, H. Hinrichsen and M. A. Muñoz, "Entropy estimates of small
   data sets", *J. Phys. A* 41 (2008) 202001.
.. [ChaoWangJost2013] A. Chao, Y. T. Wang and L. Jost, "Entropy and the species accumulation
   curve: a novel entropy estimator via discovery rates of new species", *Methods Ecol. Evol.* 4
   (2013) 1091-1100.
.. [VuYuKass2007] V. Q. Vu, B. Yu and R. E. Kass, "Coverage-adjusted entropy estimation",
   *Stat. Med.* 26 (2007) 4039-4060.
.. [WolpertWolf1995] D. H. Wolpert and D. R. Wolf, "Estimating functions of probability
   distributions from a finite set of samples", *Phys. Rev. E* 52 (1995) 6841-6854.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np
from scipy.special import digamma, gammaln, xlogy

from thomas.errors import InputError
from thomas.registry import Registry

__all__ = [
    "ESTIMATORS",
    "EntropyEstimator",
    "PluginEstimator",
    "MillerMadowEstimator",
    "JackknifeEstimator",
    "ChaoShenEstimator",
    "GrassbergerEstimator",
    "Grassberger1988Estimator",
    "NSBEstimator",
    "JamesSteinEstimator",
    "ZhangEstimator",
    "BonachelaEstimator",
    "ChaoWangJostEstimator",
    "DirichletEstimator",
    "CoverageEstimator",
    "DIRICHLET_PRIORS",
    "entropy",
    "get_estimator",
    "validate_counts",
    "nats_to_base",
    "trigamma",
]


def validate_counts(counts, *, name: str = "counts") -> np.ndarray:
    """Check a count vector or a stack of count vectors and return it as float64, 2-D.

    Parameters
    ----------
    counts : array_like, shape (k,) or (n, k)
        Non-negative integer counts (integer, boolean or integral float dtype).
    name : str
        What to call the array in error messages.

    Returns
    -------
    numpy.ndarray of float64, shape (n, k)
        The counts, one histogram per row (a 1-D input becomes one row).

    Raises
    ------
    InputError
        (a ``ValueError``) if the array is empty, not 1-D/2-D, non-numeric, contains NaN/inf,
        negative or non-integer values, or has a row whose total is zero. The message names the
        first offending entry.
    """
    array = np.asarray(counts)
    if array.dtype == object or not (
        np.issubdtype(array.dtype, np.number) or array.dtype == np.bool_
    ):
        raise InputError(f"{name} must be numeric counts, got dtype {array.dtype}")
    if np.issubdtype(array.dtype, np.complexfloating):
        raise InputError(f"{name} must be real counts, got dtype {array.dtype}")
    if array.ndim not in (1, 2):
        raise InputError(f"{name} must be 1-D (one histogram) or 2-D (one per row), got shape {array.shape}")
    if array.size == 0:
        raise InputError(f"{name} is empty (shape {array.shape}); a histogram needs at least one bin")
    rows = np.atleast_2d(array)
    values = rows.astype(np.float64, copy=False)
    if np.issubdtype(array.dtype, np.floating):
        bad = ~np.isfinite(values)
        if bad.any():
            raise InputError(f"{name}{_where(bad, array.ndim)} is {rows[_first(bad)]}, not a finite count")
        bad = values != np.round(values)
        if bad.any():
            raise InputError(f"{name}{_where(bad, array.ndim)} = {rows[_first(bad)]} is not an integer count")
    bad = values < 0
    if bad.any():
        raise InputError(f"{name}{_where(bad, array.ndim)} = {rows[_first(bad)]} is negative")
    totals = values.sum(axis=1)
    if (totals == 0).any():
        row = int(np.flatnonzero(totals == 0)[0])
        where = f" row {row}" if array.ndim == 2 else ""
        raise InputError(f"{name}{where} has no observations (all counts are zero): entropy undefined")
    return np.ascontiguousarray(values)


def _first(mask: np.ndarray) -> tuple[int, ...]:
    return tuple(int(i) for i in np.argwhere(mask)[0])


def _where(mask: np.ndarray, ndim: int) -> str:
    row, column = _first(mask)
    return f"[{column}]" if ndim == 1 else f"[{row}, {column}]"


def nats_to_base(values, base: float):
    """Convert entropies or informations from nats to units of ``base`` (2: bits, e: nats)."""
    return values / math.log(_check_base(base))


def _check_base(base: float) -> float:
    base = float(base)
    if not (math.isfinite(base) and base > 0 and base != 1.0):
        raise InputError(f"base must be a positive number other than 1 (2: bits, e: nats), got {base}")
    return base


_TRIGAMMA_ASYMPTOTIC_FROM = 10.0
"""Below this argument :func:`trigamma` recurses upward; above, its asymptotic series has relative
error < 1e-13."""


def trigamma(x: np.ndarray) -> np.ndarray:
    """ψ₁(x), the trigamma function, for ``x > 0``, elementwise.

    ``scipy.special.polygamma(1, x)`` goes through the Hurwitz zeta function and dominated the NSB
    estimator's run time (about 20x slower). Here: the recurrence ``ψ₁(x) = ψ₁(x+1) + 1/x²`` up to
    ``x >= 10``, then the asymptotic series ``1/x + 1/(2x²) + sum_k B_2k / x^(2k+1)``
    (Abramowitz & Stegun 6.4.12), accurate to about 1e-13 relative (tested against scipy).
    """
    x = np.array(x, dtype=np.float64)
    result = np.zeros_like(x)
    for _ in range(int(_TRIGAMMA_ASYMPTOTIC_FROM)):
        small = x < _TRIGAMMA_ASYMPTOTIC_FROM
        if not small.any():
            break
        result += np.where(small, 1.0 / np.where(small, x, 1.0) ** 2, 0.0)
        x = np.where(small, x + 1.0, x)
    inverse = 1.0 / x
    inverse2 = inverse * inverse
    series = inverse2 * (1 / 6 - inverse2 * (1 / 30 - inverse2 * (1 / 42 - inverse2 * (1 / 30 - inverse2 * 5 / 66))))
    return result + inverse + inverse2 / 2.0 + inverse * series


class EntropyEstimator(ABC):
    """An estimator of Shannon entropy from counts.

    Subclasses implement :meth:`nats` on validated input; :func:`entropy` does validation and unit
    conversion. Estimators are stateless and vectorised over rows.
    """

    name: ClassVar[str]
    """Registry key, as passed to :func:`entropy`."""

    @abstractmethod
    def nats(self, counts: np.ndarray) -> np.ndarray:
        """Entropy estimates in nats.

        Parameters
        ----------
        counts : numpy.ndarray of float64, shape (n, k)
            Validated counts (non-negative integers, every row total > 0).

        Returns
        -------
        numpy.ndarray of float64, shape (n,)
        """

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


def _plugin_nats(counts: np.ndarray, totals: np.ndarray) -> np.ndarray:
    """``log N - (1/N) sum_i n_i log n_i``, the plug-in entropy, per row (nats)."""
    value = np.log(totals) - xlogy(counts, counts).sum(axis=1) / totals
    return np.maximum(value, 0.0)


class PluginEstimator(EntropyEstimator):
    """Plug-in (maximum-likelihood) entropy ``-sum_i p̂_i log p̂_i``.

    Biased downward: ``-log(1 + (K-1)/N) <= E[Ĥ] - H <= 0`` (:func:`thomas.information.bounds.
    mle_bias_bound`).
    """

    name = "plugin"

    def nats(self, counts: np.ndarray) -> np.ndarray:
        return _plugin_nats(counts, counts.sum(axis=1))


class MillerMadowEstimator(EntropyEstimator):
    """Miller–Madow: plug-in plus ``(m̂ - 1) / (2N)``, with ``m̂`` the non-empty bins [Miller1955]_.

    Removes the leading ``-(m-1)/(2N)`` term of the plug-in bias when every bin is well sampled
    (:func:`thomas.information.bounds.miller_madow_bias_bound`).
    """

    name = "miller_madow"

    def nats(self, counts: np.ndarray) -> np.ndarray:
        totals = counts.sum(axis=1)
        observed_bins = (counts > 0).sum(axis=1)
        return _plugin_nats(counts, totals) + (observed_bins - 1) / (2.0 * totals)


class JackknifeEstimator(EntropyEstimator):
    """Leave-one-out jackknife of the plug-in entropy, in closed form from the counts.

    ``Ĥ_JK = N Ĥ - (N-1)/N sum_j Ĥ_{-j}``, where ``Ĥ_{-j}`` is the plug-in entropy without
    sample ``j`` [Efron1981]_. Removing one sample from bin ``i`` gives
    ``Ĥ_{-i} = log(N-1) - (S - n_i log n_i + (n_i-1) log(n_i-1)) / (N-1)`` with
    ``S = sum_i n_i log n_i``, and ``n_i`` samples share that value, so no resampling loop is
    needed. With ``N = 1`` there is nothing to leave out: the estimate is the plug-in value 0.
    """

    name = "jackknife"

    def nats(self, counts: np.ndarray) -> np.ndarray:
        totals = counts.sum(axis=1)
        plugin = _plugin_nats(counts, totals)
        single = totals < 2
        reduced = np.where(single, 2.0, totals) - 1.0  # N-1, kept >= 1 where N = 1 (unused)
        s = xlogy(counts, counts).sum(axis=1)
        minus_one = np.maximum(counts - 1.0, 0.0)
        leave_out = np.log(reduced)[:, None] - (
            s[:, None] - xlogy(counts, counts) + xlogy(minus_one, minus_one)
        ) / reduced[:, None]
        mean_leave_out = (counts * leave_out).sum(axis=1) / totals
        jackknife = totals * plugin - (totals - 1.0) * mean_leave_out
        # H_JK >= Ĥ (plug-in entropy is concave and the leave-one-out p̂'s average to p̂); the
        # maximum only removes rounding error.
        return np.where(single, plugin, np.maximum(jackknife, plugin))


class ChaoShenEstimator(EntropyEstimator):
    """Chao–Shen coverage-adjusted Horvitz–Thompson entropy [ChaoShen2003]_.

    ``Ĉ = 1 - f_1/N`` (Good–Turing sample coverage, ``f_1`` singletons), ``p̃_i = Ĉ p̂_i`` and
    ``Ĥ = -sum_i p̃_i log p̃_i / (1 - (1 - p̃_i)^N)``. When every observation is a singleton
    (``f_1 = N``) the coverage would be 0; as in Chao and Shen's software ``f_1`` is then taken as
    ``N - 1``, so the estimate stays finite.
    """

    name = "chao_shen"

    def nats(self, counts: np.ndarray) -> np.ndarray:
        totals = counts.sum(axis=1)
        singletons = (counts == 1).sum(axis=1).astype(np.float64)
        singletons = np.where(singletons == totals, totals - 1.0, singletons)
        coverage = 1.0 - singletons / totals
        adjusted = coverage[:, None] * counts / totals[:, None]
        with np.errstate(divide="ignore"):  # p̃ = 1 (one bin, no singletons): log1p(-1) = -inf
            inclusion = -np.expm1(totals[:, None] * np.log1p(-adjusted))  # 1 - (1 - p̃)^N
        terms = np.divide(
            -xlogy(adjusted, adjusted), inclusion, out=np.zeros_like(adjusted), where=counts > 0
        )
        return np.maximum(terms.sum(axis=1), 0.0)


class GrassbergerEstimator(EntropyEstimator):
    """Grassberger (2003) estimator ``log N - (1/N) sum_i n_i G(n_i)`` [Grassberger2003]_.

    ``G(n) = ψ(n) + (1/2) (-1)^n (ψ((n+1)/2) - ψ(n/2))`` (ψ the digamma function), which replaces
    ``log n`` of the plug-in formula and reduces the bias for small counts; empty bins contribute 0.
    The raw value can be slightly negative when almost all counts are in one bin (e.g. ``[2]``
    gives ``log 2 - G(2) ≈ -0.037`` nats); since ``H >= 0`` it is clipped at 0. For odd ``n`` a
    single occupied bin gives a small positive value (``≈ 1/n`` nats), not 0.
    """

    name = "grassberger"

    def nats(self, counts: np.ndarray) -> np.ndarray:
        totals = counts.sum(axis=1)
        safe = np.where(counts > 0, counts, 1.0)
        sign = np.where(np.mod(safe, 2.0) == 0, 1.0, -1.0)
        g = digamma(safe) + 0.5 * sign * (digamma((safe + 1.0) / 2.0) - digamma(safe / 2.0))
        return np.maximum(np.log(totals) - (counts * g).sum(axis=1) / totals, 0.0)


class NSBEstimator(EntropyEstimator):
    """Nemenman–Shafee–Bialek posterior-mean entropy with ``K`` = the row length [NSB2002]_.

    Counts are modelled as multinomial with a symmetric Dirichlet(β) prior on the ``K`` bin
    probabilities. For fixed β the posterior mean entropy is [WolpertWolf1995]_
    ``E[H | n, β] = ψ(N + Kβ + 1) - sum_i (n_i + β)/(N + Kβ) ψ(n_i + β + 1)``. NSB mixes over β with
    the prior ``p(β) ∝ dξ/dβ = K ψ₁(Kβ + 1) - ψ₁(β + 1)``, which makes the *prior* on the entropy
    ``ξ(β) = ψ(Kβ + 1) - ψ(β + 1)`` uniform on ``[0, log K]``; the evidence is
    ``p(n | β) = Γ(Kβ)/Γ(N + Kβ) prod_i Γ(n_i + β)/Γ(β)``.

    The one-dimensional integral over ``u = log β`` is done by the trapezoidal rule, first on a
    coarse grid over ``β ∈ [1e-8, 1e8]``, then on a fine grid around each row's posterior mode
    (where the log integrand is within :attr:`LOG_WINDOW` of its maximum), all rows at once.
    Sums over bins run over the distinct count values of the chunk weighted by how many bins hold
    each, which is what makes many large histograms affordable. ``K = 1`` gives 0.

    Parameters
    ----------
    coarse_points, fine_points : int
        Grid sizes of the two passes.
    max_cells : int
        Rows are processed in chunks so that ``rows * points * K`` stays below this (memory).
        Cost is ``O(rows * (coarse_points + fine_points) * min(K, distinct counts))`` special
        function evaluations.
    """

    name = "nsb"
    LOG_BETA_RANGE = (math.log(1e-8), math.log(1e8))
    LOG_WINDOW = 40.0  # nats of log-integrand below the mode that the fine grid still covers

    def __init__(self, *, coarse_points: int = 161, fine_points: int = 121, max_cells: int = 4_000_000):
        self.coarse_points = coarse_points
        self.fine_points = fine_points
        self.max_cells = max_cells

    def __repr__(self) -> str:
        return (
            f"NSBEstimator(coarse_points={self.coarse_points}, fine_points={self.fine_points}, "
            f"max_cells={self.max_cells})"
        )

    def nats(self, counts: np.ndarray) -> np.ndarray:
        rows, bins = counts.shape
        if bins == 1:
            return np.zeros(rows)
        chunk = max(1, self.max_cells // (max(self.coarse_points, self.fine_points) * bins))
        return np.concatenate(
            [self._nats_chunk(counts[start : start + chunk]) for start in range(0, rows, chunk)]
        )

    @staticmethod
    def _count_profile(counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Values and multiplicities, (rows, J) each, with sum_j w_j f(v_j) = sum_i f(n_i).

        Bins with equal counts share every term, so when the chunk has fewer distinct count
        values than bins, each row is summarised by how many of its bins hold each value.
        """
        rows, bins = counts.shape
        distinct = np.unique(counts)
        if distinct.size >= bins:
            return counts, np.ones_like(counts)
        index = np.searchsorted(distinct, counts) + distinct.size * np.arange(rows)[:, None]
        weights = np.bincount(index.ravel(), minlength=rows * distinct.size).reshape(rows, distinct.size)
        return np.broadcast_to(distinct, (rows, distinct.size)), weights.astype(np.float64)

    def _log_integrand(self, profile, bins: int, totals: np.ndarray, log_beta: np.ndarray) -> np.ndarray:
        """log[p(n | β) p(β) β] on a grid; ``log_beta`` shape (rows, points) -> (rows, points)."""
        values, weights = profile
        beta = np.exp(log_beta)
        kbeta = bins * beta
        # sum_i [lnΓ(n_i + β) - lnΓ(β)], zero for empty bins.
        if log_beta.strides[0] == 0 and values.strides[0] == 0:  # one grid, one set of values
            shared = gammaln(values[0][None, :] + beta[0][:, None]) - gammaln(beta[0])[:, None]
            bin_terms = weights @ shared.T  # (rows, J) @ (J, points)
        else:
            per_value = gammaln(values[:, None, :] + beta[:, :, None]) - gammaln(beta)[:, :, None]
            bin_terms = np.einsum("rgj,rj->rg", per_value, weights)
        log_evidence = gammaln(kbeta) - gammaln(totals + kbeta) + bin_terms
        prior = bins * trigamma(kbeta + 1.0) - trigamma(beta + 1.0)
        return log_evidence + np.log(np.maximum(prior, np.finfo(float).tiny)) + log_beta

    @staticmethod
    def _posterior_mean_entropy(profile, bins: int, totals: np.ndarray, log_beta: np.ndarray) -> np.ndarray:
        """E[H | n, β] on a grid; (rows, points)."""
        values, weights = profile
        beta = np.exp(log_beta)
        concentration = totals + bins * beta
        shifted = values[:, None, :] + beta[:, :, None]
        weighted = np.einsum("rgj,rj->rg", shifted * digamma(shifted + 1.0), weights)
        return digamma(concentration + 1.0) - weighted / concentration

    def _nats_chunk(self, counts: np.ndarray) -> np.ndarray:
        rows, bins = counts.shape
        totals = counts.sum(axis=1)[:, None]
        profile = self._count_profile(counts)
        low, high = self.LOG_BETA_RANGE
        coarse = np.broadcast_to(np.linspace(low, high, self.coarse_points), (rows, self.coarse_points))
        log_weight = self._log_integrand(profile, bins, totals, coarse)
        peak = log_weight.max(axis=1, keepdims=True)
        inside = log_weight >= peak - self.LOG_WINDOW
        step = (high - low) / (self.coarse_points - 1)
        first = np.argmax(inside, axis=1)
        last = self.coarse_points - 1 - np.argmax(inside[:, ::-1], axis=1)
        start = np.maximum(coarse[np.arange(rows), first] - step, low)
        stop = np.minimum(coarse[np.arange(rows), last] + step, high)
        fraction = np.linspace(0.0, 1.0, self.fine_points)
        fine = start[:, None] + (stop - start)[:, None] * fraction[None, :]
        log_weight = self._log_integrand(profile, bins, totals, fine)
        weight = np.exp(log_weight - log_weight.max(axis=1, keepdims=True))
        values = self._posterior_mean_entropy(profile, bins, totals, fine)
        spacing = np.diff(fine, axis=1)
        numerator = (0.5 * (weight[:, 1:] * values[:, 1:] + weight[:, :-1] * values[:, :-1]) * spacing).sum(axis=1)
        denominator = (0.5 * (weight[:, 1:] + weight[:, :-1]) * spacing).sum(axis=1)
        return np.clip(numerator / denominator, 0.0, math.log(bins))


class Grassberger1988Estimator(EntropyEstimator):
    """Grassberger (1988): ``log N - (1/N) sum_i n_i [ψ(n_i) + (-1)^{n_i} / (n_i + 1)]`` [Grassberger1988]_.

    The earlier of Grassberger's two corrections (``grassberger`` is the 2003 one); empty bins
    contribute 0. Clipped at 0 (``H >= 0``); one occupied bin gives a small non-zero value.
    """

    name = "grassberger_1988"

    def nats(self, counts: np.ndarray) -> np.ndarray:
        totals = counts.sum(axis=1)
        safe = np.where(counts > 0, counts, 1.0)
        sign = np.where(np.mod(safe, 2.0) == 0, 1.0, -1.0)
        g = digamma(safe) + sign / (safe + 1.0)
        return np.maximum(np.log(totals) - (counts * g).sum(axis=1) / totals, 0.0)


class JamesSteinEstimator(EntropyEstimator):
    """James–Stein shrinkage of the frequencies towards the uniform ``1/K`` [HausserStrimmer2009]_.

    ``p̃_i = λ/K + (1 - λ) p̂_i`` with the data-driven intensity
    ``λ = (1 - sum p̂_i²) / ((N - 1) sum (1/K - p̂_i)²)``, clipped to [0, 1] (``λ = 1`` for
    ``N = 1`` or ``p̂`` already uniform), then the plug-in entropy of ``p̃``. ``K`` is the row
    length: empty bins count (pad with zero bins for categories not seen).
    """

    name = "james_stein"

    def nats(self, counts: np.ndarray) -> np.ndarray:
        bins = counts.shape[1]
        totals = counts.sum(axis=1)
        frequencies = counts / totals[:, None]
        spread = ((1.0 / bins - frequencies) ** 2).sum(axis=1)
        variance = (1.0 - (frequencies**2).sum(axis=1)) / np.maximum(totals - 1.0, 1.0)
        degenerate = (totals <= 1.0) | (spread == 0.0)
        intensity = np.where(degenerate, 1.0, np.clip(variance / np.where(spread > 0, spread, 1.0), 0.0, 1.0))
        shrunk = intensity[:, None] / bins + (1.0 - intensity[:, None]) * frequencies
        return np.maximum(-xlogy(shrunk, shrunk).sum(axis=1), 0.0)


class ZhangEstimator(EntropyEstimator):
    """Zhang (2012) estimator in Turing's perspective, in closed form ``ψ(N) - (1/N) sum_i n_i ψ(n_i)``.

    Zhang's ``Ĥ_z = sum_{v=1}^{N-1} (1/v) N^{v+1} (N-v-1)!/N! sum_i p̂_i prod_{j=0}^{v-1}
    (1 - p̂_i - j/N)`` [Zhang2012]_ is identically ``sum_i (n_i/N) (ψ(N) - ψ(n_i))`` (Schürmann
    2015; the tests check the identity against the sum as printed). Its bias decays exponentially
    in N for a finite alphabet. Empty bins contribute 0; ``>= 0``.
    """

    name = "zhang"

    def nats(self, counts: np.ndarray) -> np.ndarray:
        totals = counts.sum(axis=1)
        safe = np.where(counts > 0, counts, 1.0)
        terms = counts * (digamma(totals)[:, None] - digamma(safe))  # >= 0 bin by bin, 0 for n_i = N
        return np.maximum(terms, 0.0).sum(axis=1) / totals


class BonachelaEstimator(EntropyEstimator):
    """Bonachela, Hinrichsen and Muñoz (2008) "balanced" estimator for small data sets [Bonachela2008]_.

    ``Ĥ = 1/(N+2) sum_i (n_i + 1) sum_{j = n_i + 2}^{N + 2} 1/j
    = 1/(N+2) sum_i (n_i + 1) [ψ(N + 3) - ψ(n_i + 2)]``, the sum over all ``K`` bins of the row
    (empty bins contribute ``(ψ(N+3) - ψ(2))/(N+2)`` each, so ``K`` matters as for NSB).
    """

    name = "bonachela"

    def nats(self, counts: np.ndarray) -> np.ndarray:
        totals = counts.sum(axis=1)
        inner = digamma(totals + 3.0)[:, None] - digamma(counts + 2.0)
        return ((counts + 1.0) * inner).sum(axis=1) / (totals + 2.0)


class ChaoWangJostEstimator(EntropyEstimator):
    """Chao, Wang and Jost (2013) estimator via the discovery rate of new species [ChaoWangJost2013]_.

    ``Ĥ = sum_{1 <= n_i <= N-1} (n_i/N) (ψ(N) - ψ(n_i))
    + (f_1/N) (1 - A)^{1-N} (-log A - sum_{r=1}^{N-1} (1 - A)^r / r)``,
    with ``f_1``, ``f_2`` the numbers of singletons and doubletons and
    ``A = 2 f_2 / ((N-1) f_1 + 2 f_2)`` (``f_2 > 0``), ``2 / ((N-1)(f_1 - 1) + 2)`` (``f_2 = 0 <
    f_1``), 1 (no singletons; the second term is then 0). The first term is Zhang's estimator.

    Numerics: since ``-log A = sum_{r >= 1} (1-A)^r / r``, the bracket is the tail
    ``sum_{r >= N} (1-A)^r / r`` and the second term is ``(f_1/N) S`` with
    ``S = sum_{m >= 1} b^m / (m + N - 1) = ∫_0^∞ b e^{-N s} / (A + b (1 - e^{-s})) ds``,
    ``b = 1 - A``. The integral is evaluated with the trapezoidal rule in ``w = log s`` over
    :attr:`POINTS` nodes (spectrally accurate for this smooth, doubly exponentially decaying
    integrand), all rows at once. This avoids the overflow of ``(1-A)^{1-N}`` and the
    cancellation inside the printed bracket at large N (tested against 80-digit arithmetic).
    """

    name = "chao_wang_jost"
    POINTS = 1201
    LOG_MARGIN = 40.0  # the grid starts this far (in log s) below min(A, 1/N) and ends at 60/N

    def nats(self, counts: np.ndarray) -> np.ndarray:
        totals = counts.sum(axis=1)
        first = ZhangEstimator().nats(counts)
        singletons = (counts == 1).sum(axis=1).astype(np.float64)
        doubletons = (counts == 2).sum(axis=1).astype(np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):
            a = np.where(
                doubletons > 0,
                2.0 * doubletons / ((totals - 1.0) * singletons + 2.0 * doubletons),
                np.where(singletons > 0, 2.0 / ((totals - 1.0) * (singletons - 1.0) + 2.0), 1.0),
            )
        active = (singletons > 0) & (a < 1.0)
        second = np.zeros_like(totals)
        if active.any():
            n, a_active = totals[active][:, None], a[active][:, None]
            b = 1.0 - a_active
            low = np.log(np.minimum(a_active, 1.0 / n)) - self.LOG_MARGIN
            high = np.log(60.0 / n)
            w = low + (high - low) * np.linspace(0.0, 1.0, self.POINTS)[None, :]
            s = np.exp(w)
            integrand = b * np.exp(-n * s) * s / (a_active - b * np.expm1(-s))
            step = (high - low)[:, 0] / (self.POINTS - 1)
            integral = step * (integrand.sum(axis=1) - 0.5 * (integrand[:, 0] + integrand[:, -1]))
            second[active] = singletons[active] / totals[active] * integral
        return first + second


GOOD_TURING_CONFIDENCE = 1.96
"""Gale and Sampson's switch from Turing's to the smoothed estimate: once they differ by less than
this many standard deviations of Turing's estimate (1.96: 95 %)."""


class CoverageEstimator(EntropyEstimator):
    """Plug-in entropy of Simple Good–Turing frequencies (Gale and Sampson 1995) [GaleSampson1995]_.

    Turing's estimate gives the unseen probability mass ``P_0 = f_1/N`` (one minus the sample
    coverage ``Ĉ = 1 - f_1/N``) and an adjusted count ``r* = (r+1) N_{r+1} / N_r`` for the
    ``N_r`` bins seen ``r`` times. Simple Good–Turing smooths ``N_r`` first: ``Z_r = N_r / (0.5
    (t - q))`` with ``q``, ``t`` the neighbouring observed counts (``t = 2r - q`` for the largest),
    a least-squares line ``log Z_r = a + b log r``, and ``S(r) = exp(a) r^b``; for increasing
    ``r`` it uses Turing's ``r*`` while it differs from the smoothed ``(r+1) S(r+1)/S(r)`` by more
    than :data:`GOOD_TURING_CONFIDENCE` standard deviations
    ``sqrt((r+1)² N_{r+1}/N_r² (1 + N_{r+1}/N_r))`` (and ``N_{r+1} > 0``), the smoothed value
    from then on. The seen bins get ``p_r = (1 - P_0) r* / sum_r N_r r*``; ``P_0`` is shared
    equally by the row's empty bins (``K`` = the row length: pad with zero bins for unseen
    categories), and dropped (the seen bins renormalised) when the row has none. Rows are
    processed one at a time (a regression each).

    References
    ----------
    .. [GaleSampson1995] W. A. Gale and G. Sampson, "Good-Turing frequency estimation without
       tears", *J. Quant. Linguist.* 2 (1995) 217-237; coverage: I. J. Good, *Biometrika* 40
       (1953) 237-264.
    """

    name = "coverage"

    def nats(self, counts: np.ndarray) -> np.ndarray:
        return np.array([self._row(row) for row in counts])

    @staticmethod
    def adjusted_counts(row: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distinct observed counts ``r`` and their Simple Good–Turing ``r*``."""
        values, frequencies = np.unique(row[row > 0], return_counts=True)
        frequencies = frequencies.astype(np.float64)
        previous = np.concatenate([[0.0], values[:-1]])
        following = np.concatenate([values[1:], [2.0 * values[-1] - previous[-1]]])
        z = frequencies / (0.5 * (following - previous))
        if values.size > 1:
            slope, _ = np.polyfit(np.log(values), np.log(z), 1)
        else:
            slope = 0.0  # one distinct count: every seen bin ends up with the same share anyway
        table = dict(zip(values.tolist(), frequencies.tolist()))
        adjusted = np.empty(values.size)
        smoothed_from_here = False
        for index, r in enumerate(values.tolist()):
            smoothed = (r + 1.0) * ((r + 1.0) / r) ** slope
            following_count = table.get(r + 1, 0.0)
            if not smoothed_from_here:
                if following_count == 0.0:
                    smoothed_from_here = True
                else:
                    turing = (r + 1.0) * following_count / table[r]
                    deviation = math.sqrt(
                        (r + 1.0) ** 2 * following_count / table[r] ** 2 * (1.0 + following_count / table[r])
                    )
                    if abs(turing - smoothed) <= GOOD_TURING_CONFIDENCE * deviation:
                        smoothed_from_here = True
                    else:
                        adjusted[index] = turing
            if smoothed_from_here:
                adjusted[index] = smoothed
        return values, adjusted

    def _row(self, row: np.ndarray) -> float:
        total = row.sum()
        values, adjusted = self.adjusted_counts(row)
        frequencies = np.array([np.count_nonzero(row == r) for r in values], dtype=np.float64)
        empty = int(np.count_nonzero(row == 0))
        unseen = float(np.count_nonzero(row == 1)) / total if empty else 0.0
        seen = (1.0 - unseen) * adjusted / (frequencies * adjusted).sum()
        value = -(frequencies * xlogy(seen, seen)).sum()
        if unseen > 0:
            share = unseen / empty
            value -= empty * share * math.log(share)
        return max(float(value), 0.0)


DIRICHLET_PRIORS: dict[str, str] = {
    "jeffreys": "a = 1/2",
    "laplace": "a = 1",
    "perks": "a = 1/K",
    "schurmann_grassberger": "a = 1/K",
    "minimax": "a = sqrt(N)/K",
}
"""Named symmetric Dirichlet priors of :class:`DirichletEstimator` (pseudocount ``a`` per bin)."""


class DirichletEstimator(EntropyEstimator):
    """Plug-in entropy of the posterior-mean frequencies under a symmetric Dirichlet(a) prior.

    ``p̃_i = (n_i + a) / (N + K a)``, ``Ĥ = -sum_i p̃_i log p̃_i`` (the "Bayesian" estimators of
    Hausser & Strimmer 2009, Table 1, and of the R package ``entropy``). ``K`` is the row length.
    This is *not* the posterior mean of the entropy (that is ``nsb``'s ingredient, which also
    mixes over ``a``).

    Parameters
    ----------
    prior : str or float
        A name of :data:`DIRICHLET_PRIORS` (``jeffreys`` 1/2, ``laplace`` 1, ``perks`` and
        ``schurmann_grassberger`` 1/K, ``minimax`` sqrt(N)/K) or a pseudocount ``a >= 0``
        (0 is the plug-in).
    """

    name = "dirichlet"

    def __init__(self, prior: str | float = "jeffreys"):
        if isinstance(prior, str):
            if prior not in DIRICHLET_PRIORS:
                raise InputError(f"unknown Dirichlet prior {prior!r}; valid: {', '.join(DIRICHLET_PRIORS)} or a number >= 0")
        elif isinstance(prior, bool) or not isinstance(prior, (int, float, np.integer, np.floating)) or not (
            math.isfinite(prior) and prior >= 0
        ):
            raise InputError(f"a Dirichlet pseudocount must be a finite number >= 0, got {prior!r}")
        self.prior = prior

    def __repr__(self) -> str:
        return f"DirichletEstimator(prior={self.prior!r})"

    def pseudocount(self, totals: np.ndarray, bins: int) -> np.ndarray:
        """The pseudocount ``a`` per row, shape (n,)."""
        named = {
            "jeffreys": lambda: np.full(totals.shape, 0.5),
            "laplace": lambda: np.ones(totals.shape),
            "perks": lambda: np.full(totals.shape, 1.0 / bins),
            "schurmann_grassberger": lambda: np.full(totals.shape, 1.0 / bins),
            "minimax": lambda: np.sqrt(totals) / bins,
        }
        if isinstance(self.prior, str):
            return named[self.prior]()
        return np.full(totals.shape, float(self.prior))

    def nats(self, counts: np.ndarray) -> np.ndarray:
        bins = counts.shape[1]
        totals = counts.sum(axis=1)
        a = self.pseudocount(totals, bins)
        smoothed = (counts + a[:, None]) / (totals + bins * a)[:, None]
        return np.maximum(-xlogy(smoothed, smoothed).sum(axis=1), 0.0)


ESTIMATORS: Registry[EntropyEstimator] = Registry("entropy estimator", {
    estimator.name: estimator
    for estimator in (
        PluginEstimator(),
        MillerMadowEstimator(),
        JackknifeEstimator(),
        ChaoShenEstimator(),
        GrassbergerEstimator(),
        Grassberger1988Estimator(),
        NSBEstimator(),
        JamesSteinEstimator(),
        ZhangEstimator(),
        BonachelaEstimator(),
        ChaoWangJostEstimator(),
        DirichletEstimator(),
        CoverageEstimator(),
    )
})
"""Entropy estimators by name: ``plugin``, ``miller_madow``, ``jackknife``, ``chao_shen``,
``grassberger``, ``grassberger_1988``, ``nsb``, ``james_stein``, ``zhang``, ``bonachela``,
``chao_wang_jost``, ``dirichlet`` (Jeffreys prior by default; others with ``prior=``),
``coverage`` (Simple Good–Turing)."""


def get_estimator(estimator: str | EntropyEstimator, **options) -> EntropyEstimator:
    """Look up an estimator by name (or pass an :class:`EntropyEstimator` through).

    Parameters
    ----------
    estimator : str or EntropyEstimator
    **options
        Constructor options for a named estimator, e.g. ``prior="laplace"`` for ``dirichlet``;
        none may be given with an instance.

    Raises
    ------
    ValueError
        (an :class:`~thomas.errors.InputError`) for an unknown name (the message lists the valid
        ones) or options the estimator does not take.
    """
    if isinstance(estimator, EntropyEstimator):
        if options:
            raise InputError(f"options {sorted(options)} cannot be given with an estimator instance")
        return estimator
    found = ESTIMATORS.get(estimator)
    if not options:
        return found
    try:
        return type(found)(**options)
    except TypeError:
        raise InputError(f"estimator {estimator!r} takes no options {sorted(options)}") from None


def entropy(counts, estimator: str | EntropyEstimator = "plugin", base: float = 2.0, **options):
    """Estimate Shannon entropy from counts.

    Parameters
    ----------
    counts : array_like, shape (k,) or (n, k)
        Non-negative integer counts of one histogram, or one histogram per row.
    estimator : str or EntropyEstimator
        A key of :data:`ESTIMATORS` (``plugin``, ``miller_madow``, ``jackknife``, ``chao_shen``,
        ``grassberger``, ``grassberger_1988``, ``nsb``, ``james_stein``, ``zhang``,
        ``bonachela``, ``chao_wang_jost``, ``dirichlet``, ``coverage``) or an estimator instance.
    base : float
        Logarithm base of the result: 2 gives bits (default), ``numpy.e`` nats.
    **options
        Options of a named estimator, e.g. ``entropy(counts, "dirichlet", prior="laplace")``.

    Returns
    -------
    float or numpy.ndarray of shape (n,)
        The entropy estimate(s) in units of ``base``: a float for 1-D input, one value per row for
        2-D input.

    Raises
    ------
    ValueError
        Unknown estimator; bad counts (empty, negative, non-integer, NaN, all-zero row), bad base.

    Examples
    --------
    >>> entropy([5, 5, 5, 5])
    2.0
    """
    chosen = get_estimator(estimator, **options)
    base = _check_base(base)
    values = validate_counts(counts)
    result = nats_to_base(chosen.nats(values), base)
    return float(result[0]) if np.ndim(counts) == 1 else result
