"""Statistics of one run's response to a control parameter swept up and down, or perturbed.

A run of a control experiment records a response (evidence, a decision) while a control
parameter is swept up then down, or held and perturbed for a while. These are the per-run numbers
the control study (:mod:`thomas.analysis.control_study`) tests across runs: the hysteresis loop
(:func:`loop_area`), the switch of a decision (:func:`switch_index`), and the times of a
perturbation's effects (:func:`settle_time`, :func:`half_recovery_time`, :func:`fall_time`).
"""

from __future__ import annotations

import numpy as np

from thomas.errors import InputError

__all__ = [
    "DEFAULT_LOOP_GRID",
    "SWITCH_PERSISTENCE",
    "loop_area",
    "switch_index",
    "settle_time",
    "half_recovery_time",
    "fall_time",
]

DEFAULT_LOOP_GRID = np.linspace(0.1, 0.9, 33)
"""Control values at which the two branches of a sweep are compared (registered: 0.1-0.9)."""
SWITCH_PERSISTENCE = 5
"""A decision switch is the first of this many consecutive "self" steps (registered)."""


def _branch(x, y) -> tuple[np.ndarray, np.ndarray]:
    """Sorted unique ``x`` with the mean ``y`` of each."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.shape != y.shape or x.ndim != 1:
        raise InputError(f"a branch needs x and y of one shape, got {x.shape} and {y.shape}",
                         option="x")
    keep = np.isfinite(x) & np.isfinite(y)
    unique, inverse = np.unique(x[keep], return_inverse=True)
    sums = np.bincount(inverse, weights=y[keep], minlength=unique.size)
    counts = np.bincount(inverse, minlength=unique.size)
    return unique, sums / np.maximum(counts, 1)


def loop_area(x_up, y_up, x_down, y_down, grid=DEFAULT_LOOP_GRID) -> float:
    """Signed hysteresis: mean over ``grid`` of the down branch minus the up branch.

    Each branch is linearly interpolated in its control ``x`` (repeated ``x`` are averaged);
    grid points outside either branch's range of ``x`` are left out.

    Parameters
    ----------
    x_up, y_up : array_like, shape (n,)
        Control and response on the way up.
    x_down, y_down : array_like, shape (m,)
        ... and on the way down.
    grid : array_like
        Control values compared.

    Returns
    -------
    float
        In the response's units; NaN if no grid point is inside both branches. Positive: the
        response stays higher on the way down (it remembers the high control).
    """
    xu, yu = _branch(x_up, y_up)
    xd, yd = _branch(x_down, y_down)
    grid = np.asarray(grid, dtype=float)
    if xu.size < 2 or xd.size < 2:
        return float("nan")
    inside = (grid >= max(xu[0], xd[0])) & (grid <= min(xu[-1], xd[-1]))
    if not inside.any():
        return float("nan")
    g = grid[inside]
    return float(np.mean(np.interp(g, xd, yd) - np.interp(g, xu, yu)))


def switch_index(indicator, persistence: int = SWITCH_PERSISTENCE) -> int | None:
    """First index ``i`` with ``indicator[i : i + persistence]`` all true, or None."""
    on = np.asarray(indicator, dtype=float) > 0.5
    if persistence < 1:
        raise InputError(f"persistence must be >= 1, got {persistence}", option="persistence")
    if on.size < persistence:
        return None
    runs = np.convolve(on.astype(int), np.ones(persistence, dtype=int), mode="valid")
    hits = np.flatnonzero(runs == persistence)
    return int(hits[0]) if hits.size else None


def settle_time(t, indicator, start_s: float, end_s: float, target: bool) -> float:
    """Time from ``start_s`` until the indicator equals ``target`` for good (until ``end_s``).

    Parameters
    ----------
    t : array_like, shape (n,)
        Increasing times, seconds.
    indicator : array_like, shape (n,)
        0/1 decisions.
    start_s, end_s : float
        The span ``[start_s, end_s)`` considered.
    target : bool

    Returns
    -------
    float
        ``s - start_s`` for the first step ``s`` in the span from which every step of the span
        equals ``target`` (0 if all do); NaN if the last step of the span does not (censored).
    """
    t = np.asarray(t, dtype=float)
    value = np.asarray(indicator, dtype=float) > 0.5
    span = (t >= start_s) & (t < end_s)
    if not span.any():
        return float("nan")
    ts, vs = t[span], value[span] == bool(target)
    if not vs[-1]:
        return float("nan")
    wrong = np.flatnonzero(~vs)
    first = 0 if wrong.size == 0 else wrong[-1] + 1
    return float(ts[first] - start_s)


def half_recovery_time(t, y, start_s: float, end_s: float, baseline: float, level: float) -> float:
    """Time from ``start_s`` until ``y`` first regains half of ``level - baseline``.

    Returns
    -------
    float
        Seconds; NaN if ``y`` stays below ``baseline + (level - baseline) / 2`` in
        ``[start_s, end_s)`` or if ``level <= baseline`` (nothing to recover).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if not level > baseline:
        return float("nan")
    span = (t >= start_s) & (t < end_s)
    hit = np.flatnonzero(span & (y >= baseline + 0.5 * (level - baseline)))
    return float(t[hit[0]] - start_s) if hit.size else float("nan")


def fall_time(t, y, start_s: float, end_s: float, high: float, low: float) -> float:
    """10-90 % fall time after ``start_s``: from first below 90 % to first below 10 % of the drop.

    Returns
    -------
    float
        Seconds; NaN if ``high <= low`` or a level is not reached in ``[start_s, end_s)``.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if not high > low:
        return float("nan")
    span = (t >= start_s) & (t < end_s)
    drop = high - low
    upper = np.flatnonzero(span & (y <= high - 0.1 * drop))
    lower = np.flatnonzero(span & (y <= low + 0.1 * drop))
    if upper.size == 0 or lower.size == 0:
        return float("nan")
    return float(t[lower[0]] - t[upper[0]])
