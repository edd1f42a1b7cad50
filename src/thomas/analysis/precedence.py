"""Which measure changes first within a run: half-change times and their paired lag (H2).

The coincidence test of :mod:`thomas.analysis.study` needs a detected transition in both
measures of a run, which few runs have. This module asks a weaker, model-free question of every
run: *when has each measure made half of its change?*

For one run and one measure with values ``y_i`` at steps ``s_i`` and a registered direction
(``"rise"`` or ``"fall"``), the **half-change time** is

1. the isotonic regression ``f`` of ``y`` on ``s`` (non-decreasing for a rise, non-increasing for a
   fall; :class:`sklearn.isotonic.IsotonicRegression`), the best monotone approximation of the
   run in least squares;
2. its total change ``f_last - f_first`` (none, and no time, if ``f`` is flat);
3. the first step at which ``f`` has covered ``fraction`` (default 1/2) of that change, linearly
   interpolated between the two samples around the crossing: for a rise,
   ``t = s_{i-1} + (level - f_{i-1}) / (f_i - f_{i-1}) * (s_i - s_{i-1})`` with
   ``level = f_first + fraction (f_last - f_first)`` and ``i`` the first index with
   ``f_i >= level``.

A jump between two samples is placed midway between them; a linear ramp at its midpoint. The
**lag** of two measures in a run is the difference of their half-change times; across runs its
median, bootstrap CI, Wilcoxon signed-rank test and the Spearman correlation of the times are
those of :func:`thomas.analysis.study.paired_lag`. This is "which changes first", not a claim that
either change is a transition.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from sklearn.isotonic import IsotonicRegression

from thomas.analysis.study import paired_lag
from thomas.errors import InputError

__all__ = ["DIRECTIONS", "HALF", "half_change_step", "half_change_times", "precedence"]

DIRECTIONS = ("rise", "fall")
HALF = 0.5
"""Default fraction of the change that defines the half-change time."""
MIN_SAMPLES = 2
"""Samples a run needs for a half-change time."""


def half_change_step(steps, values, *, direction: str, fraction: float = HALF) -> float:
    """Step at which the run's best monotone approximation has made ``fraction`` of its change.

    Parameters
    ----------
    steps : array_like, shape (n,)
        Strictly increasing steps (e.g. training pushes).
    values : array_like, shape (n,)
        Finite values of the measure.
    direction : {"rise", "fall"}
        The direction the measure is expected to change in (fixed before looking at data).
    fraction : float
        In (0, 1).

    Returns
    -------
    float
        The half-change time in the units of ``steps``; NaN when the monotone fit is flat (no
        change in ``direction``) or there are fewer than 2 samples.
    """
    if direction not in DIRECTIONS:
        raise InputError(f"direction must be one of {', '.join(DIRECTIONS)}; got {direction!r}",
                         option="direction")
    if not 0 < fraction < 1:
        raise InputError(f"fraction must be in (0, 1); got {fraction!r}", option="fraction")
    steps = np.asarray(steps, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    if steps.shape != values.shape or steps.ndim != 1:
        raise InputError(f"steps and values must be 1-D of one length; got {steps.shape}, "
                         f"{values.shape}", option="values")
    if not (np.all(np.isfinite(steps)) and np.all(np.isfinite(values))):
        raise InputError("steps and values must be finite", option="values")
    if len(steps) < MIN_SAMPLES:
        return float("nan")
    if np.any(np.diff(steps) <= 0):
        raise InputError("steps must be strictly increasing", option="steps")
    sign = 1.0 if direction == "rise" else -1.0
    fit = IsotonicRegression(increasing=True).fit_transform(steps, sign * values)
    change = fit[-1] - fit[0]
    if not change > 0:
        return float("nan")
    level = fit[0] + fraction * change
    index = int(np.argmax(fit >= level - 1e-12 * change))
    if index == 0:
        return float(steps[0])
    before, after = fit[index - 1], fit[index]
    share = (level - before) / (after - before)
    return float(steps[index - 1] + share * (steps[index] - steps[index - 1]))


def half_change_times(results: pd.DataFrame, *, metrics: dict, step: str,
                      fraction: float = HALF) -> pd.DataFrame:
    """Half-change time of every (config, seed, metric) of a sweep's results.

    Parameters
    ----------
    results : DataFrame
        Sweep results (``config_id`` optional, ``seed``, ``step`` and the metric columns); rows
        where a metric is NaN are steps it was not measured at and are left out.
    metrics : dict
        ``metric -> direction`` ("rise" or "fall").
    step : str
        Time column.
    fraction : float

    Returns
    -------
    DataFrame
        One row per (config_id, seed, metric): ``n_points`` and ``half_change`` (NaN if none).
    """
    missing = [c for c in ("seed", step, *metrics) if c not in results.columns]
    if missing:
        raise InputError(f"results lack column(s) {', '.join(missing)}", option="metrics")
    if "config_id" not in results:
        results = results.assign(config_id="all")
    rows = []
    for (config, seed), run in results.groupby(["config_id", "seed"], sort=False):
        run = run.sort_values(step)
        for metric, direction in metrics.items():
            kept = run[[step, metric]].dropna()
            rows.append({"config_id": config, "seed": seed, "metric": metric,
                         "direction": direction, "n_points": len(kept),
                         "half_change": half_change_step(kept[step].to_numpy(), kept[metric].to_numpy(),
                                                         direction=direction, fraction=fraction)})
    return pd.DataFrame(rows)


def precedence(times: pd.DataFrame, *, first: str, second: str, seed=None) -> pd.DataFrame:
    """Lag ``half_change(second) - half_change(first)`` across the runs of each config.

    Parameters
    ----------
    times : DataFrame
        :func:`half_change_times` output.
    first, second : str
        Metrics (e.g. a representation measure and behaviour).
    seed : int, Generator or None
        For the bootstrap.

    Returns
    -------
    DataFrame
        One row per config: ``first``, ``second``, ``n_runs``, ``n_both`` (runs with both times)
        and the :func:`~thomas.analysis.study.paired_lag` statistics (``median_lag``, ``lag_ci``,
        ``wilcoxon_p``, ``spearman_rho``, ``spearman_p``; None below its minimum of runs).
    """
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    rows = []
    for config, group in times.groupby("config_id", sort=False):
        wide = group.pivot_table(index="seed", columns="metric", values="half_change",
                                 aggfunc="first", dropna=False)
        for metric in (first, second):
            if metric not in wide:
                raise InputError(f"no half-change times of {metric!r}", option="metrics")
        both = wide[[first, second]].dropna()
        rows.append({"config_id": config, "first": first, "second": second, "n_runs": len(wide),
                     **paired_lag(both[first].to_numpy(), both[second].to_numpy(), rng)})
    return pd.DataFrame(rows)
