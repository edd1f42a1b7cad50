"""Multiple-testing corrections by name: ``(p_values, alpha) -> (reject, adjusted)``.

:func:`benjamini_hochberg` and :func:`benjamini_yekutieli` control the false discovery rate (their
adjusted values are :func:`scipy.stats.false_discovery_control`'s); :func:`holm` and
:func:`bonferroni` the family-wise error rate. :func:`correct` picks one from :data:`CORRECTIONS`.

References
----------
.. [BH1995] Y. Benjamini and Y. Hochberg, "Controlling the false discovery rate", *J. R. Stat.
   Soc. B* 57 (1995) 289-300.
.. [BY2001] Y. Benjamini and D. Yekutieli, "The control of the false discovery rate in multiple
   testing under dependency", *Ann. Statist.* 29 (2001) 1165-1188.
.. [Holm1979] S. Holm, "A simple sequentially rejective multiple test procedure", *Scand. J.
   Statist.* 6 (1979) 65-70.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from scipy.stats import false_discovery_control

from thomas.errors import InputError
from thomas.params import LEVEL, check
from thomas.registry import Registry


def _check_p_values(p_values, alpha: float) -> np.ndarray:
    p = np.asarray(p_values, dtype=float)
    if p.ndim != 1:
        raise InputError(f"p_values must be 1-D, got shape {p.shape}")
    check("alpha", alpha, LEVEL)
    bad = ~np.isfinite(p) | (p < 0.0) | (p > 1.0)
    if bad.any():
        index = int(np.flatnonzero(bad)[0])
        raise InputError(f"p_values[{index}] = {p[index]} is not a probability in [0, 1]")
    return p


def _false_discovery(p_values, alpha: float, method: str) -> tuple[np.ndarray, np.ndarray]:
    p = _check_p_values(p_values, alpha)
    if p.size == 0:
        return np.zeros(0, dtype=bool), np.zeros(0)
    q_values = false_discovery_control(p, method=method)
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
        BH-adjusted p-values ``min_{j >= i} (m / j) p_(j)``, clipped to 1, in the input order
        (:func:`scipy.stats.false_discovery_control` with ``method="bh"``).
    """
    return _false_discovery(p_values, alpha, "bh")


def benjamini_yekutieli(p_values, alpha: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Benjamini–Yekutieli: BH with ``m`` replaced by ``m sum_{i<=m} 1/i`` [BY2001]_.

    Controls the false discovery rate at ``alpha`` under *any* dependence between the p-values
    (e.g. circular-shift p-values of many features against one shared delay series), at the
    price of about ``log m`` times smaller thresholds than BH.

    Parameters and returns as :func:`benjamini_hochberg`; the adjusted values are
    ``min_{j >= i} c_m (m / j) p_(j)`` with ``c_m = sum_{i=1}^m 1/i``, clipped to 1
    (:func:`scipy.stats.false_discovery_control` with ``method="by"``).
    """
    return _false_discovery(p_values, alpha, "by")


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


CORRECTIONS: Registry[Callable[..., tuple[np.ndarray, np.ndarray]]] = Registry(
    "correction",
    {"bh": benjamini_hochberg, "by": benjamini_yekutieli, "holm": holm, "bonferroni": bonferroni},
)
"""Multiple-testing corrections by name, each ``(p_values, alpha) -> (reject, adjusted)``:
``"bh"`` and ``"by"`` control the false discovery rate, ``"holm"`` and ``"bonferroni"`` the
family-wise error rate."""

FALSE_DISCOVERY_RATE = ("bh", "by")
"""The corrections of :data:`CORRECTIONS` that control the false discovery rate (the others
control the family-wise error rate)."""


def available_corrections() -> tuple[str, ...]:
    """Names accepted by :func:`correct`, sorted."""
    return CORRECTIONS.names()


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
    return CORRECTIONS.get(method)(p_values, alpha)
