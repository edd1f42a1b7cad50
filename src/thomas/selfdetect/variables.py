"""From tracks and motor commands to the two per-frame variables of self-detection.

* **Frames.** A recording's frame times are the union of its track timestamps (detections closer
  than :data:`FRAME_TIME_TOLERANCE_S` are one frame). All features are assumed to be tracked on the
  same camera clock; a feature that is not detected in a frame simply has no position there.
* **M (moved).** ``M[k, i] = 1`` if feature ``k``'s displacement between frames ``i - L`` and ``i``
  exceeds its movement threshold, ``L`` the frames spanning ``MovementThreshold.window_s`` (at
  least 1; ``window_s = 0``: consecutive frames). ``M[k, i]`` is *undefined* if the feature is
  missing in frame ``i`` or ``i - L``, or if the camera skipped frames between them (an interval
  longer than ``gap_factor`` times the median frame interval): displacements are never taken
  across gaps, so a return after a dropout never looks like a jump.
* **Movement threshold** (per feature, in pixels)::

      threshold = max(min_threshold_px, 2 * jitter_px * sqrt(ln(1 / false_move_rate)))

  where ``jitter_px`` is a robust estimate of the per-coordinate tracking noise: the median
  absolute *second* difference of the positions over runs of three consecutive frames, divided by
  ``0.6745 * sqrt(6)`` (for white Gaussian jitter of s.d. sigma a second difference has s.d.
  ``sqrt(6) * sigma``; 0.6745 is the normal's MAD/s.d. ratio). Second differences cancel any
  constant velocity, so a *drifting* marker's slow, steady motion does not inflate its noise
  estimate, and movement episodes (a minority of frames with accelerations) do not move the
  median. With jitter of s.d. sigma the frame-to-frame displacement is Rayleigh with scale
  ``sqrt(2) sigma`` and exceeds the threshold with probability ``false_move_rate`` (default 1%,
  threshold ~4.3 sigma: 4.3 px for 1 px jitter). A stricter 0.1% (5.3 sigma) keeps static
  markers from flickering but misses more of the slow, small image motion of the simulated
  robot's turret marker (measured in ``docs/selfdetect.md``); jitter flicker is independent of
  the commands, so the tests keep static markers' false-positive rate at the nominal level
  either way. A steady drift of ``v`` px/frame is then either
  always above the threshold (M constant), always below (M constant) or close to it (M flickers
  with jitter, independently of the robot's commands): in no case does the threshold create a
  dependence on D. The threshold is a function of the feature's own track only, so under the null
  hypothesis (feature independent of the robot's commands) M stays independent of D and every
  test downstream stays valid, whatever the threshold.
* **D (delay).** ``D[i]`` = time since the most recent motor command at or before frame ``i``
  (seconds; undefined before the first command), binned into ``floor(D / bin_width_s)`` bins with
  every delay at or above ``cap_s`` in one last bin. Defaults: 0.1 s bins capped at 2 s (21 bins):
  the robot's own efferent-afferent delays are ~0.1-1 s, and past ~2 s "long after" is one state.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from thomas.errors import InputError
from thomas.information.mutual_information import mutual_information_table

__all__ = [
    "DEFAULT_BIN_WIDTH_S",
    "DEFAULT_CAP_S",
    "DEFAULT_FALSE_MOVE_RATE",
    "DEFAULT_GAP_FACTOR",
    "DEFAULT_MIN_THRESHOLD_PX",
    "FRAME_TIME_TOLERANCE_S",
    "FrameVariables",
    "MovementThreshold",
    "DelayBinning",
    "frame_times",
    "position_grid",
    "consecutive_frames",
    "DEFAULT_WINDOW_S",
    "lag_frames",
    "lagged_steps",
    "jitter_scale",
    "movement",
    "delay_since_command",
    "frame_variables",
    "plugin_mi_bits",
    "variables_from_grid",
]

DEFAULT_BIN_WIDTH_S = 0.1
"""Width of a delay bin, seconds."""
DEFAULT_CAP_S = 2.0
"""Delays at or above this many seconds share the last bin."""
DEFAULT_FALSE_MOVE_RATE = 0.01
"""Probability that pure Gaussian jitter is called a movement in one frame."""
DEFAULT_MIN_THRESHOLD_PX = 0.5
"""Floor of the movement threshold, pixels (for jitter-free, e.g. projected, tracking)."""
DEFAULT_GAP_FACTOR = 1.5
"""A frame interval longer than this many median intervals is a camera gap (no differencing)."""
DEFAULT_WINDOW_S = 0.1
"""Time scale of M, seconds (0: consecutive frames). 0.1 s, one delay bin: at 60 fps M compares
positions 6 frames apart, at 15 fps 2 (measured in ``docs/selfdetect.md``: the per-frame M missed
the slowest arm markers at 45-60 fps, this one none)."""
FRAME_TIME_TOLERANCE_S = 1e-3
"""Detections whose timestamps differ by less than this belong to the same frame."""
MIN_JITTER_SAMPLES = 8
"""Fewer second differences than this: the jitter estimate is unavailable (threshold = floor)."""
_MAD_TO_SD = 0.6744897501960817
_SECOND_DIFFERENCE_SD = np.sqrt(6.0)


@dataclass(frozen=True)
class MovementThreshold:
    """How M (moved) is computed from positions.

    Parameters
    ----------
    false_move_rate : float
        Target per-frame probability that Gaussian jitter alone exceeds the threshold, in (0, 1).
    min_threshold_px : float
        Lower bound of the threshold, pixels (>= 0).
    gap_factor : float
        Frame intervals above ``gap_factor`` times the median interval are gaps (> 1).
    window_s : float
        Time scale of M, seconds (>= 0): M compares a feature's position with its position
        :func:`lag_frames` frames earlier, the frames spanning about ``window_s`` (at least one).
        ``0`` = consecutive frames (per-frame displacement). The jitter of a difference of two
        positions does not depend on how far apart they are, so the threshold is the same for
        every window, while a slow movement covers ``lag`` times as many pixels: on a fixed time
        scale M does not miss slow or small motion at high frame rates.
    """

    false_move_rate: float = DEFAULT_FALSE_MOVE_RATE
    min_threshold_px: float = DEFAULT_MIN_THRESHOLD_PX
    gap_factor: float = DEFAULT_GAP_FACTOR
    window_s: float = DEFAULT_WINDOW_S

    def __post_init__(self) -> None:
        if not 0.0 < self.false_move_rate < 1.0:
            raise ValueError(f"false_move_rate must be in (0, 1), got {self.false_move_rate}")
        if not self.min_threshold_px >= 0.0:
            raise ValueError(f"min_threshold_px must be >= 0, got {self.min_threshold_px}")
        if not self.gap_factor > 1.0:
            raise ValueError(f"gap_factor must be > 1, got {self.gap_factor}")
        if not (np.isfinite(self.window_s) and self.window_s >= 0.0):
            raise ValueError(f"window_s must be a finite number >= 0, got {self.window_s}")

    def lag(self, median_interval_s: float) -> int:
        """Frames between the two positions M compares (:func:`lag_frames`)."""
        return lag_frames(self.window_s, median_interval_s)

    @property
    def jitter_multiplier(self) -> float:
        """Threshold in units of the per-coordinate jitter s.d.: ``2 sqrt(ln(1/rate))``."""
        return float(2.0 * np.sqrt(np.log(1.0 / self.false_move_rate)))


MAX_DELAY_BINS = 1000
"""Most delay bins ``cap_s / bin_width_s`` may ask for (each bin is a column of every MI table)."""


@dataclass(frozen=True)
class DelayBinning:
    """How D (time since the last command) is binned.

    Parameters
    ----------
    bin_width_s : float
        Bin width, seconds (> 0).
    cap_s : float
        Delays ``>= cap_s`` go to the last bin (``cap_s >= bin_width_s``).
    """

    bin_width_s: float = DEFAULT_BIN_WIDTH_S
    cap_s: float = DEFAULT_CAP_S

    def __post_init__(self) -> None:
        if not self.bin_width_s > 0:
            raise ValueError(f"bin_width_s must be > 0, got {self.bin_width_s}")
        if not self.cap_s >= self.bin_width_s:
            raise ValueError(f"cap_s must be >= bin_width_s, got {self.cap_s} < {self.bin_width_s}")
        if not self.cap_s / self.bin_width_s <= MAX_DELAY_BINS:
            raise InputError(f"cap_s / bin_width_s = {self.cap_s / self.bin_width_s:.3g} delay bins; "
                             f"at most {MAX_DELAY_BINS}", option="cap_s")

    @property
    def n_bins(self) -> int:
        """Number of delay bins (the last one is ``[cap_s, inf)``)."""
        return int(np.ceil(self.cap_s / self.bin_width_s - 1e-9)) + 1

    def bin(self, delay_s: np.ndarray) -> np.ndarray:
        """Bin delays (seconds, NaN = undefined) into ``0 .. n_bins - 1`` (``-1`` = undefined).

        Parameters
        ----------
        delay_s : ndarray, shape (N,)

        Returns
        -------
        ndarray of int64, shape (N,)
        """
        delay_s = np.asarray(delay_s, dtype=np.float64)
        out = np.full(delay_s.shape, -1, dtype=np.int64)
        ok = np.isfinite(delay_s)
        capped = np.minimum(delay_s[ok], self.cap_s)
        index = np.floor(capped / self.bin_width_s + 1e-9).astype(np.int64)
        out[ok] = np.minimum(index, self.n_bins - 1)
        return out


@dataclass(frozen=True)
class FrameVariables:
    """Per-frame M and D for every feature of a recording.

    Attributes
    ----------
    features : tuple of str, length K
    frame_times : ndarray, shape (N,), seconds, increasing
    moved : ndarray of bool, shape (K, N)
        M; meaningful only where ``defined``.
    defined : ndarray of bool, shape (K, N)
        Both M (feature seen in this and the previous frame, no camera gap) and D (a command
        happened at or before the frame) are defined.
    delay_s : ndarray, shape (N,)
        Time since the last command, seconds (NaN before the first command).
    delay_bin : ndarray of int64, shape (N,)
        Binned D (``-1`` before the first command).
    n_delay_bins : int
    threshold_px : ndarray, shape (K,)
        Movement threshold used per feature, pixels.
    jitter_px : ndarray, shape (K,)
        Estimated per-coordinate jitter s.d., pixels (NaN where unavailable).
    command_times : ndarray, shape (C,)
        Distinct command times, seconds, increasing.
    binning : DelayBinning
    defined_motion : ndarray of bool, shape (K, N)
        M is defined (whether or not D is).
    """

    features: tuple[str, ...]
    frame_times: np.ndarray
    moved: np.ndarray
    defined: np.ndarray
    delay_s: np.ndarray
    delay_bin: np.ndarray
    n_delay_bins: int
    threshold_px: np.ndarray
    jitter_px: np.ndarray
    command_times: np.ndarray
    binning: DelayBinning = field(default_factory=DelayBinning)
    defined_motion: np.ndarray | None = None
    """ndarray of bool, shape (K, N): M alone is defined (D may not be)."""

    @property
    def n_frames(self) -> np.ndarray:
        """Frames with both M and D defined, per feature, shape (K,)."""
        return self.defined.sum(axis=1)

    def tables(self) -> np.ndarray:
        """Joint counts of (M, D) per feature over the frames where both are defined, shape
        (K, 2, n_delay_bins)."""
        n_features, n_bins = len(self.features), self.n_delay_bins
        k_index, frame_index = np.nonzero(self.defined)
        flat = (k_index * 2 + self.moved[k_index, frame_index]) * n_bins + self.delay_bin[frame_index]
        counts = np.bincount(flat, minlength=n_features * 2 * n_bins)
        return counts.reshape(n_features, 2, n_bins)

    def onset_counts(self) -> np.ndarray:
        """Movement onsets (M 0 -> 1 between frames where M is defined, D defined) per feature,
        shape (K,)."""
        motion = self.defined_motion if self.defined_motion is not None else self.defined
        onset = self.moved[:, 1:] & ~self.moved[:, :-1] & self.defined[:, 1:] & motion[:, :-1]
        return onset.sum(axis=1)

    def head(self, n: int) -> "FrameVariables":
        """The first ``n`` frames (same thresholds; the commands up to the last of them)."""
        t_end = self.frame_times[n - 1]
        return FrameVariables(
            features=self.features,
            frame_times=self.frame_times[:n],
            moved=self.moved[:, :n],
            defined=self.defined[:, :n],
            delay_s=self.delay_s[:n],
            delay_bin=self.delay_bin[:n],
            n_delay_bins=self.n_delay_bins,
            threshold_px=self.threshold_px,
            jitter_px=self.jitter_px,
            command_times=self.command_times[self.command_times <= t_end],
            binning=self.binning,
            defined_motion=None if self.defined_motion is None else self.defined_motion[:, :n],
        )


def plugin_mi_bits(tables: np.ndarray) -> np.ndarray:
    """Plug-in MI (bits) of a stack of (M, D) tables, shape (K, 2, B) -> (K,); NaN for empty ones."""
    out = np.full(tables.shape[0], np.nan)
    nonempty = tables.sum(axis=(1, 2)) > 0
    if nonempty.any():
        out[nonempty] = np.atleast_1d(mutual_information_table(tables[nonempty]))
    return out


def frame_times(times_s: np.ndarray, tolerance_s: float = FRAME_TIME_TOLERANCE_S) -> np.ndarray:
    """The recording's frames: distinct detection times, merging times closer than ``tolerance_s``.

    Parameters
    ----------
    times_s : ndarray, shape (R,)
        Detection timestamps, seconds.
    tolerance_s : float
        Merge tolerance, seconds.

    Returns
    -------
    ndarray, shape (N,)
        Frame times (the first timestamp of each merged group), increasing.
    """
    unique = np.unique(np.asarray(times_s, dtype=np.float64))
    if unique.size == 0:
        return unique
    keep = np.concatenate([[True], np.diff(unique) >= tolerance_s])
    return unique[keep]


def position_grid(
    tracks: pd.DataFrame, frames_s: np.ndarray | None = None
) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """Arrange detections on the frame grid.

    Parameters
    ----------
    tracks : pandas.DataFrame
        Columns ``t, feature, x, y`` (validated, see :mod:`thomas.io.tables`).
    frames_s : ndarray, shape (N,), optional
        Frame times; default :func:`frame_times` of the tracks.

    Returns
    -------
    features : tuple of str, length K (sorted)
    frames_s : ndarray, shape (N,)
    positions : ndarray, shape (K, N, 2), pixels; NaN where the feature is not seen.

    Raises
    ------
    ValueError
        If a feature has two detections in one frame.
    """
    t = tracks["t"].to_numpy(dtype=np.float64)
    if frames_s is None:
        frames_s = frame_times(t)
    labels = tracks["feature"].astype(str).to_numpy()
    features, feature_index = np.unique(labels, return_inverse=True)
    frame_index = np.searchsorted(frames_s, t + FRAME_TIME_TOLERANCE_S / 2, side="right") - 1
    frame_index = np.clip(frame_index, 0, len(frames_s) - 1)
    flat = feature_index * len(frames_s) + frame_index
    counts = np.bincount(flat, minlength=len(features) * len(frames_s))
    if np.any(counts > 1):
        where = int(np.flatnonzero(counts > 1)[0])
        raise ValueError(
            f"feature {features[where // len(frames_s)]!r} has several detections in the frame at "
            f"t = {frames_s[where % len(frames_s)]:.6f} s"
        )
    positions = np.full((len(features), len(frames_s), 2), np.nan)
    positions[feature_index, frame_index, 0] = tracks["x"].to_numpy(dtype=np.float64)
    positions[feature_index, frame_index, 1] = tracks["y"].to_numpy(dtype=np.float64)
    return tuple(str(f) for f in features), np.asarray(frames_s), positions


def consecutive_frames(frames_s: np.ndarray, gap_factor: float = DEFAULT_GAP_FACTOR) -> np.ndarray:
    """Which frames directly follow their predecessor (no camera gap).

    Parameters
    ----------
    frames_s : ndarray, shape (N,)
    gap_factor : float

    Returns
    -------
    ndarray of bool, shape (N,)
        ``out[i]`` is True if ``i > 0`` and ``t[i] - t[i-1] <= gap_factor * median interval``.
    """
    out = np.zeros(len(frames_s), dtype=bool)
    if len(frames_s) < 2:
        return out
    intervals = np.diff(frames_s)
    out[1:] = intervals <= gap_factor * np.median(intervals)
    return out


def jitter_scale(positions: np.ndarray, consecutive: np.ndarray) -> np.ndarray:
    """Robust per-coordinate tracking-noise s.d. per feature, from second differences.

    Parameters
    ----------
    positions : ndarray, shape (K, N, 2), pixels (NaN = not seen)
    consecutive : ndarray of bool, shape (N,)
        From :func:`consecutive_frames`.

    Returns
    -------
    ndarray, shape (K,)
        ``median |x[i+1] - 2 x[i] + x[i-1]| / (0.6745 sqrt 6)`` over both coordinates and all
        gap-free triples, pixels; NaN where fewer than :data:`MIN_JITTER_SAMPLES` triples exist.
    """
    n_features = positions.shape[0]
    out = np.full(n_features, np.nan)
    if positions.shape[1] < 3:
        return out
    second = positions[:, 2:] - 2.0 * positions[:, 1:-1] + positions[:, :-2]
    triple_ok = consecutive[1:-1] & consecutive[2:]
    for k in range(n_features):
        values = np.abs(second[k][triple_ok])
        values = values[np.isfinite(values)].ravel()
        if values.size >= MIN_JITTER_SAMPLES:
            out[k] = np.median(values) / (_MAD_TO_SD * _SECOND_DIFFERENCE_SD)
    return out


def lag_frames(window_s: float, median_interval_s: float) -> int:
    """Frames spanning about ``window_s`` seconds: ``max(1, round(window_s / median interval))``.

    Parameters
    ----------
    window_s : float
        Seconds (0: one frame).
    median_interval_s : float
        Median frame interval, seconds (NaN or <= 0: one frame).

    Returns
    -------
    int
    """
    if not window_s > 0 or not np.isfinite(median_interval_s) or not median_interval_s > 0:
        return 1
    return max(1, int(np.floor(window_s / median_interval_s + 0.5)))


def lagged_steps(
    positions: np.ndarray,
    frames_s: np.ndarray,
    lag: int,
    max_interval_s: float,
    start: int = 0,
    stop: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Displacement of every feature between frame ``i - lag`` and frame ``i``.

    Parameters
    ----------
    positions : ndarray, shape (K, N, 2), pixels (NaN = not seen)
    frames_s : ndarray, shape (N,), seconds
    lag : int
        Frames back (>= 1).
    max_interval_s : float
        A frame interval longer than this is a camera gap, seconds.
    start, stop : int
        Frames ``i`` in ``[max(start, lag), stop)`` (default: all).

    Returns
    -------
    step : ndarray, shape (K, stop - max(start, lag)), pixels
        ``|p_i - p_{i - lag}|`` (NaN where either position is missing).
    defined : ndarray of bool, same shape
        Both positions seen and no camera gap among the ``lag`` intervals between them.
    """
    stop = frames_s.size if stop is None else int(stop)
    start = max(int(start), int(lag))
    n_features = positions.shape[0]
    if stop <= start:
        return np.zeros((n_features, 0)), np.zeros((n_features, 0), dtype=bool)
    step = np.linalg.norm(positions[:, start:stop] - positions[:, start - lag : stop - lag], axis=2)
    intervals_ok = np.diff(frames_s[start - lag : stop]) <= max_interval_s  # interval u: frames u, u + 1
    bad = np.concatenate([[0], np.cumsum(~intervals_ok)])
    local = np.arange(lag, stop - start + lag)  # frame i = start - lag + local
    window_ok = (bad[local] - bad[local - lag]) == 0
    defined = np.isfinite(step) & window_ok[None, :]
    return step, defined


def movement(
    positions: np.ndarray,
    frames_s: np.ndarray,
    threshold: MovementThreshold | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """M per feature and frame.

    Parameters
    ----------
    positions : ndarray, shape (K, N, 2), pixels (NaN = not seen)
    frames_s : ndarray, shape (N,), seconds
    threshold : MovementThreshold, optional

    Returns
    -------
    moved : ndarray of bool, shape (K, N)
    observed : ndarray of bool, shape (K, N)
        M is defined (seen in this and the previous frame, no gap).
    threshold_px : ndarray, shape (K,)
    jitter_px : ndarray, shape (K,)
    """
    threshold = threshold or MovementThreshold()
    consecutive = consecutive_frames(frames_s, threshold.gap_factor)
    jitter = jitter_scale(positions, consecutive)
    scaled = np.where(np.isfinite(jitter), jitter * threshold.jitter_multiplier, 0.0)
    threshold_px = np.maximum(threshold.min_threshold_px, scaled)
    n_features, n_frames = positions.shape[:2]
    moved = np.zeros((n_features, n_frames), dtype=bool)
    observed = np.zeros((n_features, n_frames), dtype=bool)
    if n_frames >= 2:
        median = float(np.median(np.diff(frames_s)))
        lag = threshold.lag(median)
        step, ok = lagged_steps(positions, frames_s, lag, threshold.gap_factor * median)
        observed[:, lag:] = ok
        moved[:, lag:] = ok & (np.where(ok, step, 0.0) > threshold_px[:, None])
    return moved, observed, threshold_px, jitter


def delay_since_command(frames_s: np.ndarray, command_times_s: np.ndarray) -> np.ndarray:
    """Time since the most recent command at or before each frame.

    Parameters
    ----------
    frames_s : ndarray, shape (N,), seconds
    command_times_s : ndarray, shape (C,), seconds, increasing

    Returns
    -------
    ndarray, shape (N,), seconds; NaN before the first command.
    """
    frames_s = np.asarray(frames_s, dtype=np.float64)
    commands = np.asarray(command_times_s, dtype=np.float64)
    index = np.searchsorted(commands, frames_s, side="right") - 1
    out = np.full(frames_s.shape, np.nan)
    ok = index >= 0
    out[ok] = frames_s[ok] - commands[index[ok]]
    return out


def frame_variables(
    commands: pd.DataFrame,
    tracks: pd.DataFrame,
    *,
    threshold: MovementThreshold | None = None,
    binning: DelayBinning | None = None,
) -> FrameVariables:
    """Compute M and D for every feature of a recording.

    Parameters
    ----------
    commands : pandas.DataFrame
        Column ``t`` (seconds); other columns are ignored. Commands with equal ``t`` (several
        joints at once) count as one command.
    tracks : pandas.DataFrame
        Columns ``t, feature, x, y``.
    threshold : MovementThreshold, optional
    binning : DelayBinning, optional

    Returns
    -------
    FrameVariables
    """
    features, frames_s, positions = position_grid(tracks)
    return variables_from_grid(
        features, frames_s, positions, commands["t"].to_numpy(dtype=np.float64), threshold, binning
    )


def variables_from_grid(
    features: tuple[str, ...] | list[str],
    frames_s: np.ndarray,
    positions: np.ndarray,
    command_times_s: np.ndarray,
    threshold: MovementThreshold | None = None,
    binning: DelayBinning | None = None,
) -> FrameVariables:
    """Compute M and D from a position grid and command times.

    Parameters
    ----------
    features : sequence of str, length K
    frames_s : ndarray, shape (N,), seconds
    positions : ndarray, shape (K, N, 2), pixels (NaN = not seen)
    command_times_s : ndarray, shape (C,), seconds (duplicates allowed)
    threshold : MovementThreshold, optional
    binning : DelayBinning, optional

    Returns
    -------
    FrameVariables
    """
    binning = binning or DelayBinning()
    moved, observed, threshold_px, jitter = movement(positions, frames_s, threshold)
    command_times = np.unique(np.asarray(command_times_s, dtype=np.float64))
    delay = delay_since_command(frames_s, command_times)
    delay_bin = binning.bin(delay)
    return FrameVariables(
        features=tuple(features),
        frame_times=np.asarray(frames_s, dtype=np.float64),
        moved=moved,
        defined=observed & (delay_bin >= 0)[None, :],
        delay_s=delay,
        delay_bin=delay_bin,
        n_delay_bins=binning.n_bins,
        threshold_px=threshold_px,
        jitter_px=jitter,
        command_times=command_times,
        binning=binning,
        defined_motion=observed,
    )
