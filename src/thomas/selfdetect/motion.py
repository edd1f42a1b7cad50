"""M for image regions: did the region change over the last ~0.1 s?

The image is cut into square regions of ``patch_px`` pixels (the rows and columns left over at the
bottom and right edge, fewer than ``patch_px``, belong to no region).  For frame t, with L =
max(1, round(``window_s`` x fps)) frames of look-back (3 at 30 fps, as the M of tracked features in
:mod:`thomas.selfdetect.variables`):

1. **gain**: every frame is scaled by ``g_0 / g_t``, g_t the median grey level of the frame
   (sampled on a grid of every :data:`GAIN_STRIDE`-th pixel), g_0 that of the first frame, so a
   change of the lighting's brightness (flicker, auto-exposure) changes no pixel;
2. **pixel change**: ``|I_t - I_{t-L}| > tau`` grey levels (of 255), after the gain, with
   ``tau = max(pixel_threshold, noise_multiplier x sigma)``; sigma is the pixel noise of a
   difference, estimated once from the first :data:`NOISE_ESTIMATE_S` s of frames (the median over
   those frames of median |difference| / 0.6745; 0 for noise-free rendering, about 4 grey levels
   for sensor noise of 3), during which M is undefined.  Fixed afterwards and the same for every
   region and frame, it cannot line M up with the commands;
3. **region change**: M = 1 when at least ``changed_fraction`` of the region's pixels changed.

Sensor noise and compression artefacts change isolated pixels by a few grey levels; a moving edge
changes a connected run of pixels by tens: the threshold of step 2 takes out the first, the count
of step 3 the isolated pixels that still cross it.  Every step uses the frame's own pixels (and
the gain, the whole frame's median), never the motor commands, so M cannot acquire a dependence on
D that is not in the video: a test of I(M; D) stays valid whatever the thresholds (they change
only its power).

Memory: the last L + 1 frames, whatever the length of the video.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from thomas.errors import InputError

#: The gain is the median of every GAIN_STRIDE-th pixel in each direction.
GAIN_STRIDE = 4
#: Frames darker than this median grey level keep their gain (no division by ~0).
MIN_GAIN_LEVEL = 1.0
#: Seconds of frames at the start from which the pixel noise is estimated.
NOISE_ESTIMATE_S = 1.0
#: Median |x| / MAD_TO_SD is the standard deviation of a Gaussian x.
MAD_TO_SD = 0.6745


@dataclass(frozen=True)
class RegionMotion:
    """How a region's change is measured (see the module docstring).

    Parameters
    ----------
    patch_px : int
        Side of a region (pixels of the frames given to :meth:`RegionMotionStream.update`).
    window_s : float
        Look-back (s); L = max(1, round(window_s x fps)) frames.
    pixel_threshold : float
        Grey levels (0-255) a pixel must change by at least, after the gain correction.
    changed_fraction : float
        Fraction of a region's pixels that must change, in (0, 1].
    noise_multiplier : float
        The pixel threshold is at least this many noise standard deviations (0: no noise estimate,
        M defined from the first L frames on).
    """

    patch_px: int = 5
    window_s: float = 0.1
    pixel_threshold: float = 6.0
    changed_fraction: float = 0.2
    noise_multiplier: float = 4.0

    def __post_init__(self) -> None:
        if isinstance(self.patch_px, bool) or int(self.patch_px) != self.patch_px or self.patch_px < 1:
            raise InputError(f"patch_px must be a positive integer, got {self.patch_px!r}")
        if not self.window_s >= 0:
            raise InputError(f"window_s must be >= 0, got {self.window_s!r}")
        if not 0 < self.pixel_threshold < 255:
            raise InputError(f"pixel_threshold must be in (0, 255) grey levels, got {self.pixel_threshold!r}")
        if not 0 < self.changed_fraction <= 1:
            raise InputError(f"changed_fraction must be in (0, 1], got {self.changed_fraction!r}")
        if not self.noise_multiplier >= 0:
            raise InputError(f"noise_multiplier must be >= 0, got {self.noise_multiplier!r}")

    def lag(self, fps: float) -> int:
        """Look-back in frames at ``fps`` (Hz)."""
        return max(1, int(round(self.window_s * fps)))

    def grid_shape(self, height: int, width: int) -> tuple[int, int]:
        """(rows, columns) of regions in a (height, width) frame."""
        return height // self.patch_px, width // self.patch_px

    def stream(self, fps: float, height: int, width: int) -> "RegionMotionStream":
        """A :class:`RegionMotionStream` for frames of this size at ``fps``."""
        return RegionMotionStream(self, fps, height, width)


class RegionMotionStream:
    """M per region, one frame at a time.

    Parameters
    ----------
    motion : RegionMotion
    fps : float
        Frame rate (Hz).
    height, width : int
        Frame size (pixels).
    """

    def __init__(self, motion: RegionMotion, fps: float, height: int, width: int) -> None:
        if not fps > 0:
            raise InputError(f"fps must be positive, got {fps!r}")
        self.motion = motion
        self.lag = motion.lag(fps)
        self.shape = motion.grid_shape(height, width)
        if min(self.shape) < 1:
            raise InputError(f"frames of {width} x {height} pixels hold no region of {motion.patch_px} pixels")
        self.frame_shape = (height, width)
        patch = motion.patch_px
        self._crop = (self.shape[0] * patch, self.shape[1] * patch)
        self._min_changed = int(np.ceil(motion.changed_fraction * patch * patch))
        self._count_dtype = np.uint8 if patch * patch <= np.iinfo(np.uint8).max else np.int32
        self._ring = np.zeros((self.lag + 1, *self._crop), dtype=np.float32)
        self._reference_gain = None
        self.n_frames = 0
        self._noise_frames = int(round(NOISE_ESTIMATE_S * fps)) if motion.noise_multiplier > 0 else 0
        self._noise_levels: list[float] = []
        self.threshold = float(motion.pixel_threshold) if self._noise_frames == 0 else None

    @property
    def nbytes(self) -> int:
        """Bytes of the frame ring (the last L + 1 frames)."""
        return int(self._ring.nbytes)

    @property
    def n_regions(self) -> int:
        return self.shape[0] * self.shape[1]

    def update(self, frame: np.ndarray) -> np.ndarray | None:
        """Take one grey frame; return M (flat region indices that changed) or None before L frames.

        Parameters
        ----------
        frame : ndarray, shape (height, width), uint8 or float (grey levels 0-255)

        Returns
        -------
        ndarray of int64, shape (n_changed,), or None
            Indices into the row-major (rows, columns) region grid; None while fewer than L
            earlier frames exist or the noise is being estimated (M undefined).
        """
        if frame.shape != self.frame_shape:
            raise InputError(f"frame {self.n_frames} has shape {frame.shape}, expected {self.frame_shape}")
        image = frame[: self._crop[0], : self._crop[1]]
        gain = float(np.median(image[::GAIN_STRIDE, ::GAIN_STRIDE]))
        if self._reference_gain is None:
            self._reference_gain = max(gain, MIN_GAIN_LEVEL)
        slot = self.n_frames % (self.lag + 1)
        scaled = self._ring[slot]
        np.multiply(image, np.float32(self._reference_gain / max(gain, MIN_GAIN_LEVEL)), out=scaled,
                    casting="unsafe")
        self.n_frames += 1
        if self.n_frames <= self.lag:
            return None
        earlier = self._ring[(slot - self.lag) % (self.lag + 1)]
        difference = np.abs(scaled - earlier)
        if self.threshold is None:
            self._noise_levels.append(float(np.median(difference)) / MAD_TO_SD)
            if len(self._noise_levels) >= self._noise_frames:
                noise = float(np.median(self._noise_levels))
                self.threshold = max(float(self.motion.pixel_threshold), self.motion.noise_multiplier * noise)
                self._noise_levels = []
            return None
        return np.flatnonzero(self._region_counts(difference > self.threshold) >= self._min_changed)

    def _region_counts(self, changed: np.ndarray) -> np.ndarray:
        """(rows, columns) changed pixels per region of a (crop height, crop width) bool image.

        Sums the ``patch_px`` rows, then the ``patch_px`` columns, of each region as whole
        slices (numpy's reduction over the two strided axes at once is ~10x slower).
        """
        patch = self.motion.patch_px
        rows = changed.view(np.uint8).reshape(self.shape[0], patch, self._crop[1])
        counts = rows[:, 0].astype(self._count_dtype)
        for i in range(1, patch):
            counts += rows[:, i]
        columns = counts.reshape(self.shape[0], self.shape[1], patch)
        counts = columns[..., 0].copy()
        for j in range(1, patch):
            counts += columns[..., j]
        return counts
