"""Figures of the button-learning experiment, regenerated from saved results.

* :func:`plot_success_curve` -- exploitation success vs training pushes (seed, Fig. 6); one run
  or the mean with a 95 % CI over seeds, per strategy.
* :func:`plot_press_cloud` -- observed press locations over the panel image, coloured by the
  acoustic outcome (seed, Fig. 8).
* :func:`plot_novel_heatmap` -- the visual model's Pr(V = buzzer | p) over a *novel* panel, with
  the true functional patches outlined.
* :func:`plot_learning_curves` -- several measures vs training pushes, one line per strategy
  with its interval (computed by the caller: ``mean``, ``low``, ``high`` columns);
* :func:`plot_contacts` -- presses that rang with a part of the finger other than the tip: the
  tracked fingertip against the contact point over the panel, and press frames (seed, Fig. 7);
* :func:`plot_audio_density` -- the auditory event point cloud and its thresholded density, the
  prior work's labels (seed, Fig. 8a; :mod:`thomas.buttons.labels`);
* :func:`write_figures` -- the figures from a run folder written by
  :func:`thomas.buttons.storage.save_result` (the success curve, the press cloud, the heat map,
  and Figs. 7 and 8a when the run saved what they need).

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
from thomas.vision.features import PATCH_SIZE_PX

__all__ = ["plot_success_curve", "plot_press_cloud", "plot_novel_heatmap", "plot_learning_curves",
           "plot_contacts", "plot_audio_density", "write_figures", "save_figure", "FIGURE_FILES"]

FIGURE_FILES = {
    "success": "fig6_success.png",
    "presses": "fig8_presses.png",
    "heatmap": "novel_heatmap.png",
    "contacts": "fig7_contacts.png",
    "audio": "fig8a_audio.png",
}
"""File names :func:`write_figures` writes into the run folder."""
CONFIDENCE = 0.95
BUZZER_COLOUR, SILENT_COLOUR = "#1a9850", "#d73027"
#: Colours of the finger parts in Fig. 7, and of the tracked point.
PART_COLOURS = {"tip": "#4d4d4d", "pad": "#1f78b4", "side": "#ff7f00", "knuckle": "#e7298a"}
TRACKED_COLOUR = "#00e5ff"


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


def plot_contacts(panel_image: np.ndarray, pushes: pd.DataFrame, frames=None, origins=None,
                  frame_pushes=None):
    """Presses that rang, tracked fingertip against contact point, by finger part (seed, Fig. 7).

    Parameters
    ----------
    panel_image : ndarray (H, W, 3) uint8
    pushes : DataFrame
        Columns ``phase``, ``training_pushes``, ``buzzer_true``, ``observed_x``, ``observed_y``
        (tracked fingertip), ``contact_part``, ``contact_x``, ``contact_y`` (pixels); the
        training pushes that really rang are drawn, a segment from the tracked point (dot) to
        the contact point (cross) coloured by the part that touched.
    frames : ndarray (n, S, S, 3) uint8, optional
        Crops of press frames (:class:`thomas.buttons.contacts.ContactFrames`), drawn beside with
        both points marked.
    origins : ndarray (n, 2), optional
        (x, y) of each crop's corner in the image (pixels).
    frame_pushes : ndarray (n,), optional
        Training push number of each crop.

    Returns
    -------
    matplotlib Figure
    """
    n_frames = 0 if frames is None else len(frames)
    figure = Figure(figsize=(6.4 + 2.2 * min(3, max(n_frames, 1)) * (n_frames > 0), 4.8), dpi=FIGURE_DPI,
                    layout="constrained")
    grid = figure.add_gridspec(2, 2 + 3 * (n_frames > 0), width_ratios=[1.5, 1.5] + [1] * 3 * (n_frames > 0))
    ax = figure.add_subplot(grid[:, :2])
    ax.imshow(panel_image)
    rang = pushes[(pushes.phase == "train") & pushes.buzzer_true & pushes.observed_x.notna()
                  & pushes.contact_x.notna()]
    for part, colour in PART_COLOURS.items():
        chosen = rang[rang.contact_part == part]
        if chosen.empty:
            continue
        for row in chosen.itertuples():
            ax.plot([row.observed_x, row.contact_x], [row.observed_y, row.contact_y], color=colour, lw=0.8)
        ax.scatter(chosen.contact_x, chosen.contact_y, s=16, marker="x", c=colour, linewidths=1.0,
                   label=f"{part} ({len(chosen)})")
    ax.scatter(rang.observed_x, rang.observed_y, s=8, c=TRACKED_COLOUR, edgecolors="black", linewidths=0.3,
               label="tracked fingertip")
    ax.set_axis_off()
    ax.legend(loc="lower right", fontsize="x-small", title="rang with", title_fontsize="x-small")
    by_push = rang.set_index("training_pushes")
    for k in range(min(n_frames, 6)):
        crop_ax = figure.add_subplot(grid[k // 3, 2 + k % 3])
        crop_ax.imshow(frames[k])
        x0, y0 = (0, 0) if origins is None else origins[k]
        push = None if frame_pushes is None else int(frame_pushes[k])
        if push is not None and push in by_push.index:
            row = by_push.loc[push]
            row = row.iloc[0] if isinstance(row, pd.DataFrame) else row
            colour = PART_COLOURS.get(row.contact_part, "white")
            crop_ax.scatter([row.observed_x - x0], [row.observed_y - y0], s=30, c=TRACKED_COLOUR,
                            edgecolors="black", linewidths=0.5)
            crop_ax.scatter([row.contact_x - x0], [row.contact_y - y0], s=40, marker="x", c=colour, linewidths=1.5)
            distance = float(np.hypot(row.contact_x - row.observed_x, row.contact_y - row.observed_y))
            crop_ax.set_title(f"push {push}: {row.contact_part}, {distance:.0f} px", fontsize="x-small")
        crop_ax.set_axis_off()
    return figure


def plot_audio_density(panel_image: np.ndarray, track_px: np.ndarray, labels=None):
    """The auditory event point cloud and its thresholded density (seed, Fig. 8a).

    Parameters
    ----------
    panel_image : ndarray (H, W, 3) uint8
    track_px : ndarray (n, 2)
        The fingertip's image positions during heard events (pixels), all training pushes.
    labels : AudioDensityLabels, optional
        Its kernel and threshold (defaults otherwise); the density is built here from
        ``track_px``.

    Returns
    -------
    matplotlib Figure
        Left: the points over the panel. Right: D(p) (seconds of buzzing per patch), the patches
        at or above the threshold outlined.
    """
    from thomas.buttons.labels import AudioDensityLabels

    height, width = panel_image.shape[:2]
    rows, cols = height // PATCH_SIZE_PX, width // PATCH_SIZE_PX
    density = AudioDensityLabels(rows, cols) if labels is None else labels
    density.update(None, True, np.asarray(track_px, dtype=np.float64).reshape(-1, 2))
    figure = Figure(figsize=(12.0, 4.8), dpi=FIGURE_DPI, layout="constrained")
    cloud_ax, density_ax = figure.subplots(1, 2)
    cloud_ax.imshow(panel_image)
    points = np.asarray(track_px, dtype=np.float64).reshape(-1, 2)
    cloud_ax.scatter(points[:, 0], points[:, 1], s=6, c=BUZZER_COLOUR, edgecolors="white", linewidths=0.3,
                     label=f"fingertip during heard events ({len(points)} points)")
    cloud_ax.legend(loc="lower right", fontsize="x-small")
    cloud_ax.set_axis_off()
    grid = density.density_.reshape(rows, cols)
    density_ax.imshow(panel_image, alpha=0.5)
    shown = density_ax.imshow(np.ma.masked_equal(grid, 0.0), extent=(0, width, height, 0), cmap="viridis",
                              alpha=0.75, interpolation="nearest")
    above = grid >= density.threshold_s
    if above.any():
        density_ax.contour(np.arange(cols) * PATCH_SIZE_PX + PATCH_SIZE_PX / 2,
                           np.arange(rows) * PATCH_SIZE_PX + PATCH_SIZE_PX / 2, above.astype(float),
                           levels=[0.5], colors="red", linewidths=1.0)
    density_ax.set_title(f"density (kernel std {density.bandwidth_px:g} px); red: >= {density.threshold_s:g} s "
                         f"({int(above.sum())} patches labelled buzzer)", fontsize="small")
    figure.colorbar(shown, ax=density_ax, fraction=0.035, label="buzzing per patch (s)")
    density_ax.set_axis_off()
    return figure


def _figure_axes(ax, size):
    if ax is not None:
        return ax.figure, ax
    figure = Figure(figsize=size, dpi=FIGURE_DPI, layout="constrained")
    return figure, figure.add_subplot()




def write_figures(run_dir) -> dict[str, Path]:
    """Regenerate the figures from a saved run folder (:data:`FIGURE_FILES`).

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
    if "contact_x" in pushes:
        figure = plot_contacts(arrays["panel_image"], pushes, arrays.get("contact_frames"),
                               arrays.get("contact_frame_origins"), arrays.get("contact_frame_pushes"))
        written["contacts"] = run_dir / FIGURE_FILES["contacts"]
        save_figure(figure, written["contacts"])
    if "audio_track_px" in arrays:
        figure = plot_audio_density(arrays["panel_image"], arrays["audio_track_px"])
        written["audio"] = run_dir / FIGURE_FILES["audio"]
        save_figure(figure, written["audio"])
    return written
