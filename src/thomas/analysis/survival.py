r"""Time to an event with censored runs: the Kaplan-Meier estimate and its median.

A run that never reaches a threshold (success >= 90 %, say) within its budget is *censored* at the
budget: it is known only that its time exceeds it. Dropping such runs, or taking the median of the
runs that got there, makes a strategy that often fails look fast. The Kaplan-Meier estimate keeps
them. At the distinct event times :math:`t_1 < t_2 < \dots`, with :math:`d_i` events among the
:math:`n_i` runs still at risk (time >= t_i, censored ones included),

.. math::

    \hat S(t) = \prod_{t_i \le t} \left(1 - \frac{d_i}{n_i}\right), \qquad
    \widehat{\mathrm{Var}}\,\log \hat S(t) = \sum_{t_i \le t} \frac{d_i}{n_i (n_i - d_i)}
    \quad\text{(Greenwood)}.

The pointwise interval is the log(-log) one (it stays inside [0, 1]):
:math:`\hat S^{\exp(\pm z\,\sigma/\log \hat S)}` with :math:`\sigma^2` the Greenwood sum above.
The median is the first time with :math:`\hat S(t) \le 1/2`; its interval (Brookmeyer & Crowley,
Biometrics 1982, in the form of inverting the pointwise band: the times at which S(t) = 1/2 is
inside the band) runs from the first time the band's lower limit is <= 1/2 to the first time its
upper limit is; None where that never happens within the data (the median, or its upper limit,
is beyond the longest follow-up).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

from thomas.errors import InputError

__all__ = ["KaplanMeier", "kaplan_meier"]


@dataclass(frozen=True)
class KaplanMeier:
    """The Kaplan-Meier estimate at the distinct event times.

    Attributes
    ----------
    times : ndarray (m,)
        Distinct times at which at least one event happened, increasing.
    at_risk, events : ndarray (m,) int
        n_i and d_i at each of them.
    survival : ndarray (m,)
        S(t_i), the estimated share of runs whose event is later than t_i.
    lower, upper : ndarray (m,)
        Pointwise log(-log) confidence band of S(t_i) (NaN where S = 0 or 1 has no band).
    median : float or None
        First t_i with S(t_i) <= 1/2; None if S stays above 1/2 (more than half censored
        before an event).
    median_lower, median_upper : float or None
        The median's confidence interval (module docs); None = beyond the data.
    confidence : float
    n_runs, n_censored : int
    """

    times: np.ndarray
    at_risk: np.ndarray
    events: np.ndarray
    survival: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    median: float | None
    median_lower: float | None
    median_upper: float | None
    confidence: float
    n_runs: int
    n_censored: int


def kaplan_meier(times, observed, *, confidence: float = 0.95) -> KaplanMeier:
    """Kaplan-Meier estimate of the time to an event (module docs).

    Parameters
    ----------
    times : array of shape (n,)
        Each run's event time, or its censoring time where the event was not observed.
    observed : array of shape (n,), bool
        True where the event happened at ``times``; False = censored there.
    confidence : float, default 0.95

    Returns
    -------
    KaplanMeier
    """
    times = np.asarray(times, dtype=np.float64).reshape(-1)
    observed = np.asarray(observed, dtype=bool).reshape(-1)
    if times.shape != observed.shape or times.size == 0:
        raise InputError(f"times ({times.size}) and observed ({observed.size}) must be non-empty and "
                         "of the same length")
    if not np.all(np.isfinite(times)):
        raise InputError("times must be finite (give censored runs their censoring time)")
    if not 0.0 < confidence < 1.0:
        raise InputError(f"confidence must be in (0, 1); got {confidence!r}")
    event_times = np.unique(times[observed])
    at_risk = np.array([(times >= t).sum() for t in event_times], dtype=np.int64)
    events = np.array([((times == t) & observed).sum() for t in event_times], dtype=np.int64)
    survival = np.cumprod(1.0 - events / at_risk)
    with np.errstate(divide="ignore", invalid="ignore"):
        greenwood = np.cumsum(events / (at_risk * (at_risk - events)))
        z = stats.norm.ppf(0.5 + confidence / 2.0)
        log_survival = np.log(survival)
        spread = z * np.sqrt(greenwood) / np.abs(log_survival)
        lower = survival ** np.exp(spread)
        upper = survival ** np.exp(-spread)
    undefined = (survival <= 0.0) | (survival >= 1.0) | ~np.isfinite(spread)
    lower, upper = np.where(undefined, np.nan, lower), np.where(undefined, np.nan, upper)
    # where S = 0 the band is degenerate: the lower limit is 0 as well
    lower = np.where(survival <= 0.0, 0.0, lower)
    upper = np.where(survival <= 0.0, 0.0, upper)
    return KaplanMeier(event_times, at_risk, events, survival, lower, upper,
                       _first_at_or_below(event_times, survival),
                       _first_at_or_below(event_times, lower),
                       _first_at_or_below(event_times, upper),
                       float(confidence), int(times.size), int((~observed).sum()))


def _first_at_or_below(times, curve, level: float = 0.5) -> float | None:
    below = np.flatnonzero(np.nan_to_num(curve, nan=1.0) <= level)
    return float(times[below[0]]) if below.size else None
