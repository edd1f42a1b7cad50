"""Tests of independence for iid (exchangeable) pairs: the G-test and the exact permutation test.

Both assume the N pairs are iid. **Neither is valid for autocorrelated series**: a feature that
moves in long bursts gives them far fewer effective samples than frames, and they flag
independent movers as dependent most of the time (use :mod:`.circular_shift` or
:mod:`.schedule_redraw` on frame data).

References
----------
.. [Williams1976] D. A. Williams, "Improved likelihood ratio tests for complete contingency
   tables", *Biometrika* 63 (1976) 33-37.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import chi2

from thomas.errors import InputError
from thomas.information.entropy import _check_base, validate_counts
from thomas.information.mutual_information import (
    _plugin_mi_nats,
    contingency_table,
    mutual_information_table,
)
from thomas.information.significance.resampling import TestResult, resampling_p_value
from thomas.params import Integer, check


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
    n_tables = check("n_tables", n_tables, Integer(1))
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
    n_permutations = check("n_permutations", n_permutations, Integer(1))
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
