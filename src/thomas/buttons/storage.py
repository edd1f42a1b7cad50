"""Saving a run: Parquet tables, ``summary.json`` and the images the figures need, atomically."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from thomas.buttons.loop import ButtonsResult
from thomas.buttons.robot import save_robot
from thomas.io.atomic import atomic_path, write_json_atomic, write_parquet_atomic

__all__ = ["save_result", "PUSHES_FILE", "EVALUATION_FILE", "SUMMARY_FILE", "IMAGES_FILE"]


PUSHES_FILE = "pushes.parquet"
EVALUATION_FILE = "evaluation.parquet"
SUMMARY_FILE = "summary.json"
IMAGES_FILE = "images.npz"


def save_result(result: ButtonsResult, out_dir) -> dict[str, Path]:
    """Write a run's results, each file atomically.

    Files: ``pushes.parquet`` (one row per push), ``evaluation.parquet`` (one row per checkpoint),
    ``summary.json`` and ``images.npz`` (training-panel image, first novel panel's image, the
    final Pr(V=buzzer|p) heat map, its functional-patch mask and board-patch mask, the press frames and
    the auditory event cloud of Figs. 7 and 8a) -- everything the figures need --
    and the robot's learned models (``robot.json``, ``robot.pkl``: :mod:`thomas.buttons.robot`).

    Returns
    -------
    dict of name -> Path
    """
    out = Path(out_dir)
    paths = {name: out / name for name in (PUSHES_FILE, EVALUATION_FILE, SUMMARY_FILE, IMAGES_FILE)}
    write_parquet_atomic(result.pushes, paths[PUSHES_FILE])
    write_parquet_atomic(result.evaluation, paths[EVALUATION_FILE])
    write_json_atomic(result.summary, paths[SUMMARY_FILE], default=_json_default)
    arrays = {"panel_image": result.panel_image}
    if result.novel_image is not None:
        arrays.update(novel_image=result.novel_image,
                      novel_buzzer_probability=result.novel_buzzer_probability,
                      novel_functional_patches=result.novel_functional_patches)
        if result.novel_board_patches is not None:
            arrays["novel_board_patches"] = result.novel_board_patches
    arrays.update(result.figure_arrays)

    with atomic_path(paths[IMAGES_FILE]) as temporary, open(temporary, "wb") as handle:
        np.savez_compressed(handle, **arrays)
    if result.robot is not None:
        paths.update(save_robot(result.robot, out))
    return paths


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
