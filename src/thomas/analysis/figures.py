"""Figures of the phase analysis: curves with their fitted jumps, and the onset distribution; the
figures of a control study (:func:`plot_control_study`).

Every figure is drawn from saved results (a curves table and the :class:`~thomas.analysis.phase.
RunPhase` records or their table) and written atomically (temporary file + rename). matplotlib
is used with the non-interactive ``Agg`` backend.
"""

from __future__ import annotations

from os import PathLike
from pathlib import Path

import numpy as np
import pandas as pd

from thomas.analysis.curves import DEFAULT_METRIC, RUN_COLUMN, STEP_COLUMN
from thomas.io.atomic import save_figure

__all__ = ["plot_phase_runs", "plot_control_study"]

MAX_PANELS = 12
"""Runs drawn in the per-run panel figure (transitions first)."""
PANEL_COLUMNS = 4
PANEL_SIZE_IN = (3.2, 2.4)


def plot_phase_runs(
    curves: pd.DataFrame,
    results,
    path: str | PathLike,
    *,
    metric: str = DEFAULT_METRIC,
    max_panels: int = MAX_PANELS,
) -> Path:
    """Per-run panels (data, fitted logistic, onset and its CI) plus the onset histogram.

    Parameters
    ----------
    curves : DataFrame
        ``run, step, metric`` table.
    results : list of RunPhase
        From :meth:`thomas.analysis.phase.PhaseDetector.detect`.
    path : str or PathLike
        Output image (``.png``, ``.pdf``, ``.svg``).
    metric : str
    max_panels : int
        Runs shown (transitions first, then the others, in input order).

    Returns
    -------
    Path
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from scipy.special import expit

    shown = sorted(results, key=lambda r: not r.transition)[:max_panels]
    n_panels = len(shown) + 1
    rows = int(np.ceil(n_panels / PANEL_COLUMNS))
    columns = min(PANEL_COLUMNS, n_panels)
    figure, axes = plt.subplots(rows, columns, squeeze=False,
                                figsize=(PANEL_SIZE_IN[0] * columns, PANEL_SIZE_IN[1] * rows))
    by_run = {str(run): frame for run, frame in curves.groupby(RUN_COLUMN, sort=False)}
    for axis, result in zip(axes.ravel(), shown):
        frame = by_run[result.run].sort_values(STEP_COLUMN)
        steps = frame[STEP_COLUMN].to_numpy(float)
        axis.plot(steps, frame[metric].to_numpy(float), ".", ms=2, color="0.5")
        if result.logistic_onset is not None:
            fitted = result.level_before + (result.level_after - result.level_before) * expit(
                (steps - result.logistic_onset) / max(result.logistic_width, 1e-12))
            style = "C3" if result.transition else "C0"
            axis.plot(steps, fitted, "-", color=style, lw=1.2)
        if result.transition:
            axis.axvline(result.onset, color="C3", lw=0.8)
            axis.axvspan(*result.ci, color="C3", alpha=0.2)
        label = "transition" if result.transition else f"smooth ({result.best_smooth_model})"
        axis.set_title(f"{result.run}: {label}", fontsize=8)
        axis.tick_params(labelsize=7)
    onset_axis = axes.ravel()[len(shown)]
    onsets = [r.onset for r in results if r.transition]
    if onsets:
        onset_axis.hist(onsets, bins=min(30, max(5, len(onsets) // 3)), color="C3")
    onset_axis.set_title(f"onsets ({len(onsets)} of {len(results)} runs)", fontsize=8)
    onset_axis.set_xlabel(STEP_COLUMN, fontsize=7)
    onset_axis.tick_params(labelsize=7)
    for axis in axes.ravel()[n_panels:]:
        axis.set_visible(False)
    figure.tight_layout()
    return save_figure(figure, path)


def plot_control_study(study) -> dict:
    """A :class:`~thomas.analysis.control_study.ControlStudy`'s figures: ``hysteresis``, ``move``
    and (when a switch threshold is known) ``recovery``.

    Returns
    -------
    dict of str to matplotlib.figure.Figure
    """
    import matplotlib

    matplotlib.use("Agg")
    figures = {"hysteresis": _hysteresis_figure(study.curves["sweep"]),
               "move": _move_figure(study.curves["move"], study.protocol)}
    recovery = _recovery_figure(study)
    if recovery is not None:
        figures["recovery"] = recovery
    return figures


def _memory_grid(memories, column_width_in: float):
    """Two rows (evidence, decision) by one column per memory."""
    import matplotlib.pyplot as plt

    return plt.subplots(2, len(memories), figsize=(column_width_in * len(memories), 5.6),
                        squeeze=False)


def _finish_grid(fig, axes, evidence_label: str, decision_label: str):
    axes[0, 0].set_ylabel(evidence_label)
    axes[1, 0].set_ylabel(decision_label)
    axes[0, 0].legend(fontsize=6)
    fig.tight_layout()
    return fig


def _hysteresis_figure(sweep: pd.DataFrame):
    """The median response and decision of the coupling sweep, up and down, per memory."""
    memories = list(dict.fromkeys(sweep["memory"]))
    fig, axes = _memory_grid(memories, 3.2)
    for k, memory in enumerate(memories):
        part = sweep[sweep["memory"] == memory]
        for branch, style in (("up", "-"), ("down", "--")):
            b = part[part["branch"] == branch]
            axes[0, k].plot(b["q"], b["mi_bits"], style, label=f"{branch} vs q")
            axes[0, k].plot(b["q_window"], b["mi_bits"], style, alpha=0.5,
                            label=f"{branch} vs q in memory")
            axes[1, k].plot(b["q"], b["decision"], style, label=branch)
        axes[0, k].set_title(memory)
        axes[1, k].set_xlabel("coupling q")
    return _finish_grid(fig, axes, "median I(M;D), bits", "median decision (1 = self)")


def _move_figure(move: pd.DataFrame, protocol):
    """The mean response and decision of the move runs over time, per memory and q0."""
    memories = list(dict.fromkeys(move["memory"]))
    fig, axes = _memory_grid(memories, 4.5)
    for k, memory in enumerate(memories):
        part = move[move["memory"] == memory]
        for coupling, chunk in part.groupby("config.coupling"):
            axes[0, k].plot(chunk["t_s"], chunk["mi_bits"], label=f"q0 = {coupling:g}")
            axes[1, k].plot(chunk["t_s"], chunk["decision"], label=f"q0 = {coupling:g}")
        for ax in axes[:, k]:
            ax.axvspan(protocol.t0_s, protocol.t1_s, color="0.9")
        axes[0, k].set_title(f"{memory}: moved to the other arm in "
                             f"[{protocol.t0_s:g}, {protocol.t1_s:g}) s")
        axes[1, k].set_xlabel("t (s)")
    return _finish_grid(fig, axes, "mean I(M;D), bits", "fraction of runs 'self'")


def _recovery_figure(study):
    """Median times after the move against q0, with the window's predictions; None without a
    switch threshold."""
    import matplotlib.pyplot as plt

    window = study.protocol.window_s
    label = study.window_label
    recovery = study.recovery
    recovery = recovery[(recovery["memory"] == label) & (recovery["coupling"] > 0)]
    q_star = float(np.nanmedian(study.switches[study.switches["memory"] == label]["q_up"]))
    if not (len(recovery) and np.isfinite(q_star)):
        return None
    fig, ax = plt.subplots(figsize=(5.5, 4))
    levels = np.array(sorted(recovery["coupling"].unique()))
    for column, marker, text in (("tau_off_s", "v", "to 'not self' after the move"),
                                 ("tau_on_s", "^", "back to 'self' after the return"),
                                 ("half_recovery_s", "o", "MI half recovered")):
        medians = recovery.groupby("coupling")[column].median().reindex(levels)
        ax.plot(levels, medians, marker, label=text)
    q = np.linspace(q_star, 1.0, 100)
    ax.plot(q, window * (1 - q_star / q), ":", color="C0", label="W (1 - q*/q0)")
    ax.plot(q, window * q_star / q, ":", color="C1", label="W q*/q0")
    ax.axvline(q_star, color="0.6", lw=0.8)
    ax.set_xlabel("coupling q0")
    ax.set_ylabel("median time (s)")
    ax.set_title(f"{label}: recovery after the move (q* = {q_star:.2f})")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig
