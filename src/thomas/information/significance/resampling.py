"""Resampling p-values: the rank of the observed statistic among null statistics.

``(k + 1) / (n + 1)`` with ``k`` the number of null statistics ``>=`` the observed one (ties within
:data:`TIE_TOLERANCE` count as ``>=``) is valid (``P(p <= α) <= α``) for exchangeable nulls
[PhipsonSmyth2010]_. :func:`declustered_p_values` counts a null whose neighbouring values are
near-copies of each other (circular shifts) in clusters instead.

References
----------
.. [PhipsonSmyth2010] B. Phipson and G. K. Smyth, "Permutation p-values should never be zero",
   *Stat. Appl. Genet. Mol. Biol.* 9 (2010) 39.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import gamma as gamma_distribution

from thomas.errors import InputError

TIE_TOLERANCE = 1e-12
"""Relative tolerance under which a null statistic counts as equal to the observed one (so that
identical tables evaluated in a different order cannot break a tie by rounding)."""

@dataclass(frozen=True)
class TestResult:
    """Outcome of a test of independence.

    Attributes
    ----------
    statistic : float
        The observed statistic (G for :func:`g_test`; plug-in MI in units of ``base`` for the
        resampling tests; whatever the caller's function returns for :func:`schedule_redraw_test`).
    p_value : float
        Probability under the null of a statistic at least as large.
    method : str
        Which test produced it.
    n_null : int
        Number of null statistics behind the p-value (0 for asymptotic tests).
    null : numpy.ndarray or None
        The null statistics, shape (n_null,), for resampling tests.
    """

    __test__ = False  # not a pytest test class despite the name

    statistic: float
    p_value: float
    method: str
    n_null: int
    null: np.ndarray | None = None


def resampling_p_value(observed: float, null: np.ndarray) -> float:
    """``(k + 1) / (n + 1)``, ``k = #{null >= observed}`` (ties within :data:`TIE_TOLERANCE`)."""
    null = np.asarray(null, dtype=float)
    threshold = observed - TIE_TOLERANCE * max(1.0, abs(observed))
    exceed = int(np.count_nonzero(null >= threshold))
    return (exceed + 1) / (null.size + 1)


def resampling_p_values(observed, null, *, extrapolate_tail: bool = False) -> np.ndarray:
    """:func:`resampling_p_value` for many statistics at once, optionally with a Gamma tail.

    Parameters
    ----------
    observed : array_like, shape (...)
        Observed statistics (one per feature).
    null : array_like, shape (..., n)
        Null statistics, the last axis over resamples (shifts or re-drawn schedules).
    extrapolate_tail : bool
        Where no null statistic reaches the observed one, report
        ``min(1/(n+1), Gamma.sf(observed))`` with the Gamma's shape and scale matched to the null's
        mean and variance instead of ``1/(n+1)``. Approximate and anti-conservative on short
        series (it is not a valid p-value in general); off by default.

    Returns
    -------
    numpy.ndarray of float64, shape (...)
        ``(k + 1) / (n + 1)``, ``k = #{null >= observed}`` (ties within :data:`TIE_TOLERANCE`).
    """
    observed = np.asarray(observed, dtype=float)
    null = np.asarray(null, dtype=float)
    if null.ndim < 1 or null.shape[:-1] != observed.shape:
        raise InputError(f"null must have shape observed.shape + (n,), got {null.shape} for {observed.shape}")
    if null.shape[-1] == 0:
        raise InputError("null is empty: a resampling p-value needs at least one null statistic")
    threshold = observed - TIE_TOLERANCE * np.maximum(1.0, np.abs(observed))
    exceed = np.count_nonzero(null >= threshold[..., None], axis=-1)
    p_values = (exceed + 1) / (null.shape[-1] + 1)
    if extrapolate_tail:
        mean = null.mean(axis=-1)
        variance = null.var(axis=-1)
        usable = (exceed == 0) & (mean > 0) & (variance > 0)
        if usable.any():
            shape = mean[usable] ** 2 / variance[usable]
            scale = variance[usable] / mean[usable]
            tail = gamma_distribution.sf(observed[usable], shape, scale=scale)
            p_values = np.array(p_values, dtype=float)
            p_values[usable] = np.minimum(p_values[usable], tail)
    return p_values


DEFAULT_CLUSTER_QUANTILE = 0.9
"""Null shifts above this quantile of the null make the runs whose mean length is the cluster size
of :func:`declustered_p_values`."""


def exceedance_cluster_size(null: np.ndarray, quantile: float = DEFAULT_CLUSTER_QUANTILE) -> np.ndarray:
    """Mean length of the runs of consecutive null shifts above the null's ``quantile``.

    The runs estimate of ``1 / theta``, theta the extremal index of the null profile: neighbouring
    circular shifts give nearly the same table, so large null values come in clusters of about
    this many shifts.

    Parameters
    ----------
    null : ndarray, shape (F, n)
        Null statistics in shift order (consecutive shifts are neighbours).
    quantile : float
        In (0, 1).

    Returns
    -------
    ndarray, shape (F,)
        Cluster size in shifts, >= 1 (1 where no null value lies above the quantile).
    """
    null = np.atleast_2d(np.asarray(null, dtype=np.float64))
    if not 0.0 < quantile < 1.0:
        raise InputError(f"quantile must be in (0, 1), got {quantile!r}")
    if null.shape[1] == 0:
        return np.ones(null.shape[0])
    level = np.quantile(null, quantile, axis=1, keepdims=True)
    above = null > level
    runs = above[:, 0].astype(np.int64) + np.count_nonzero(above[:, 1:] & ~above[:, :-1], axis=1)
    return np.maximum(1.0, above.sum(axis=1) / np.maximum(runs, 1))


def declustered_p_values(observed: np.ndarray, null: np.ndarray, quantile: float = DEFAULT_CLUSTER_QUANTILE) -> np.ndarray:
    """Circular-shift p-values that count the null in clusters of neighbouring shifts.

    ``p = (k + c) / (n + c)`` with ``k`` the null shifts at or above the observed statistic, ``n``
    the null shifts and ``c`` their cluster size (:func:`exceedance_cluster_size`). The plain
    ``(k + 1) / (n + 1)`` treats the ``n`` shifts as exchangeable with shift 0, but when the shifts
    next to 0 are left out of the null (``min_shift``: they may still line a response up with its
    cause), shift 0 competes alone against clusters of ``c`` near-copies: on self-detection
    recordings without self features the plain p-value was at its floor ``1 / (n + 1)`` several
    times more often than ``1 / (n + 1)`` (measured in ``docs/selfdetect.md``). With ``n / c`` clusters of ``c`` equal values the formula
    is the exact rank of the observed value among the clusters, ``(1 + k / c) / (1 + n / c)``.
    Never below the plain p-value (``c >= 1``), equal to it when the null has no clusters.

    Parameters
    ----------
    observed : ndarray, shape (F,)
    null : ndarray, shape (F, n)
        In shift order.
    quantile : float

    Returns
    -------
    ndarray, shape (F,)
    """
    observed = np.atleast_1d(np.asarray(observed, dtype=np.float64))
    null = np.atleast_2d(np.asarray(null, dtype=np.float64))
    plain = resampling_p_values(observed, null)
    n = null.shape[1]
    exceed = np.rint(plain * (n + 1) - 1)
    cluster = exceedance_cluster_size(null, quantile)
    return (exceed + cluster) / (n + cluster)
