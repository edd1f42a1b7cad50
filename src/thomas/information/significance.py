"""Significance of mutual information: is ``I(X;Y) > 0``?

Which test is valid depends on how the samples were generated:

- :func:`g_test` -- iid pairs, asymptotic χ²; for iid data with large counts.
- :func:`iid_permutation_test` -- iid (exchangeable) pairs, exact permutation null; iid data,
  any counts.
- :func:`circular_shift_test` -- X and Y independent *processes*, one of them (approximately)
  stationary; autocorrelated (frame) data.
- :func:`schedule_redraw_test` -- the robot drew its command schedule at random from a known
  distribution and the data are independent of that draw; exact for robot data at any
  autocorrelation.
- :func:`declustered_p_values` -- circular-shift p-values that count the null in clusters of
  neighbouring shifts (valid far in the tail when the shifts near 0 are left out).
- :func:`correct` -- multiple-testing corrections by name (registry :data:`CORRECTIONS`):
  :func:`benjamini_hochberg` (FDR), :func:`benjamini_yekutieli` (FDR, any dependence),
  :func:`holm` and :func:`bonferroni` (family-wise error rate).

Frames where a variable is undefined (a feature out of view, no command yet) are handled by the
masks of :func:`circular_shift_mi` (``x_mask=``, ``y_mask=``): they drop out of each shifted table
instead of being cut from the series, so the shifts keep ranging over the whole recording. For a
stream, :class:`ScheduleRedrawNull` draws the re-drawn schedules once and reuses them at every look,
and both tests take many features at once.

Robot frame data are autocorrelated: a feature that moves in long bursts gives an iid test far
fewer effective samples than frames, and the G-test or a shuffle flags independent movers as
dependent most of the time. Use the circular-shift or schedule-redraw tests on such data.

Resampling p-values are ``(k + 1) / (n + 1)`` with ``k`` the number of null statistics ``>=`` the
observed one (ties within :data:`TIE_TOLERANCE` count as ``>=``), which makes them valid
(``P(p <= α) <= α``) for exchangeable nulls [PhipsonSmyth2010]_.

References
----------
.. [PhipsonSmyth2010] B. Phipson and G. K. Smyth, "Permutation p-values should never be zero",
   *Stat. Appl. Genet. Mol. Biol.* 9 (2010) 39.
.. [Williams1976] D. A. Williams, "Improved likelihood ratio tests for complete contingency
   tables", *Biometrika* 63 (1976) 33-37.
.. [BH1995] Y. Benjamini and Y. Hochberg, "Controlling the false discovery rate", *J. R. Stat.
   Soc. B* 57 (1995) 289-300.
.. [Holm1979] S. Holm, "A simple sequentially rejective multiple test procedure", *Scand. J.
   Statist.* 6 (1979) 65-70.
.. [BY2001] Y. Benjamini and D. Yekutieli, "The control of the false discovery rate in multiple
   testing under dependency", *Ann. Statist.* 29 (2001) 1165-1188.
.. [Quiroga2002] R. Quian Quiroga et al., "Performance of different synchronization measures in
   real data", *Phys. Rev. E* 65 (2002) 041903 (time-shifted surrogates); see also
   J. Theiler et al., *Physica D* 58 (1992) 77-94 for surrogate-data testing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
import scipy.fft
from scipy.special import xlogy
from scipy.stats import chi2
from scipy.stats import gamma as gamma_distribution

from thomas.errors import InputError
from thomas.information.entropy import _check_base, validate_counts
from thomas.information.mutual_information import (
    _category_count,
    _plugin_mi_nats,
    contingency_table,
    mutual_information_table,
    validate_codes,
)

__all__ = [
    "TestResult",
    "TIE_TOLERANCE",
    "DEFAULT_MIN_SHIFT_FRACTION",
    "g_test",
    "iid_permutation_test",
    "iid_null_tables",
    "circular_shift_mi",
    "circular_shift_test",
    "circular_shift_p_values",
    "FFT_CHUNK_VALUES",
    "schedule_redraw_test",
    "ScheduleRedrawNull",
    "benjamini_hochberg",
    "benjamini_yekutieli",
    "holm",
    "bonferroni",
    "CORRECTIONS",
    "available_corrections",
    "correct",
    "resampling_p_value",
    "resampling_p_values",
    "DEFAULT_CLUSTER_QUANTILE",
    "exceedance_cluster_size",
    "declustered_p_values",
]

TIE_TOLERANCE = 1e-12
"""Relative tolerance under which a null statistic counts as equal to the observed one (so that
identical tables evaluated in a different order cannot break a tie by rounding)."""

DEFAULT_MIN_SHIFT_FRACTION = 0.05
"""Default ``min_shift`` of :func:`circular_shift_test` as a fraction of N (``N // 20``)."""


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


def _table_2d(table) -> np.ndarray:
    array = np.asarray(table)
    if array.ndim != 2:
        raise InputError(f"table must be 2-D (k_x, k_y), got shape {array.shape}")
    return validate_counts(array.reshape(1, -1), name="table").reshape(array.shape)


def g_test(table, williams: bool = False) -> TestResult:
    """Likelihood-ratio (G) test of independence on a contingency table.

    ``G = 2 sum_ij n_ij log(n_ij N / (n_i. n_.j)) = 2 N Î`` (Î plug-in MI in nats) is compared with
    χ² on ``df = (r - 1)(c - 1)`` degrees of freedom, where ``r`` and ``c`` count the *observed*
    (non-empty) rows and columns. With ``df = 0`` there is no evidence: ``p = 1``.

    Assumptions: the N pairs are iid and the expected counts are large enough for the asymptotic
    χ² law (a common rule: most expected counts >= 5). **Not valid for autocorrelated series**:
    on bursty frame data G is inflated by roughly the autocorrelation time and the test rejects
    independent movers most of the time.

    Parameters
    ----------
    table : array_like, shape (k_x, k_y)
        Joint counts.
    williams : bool
        Divide G by Williams' factor ``q = 1 + (N sum_i 1/n_i. - 1)(N sum_j 1/n_.j - 1) /
        (6 N df)`` [Williams1976]_, which brings the χ² approximation closer at small N.

    Returns
    -------
    TestResult
        ``statistic`` = G (Williams-corrected if asked), ``n_null = 0``.
    """
    counts = _table_2d(table)
    counts = counts[counts.sum(axis=1) > 0][:, counts.sum(axis=0) > 0]
    rows, columns = counts.shape
    df = (rows - 1) * (columns - 1)
    total = counts.sum()
    statistic = float(2.0 * total * _plugin_mi_nats(counts[None])[0])
    method = "g-test"
    if df == 0:
        return TestResult(statistic=0.0, p_value=1.0, method=method, n_null=0)
    if williams:
        row_sums, column_sums = counts.sum(axis=1), counts.sum(axis=0)
        q = 1.0 + (total * np.sum(1.0 / row_sums) - 1.0) * (total * np.sum(1.0 / column_sums) - 1.0) / (
            6.0 * total * df
        )
        statistic = float(statistic / q)
        method = "g-test (Williams)"
    return TestResult(statistic=statistic, p_value=float(chi2.sf(statistic, df)), method=method, n_null=0)


def iid_null_tables(table, n_tables: int, seed: int | np.random.Generator | None = None) -> np.ndarray:
    """Contingency tables with the margins of ``table``, as from randomly permuting one sample.

    Permuting ``y`` against ``x`` gives a table whose rows are successive multivariate
    hypergeometric draws from the column totals. The first row is drawn for all tables at once
    with :meth:`numpy.random.Generator.multivariate_hypergeometric`; later rows (whose remaining
    column totals differ per table) cell by cell with vectorised univariate hypergeometric draws.
    The loops run over cells, never over tables. The smaller dimension is used as rows.

    Parameters
    ----------
    table : array_like, shape (k_x, k_y)
        Observed joint counts (only the margins are used).
    n_tables : int
        Number of null tables.
    seed : int, numpy.random.Generator or None
        Randomness.

    Returns
    -------
    numpy.ndarray of int64, shape (n_tables, k_x, k_y)
    """
    counts = _table_2d(table).astype(np.int64)
    if int(n_tables) != n_tables or n_tables < 1:
        raise InputError(f"the number of null tables must be a positive integer, got {n_tables!r}")
    rng = np.random.default_rng(seed)
    transpose = counts.shape[0] > counts.shape[1]
    if transpose:
        counts = counts.T
    row_sums, column_sums = counts.sum(axis=1), counts.sum(axis=0)
    rows, columns = counts.shape
    out = np.zeros((n_tables, rows, columns), dtype=np.int64)
    remaining = np.broadcast_to(column_sums, (n_tables, columns)).copy()
    for row in range(rows - 1):
        if row == 0:
            drawn = rng.multivariate_hypergeometric(column_sums, int(row_sums[0]), size=n_tables)
        else:
            drawn = np.zeros((n_tables, columns), dtype=np.int64)
            need = np.full(n_tables, row_sums[row], dtype=np.int64)
            left = remaining.sum(axis=1)
            for column in range(columns - 1):
                good = remaining[:, column]
                left = left - good
                drawn[:, column] = rng.hypergeometric(good, left, need)
                need = need - drawn[:, column]
            drawn[:, columns - 1] = need
        out[:, row] = drawn
        remaining -= drawn
    out[:, rows - 1] = remaining
    return out.transpose(0, 2, 1) if transpose else out


def iid_permutation_test(
    x, y, n_permutations: int = 1000, seed: int | np.random.Generator | None = None, base: float = 2.0
) -> TestResult:
    """Permutation test of independence with the plug-in MI as statistic.

    The null tables are exactly those of random permutations of ``y`` against ``x``
    (:func:`iid_null_tables`, drawn from the multivariate hypergeometric law, not by shuffling).

    Assumptions: the pairs are exchangeable (iid). Exact at any N for iid data; **not valid for
    autocorrelated series** (same failure as :func:`g_test`).

    Parameters
    ----------
    x, y : array_like of int, shape (N,)
        Paired integer-coded samples.
    n_permutations : int
        Number of null tables.
    seed : int, numpy.random.Generator or None
        Randomness.
    base : float
        Units of the statistic: 2 bits (default), ``numpy.e`` nats.

    Returns
    -------
    TestResult
        ``statistic`` = plug-in MI, ``p_value = (k+1)/(n+1)``, ``null`` the permutation MIs.
    """
    table = contingency_table(x, y)
    base = _check_base(base)
    null_tables = iid_null_tables(table, n_permutations, seed)
    observed = mutual_information_table(table, base=base)
    null = mutual_information_table(null_tables, base=base)
    return TestResult(
        statistic=observed,
        p_value=resampling_p_value(observed, null),
        method="iid permutation",
        n_null=int(n_permutations),
        null=null,
    )


FFT_CHUNK_VALUES = 2**22
"""Largest number of float64 values one batched inverse FFT produces (32 MiB); the columns of the
table are processed in chunks of ``FFT_CHUNK_VALUES // N``."""


def _indicator_spectra(codes: np.ndarray, categories: int) -> np.ndarray:
    """rfft of the indicator series 1[codes == c] for every category c; (categories, N//2+1)."""
    indicators = np.zeros((categories, codes.size))
    indicators[codes, np.arange(codes.size)] = 1.0
    return scipy.fft.rfft(indicators, axis=1)


def _shifted_joint_terms(spectra_x: np.ndarray, spectra_y: np.ndarray, column_sums: np.ndarray, size: int) -> np.ndarray:
    """``sum_ij f(n_ij(s))``, ``f(n) = n log n``, for every shift s; (size,).

    ``n_ij(s) = irfft(conj(A_i) B_j)[s]``; the last row is the column total minus the others.
    Counts are integers in ``0..N``, so ``f`` is looked up in a table instead of evaluated.
    """
    levels = np.arange(size + 1, dtype=np.float64)
    f_table = xlogy(levels, levels)
    joint_terms = np.zeros(size)
    chunk = max(1, FFT_CHUNK_VALUES // size)
    for first in range(0, spectra_y.shape[0], chunk):
        block = spectra_y[first : first + chunk]
        accumulated = np.zeros((block.shape[0], size), dtype=np.int64)
        for row in range(spectra_x.shape[0] - 1):
            product = np.conj(spectra_x[row])[None, :] * block
            counts = np.rint(scipy.fft.irfft(product, n=size, axis=1)).astype(np.int64)
            np.clip(counts, 0, size, out=counts)
            joint_terms += f_table[counts].sum(axis=0)
            accumulated += counts
        last_row = np.clip(column_sums[first : first + chunk, None].astype(np.int64) - accumulated, 0, size)
        joint_terms += f_table[last_row].sum(axis=0)
    return joint_terms


def _codes_2d(x, name: str) -> np.ndarray:
    array = np.asarray(x)
    if array.ndim != 2:
        return validate_codes(array, name=name)
    if array.shape[0] == 0:
        raise InputError(f"{name} has no rows (shape {array.shape})")
    return validate_codes(array.reshape(-1), name=f"{name} (flattened)").reshape(array.shape)


def circular_shift_mi(
    x,
    y,
    n_x: int | None = None,
    n_y: int | None = None,
    base: float = 2.0,
    *,
    x_mask=None,
    y_mask=None,
) -> np.ndarray:
    """Plug-in MI between ``x_t`` and ``y_{(t+s) mod N}`` for every shift ``s = 0 .. N-1`` at once.

    The joint count of ``(i, j)`` at shift ``s`` is the circular cross-correlation
    ``c_ij[s] = sum_t 1[x_t = i] 1[y_{t+s} = j] = irfft(conj(A_i) B_j)[s]`` of the indicator series
    (rounded to integers; FFT error is far below 0.5 for any practical N). The margins do not
    change with ``s``, so only ``sum_ij n_ij log n_ij`` is needed per shift; the last row of each
    table follows from the margins, so ``(min(k_x, k_y) - 1)`` batched inverse FFTs suffice.
    Cost ``O((k_x + k_y + k_x k_y) N log N)``; memory ``O((k_x + k_y) N)`` plus
    :data:`FFT_CHUNK_VALUES`.

    Parameters
    ----------
    x : array_like of int, shape (N,) or (F, N)
        Integer-coded series, or one series per row (e.g. "moved" of F tracked features): the
        spectra of ``y`` (e.g. the delay since the last command) are then computed once for all.
    y : array_like of int, shape (N,)
        Integer-coded series.
    n_x, n_y : int, optional
        Number of categories (default ``max + 1``, over all rows of ``x``, defined frames only).
    base : float
        2 for bits (default), ``numpy.e`` for nats.
    x_mask : array_like of bool, shape of ``x``, optional
        True where ``x`` is defined (e.g. the feature was seen); codes where it is False are
        ignored (any value, e.g. -1).
    y_mask : array_like of bool, shape (N,), optional
        True where ``y`` is defined (e.g. a command has been issued); as ``x_mask``.

    Returns
    -------
    numpy.ndarray of float64, shape (N,) or (F, N)
        ``mi[..., s]``; ``mi[..., 0]`` is the MI of the data as observed.

    Notes
    -----
    With a mask, the table at shift ``s`` counts only the frames ``t`` with ``x_t`` and
    ``y_{(t+s) mod N}`` both defined: ``n_ij(s) = sum_t 1[x_t = i, defined] 1[y_{t+s} = j,
    defined]``, again one circular cross-correlation per cell. The margins and the sample size
    ``n(s)`` now change with the shift, so every cell is computed and each shift's MI uses its own
    margins (``0`` for a shift with no frame defined on both sides). The shifts range over all N
    frames, not just the defined ones, which keeps the p-value's resolution at ``1/N`` for a
    feature that is often out of view. Cost ``O(F k_x k_y N log N)``.
    """
    base = _check_base(base)
    if x_mask is not None or y_mask is not None:
        return _masked_circular_shift_mi(x, y, n_x, n_y, base, x_mask, y_mask)
    x = _codes_2d(x, "x")
    y = validate_codes(y, name="y")
    if x.ndim == 2:
        if x.shape[1] != y.size:
            raise InputError(f"each row of x must have the length of y, got {x.shape[1]} and {y.size}")
        n_x = int(x.max()) + 1 if n_x is None else n_x
        y_table = contingency_table(x[0], y, max(n_x, int(x.max()) + 1), n_y)  # validates y, n_y
        n_y = y_table.shape[1]
        spectra_y = _indicator_spectra(y, n_y)
        return np.stack([_shift_mi_from_spectra(row, y, n_x, n_y, spectra_y, base) for row in x])
    table = contingency_table(x, y, n_x, n_y)  # validates, checks lengths, gives the categories
    n_x, n_y = table.shape
    if n_x > n_y:  # loop over the smaller alphabet: MI(x_t, y_{t+s}) = MI(y_u, x_{u-s})
        swapped = circular_shift_mi(y, x, n_y, n_x, base)
        return swapped[(-np.arange(x.size)) % x.size]
    return _shift_mi_from_spectra(x, y, n_x, n_y, _indicator_spectra(y, n_y), base)


def _mask(mask, shape: tuple[int, ...], name: str) -> np.ndarray:
    if mask is None:
        return np.ones(shape, dtype=bool)
    array = np.asarray(mask)
    if array.dtype != np.bool_:
        raise InputError(f"{name} must be a boolean array (True where defined), got dtype {array.dtype}")
    if array.shape != shape:
        raise InputError(f"{name} must have shape {shape}, got {array.shape}")
    return array


def _masked_codes(codes, mask, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Codes with undefined entries set to 0 (then validated) and the mask, same shape."""
    array = np.asarray(codes)
    if array.ndim not in (1, 2):
        raise InputError(f"{name} must be 1-D or 2-D (one series per row), got shape {array.shape}")
    defined = _mask(mask, array.shape, f"{name}_mask")
    filled = np.where(defined, array, 0)
    return _codes_2d(filled, name), defined


def _masked_circular_shift_mi(x, y, n_x, n_y, base, x_mask, y_mask) -> np.ndarray:
    x, x_defined = _masked_codes(x, x_mask, "x")
    y, y_defined = _masked_codes(y, y_mask, "y")
    if y.ndim != 1:
        raise InputError(f"y must be 1-D, got shape {y.shape}")
    single = x.ndim == 1
    x, x_defined = np.atleast_2d(x), np.atleast_2d(x_defined)
    size = y.size
    if x.shape[1] != size:
        raise InputError(f"x and y must have the same length, got {x.shape[1]} and {size}")
    n_x = _category_count(np.where(x_defined, x, 0).reshape(-1), n_x, "x")
    n_y = _category_count(np.where(y_defined, y, 0), n_y, "y")
    if n_x > n_y and single:  # loop over the smaller alphabet: MI(x_t, y_{t+s}) = MI(y_u, x_{u-s})
        swapped = _masked_shift_rows(y[None], y_defined[None], x[0], x_defined[0], n_y, n_x)[0]
        return swapped[(-np.arange(size)) % size] / math.log(base)
    nats = _masked_shift_rows(x, x_defined, y, y_defined, n_x, n_y)
    return (nats[0] if single else nats) / math.log(base)


def _masked_shift_rows(x, x_defined, y, y_defined, n_x, n_y) -> np.ndarray:
    """Masked shifted MI in nats, one row of ``x`` at a time against the shared spectra of ``y``."""
    size = y.size
    levels = np.arange(size + 1, dtype=np.float64)
    f_table = xlogy(levels, levels)
    spectra_y = _indicator_spectra(np.where(y_defined, y, n_y), n_y + 1)[:n_y]  # undefined: no row
    chunk = max(1, FFT_CHUNK_VALUES // size)
    out = np.zeros((x.shape[0], size))
    for feature in range(x.shape[0]):
        codes = np.where(x_defined[feature], x[feature], n_x)
        present = np.unique(codes[codes < n_x])  # empty rows contribute nothing at any shift
        if present.size == 0:
            continue
        spectra_x = _indicator_spectra(codes, n_x + 1)[present]
        joint_terms = np.zeros(size)
        row_terms = np.zeros(size)
        column_counts = np.zeros((n_y, size), dtype=np.int64)
        for row in range(present.size):
            row_counts = np.zeros(size, dtype=np.int64)
            for first in range(0, n_y, chunk):
                product = np.conj(spectra_x[row])[None, :] * spectra_y[first : first + chunk]
                counts = np.rint(scipy.fft.irfft(product, n=size, axis=1)).astype(np.int64)
                np.clip(counts, 0, size, out=counts)
                joint_terms += f_table[counts].sum(axis=0)
                row_counts += counts.sum(axis=0)
                column_counts[first : first + chunk] += counts
            row_terms += f_table[row_counts]
        totals = column_counts.sum(axis=0)
        column_terms = f_table[column_counts].sum(axis=0)
        numerator = joint_terms - row_terms - column_terms + f_table[totals]
        out[feature] = np.maximum(np.divide(numerator, totals, out=np.zeros(size), where=totals > 0), 0.0)
    return out


def _shift_mi_from_spectra(x, y, n_x, n_y, spectra_y, base) -> np.ndarray:
    size = x.size
    table = contingency_table(x, y, n_x, n_y)
    row_sums = table.sum(axis=1).astype(float)
    column_sums = table.sum(axis=0).astype(float)
    occupied = np.flatnonzero(row_sums > 0)  # empty rows contribute nothing at any shift
    spectra_x = _indicator_spectra(x, n_x)[occupied]
    joint_terms = _shifted_joint_terms(spectra_x, spectra_y, column_sums, size)
    nats = (
        joint_terms
        - xlogy(row_sums, row_sums).sum()
        - xlogy(column_sums, column_sums).sum()
        + xlogy(size, size)
    ) / size
    return np.maximum(nats, 0.0) / math.log(base)


def _default_min_shift(size: int, min_shift: int | None) -> int:
    if min_shift is None:
        min_shift = max(1, int(size * DEFAULT_MIN_SHIFT_FRACTION))
    if isinstance(min_shift, bool) or int(min_shift) != min_shift or min_shift < 1:
        raise InputError(f"min_shift must be a positive integer, got {min_shift!r}")
    min_shift = int(min_shift)
    if size - min_shift < min_shift:
        raise InputError(
            f"min_shift = {min_shift} leaves no shifts for N = {size} samples (need min_shift <= N/2)"
        )
    return min_shift


def circular_shift_p_values(
    shift_mi, min_shift: int | None = None, *, extrapolate_tail: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Observed statistics and circular-shift p-values from :func:`circular_shift_mi` output.

    Parameters
    ----------
    shift_mi : array_like, shape (N,) or (F, N)
        MI at every shift (one row per feature).
    min_shift : int, optional
        As in :func:`circular_shift_test`.
    extrapolate_tail : bool
        Gamma tail beyond the largest null value (:func:`resampling_p_values`; approximate,
        off by default).

    Returns
    -------
    observed : numpy.ndarray, shape () or (F,)
        ``shift_mi[..., 0]``.
    p_values : numpy.ndarray, shape () or (F,)
        ``(k + 1) / (n + 1)`` over the shifts ``min_shift <= s <= N - min_shift``; feed these to
        :func:`benjamini_hochberg`.
    """
    mi = np.asarray(shift_mi, dtype=float)
    size = mi.shape[-1]
    min_shift = _default_min_shift(size, min_shift)
    observed = mi[..., 0]
    null = mi[..., min_shift : size - min_shift + 1]
    return observed, resampling_p_values(observed, null, extrapolate_tail=extrapolate_tail)


def circular_shift_test(
    x, y, min_shift: int | None = None, base: float = 2.0, *, x_mask=None, y_mask=None
) -> TestResult:
    """Circular-shift test of independence between two series (plug-in MI statistic).

    The null distribution is the MI of ``(x_t, y_{t+s mod N})`` over the shifts
    ``min_shift <= s <= N - min_shift``: shifting one series by a lag much longer than its
    autocorrelation time keeps each series' own temporal structure but breaks any dependence
    between them [Quiroga2002]_. Lags near 0 (either sign) are left out because a real dependence
    with a short delay survives small shifts and would inflate the null.

    Assumptions: ``x`` and ``y`` are independent processes and at least one is (approximately)
    stationary, so that the wrap-around at the ends is harmless; the autocorrelation time is
    much shorter than ``min_shift`` and than N. Neighbouring shifts give strongly correlated null
    values, so the effective number of null samples is about ``N / τ`` (τ the autocorrelation
    time); p-values finer than ``τ / N`` are not meaningful. Valid for autocorrelated (bursty)
    data, unlike :func:`g_test` and :func:`iid_permutation_test`. For many features against one
    delay series use :func:`circular_shift_mi` with 2-D ``x`` and :func:`circular_shift_p_values`.

    Parameters
    ----------
    x, y : array_like of int, shape (N,)
        Paired integer-coded series, in time order.
    min_shift : int, optional
        Smallest lag used in the null; default ``max(1, N // 20)``
        (:data:`DEFAULT_MIN_SHIFT_FRACTION`). Must leave at least one shift.
    base : float
        Units of the statistic: 2 bits (default), ``numpy.e`` nats.
    x_mask, y_mask : array_like of bool, shape (N,), optional
        True where the variable is defined; frames where either is undefined drop out of each
        shifted table (see :func:`circular_shift_mi`).

    Returns
    -------
    TestResult
        ``statistic`` = plug-in MI at shift 0, ``null`` the MIs at the allowed shifts.
    """
    if np.ndim(x) != 1:
        raise InputError(f"x must be 1-D here (use circular_shift_mi for many series), got shape {np.shape(x)}")
    mi = circular_shift_mi(x, y, base=base, x_mask=x_mask, y_mask=y_mask)
    size = mi.size
    min_shift = _default_min_shift(size, min_shift)
    null = mi[min_shift : size - min_shift + 1]
    observed = float(mi[0])
    return TestResult(
        statistic=observed,
        p_value=resampling_p_value(observed, null),
        method="circular shift",
        n_null=int(null.size),
        null=null,
    )


def _positive_count(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer, float)) or int(value) != value or value < 1:
        raise InputError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


class ScheduleRedrawNull:
    """The re-drawn schedules of a schedule-redraw test, drawn once and reused.

    A stream tests the same hypothesis at many looks on a growing recording. Drawing the
    schedules once (over the whole horizon the stream may reach) and evaluating the statistic of
    every look on the *same* draws keeps the looks comparable and costs one set of draws; the
    statistic at a look uses the part of each schedule up to that look. Since the re-drawn
    schedules come from the law of the real one, so do their prefixes, and the test at every look
    is exact. More redraws (:meth:`extend`) give finer p-values: ``1/(n + 1)`` is the only floor.

    Parameters
    ----------
    redraw : callable ``(numpy.random.Generator) -> schedule``
        Draws a schedule from the law the robot's schedule was drawn from, using only the
        generator it is given.
    n_redraws : int
        Number of schedules drawn at construction.
    seed : int, numpy.random.Generator or None
        Randomness for the draws (also for :meth:`extend`).

    Attributes
    ----------
    schedules : list
        The re-drawn schedules, in draw order.

    Examples
    --------
    >>> import numpy as np
    >>> moved = np.zeros((2, 100), dtype=int)          # two features that never move
    >>> draw = lambda rng: np.sort(rng.choice(100, size=5, replace=False))
    >>> null = ScheduleRedrawNull(draw, n_redraws=9, seed=0)
    >>> observed, p, _ = null.p_values(lambda s: moved[:, s].mean(axis=1), observed=draw(np.random.default_rng(1)))
    >>> p.tolist()
    [1.0, 1.0]
    """

    def __init__(self, redraw: Callable[[np.random.Generator], Any], n_redraws: int = 200,
                 seed: int | np.random.Generator | None = None) -> None:
        if not callable(redraw):
            raise InputError(f"redraw must be a callable (Generator) -> schedule, got {redraw!r}")
        self._redraw = redraw
        self._rng = np.random.default_rng(seed)
        self.schedules: list = []
        self.extend(_positive_count(n_redraws, "n_redraws"))

    @property
    def n_redraws(self) -> int:
        """Number of re-drawn schedules held."""
        return len(self.schedules)

    def extend(self, n_more: int) -> "ScheduleRedrawNull":
        """Draw ``n_more`` further schedules from the same generator; returns ``self``."""
        n_more = _positive_count(n_more, "n_more")
        self.schedules.extend(self._redraw(self._rng) for _ in range(n_more))
        return self

    def null(self, statistic: Callable[[Any], Any]) -> np.ndarray:
        """The statistic on every re-drawn schedule; shape (n_redraws,) + the statistic's shape."""
        values = [_finite_statistics(statistic(schedule), f"re-drawn schedule {i}")
                  for i, schedule in enumerate(self.schedules)]
        shapes = {value.shape for value in values}
        if len(shapes) != 1:
            raise InputError(f"the statistic returned arrays of different shapes {sorted(shapes)}")
        return np.stack(values)

    def p_values(self, statistic: Callable[[Any], Any], *, observed: Any,
                 extrapolate_tail: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Observed statistics, p-values and null statistics.

        Parameters
        ----------
        statistic : callable ``(schedule) -> float or array_like of shape (F,)``
            The statistic on the fixed recorded data (so far) given a schedule, one value per
            feature; larger means more dependent.
        observed : schedule, keyword-only
            The schedule the robot actually executed (up to now).
        extrapolate_tail : bool
            Gamma tail beyond the largest null value (:func:`resampling_p_values`).

        Returns
        -------
        observed : numpy.ndarray, shape () or (F,)
        p_values : numpy.ndarray, shape () or (F,)
            ``(k + 1) / (n_redraws + 1)``.
        null : numpy.ndarray, shape (n_redraws,) or (n_redraws, F)
        """
        observed_value = _finite_statistics(statistic(observed), "the observed schedule")
        null = self.null(statistic)
        if null.shape[1:] != observed_value.shape:
            raise InputError(
                f"the statistic returned shape {observed_value.shape} for the observed schedule but "
                f"{null.shape[1:]} for the re-drawn ones"
            )
        p = resampling_p_values(observed_value, np.moveaxis(null, 0, -1), extrapolate_tail=extrapolate_tail)
        return observed_value, p, null


def schedule_redraw_test(
    statistic: Callable[[Any], float],
    redraw: Callable[[np.random.Generator], Any],
    n_redraws: int = 200,
    seed: int | np.random.Generator | None = None,
    *,
    observed: Any,
) -> TestResult:
    """Randomisation test that re-draws the robot's own command schedule.

    A babbling robot drew its command schedule at random. If a feature's motion does not depend
    on the robot's commands, the statistic computed with the real schedule is just one more draw
    from the statistic computed with freshly re-drawn schedules against the *same* recorded
    feature data. This is an exact test (Fisher's randomisation test) at any autocorrelation of
    the feature, with no stationarity assumption. For many features at once, or for a stream that
    tests at many looks on the same draws, use :class:`ScheduleRedrawNull`.

    Assumptions: ``observed`` was drawn from the same distribution that ``redraw`` samples from,
    and the feature data are independent of that draw under the null (e.g. another agent's
    motion). It does not hold if the schedule was chosen in reaction to the data.

    Parameters
    ----------
    statistic : callable ``(schedule) -> float``
        The test statistic (e.g. plug-in MI between "moved" and "delay since the last command")
        computed on the fixed recorded data given a command schedule; larger means more dependent.
    redraw : callable ``(numpy.random.Generator) -> schedule``
        Draws a new schedule from the distribution the robot's schedule was drawn from; must use
        only the generator it is given for randomness.
    n_redraws : int
        Number of re-drawn schedules.
    seed : int, numpy.random.Generator or None
        Randomness passed to ``redraw``.
    observed : schedule, keyword-only
        The schedule the robot actually executed.

    Returns
    -------
    TestResult
        ``statistic`` = ``statistic(observed)``, ``p_value = (k+1)/(n+1)``, ``null`` the statistics
        of the re-drawn schedules.

    Examples
    --------
    >>> import numpy as np
    >>> moved = np.zeros(100, dtype=int)
    >>> draw = lambda rng: np.sort(rng.choice(100, size=5, replace=False))
    >>> stat = lambda s: float(moved[s].mean())
    >>> schedule_redraw_test(stat, draw, n_redraws=9, seed=0, observed=draw(np.random.default_rng(1))).p_value
    1.0
    """
    n_redraws = _positive_count(n_redraws, "n_redraws")
    observed_value = _finite_statistic(statistic(observed), "the observed schedule")
    draws = ScheduleRedrawNull(redraw, n_redraws, seed)
    null = np.array([_finite_statistic(statistic(schedule), f"re-drawn schedule {i}")
                     for i, schedule in enumerate(draws.schedules)])
    return TestResult(
        statistic=observed_value,
        p_value=resampling_p_value(observed_value, null),
        method="schedule redraw",
        n_null=n_redraws,
        null=null,
    )


def _finite_statistic(value, where: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InputError(f"the statistic returned {value!r} for {where}, not a number") from None
    if not math.isfinite(number):
        raise InputError(f"the statistic returned {number} for {where}, not a finite number")
    return number


def _finite_statistics(value, where: str) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"the statistic returned {value!r} for {where}, not numbers") from None
    if array.ndim > 1:
        raise InputError(f"the statistic must return a number or a 1-D array, got shape {array.shape} for {where}")
    bad = ~np.isfinite(array)
    if bad.any():
        index = "" if array.ndim == 0 else f"[{int(np.flatnonzero(bad)[0])}]"
        raise InputError(f"the statistic returned {array[bad].flat[0]}{index} for {where}, not a finite number")
    return array


def _check_p_values(p_values, alpha: float) -> np.ndarray:
    p = np.asarray(p_values, dtype=float)
    if p.ndim != 1:
        raise InputError(f"p_values must be 1-D, got shape {p.shape}")
    if not (isinstance(alpha, (int, float, np.floating)) and 0.0 < alpha < 1.0):
        raise InputError(f"alpha must be in (0, 1), got {alpha}")
    bad = ~np.isfinite(p) | (p < 0.0) | (p > 1.0)
    if bad.any():
        index = int(np.flatnonzero(bad)[0])
        raise InputError(f"p_values[{index}] = {p[index]} is not a probability in [0, 1]")
    return p


def _step_up(p: np.ndarray, alpha: float, factor: float) -> tuple[np.ndarray, np.ndarray]:
    """Step-up adjusted p-values ``min_{j >= i} factor (m / j) p_(j)``, clipped to 1."""
    count = p.size
    if count == 0:
        return np.zeros(0, dtype=bool), np.zeros(0)
    order = np.argsort(p, kind="stable")
    scaled = p[order] * factor * count / np.arange(1, count + 1)
    adjusted = np.minimum(np.minimum.accumulate(scaled[::-1])[::-1], 1.0)
    q_values = np.empty(count)
    q_values[order] = adjusted
    return q_values <= alpha, q_values


def benjamini_hochberg(p_values, alpha: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Benjamini–Hochberg step-up procedure controlling the false discovery rate [BH1995]_.

    Assumptions: the p-values are valid and independent or positively dependent (PRDS); under
    these the expected fraction of false discoveries among rejections is at most ``alpha``.

    Parameters
    ----------
    p_values : array_like, shape (m,)
        p-values in [0, 1]. An empty array gives empty results.
    alpha : float
        Target false discovery rate, in (0, 1).

    Returns
    -------
    reject : numpy.ndarray of bool, shape (m,)
        True where the hypothesis is rejected (``q <= alpha``).
    q_values : numpy.ndarray of float64, shape (m,)
        BH-adjusted p-values ``min_{j >= i} (m / j) p_(j)``, clipped to 1, in the input order.
    """
    return _step_up(_check_p_values(p_values, alpha), alpha, 1.0)


def benjamini_yekutieli(p_values, alpha: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Benjamini–Yekutieli: BH with ``m`` replaced by ``m sum_{i<=m} 1/i`` [BY2001]_.

    Controls the false discovery rate at ``alpha`` under *any* dependence between the p-values
    (e.g. circular-shift p-values of many features against one shared delay series), at the
    price of about ``log m`` times smaller thresholds than BH.

    Parameters and returns as :func:`benjamini_hochberg`; the adjusted values are
    ``min_{j >= i} c_m (m / j) p_(j)`` with ``c_m = sum_{i=1}^m 1/i``, clipped to 1.
    """
    p = _check_p_values(p_values, alpha)
    harmonic = float(np.sum(1.0 / np.arange(1, p.size + 1))) if p.size else 1.0
    return _step_up(p, alpha, harmonic)


def holm(p_values, alpha: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Holm's step-down procedure: family-wise error rate <= ``alpha`` under any dependence [Holm1979]_.

    Parameters
    ----------
    p_values : array_like, shape (m,)
        p-values in [0, 1]. An empty array gives empty results.
    alpha : float
        Family-wise error rate, in (0, 1).

    Returns
    -------
    reject : numpy.ndarray of bool, shape (m,)
        True where ``adjusted <= alpha``.
    adjusted : numpy.ndarray of float64, shape (m,)
        Holm-adjusted p-values ``max_{j <= i} min(1, (m - j + 1) p_(j))``, in the input order.
    """
    p = _check_p_values(p_values, alpha)
    count = p.size
    if count == 0:
        return np.zeros(0, dtype=bool), np.zeros(0)
    order = np.argsort(p, kind="stable")
    scaled = np.minimum(1.0, p[order] * (count - np.arange(count)))
    adjusted = np.empty(count)
    adjusted[order] = np.maximum.accumulate(scaled)
    return adjusted <= alpha, adjusted


def bonferroni(p_values, alpha: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Bonferroni: adjusted ``min(1, m p_i)``; family-wise error rate <= ``alpha`` under any dependence.

    Parameters and returns as :func:`holm` (which rejects everything Bonferroni rejects, and
    possibly more).
    """
    p = _check_p_values(p_values, alpha)
    adjusted = np.minimum(1.0, p * p.size)
    return adjusted <= alpha, adjusted


CORRECTIONS: dict[str, Callable[..., tuple[np.ndarray, np.ndarray]]] = {
    "bh": benjamini_hochberg,
    "by": benjamini_yekutieli,
    "holm": holm,
    "bonferroni": bonferroni,
}
"""Multiple-testing corrections by name, each ``(p_values, alpha) -> (reject, adjusted)``:
``"bh"`` and ``"by"`` control the false discovery rate, ``"holm"`` and ``"bonferroni"`` the
family-wise error rate."""


def available_corrections() -> tuple[str, ...]:
    """Names accepted by :func:`correct`, sorted."""
    return tuple(sorted(CORRECTIONS))


def correct(p_values, method: str = "bh", alpha: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Multiple-testing correction by name.

    Parameters
    ----------
    p_values : array_like, shape (m,)
        p-values in [0, 1].
    method : str
        A key of :data:`CORRECTIONS` (:func:`available_corrections`): ``"bh"`` (default),
        ``"by"``, ``"holm"``, ``"bonferroni"``.
    alpha : float
        Level, in (0, 1): false discovery rate for ``bh``/``by``, family-wise error rate for
        ``holm``/``bonferroni``.

    Returns
    -------
    reject : numpy.ndarray of bool, shape (m,)
    adjusted : numpy.ndarray of float64, shape (m,)
        Adjusted p-values (q-values for ``bh``/``by``), in the input order.

    Raises
    ------
    InputError
        For an unknown method (the message lists the valid ones), bad p-values or alpha.
    """
    try:
        procedure = CORRECTIONS[method]
    except (KeyError, TypeError):
        raise InputError(
            f"unknown correction {method!r}; valid: {', '.join(available_corrections())}"
        ) from None
    return procedure(p_values, alpha)
