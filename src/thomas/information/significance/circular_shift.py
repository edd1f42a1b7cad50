"""The circular-shift test: the MI at every circular shift of one series against the other.

Shifting one series by a lag much longer than its autocorrelation time keeps each series' own
temporal structure but breaks any dependence between them [Quiroga2002]_, so the MI at the shifts
``min_shift <= s <= N - min_shift`` (:func:`shift_null`) is a null for the MI at shift 0. One FFT
per pair of categories gives the MI at all N shifts (:func:`circular_shift_mi`); frames where a
variable is undefined drop out of each shifted table (masks) instead of being cut from the series.

References
----------
.. [Quiroga2002] R. Quian Quiroga et al., "Performance of different synchronization measures in
   real data", *Phys. Rev. E* 65 (2002) 041903 (time-shifted surrogates); see also
   J. Theiler et al., *Physica D* 58 (1992) 77-94 for surrogate-data testing.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.fft
from scipy.special import xlogy

from thomas.errors import InputError
from thomas.information.entropy import _check_base
from thomas.information.mutual_information import _category_count, contingency_table, validate_codes
from thomas.information.significance.resampling import (
    TestResult,
    resampling_p_value,
    resampling_p_values,
)
from thomas.params import Integer, check

DEFAULT_MIN_SHIFT_FRACTION = 0.05
"""Default ``min_shift`` of :func:`circular_shift_test` as a fraction of N (``N // 20``)."""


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



def min_shift_for(size: int, min_shift: int | None = None) -> int:
    """The smallest shift of the null: ``min_shift``, checked, or by default ``max(1, N // 20)``.

    Parameters
    ----------
    size : int
        N, the length of the series.
    min_shift : int, optional
        A positive integer <= N/2 (at least one shift must remain); ``None``: the default
        (:data:`DEFAULT_MIN_SHIFT_FRACTION` of N, at least 1).

    Returns
    -------
    int

    Raises
    ------
    InputError
        ``min_shift`` not a positive integer, or leaving no shifts.
    """
    if min_shift is None:
        min_shift = max(1, int(size * DEFAULT_MIN_SHIFT_FRACTION))
    min_shift = check("min_shift", min_shift, Integer(1))
    if size - min_shift < min_shift:
        raise InputError(
            f"min_shift = {min_shift} leaves no shifts for N = {size} samples (need min_shift <= N/2)"
        )
    return min_shift


def min_shift_from_seconds(frame_times_s, min_shift_s: float, fraction: float = 0.0) -> int:
    """The smallest shift, in frames, of a null that leaves out shifts shorter than ``min_shift_s``.

    ``max(1, floor(fraction N), ceil(min_shift_s r))`` with ``r = (N - 1) / (t_last - t_first)`` the
    mean frame rate (0 for fewer than two distinct times). The one rule by which a shift given in
    seconds becomes a shift in frames.

    Parameters
    ----------
    frame_times_s : array_like, shape (N,)
        Frame times, seconds, increasing.
    min_shift_s : float
        Shortest shift kept in the null, seconds.
    fraction : float
        ... and at least this fraction of N (:data:`DEFAULT_MIN_SHIFT_FRACTION` for the
        self-detection circular-shift test; 0: seconds only).

    Returns
    -------
    int
        At least 1; may leave no shifts (check with :func:`min_shift_for`).
    """
    times = np.asarray(frame_times_s, dtype=float)
    size = times.size
    rate = (size - 1) / (times[-1] - times[0]) if size > 1 and times[-1] > times[0] else 0.0
    return max(1, int(size * fraction), int(math.ceil(min_shift_s * rate)))


def shift_null(shift_mi, min_shift: int) -> np.ndarray:
    """The null part of :func:`circular_shift_mi` output: shifts ``min_shift .. N - min_shift``.

    Parameters
    ----------
    shift_mi : array_like, shape (..., N)
        A statistic at every circular shift, shift 0 first.
    min_shift : int
        From :func:`min_shift_for`.

    Returns
    -------
    numpy.ndarray, shape (..., N - 2 min_shift + 1)
        A view, in shift order.
    """
    shift_mi = np.asarray(shift_mi)
    size = shift_mi.shape[-1]
    return shift_mi[..., min_shift : size - min_shift + 1]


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
    observed = mi[..., 0]
    null = shift_null(mi, min_shift_for(size, min_shift))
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
    null = shift_null(mi, min_shift_for(mi.size, min_shift))
    observed = float(mi[0])
    return TestResult(
        statistic=observed,
        p_value=resampling_p_value(observed, null),
        method="circular shift",
        n_null=int(null.size),
        null=null,
    )
