"""Figures of the button-learning experiment, regenerated from saved results.

* :func:`plot_success_curve` -- exploitation success vs training pushes (seed, Fig. 6); one run
  or the mean with a 95 % CI over seeds, per strategy.
* :func:`plot_press_cloud` -- observed press locations over the panel image, coloured by the
  acoustic outcome (seed, Fig. 8).
* :func:`plot_novel_heatmap` -- the visual model's Pr(V = buzzer | p) over a *novel* panel, with
  the true functional patches outlined.
* :func:`plot_learning_curves` -- several measures vs training pushes, one line per strategy
  with its interval (computed by the caller: ``mean``, ``low``, ``high`` columns);
* :func:`write_figures` -- the first three from a run folder written by
  :func:`thomas.buttons.storage.save_result`.

Matplotlib is used through :class:`matplotlib.figure.Figure` objects only (no pyplot state, no
display needed); files are written atomically.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from scipy import stats

from thomas.io.atomic import FIGURE_DPI, save_figure

__all__ = ["plot_success_curve", "plot_press_cloud", "plot_novel_heatmap", "plot_learning_curves",
           "write_figures", "save_figure", "FIGURE_FILES"]

FIGURE_FILES = {
    "success": "fig6_success.png",
    "presses": "fig8_presses.png",
    "heatmap": "novel_heatmap.png",
}
"""File names :func:`write_figures` writes into the run folder."""
CONFIDENCE = 0.95
PATCH_SIZE_PX = 10
BUZZER_COLOUR, SILENT_COLOUR = "#1a9850", "#d73027"


def plot_success_curve(evaluation: pd.DataFrame, *, ax=None):
    """Exploitation success rate vs training pushes.

    Parameters
    ----------
    evaluation : DataFrame
        Columns ``training_pushes``, ``success_rate`` and optionally ``strategy`` and ``seed``
        (several runs: mean and Student-t 95 % CI over seeds per strategy).
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib Figure
    """
    figure, ax = _figure_axes(ax, (5.0, 3.6))
    frame = evaluation.copy()
    if "strategy" not in frame:
        frame["strategy"] = "run"
    for strategy, group in frame.groupby("strategy", sort=True):
        summary = group.groupby("training_pushes").success_rate.agg(["mean", "std", "count"])
        x = summary.index.to_numpy()
        mean = summary["mean"].to_numpy() * 100
        line = ax.plot(x, mean, marker="o", label=strategy)[0]
        multi = summary["count"].to_numpy() > 1
        if multi.any():
            half = (stats.t.ppf(0.5 + CONFIDENCE / 2, np.maximum(summary["count"] - 1, 1))
                    * summary["std"].fillna(0) / np.sqrt(summary["count"])).to_numpy() * 100
            ax.fill_between(x, mean - half, mean + half, color=line.get_color(), alpha=0.2)
    ax.set_xlabel("training pushes")
    ax.set_ylabel("exploitation success (%)")
    ax.set_ylim(-2, 102)
    ax.set_xlim(left=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    return figure


def plot_learning_curves(curves: pd.DataFrame, titles: dict[str, str]):
    """Learning curves of several measures, one panel per measure, one line per strategy.

    Parameters
    ----------
    curves : DataFrame
        Columns ``measure``, ``strategy``, ``training_pushes``, ``mean``, ``low``, ``high`` (the
        interval is drawn as a band; computing it is the caller's).
    titles : dict of measure -> axis label
        Which measures to draw, in order.

    Returns
    -------
    matplotlib Figure
    """
    figure = Figure(figsize=(4.2 * len(titles), 3.6), dpi=FIGURE_DPI, layout="constrained")
    axes = figure.subplots(1, len(titles), squeeze=False)[0]
    for ax, (measure, title) in zip(axes, titles.items()):
        for strategy, group in curves[curves.measure == measure].groupby("strategy", sort=True):
            group = group.sort_values("training_pushes")
            line = ax.plot(group.training_pushes, group["mean"], marker="o", markersize=3, label=strategy)[0]
            ax.fill_between(group.training_pushes, group["low"], group["high"], color=line.get_color(), alpha=0.15)
        ax.set_xlabel("training pushes")
        ax.set_ylabel(title)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize="x-small")
    return figure


def plot_press_cloud(panel_image: np.ndarray, pushes: pd.DataFrame, *, ax=None):
    """Observed (tracked) press locations over the panel, coloured by the heard outcome.

    Parameters
    ----------
    panel_image : ndarray (H, W, 3) uint8
    pushes : DataFrame
        Columns ``phase``, ``observed_x``, ``observed_y`` (pixels), ``buzzer_detected``;
        training pushes are drawn.
    """
    figure, ax = _figure_axes(ax, (6.4, 4.8))
    ax.imshow(panel_image)
    train = pushes[(pushes.phase == "train") & pushes.observed_x.notna()]
    for value, colour, label in ((False, SILENT_COLOUR, "silent"), (True, BUZZER_COLOUR, "buzzer")):
        chosen = train[train.buzzer_detected == value]
        ax.scatter(chosen.observed_x, chosen.observed_y, s=14, c=colour, edgecolors="white",
                   linewidths=0.4, label=f"{label} ({len(chosen)})")
    ax.set_axis_off()
    ax.legend(loc="lower right", fontsize="small")
    return figure


def plot_novel_heatmap(novel_image, probability, functional_patches=None, board_patches=None, *,
                       ax=None):
    """Pr(V = buzzer | p) over a novel panel, patch by patch, over the image.

    Parameters
    ----------
    novel_image : ndarray (H, W, 3) uint8
    probability : ndarray (R, C)
    functional_patches : ndarray (R, C) bool, optional
        Outlined (ground truth).
    board_patches : ndarray (R, C) bool, optional
        The panel's patches (board, housings, caps): its outline is drawn and the patches off the
        panel (walls, floor: not part of the detection task) are greyed out.
    """
    figure, ax = _figure_axes(ax, (6.4, 4.8))
    height, width = novel_image.shape[:2]
    ax.imshow(novel_image, alpha=0.55)
    shown = ax.imshow(probability, extent=(0, width, height, 0), cmap="magma", vmin=0, vmax=1,
                      alpha=0.6, interpolation="nearest")
    if board_patches is not None:
        board = np.asarray(board_patches, dtype=bool)
        ax.imshow(np.where(board, np.nan, 1.0), extent=(0, width, height, 0), cmap="Greys",
                  vmin=0, vmax=1, alpha=0.55, interpolation="nearest")
        ax.contour(np.arange(board.shape[1]) * PATCH_SIZE_PX + PATCH_SIZE_PX / 2,
                   np.arange(board.shape[0]) * PATCH_SIZE_PX + PATCH_SIZE_PX / 2,
                   board.astype(float), levels=[0.5], colors="white", linewidths=1.5)
    if functional_patches is not None:
        rows, cols = np.nonzero(functional_patches)
        ax.scatter(cols * PATCH_SIZE_PX + PATCH_SIZE_PX / 2, rows * PATCH_SIZE_PX + PATCH_SIZE_PX / 2,
                   s=4, marker="s", facecolors="none", edgecolors="cyan", linewidths=0.5)
    figure.colorbar(shown, ax=ax, fraction=0.035, label="Pr(V = buzzer | patch)")
    ax.set_axis_off()
    return figure


def _figure_axes(ax, size):
    if ax is not None:
        return ax.figure, ax
    figure = Figure(figsize=size, dpi=FIGURE_DPI, layout="constrained")
    return figure, figure.add_subplot()




def write_figures(run_dir) -> dict[str, Path]:
    """Regenerate the three figures from a saved run folder.

    Parameters
    ----------
    run_dir : path
        A folder written by :func:`thomas.buttons.storage.save_result`.

    Returns
    -------
    dict of name -> Path of the PNG written
    """
    run_dir = Path(run_dir)
    pushes = pd.read_parquet(run_dir / "pushes.parquet")
    evaluation = pd.read_parquet(run_dir / "evaluation.parquet")
    summary = json.loads((run_dir / "summary.json").read_text())
    with np.load(run_dir / "images.npz") as images:
        arrays = {name: images[name] for name in images.files}
    written = {}
    if len(evaluation) and evaluation.success_rate.notna().any():
        frame = evaluation.assign(strategy=f"exploitation after {summary['config_strategy']}")
        figure = plot_success_curve(frame)
        n_eval = int(evaluation.n_eval_pushes.max())
        figure.axes[0].set_title(f"seed {summary['config_seed']}: {n_eval} evaluation pushes per point")
        written["success"] = run_dir / FIGURE_FILES["success"]
        save_figure(figure, written["success"])
    figure = plot_press_cloud(arrays["panel_image"], pushes)
    written["presses"] = run_dir / FIGURE_FILES["presses"]
    save_figure(figure, written["presses"])
    if "novel_buzzer_probability" in arrays:
        figure = plot_novel_heatmap(arrays["novel_image"], arrays["novel_buzzer_probability"],
                                    arrays.get("novel_functional_patches"),
                                    arrays.get("novel_board_patches"))
        written["heatmap"] = run_dir / FIGURE_FILES["heatmap"]
        save_figure(figure, written["heatmap"])
    return written
