"""A self-detection recording: what the robot commanded, what the camera tracked, what is known.

One type, :class:`Recording`, whatever the source:

* two CSV files ``commands.csv`` and ``tracks.csv`` (:mod:`thomas.io.tables`), one ``.mcap``
  file written by :class:`thomas.io.mcap.McapRecorder` (JSON messages on ``/thomas/commands`` and
  ``/thomas/tracks`` by default) or a ROS 2 bag directory (or ``.db3`` file) read with ``rosbags``
  (:mod:`thomas.io.rosbag`): :func:`load_recording`, law and truth unknown;
* the synthetic generator (:func:`thomas.selfdetect.synthetic.synthetic_recording`) and the
  MuJoCo world's babbling (:func:`thomas.experiments.babbling.record_babbling`): their recordings
  are ``Recording`` s that also carry the babbling law they were drawn by and the ground truth.

Whatever the source, the tables go through the same strict validation, and a recording with no
commands at all is an :class:`thomas.errors.InputError`. :meth:`Recording.score` scores a
detector's results against the recording's ground truth.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Iterable

import numpy as np
import pandas as pd

from thomas.errors import InputError
from thomas.io.tables import read_commands, read_tracks, validate_commands, validate_tracks
from thomas.selfdetect.schedule import RenewalLaw

__all__ = [
    "DEFAULT_COMMANDS_TOPIC",
    "DEFAULT_TRACKS_TOPIC",
    "SELF_KINDS",
    "Recording",
    "load_recording",
]

DEFAULT_COMMANDS_TOPIC = "/thomas/commands"
DEFAULT_TRACKS_TOPIC = "/thomas/tracks"
SELF_KINDS = frozenset({"self", "arm", "hand"})
"""Ground-truth kinds that are the robot's own body (the world's role ``"self"``; the synthetic
generator's ``"arm"`` and ``"hand"``)."""


@dataclass
class Recording:
    """Commands and tracks of one babbling session, with what is known about it.

    Attributes
    ----------
    commands : pandas.DataFrame
        ``t`` (s), ``joint`` (name), ``target``: one row per commanded joint.
    tracks : pandas.DataFrame
        ``t`` (s), ``feature`` (name), ``x``, ``y`` (pixels): one row per detection.
    law : RenewalLaw or None
        The law the command times were drawn by, when known (the robot's own babbling; the
        schedule-redraw test needs it).
    truth : dict of str to str or None
        Feature -> ground-truth kind, when known (:data:`SELF_KINDS` are self).
    joints : dict of str to tuple of str or None
        Feature -> the joints that move it, when known.
    """

    commands: pd.DataFrame
    tracks: pd.DataFrame
    law: RenewalLaw | None = None
    truth: dict[str, str] | None = field(default=None, kw_only=True)
    joints: dict[str, tuple[str, ...]] | None = field(default=None, kw_only=True)

    def __iter__(self):
        """``commands, tracks = recording``: the two tables (as the readers returned them)."""
        return iter((self.commands, self.tracks))

    @property
    def is_self(self) -> dict[str, bool]:
        """Feature -> True if the ground truth says it is the robot's body (empty: no truth)."""
        return {f: kind in SELF_KINDS for f, kind in (self.truth or {}).items()}

    def redraw(self, duration_s: float, rng: np.random.Generator) -> np.ndarray:
        """A fresh command schedule from the recording's law, seconds (for null benchmarks)."""
        if self.law is None:
            raise InputError("this recording's babbling law is not known", option="law")
        return self.law.draw(duration_s, rng)

    def write_csv(self, out_dir: str | os.PathLike) -> tuple[Path, Path]:
        """Write ``commands.csv`` and ``tracks.csv`` into ``out_dir`` (atomically).

        Returns
        -------
        (Path, Path)
            The paths of the commands and tracks files.
        """
        from thomas.io.atomic import write_csv_atomic

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        paths = (out / "commands.csv", out / "tracks.csv")
        for frame, path in zip((self.commands, self.tracks), paths):
            write_csv_atomic(frame, path, float_format="%.6f")
        return paths

    def score(self, results: Iterable) -> list[dict]:
        """The detector's results against the ground truth, one row per feature.

        Parameters
        ----------
        results : iterable of FeatureResult
            ``SelfDetector.results_``.

        Returns
        -------
        list of dict
            One JSON-ready row per result: its fields (:meth:`FeatureResult.to_dict`) and ``truth`` (the kind,
            ``"unknown"`` for a feature the truth does not name), ``correct`` (the decision
            agrees with the truth; ``None`` when undecided or the truth is unknown) and, with
            known joints, ``joints_truth`` and ``joint_pairs_right`` (how many of the recording's
            commanded joints the result assigns as the truth does).

        Raises
        ------
        InputError
            The recording has no ground truth.
        """
        if self.truth is None:
            raise InputError("this recording has no ground truth to score against", option="truth")
        commanded = sorted(set(self.commands["joint"].astype(str))) if "joint" in self.commands else []
        rows = []
        for result in results:
            kind = self.truth.get(result.feature, "unknown")
            row = {**result.to_dict(), "truth": kind}
            if result.decision == "undecided" or kind == "unknown":
                row["correct"] = None
            else:
                row["correct"] = (result.decision == "self") == (kind in SELF_KINDS)
            if self.joints is not None:
                truth_joints = set(self.joints.get(result.feature, ()))
                found = set(result.joints)
                row["joints_truth"] = sorted(truth_joints)
                row["joint_pairs_right"] = sum((j in found) == (j in truth_joints) for j in commanded)
            rows.append(row)
        return rows


def load_recording(
    commands: str | PathLike,
    tracks: str | PathLike | None = None,
    *,
    commands_topic: str = DEFAULT_COMMANDS_TOPIC,
    tracks_topic: str = DEFAULT_TRACKS_TOPIC,
) -> Recording:
    """Read and validate a recording.

    Parameters
    ----------
    commands : path
        ``commands.csv``, or an ``.mcap`` file / ROS 2 bag holding both topics.
    tracks : path, optional
        ``tracks.csv`` (required with a CSV ``commands``; ignored otherwise).
    commands_topic, tracks_topic : str
        Topics for MCAP / ROS 2 bags.

    Returns
    -------
    Recording
        Validated tables (see :mod:`thomas.io.tables`); law and truth unknown.

    Raises
    ------
    InputError
        Malformed input (names file, row, column), or no commands.
    FileNotFoundError
        A file does not exist.
    """
    source = Path(commands)
    if not source.exists():
        raise FileNotFoundError(2, "No such file", str(source))
    if source.suffix.lower() == ".mcap":
        from thomas.io.mcap import read_commands_tracks

        command_table, track_table = read_commands_tracks(
            source, commands_topic=commands_topic, tracks_topic=tracks_topic
        )
        return Recording(
            validate_commands(command_table, path=f"{source} [{commands_topic}]"),
            validate_tracks(track_table, path=f"{source} [{tracks_topic}]"),
        )
    if source.is_dir() or source.suffix.lower() == ".db3":
        from thomas.io.rosbag import read_bag

        return Recording(*read_bag(source, commands_topic=commands_topic, tracks_topic=tracks_topic))
    if tracks is None:
        raise InputError("a CSV commands file needs the tracks CSV as well", path=source)
    return Recording(read_commands(source), read_tracks(tracks))
