"""Synthetic videos with known self and other regions: for tests, calibration and benchmarks.

A textured static background; ``n_self`` square blobs that move (a back-and-forth shift of
``travel_px`` pixels) for ``move_s`` seconds starting ``delay_s`` after each of the robot's
commands; ``n_other`` blobs that do the same on their own independent schedules; optional global
flicker (brightness gain ``1 + flicker sin(2 pi t / flicker_period_s)`` times a random jitter per
frame) and Gaussian pixel noise.  Command gaps are uniform on ``[min_gap_s, max_gap_s]`` as in the
simulated world's babbling.  The frames are generated one at a time (:meth:`SyntheticVideo.frames`),
so a video of any length streams in constant memory.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Grey levels of the background texture and of the blobs.
BACKGROUND_LEVELS = (70.0, 150.0)
BLOB_LEVEL = 230.0


def _schedule(duration_s: float, rng: np.random.Generator, min_gap_s: float, max_gap_s: float) -> np.ndarray:
    n = int(np.ceil(duration_s / min_gap_s)) + 1
    times = np.cumsum(rng.uniform(min_gap_s, max_gap_s, size=n))
    return times[times < duration_s]


@dataclass
class SyntheticVideo:
    """A generated video and its truth (see the module docstring).

    Attributes
    ----------
    width, height : int
        Frame size (pixels).
    fps : float
    duration_s : float
    command_times_s : ndarray
        The robot's commands (s).
    self_mask, other_mask : ndarray of bool, shape (height, width)
        Pixels a self / other blob ever covers.
    """

    width: int
    height: int
    fps: float
    duration_s: float
    command_times_s: np.ndarray
    self_mask: np.ndarray
    other_mask: np.ndarray
    _blobs: list = field(repr=False, default_factory=list)
    _background: np.ndarray = field(repr=False, default=None)
    _seed: int = 0
    flicker: float = 0.0
    flicker_period_s: float = 1.3
    noise_sd: float = 0.0
    move_s: float = 0.6

    @property
    def n_frames(self) -> int:
        return int(np.floor(self.duration_s * self.fps)) + 1

    def frames(self):
        """Yield ``(t_s, frame)``, frame (height, width) uint8, in time order."""
        rng = np.random.default_rng([self._seed, 1])
        image = np.empty((self.height, self.width), dtype=np.float32)
        for k in range(self.n_frames):
            t = k / self.fps
            image[:] = self._background
            for y, x, size, axis, travel, starts in self._blobs:
                offset = 0.0
                index = np.searchsorted(starts, t, side="right") - 1
                if index >= 0 and t - starts[index] < self.move_s:
                    offset = travel * np.sin(np.pi * (t - starts[index]) / self.move_s)
                y0, x0 = (y + int(round(offset)), x) if axis == 0 else (y, x + int(round(offset)))
                image[y0 : y0 + size, x0 : x0 + size] = BLOB_LEVEL
            gain = 1.0
            if self.flicker:
                gain = (1.0 + self.flicker * np.sin(2 * np.pi * t / self.flicker_period_s)) * (
                    1.0 + 0.5 * self.flicker * rng.uniform(-1, 1))
            frame = image * gain
            if self.noise_sd:
                frame = frame + rng.normal(0.0, self.noise_sd, size=frame.shape)
            yield t, np.clip(np.rint(frame), 0, 255).astype(np.uint8)


def synthetic_video(seed: int = 0, *, width: int = 160, height: int = 120, fps: float = 30.0,
                    duration_s: float = 60.0, n_self: int = 3, n_other: int = 3, blob_px: int = 12,
                    travel_px: int = 8, delay_s: float = 0.1, move_s: float = 0.6, min_gap_s: float = 0.8,
                    max_gap_s: float = 2.5, flicker: float = 0.0, noise_sd: float = 0.0) -> SyntheticVideo:
    """Draw a synthetic video (see the module docstring).

    Parameters
    ----------
    seed : int
        Seeds the layout, the schedules, the flicker jitter and the noise.
    width, height : int
        Frame size (pixels).
    fps, duration_s : float
    n_self, n_other : int
        Blobs moved by the robot's commands / by independent schedules.
    blob_px, travel_px : int
        Blob side and the largest shift of a move (pixels).
    delay_s, move_s : float
        Response delay and duration of a move (s).
    min_gap_s, max_gap_s : float
        Command gaps (s), uniform.
    flicker : float
        Relative amplitude of the global brightness change (0: none).
    noise_sd : float
        Pixel noise (grey levels).

    Returns
    -------
    SyntheticVideo
    """
    rng = np.random.default_rng(seed)
    background = rng.uniform(*BACKGROUND_LEVELS, size=(height // 4 + 1, width // 4 + 1))
    background = np.kron(background, np.ones((4, 4)))[:height, :width].astype(np.float32)
    commands = _schedule(duration_s, rng, min_gap_s, max_gap_s)
    self_mask = np.zeros((height, width), dtype=bool)
    other_mask = np.zeros((height, width), dtype=bool)
    blobs = []
    cell = blob_px + 2 * travel_px
    cells = [(r, c) for r in range(height // cell) for c in range(width // cell)]
    if len(cells) < n_self + n_other:
        raise ValueError(f"a {width} x {height} frame holds only {len(cells)} blobs of {blob_px} px")
    chosen = rng.choice(len(cells), size=n_self + n_other, replace=False)
    for number, index in enumerate(chosen):
        r, c = cells[index]
        axis = int(rng.integers(2))
        travel = int(travel_px) * (1 if rng.random() < 0.5 else -1)
        y = r * cell + travel_px
        x = c * cell + travel_px
        starts = commands + delay_s if number < n_self else _schedule(duration_s, rng, min_gap_s, max_gap_s) + delay_s
        blobs.append((y, x, blob_px, axis, travel, np.asarray(starts)))
        target = self_mask if number < n_self else other_mask
        if axis == 0:
            lo, hi = sorted((y, y + travel))
            target[lo : hi + blob_px, x : x + blob_px] = True
        else:
            lo, hi = sorted((x, x + travel))
            target[y : y + blob_px, lo : hi + blob_px] = True
    return SyntheticVideo(width, height, float(fps), float(duration_s), commands, self_mask, other_mask,
                          _blobs=blobs, _background=background, _seed=seed, flicker=flicker,
                          noise_sd=noise_sd, move_s=move_s)
