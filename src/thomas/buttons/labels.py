"""Where the visual model's labels come from: press outcomes (the proposal) or auditory-event density
(the prior work).

Two ways of saying which image patches are buttons, each a :class:`LabelSource` picked by name
(:func:`make_label_source`, :data:`LABEL_SOURCES`; ``ButtonsConfig.labels`` / ``--labels``):

* ``"press"`` (default, the proposal's Fig. 8b): a pressed patch is labelled buzzer iff its presses
  rang more often than not (:meth:`thomas.learning.memory.VisuospatialMemory.labels`); unpressed
  patches carry no label.  A push changes the count of one patch.
* ``"audio-density"`` (the prior work, Fig. 8a): every detected auditory event leaves the
  fingertip's image track during it (``info["audio_track_px"]``, one point every
  ``period_s``).  Each point adds ``period_s`` seconds of Gaussian kernel (std ``bandwidth_px``)
  to a density over the image; a patch's density is the kernel's value at its centre times the
  patch's area, so

  .. math::  D(p) = \\sum_i \\Delta t\\, \\frac{a^2}{2\\pi\\sigma^2}
             \\exp\\!\\left(-\\frac{\\lVert c_p - x_i\\rVert^2}{2\\sigma^2}\\right)

  (seconds of buzzing per patch; ``a`` the patch side, ``c_p`` its centre, ``x_i`` the track
  points, the kernel cut at :data:`KERNEL_RADIUS_SIGMAS` sigma).  A patch is labelled buzzer
  where ``D(p) >= threshold_s``; the patches the fingertip pressed with a lower density are
  labelled silent.  A push with an event changes the density of every patch within the kernel's
  reach -- the proposal's first objection -- and the density counts how long it buzzed there, not
  how often pressing there rang -- its second.

The labels are read through one interface: :meth:`LabelSource.update` after each push,
:meth:`LabelSource.labels` (patches and 0/1 labels, for the visual model) and
:meth:`LabelSource.scores` (a per-patch score for ranking them, e.g. against the physics truth).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from thomas.errors import InputError
from thomas.learning.memory import OUTCOME_BUZZER, OUTCOME_SILENT
from thomas.sim.camera import FRAME_PERIOD_S
from thomas.vision.features import PATCH_SIZE_PX

__all__ = ["LabelSource", "PressLabels", "AudioDensityLabels", "EventCloud", "make_label_source",
           "LABEL_SOURCES", "DEFAULT_LABELS", "DEFAULT_BANDWIDTH_PX", "DEFAULT_THRESHOLD_S", "TRACK_PERIOD_S",
           "KERNEL_RADIUS_SIGMAS"]

DEFAULT_LABELS = "press"
"""The default label source (the proposal's)."""
DEFAULT_BANDWIDTH_PX = 3.0
"""Std (pixels) of the audio-density kernel. With :data:`DEFAULT_THRESHOLD_S`, the pair of
{3, 5, 10, 20} px x {0.005, ..., 0.16} s with the best F1 of the buzzer labels against the physics
truth on the development runs (docs/buttons.md): the prior work's labels at their best."""
DEFAULT_THRESHOLD_S = 0.04
"""Buzzing per patch (s) at and above which the audio density labels a patch buzzer."""
TRACK_PERIOD_S = FRAME_PERIOD_S
"""Time between the fingertip track's points during an event (s): a frame of the eye camera
(:data:`thomas.envs.doorbell.TRACK_PERIOD_S`)."""
KERNEL_RADIUS_SIGMAS = 4.0
"""The density kernel is cut at this many standard deviations (its weight beyond: < 4e-4)."""


class LabelSource(ABC):
    """Where the visual model's training labels come from (module docstring)."""

    name: str = ""

    @abstractmethod
    def update(self, patch: int | None, detected: bool, track_px: np.ndarray) -> None:
        """Take one push: the patch of its tracked press (None if unseen or outside the image),
        whether the buzzer was heard and the fingertip's (n, 2) image track during the heard
        events (pixels)."""

    @abstractmethod
    def labels(self, memory) -> tuple[np.ndarray, np.ndarray]:
        """(patches, labels): the labelled patch indices (int) and their labels
        (:data:`~thomas.learning.memory.OUTCOME_BUZZER` or ``OUTCOME_SILENT``)."""

    @abstractmethod
    def scores(self, memory) -> np.ndarray:
        """(R * C,) score of every patch being a button (higher = more; for ranking)."""


class PressLabels(LabelSource):
    """The proposal's labels: press outcomes counted per patch by the robot's memory."""

    name = "press"

    def update(self, patch, detected, track_px) -> None:
        """Nothing to do: the memory has recorded the press."""

    def labels(self, memory):
        return memory.labels(positive=OUTCOME_BUZZER, negative=OUTCOME_SILENT)

    def scores(self, memory):
        """Pr(M = buzzer | p), the memory's smoothed outcome probability (0.5 where unpressed
        with the default smoothing)."""
        return memory.probability()[:, OUTCOME_BUZZER]


class AudioDensityLabels(LabelSource):
    """The prior work's labels: thresholded density of auditory events along the fingertip's track.

    Parameters
    ----------
    n_rows, n_cols : int
        Patch grid (R, C) of the image.
    bandwidth_px : float
        Std of the Gaussian kernel (pixels, > 0).
    threshold_s : float
        Density (seconds of buzzing per patch, > 0) from which a patch is labelled buzzer.
    period_s : float
        Time each track point stands for (s, > 0).
    patch_size_px : int
        Side of a patch (pixels).

    Attributes
    ----------
    density_ : ndarray, shape (R * C,)
        D(p), seconds of buzzing per patch.
    pressed_ : ndarray of bool, shape (R * C,)
        Patches the tracked fingertip pressed.
    changed_ : int
        Patches whose density the last :meth:`update` changed.
    """

    name = "audio-density"

    def __init__(self, n_rows: int, n_cols: int, *, bandwidth_px: float = DEFAULT_BANDWIDTH_PX,
                 threshold_s: float = DEFAULT_THRESHOLD_S, period_s: float = TRACK_PERIOD_S,
                 patch_size_px: int = PATCH_SIZE_PX) -> None:
        for option, value in (("bandwidth_px", bandwidth_px), ("threshold_s", threshold_s),
                              ("period_s", period_s)):
            if not (np.isfinite(value) and value > 0):
                raise InputError(f"{option} must be > 0; got {value!r}")
        self.n_rows, self.n_cols = int(n_rows), int(n_cols)
        self.bandwidth_px = float(bandwidth_px)
        self.threshold_s = float(threshold_s)
        self.period_s = float(period_s)
        self.patch_size_px = int(patch_size_px)
        self.density_ = np.zeros(self.n_rows * self.n_cols)
        self.pressed_ = np.zeros(self.n_rows * self.n_cols, dtype=bool)
        self.changed_ = 0

    def update(self, patch, detected, track_px) -> None:
        if patch is not None:
            self.pressed_[int(patch)] = True
        points = np.asarray(track_px, dtype=np.float64).reshape(-1, 2)
        points = points[np.isfinite(points).all(axis=1)]
        self.changed_ = 0
        if not len(points):
            return
        size, sigma = self.patch_size_px, self.bandwidth_px
        reach = KERNEL_RADIUS_SIGMAS * sigma
        weight = self.period_s * size * size / (2.0 * np.pi * sigma * sigma)
        # the patches whose centres may lie within the kernel's reach of some point
        col_lo = max(0, int(np.floor((points[:, 0].min() - reach) / size)))
        row_lo = max(0, int(np.floor((points[:, 1].min() - reach) / size)))
        col_hi = min(self.n_cols, int(np.ceil((points[:, 0].max() + reach) / size)))
        row_hi = min(self.n_rows, int(np.ceil((points[:, 1].max() + reach) / size)))
        if col_lo >= col_hi or row_lo >= row_hi:
            return
        cx = (np.arange(col_lo, col_hi) + 0.5) * size
        cy = (np.arange(row_lo, row_hi) + 0.5) * size
        squared = ((cy[None, :, None] - points[:, 1, None, None]) ** 2
                   + (cx[None, None, :] - points[:, 0, None, None]) ** 2)  # (points, rows, cols)
        kernel = np.where(squared <= reach * reach, weight * np.exp(-squared / (2.0 * sigma * sigma)), 0.0).sum(axis=0)
        block = np.arange(row_lo, row_hi)[:, None] * self.n_cols + np.arange(col_lo, col_hi)[None, :]
        self.density_[block] += kernel
        self.changed_ = int((kernel > 0).sum())

    def labels(self, memory=None):
        buzzer = self.density_ >= self.threshold_s
        patches = np.flatnonzero(buzzer | self.pressed_)
        return patches, np.where(buzzer[patches], OUTCOME_BUZZER, OUTCOME_SILENT).astype(np.int64)

    def scores(self, memory=None):
        """D(p), seconds of buzzing per patch."""
        return self.density_.copy()


class EventCloud:
    """The auditory event point cloud of a run (Fig. 8a): every training push's fingertip track
    during its heard events (``info["audio_track_px"]``)."""

    def __init__(self) -> None:
        self.points: list[np.ndarray] = []
        self.pushes: list[np.ndarray] = []

    def add(self, push: int, info: dict) -> None:
        """Add training push ``push``'s track (1-based push number)."""
        points = np.asarray(info.get("audio_track_px", np.zeros((0, 2))), dtype=np.float64).reshape(-1, 2)
        self.points.append(points)
        self.pushes.append(np.full(len(points), int(push), dtype=np.int64))

    def arrays(self) -> dict[str, np.ndarray]:
        """``audio_track_px`` (n, 2) pixels and ``audio_track_push`` (n,) push numbers."""
        return {"audio_track_px": np.concatenate(self.points) if self.points else np.zeros((0, 2)),
                "audio_track_push": np.concatenate(self.pushes) if self.pushes else np.zeros(0, np.int64)}


LABEL_SOURCES = ("press", "audio-density")
"""Names of the label sources (:func:`make_label_source`)."""


def make_label_source(name: str, n_rows: int, n_cols: int, **params) -> LabelSource:
    """The label source ``name`` (:data:`LABEL_SOURCES`) for an R x C patch grid.

    Raises
    ------
    InputError
        For an unknown name (the message lists the valid ones).
    """
    if name == "press":
        return PressLabels()
    if name == "audio-density":
        return AudioDensityLabels(n_rows, n_cols, **params)
    raise InputError(f"unknown label source {name!r}; valid: {', '.join(LABEL_SOURCES)}")
