"""The schedule-redraw test: re-draw the robot's own command schedule from the law it was drawn by.

Exact (Fisher's randomisation test) at any autocorrelation of the feature data, when the robot
drew its schedule at random from a known law and the data are independent of that draw under the
null. This is the fixed-sample test; the anytime-valid (betting) test of the same null is
:class:`thomas.selfdetect.ScheduleRedrawTest`.
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from thomas.errors import InputError
from thomas.information.significance.resampling import (
    TestResult,
    resampling_p_value,
    resampling_p_values,
)
from thomas.params import Integer, check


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
        self.extend(check("n_redraws", n_redraws, Integer(1)))

    @property
    def n_redraws(self) -> int:
        """Number of re-drawn schedules held."""
        return len(self.schedules)

    def extend(self, n_more: int) -> "ScheduleRedrawNull":
        """Draw ``n_more`` further schedules from the same generator; returns ``self``."""
        n_more = check("n_more", n_more, Integer(1))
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
    n_redraws = check("n_redraws", n_redraws, Integer(1))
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
