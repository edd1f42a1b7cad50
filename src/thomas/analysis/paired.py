r"""Paired comparison of two strategies over the same seeds: mean difference, interval, p-value.

Runs of two strategies on the same seed (same panel, same novel panels) are paired; with
:math:`d_i = a_i - b_i` over the n seeds, :func:`paired_difference` gives

* the mean difference :math:`\bar d`;
* a percentile bootstrap interval: :math:`\bar d^*` of ``n_resamples`` resamples of the n seeds
  with replacement, and its :math:`(1 \pm \text{confidence})/2` quantiles;
* a two-sided sign-flip permutation p-value: under the null that each :math:`d_i` is symmetric
  about 0, flipping the signs at random leaves its distribution unchanged, so
  :math:`p = (1 + \#\{|\bar d^{\pm}| \ge |\bar d|\}) / (1 + B)` over B random sign vectors
  (exact enumeration of all :math:`2^n` when that is at most ``n_resamples``).

Seeds where either value is NaN are dropped (and counted). Calibration and power are checked on
generated data in ``tests/analysis/test_paired.py``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from thomas.errors import InputError

__all__ = ["PairedDifference", "paired_difference", "DEFAULT_RESAMPLES"]

DEFAULT_RESAMPLES = 10_000
"""Bootstrap resamples and random sign flips."""
_CHUNK = 2_000
"""Resamples drawn per block (bounds the memory to ~chunk * n floats)."""


@dataclass(frozen=True)
class PairedDifference:
    """Mean of a - b over paired seeds, its bootstrap interval and sign-flip p-value."""

    mean: float
    low: float
    high: float
    p_value: float
    n: int
    n_dropped: int


def paired_difference(a, b, *, confidence: float = 0.95, n_resamples: int = DEFAULT_RESAMPLES,
                      seed: int = 0) -> PairedDifference:
    """Compare paired values (module docs).

    Parameters
    ----------
    a, b : array of shape (n,)
        The two strategies' values, seed i in position i.
    confidence : float, default 0.95
    n_resamples : int, default :data:`DEFAULT_RESAMPLES`
    seed : int, default 0
        Seed of the resampling (fixed, so a table is reproducible).

    Returns
    -------
    PairedDifference
        NaN mean, interval and p-value with fewer than two complete pairs.
    """
    a = np.asarray(a, dtype=np.float64).reshape(-1)
    b = np.asarray(b, dtype=np.float64).reshape(-1)
    if a.shape != b.shape:
        raise InputError(f"paired values must have the same length; got {a.size} and {b.size}")
    if not 0.0 < confidence < 1.0:
        raise InputError(f"confidence must be in (0, 1); got {confidence!r}")
    if int(n_resamples) != n_resamples or n_resamples < 1:
        raise InputError(f"n_resamples must be a positive integer; got {n_resamples!r}")
    complete = np.isfinite(a) & np.isfinite(b)
    d = a[complete] - b[complete]
    n, dropped = int(d.size), int((~complete).sum())
    if n < 2:
        return PairedDifference(float(d.mean()) if n else float("nan"), float("nan"), float("nan"),
                                float("nan"), n, dropped)
    rng = np.random.default_rng(seed)
    means = np.concatenate([d[rng.integers(0, n, (min(_CHUNK, n_resamples - start), n))].mean(axis=1)
                            for start in range(0, n_resamples, _CHUNK)])
    low, high = np.quantile(means, [(1 - confidence) / 2, (1 + confidence) / 2])
    observed = abs(d.mean())
    tolerance = 1e-12 * max(1.0, float(np.abs(d).max()))
    if 2 ** n <= n_resamples:
        signs = np.array(list(itertools.product((-1.0, 1.0), repeat=n)))
        p_value = float(np.mean(np.abs(signs @ d / n) >= observed - tolerance))
    else:
        extreme = 0
        for start in range(0, n_resamples, _CHUNK):
            signs = rng.choice((-1.0, 1.0), (min(_CHUNK, n_resamples - start), n))
            extreme += int(np.sum(np.abs(signs @ d / n) >= observed - tolerance))
        p_value = (1 + extreme) / (1 + n_resamples)
    return PairedDifference(float(d.mean()), float(low), float(high), float(p_value), n, dropped)
