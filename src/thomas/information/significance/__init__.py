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

One module per concept: :mod:`.resampling` (resampling p-values, declustering),
:mod:`.iid` (G-test, permutation test), :mod:`.circular_shift` (the FFT engine, the minimum
shift and the null window), :mod:`.schedule_redraw` (the re-drawn-schedule null) and
:mod:`.corrections`.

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
(``P(p <= α) <= α``) for exchangeable nulls (:mod:`.resampling`).
"""

from thomas.information.significance.circular_shift import (
    DEFAULT_MIN_SHIFT_FRACTION,
    FFT_CHUNK_VALUES,
    circular_shift_mi,
    circular_shift_p_values,
    circular_shift_test,
    min_shift_for,
    min_shift_from_seconds,
    shift_null,
)
from thomas.information.significance.corrections import (
    CORRECTIONS,
    FALSE_DISCOVERY_RATE,
    available_corrections,
    benjamini_hochberg,
    benjamini_yekutieli,
    bonferroni,
    correct,
    holm,
)
from thomas.information.significance.iid import g_test, iid_null_tables, iid_permutation_test
from thomas.information.significance.resampling import (
    DEFAULT_CLUSTER_QUANTILE,
    TIE_TOLERANCE,
    TestResult,
    declustered_p_values,
    exceedance_cluster_size,
    resampling_p_value,
    resampling_p_values,
)
from thomas.information.significance.schedule_redraw import ScheduleRedrawNull, schedule_redraw_test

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
    "min_shift_for",
    "min_shift_from_seconds",
    "shift_null",
    "FFT_CHUNK_VALUES",
    "schedule_redraw_test",
    "ScheduleRedrawNull",
    "benjamini_hochberg",
    "benjamini_yekutieli",
    "holm",
    "bonferroni",
    "CORRECTIONS",
    "FALSE_DISCOVERY_RATE",
    "available_corrections",
    "correct",
    "resampling_p_value",
    "resampling_p_values",
    "DEFAULT_CLUSTER_QUANTILE",
    "exceedance_cluster_size",
    "declustered_p_values",
]
