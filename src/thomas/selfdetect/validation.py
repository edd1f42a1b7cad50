"""Input checks of a recording handed to the estimator as tables (not read from files).

The columns are checked by the readers' own rules (:mod:`thomas.io.tables`: finite numbers,
non-negative times, rows numbered from 1 in the table's order); on top, what would give a
silently wrong answer on a whole recording: frames that jump by hours (one row on another clock
would stretch the recording and change every p-value), no commands, no tracks, and commands and
tracks that never overlap in time.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from thomas.errors import InputError
from thomas.io.tables import validate_command_times, validate_tracks

__all__ = ["MAX_GAP_FRAMES", "MAX_GAP_S", "check_recording", "check_overlap"]

MAX_GAP_S = 3600.0
"""A gap between consecutive track times longer than this (seconds) and than
:data:`MAX_GAP_FRAMES` median frame intervals is taken for a clock error, not a recording."""
MAX_GAP_FRAMES = 1000


def check_recording(commands: pd.DataFrame, tracks: pd.DataFrame) -> tuple[np.ndarray, pd.DataFrame]:
    """The distinct command times and the validated tracks of a recording given as tables.

    Parameters
    ----------
    commands : pandas.DataFrame
        Column ``t`` (seconds); other columns are not read here.
    tracks : pandas.DataFrame
        Columns ``t, feature, x, y``.

    Returns
    -------
    command_times : ndarray, shape (C,)
        Distinct command times, seconds, increasing.
    tracks : pandas.DataFrame
        As :func:`thomas.io.tables.validate_tracks` returns it.

    Raises
    ------
    InputError
        Naming the table (``commands table``, ``tracks table``), row and column.
    """
    for name, table in (("commands", commands), ("tracks", tracks)):
        if not isinstance(table, pd.DataFrame):
            raise InputError(f"must be a pandas DataFrame, got {type(table).__name__}", path=f"{name} table")
    times = validate_command_times(commands, path="commands table")
    tracks = validate_tracks(tracks, path="tracks table", allow_empty=True)
    frames = np.unique(tracks["t"].to_numpy(dtype=np.float64))
    if frames.size > 2:
        gaps = np.diff(frames)
        limit = max(MAX_GAP_S, MAX_GAP_FRAMES * float(np.median(gaps)))
        if gaps.max() > limit:
            at = int(np.argmax(gaps))
            raise InputError(
                f"the frames jump from t = {float(frames[at]):g} s to t = "
                f"{float(frames[at + 1]):g} s (more than {limit:g} s): is every row on the same clock?",
                path="tracks table",
                column="t",
            )
    return np.unique(times), tracks


def check_overlap(command_times: np.ndarray, frames_s: np.ndarray) -> None:
    """Refuse a recording without commands, without frames, or whose two never overlap in time.

    Raises
    ------
    InputError
        Nothing could be decided: no answer is better than a confident wrong one.
    """
    if command_times.size == 0:
        raise InputError("no motor commands: self-detection needs the robot to act")
    if frames_s.size == 0:
        raise InputError("no tracks: self-detection needs tracked features")
    if command_times[0] > frames_s[-1] or command_times[-1] < frames_s[0]:
        raise InputError(
            f"the commands (t = {command_times[0]:g} .. {command_times[-1]:g} s) and the tracks "
            f"(t = {frames_s[0]:g} .. {frames_s[-1]:g} s) never overlap in time: are they on the same clock?"
        )
