"""Which image regions are my body? I(M; D) per region of a video, tested, FDR-controlled.

For every region of the image (:mod:`thomas.selfdetect.motion`: M = the region changed over the
last ~0.1 s) and D = the time since the robot's last motor command (binned as for tracked
features, :class:`thomas.selfdetect.variables.DelayBinning`), the detector keeps the counts of the
(M, D) table, and the same table with D taken ``s`` seconds earlier or later, for a fixed set of
shifts ``min_shift_s <= |s| <= max_shift_s`` (a step of ``shift_step_s``):

* **statistic**: ``G = n MI`` (nats times pairs, half the G statistic) of each table: a shifted
  table has fewer pairs than the unshifted one (the ends of the video do not pair), and n MI's null
  distribution, unlike MI's, hardly depends on n (chi-square-like);
* **null**: the shifted tables.  Under the null -- the region's M independent of the command
  process, one of them roughly stationary -- a shift by more than the response time breaks no
  dependence and keeps both series' own autocorrelation: the lagged (not circular) version of the
  circular-shift test of :mod:`thomas.information.significance`, because a stream cannot wrap
  around its end.  Shifts with fewer than :data:`MIN_PAIR_FRACTION` of the unshifted pairs are
  left out;
* **p-value**: declustered over neighbouring shifts
  (:func:`thomas.information.significance.declustered_p_values`), the tracked features' rule;
* **many regions**: Benjamini-Hochberg at ``alpha`` over the regions with at least
  ``min_onsets`` movement onsets.  The others get p = 1 and are left out of BH's m: the filter
  uses only a region's own M, which under the null is independent of D, so the p-values that pass
  it stay valid (independent filtering) -- and a never-moving wall does not dilute the FDR level;
* **clean-up** (``cleanup=True``, default): the mask is the BH set without its isolated regions
  (no 4-neighbour in the set) and with its enclosed holes filled (a body is connected, and a
  uniformly coloured link moving along itself changes no pixel inside it).  The FDR guarantee
  is the BH set's (``bh_mask``); the clean-up adds untested regions and drops tested ones.

Memory: the counts of the regions that have moved at least once (int32, regions x (2 x shifts +
1) x delay bins), the last ``max_shift_s`` of D codes and of changed-region lists, and the
evidence at the looks (a number of looks that grows with the log of the duration): none grows
with the video's length.  Cost per frame: proportional to the changed regions times the shifts.

Evidence over time: at each look (every :data:`LOOK_STEP_S` s up to :data:`LOOK_LINEAR_UNTIL_S`,
then every :data:`LOOK_RATIO` x longer) the test runs on the counts so far; ``decided_at_s`` of a
region is the first look from which it stayed in the mask to the end.  The guarantee is that of
the final test (fixed sample, BH): decision times are descriptive, not an anytime-valid claim.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.special import xlogy

from thomas.errors import InputError
from thomas.information.significance import benjamini_hochberg, declustered_p_values
from thomas.params import LEVEL, check
from thomas.selfdetect.motion import RegionMotion
from thomas.selfdetect.variables import DelayBinning

#: Shifts with fewer pairs than this fraction of the unshifted table's are left out of the null.
MIN_PAIR_FRACTION = 0.3
#: Looks: every LOOK_STEP_S s up to LOOK_LINEAR_UNTIL_S s, then each LOOK_RATIO x the previous.
LOOK_STEP_S = 5.0
LOOK_LINEAR_UNTIL_S = 60.0
LOOK_RATIO = 1.25
#: Looks are scheduled up to this video time (s).
LOOK_HORIZON_S = 1e7
#: Regions per chunk when the statistics of all shifts are computed (bounds the temporaries).
STATISTIC_CHUNK = 256
#: Initial rows of the count array (doubled when more regions have moved).
INITIAL_ROWS = 64


@dataclass
class RegionResults:
    """The detector's answer for every region of the grid (row-major, ``shape`` = (rows, columns)).

    Attributes
    ----------
    shape : (int, int)
        Region grid.
    patch_px : int
        Region side in the frames the detector saw (pixels).
    mask : ndarray of bool, shape (rows, columns)
        Self regions: ``bh_mask`` after the clean-up (or ``bh_mask`` itself without it).
    bh_mask : ndarray of bool, shape (rows, columns)
        Regions BH declares self at ``alpha`` over the tested regions (the FDR guarantee).
    p_value, q_value, mi_bits : ndarray of float64, shape (rows, columns)
        Declustered shift p-value (1 for regions not tested), BH q-value (1 for regions not tested),
        plug-in I(M; D) in bits of the unshifted table.
    n_onsets : ndarray of int64, shape (rows, columns)
        Movement onsets (M 0 -> 1).
    tested : ndarray of bool, shape (rows, columns)
        Regions with at least ``min_onsets`` onsets (BH's m).
    decided_at_s : ndarray of float64, shape (rows, columns)
        First look from which the region stayed self (NaN: not self).
    look_times_s : ndarray, shape (n_looks,)
        Video times of the looks (s, from the first frame).
    look_p_values : ndarray of float32, shape (n_looks, rows, columns)
        p-values at every look (the evidence over time).
    look_masks : ndarray of bool, shape (n_looks, rows, columns)
        The mask at every look.
    n_frames : int
        Frames seen.
    n_pairs : int
        Frames with M and D defined (the unshifted table's n).
    n_null_shifts : int
        Shifts in the final null.
    alpha : float
    """

    shape: tuple[int, int]
    patch_px: int
    mask: np.ndarray
    bh_mask: np.ndarray
    p_value: np.ndarray
    q_value: np.ndarray
    mi_bits: np.ndarray
    n_onsets: np.ndarray
    tested: np.ndarray
    decided_at_s: np.ndarray
    look_times_s: np.ndarray
    look_p_values: np.ndarray
    look_masks: np.ndarray
    n_frames: int
    n_pairs: int
    n_null_shifts: int
    alpha: float

    def pixel_mask(self, height: int, width: int, scale: int = 1) -> np.ndarray:
        """The mask as (height, width) bool pixels of an image ``scale`` x the detector's frames.

        Pixels beyond the region grid (the right and bottom remainder) are False.
        """
        side = self.patch_px * scale
        full = np.zeros((height, width), dtype=bool)
        blocks = np.kron(self.mask, np.ones((side, side), dtype=bool))
        rows, cols = min(height, blocks.shape[0]), min(width, blocks.shape[1])
        full[:rows, :cols] = blocks[:rows, :cols]
        return full

    def to_dict(self) -> dict:
        """JSON-ready summary: one entry per tested region, plus the grid and the looks."""
        regions = []
        for index in np.flatnonzero(self.tested.ravel()):
            row, col = divmod(int(index), self.shape[1])
            decided = float(self.decided_at_s[row, col])
            regions.append({
                "region": int(index), "row": row, "column": col,
                "x_px": col * self.patch_px, "y_px": row * self.patch_px,
                "self": bool(self.mask[row, col]), "bh_self": bool(self.bh_mask[row, col]),
                "p_value": float(self.p_value[row, col]), "q_value": float(self.q_value[row, col]),
                "mi_bits": float(self.mi_bits[row, col]), "n_onsets": int(self.n_onsets[row, col]),
                "decided_at_s": None if np.isnan(decided) else decided,
            })
        return {
            "grid": {"rows": self.shape[0], "columns": self.shape[1], "patch_px": self.patch_px},
            "alpha": self.alpha, "n_frames": self.n_frames, "n_pairs": self.n_pairs,
            "n_null_shifts": self.n_null_shifts, "n_tested": int(self.tested.sum()),
            "n_self": int(self.mask.sum()), "n_bh_self": int(self.bh_mask.sum()),
            "looks": [{"t_s": float(t), "n_self": int(m.sum())}
                      for t, m in zip(self.look_times_s, self.look_masks)],
            "regions": regions,
        }


def clean_mask(mask: np.ndarray) -> np.ndarray:
    """(rows, columns) bool: ``mask`` without regions that have no 4-neighbour in it, holes filled."""
    from scipy import ndimage

    cross = np.array([[0, 1, 0], [1, 0, 1], [0, 1, 0]])
    neighbours = ndimage.convolve(mask.astype(np.int32), cross, mode="constant")
    return ndimage.binary_fill_holes(mask & (neighbours >= 1))


def look_times(until_s: float) -> np.ndarray:
    """Look times (s) up to ``until_s``: every :data:`LOOK_STEP_S` s, then geometric."""
    times = list(np.arange(LOOK_STEP_S, min(until_s, LOOK_LINEAR_UNTIL_S) + 1e-9, LOOK_STEP_S))
    t = LOOK_LINEAR_UNTIL_S * LOOK_RATIO
    while t <= until_s:
        times.append(t)
        t *= LOOK_RATIO
    return np.asarray(times, dtype=float)


def g_statistics(moved: np.ndarray, total: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``n MI`` (nats x pairs) of binary-M tables, and the pairs n.

    Parameters
    ----------
    moved : ndarray, shape (..., J, B)
        Pairs with M = 1 in delay bin b, for J tables (shifts).
    total : ndarray, shape (J, B)
        All pairs in delay bin b (M = 0 or 1), shared by the regions.

    Returns
    -------
    statistic : ndarray of float64, shape (..., J)
        ``sum_ij n_ij log(n n_ij / (n_i. n_.j))``.
    pairs : ndarray of float64, shape (J,)
    """
    moved = np.asarray(moved, dtype=np.int64)
    total = np.asarray(total, dtype=np.int64)
    # counts are integers <= the table's n: x log x by lookup instead of a log per cell
    n_log_n = xlogy(np.arange(int(total.max(initial=0)) + 1, dtype=np.float64),
                    np.arange(int(total.max(initial=0)) + 1, dtype=np.float64))
    n = total.sum(axis=-1)
    n_moved = moved.sum(axis=-1)
    cells = n_log_n[moved].sum(axis=-1) + n_log_n[total - moved].sum(axis=-1)
    n = n.astype(np.float64)
    n_moved = n_moved.astype(np.float64)
    n_still = n - n_moved
    statistic = (cells - xlogy(n_moved, n_moved) - xlogy(n_still, n_still)
                 - n_log_n[total].sum(axis=-1) + xlogy(n, n))
    return np.maximum(statistic, 0.0), n


@dataclass
class RegionSelfDetector:
    """Self/other segmentation of a video by I(M; D) per region (see the module docstring).

    Use :meth:`start` with the frame rate and size, then :meth:`command` for every motor command
    and :meth:`update` for every frame in time order (commands at or before a frame's time first),
    and :meth:`results`; or :meth:`fit` on an iterable of frames and the command times.

    Parameters
    ----------
    motion : RegionMotion
        Regions and how their change is measured.
    binning : DelayBinning
        Delay bins of D.
    alpha : float
        FDR level of Benjamini-Hochberg across regions.
    min_shift_s, max_shift_s, shift_step_s : float
        The null's shifts (s), both signs.
    min_onsets : int
        Regions with fewer movement onsets are not tested (p = 1, left out of BH).
    cleanup : bool
        Drop isolated regions from the BH set and fill its enclosed holes (see the module docstring).
    """

    motion: RegionMotion = field(default_factory=RegionMotion)
    binning: DelayBinning = field(default_factory=DelayBinning)
    alpha: float = 0.05
    min_shift_s: float = 4.0
    max_shift_s: float = 20.0
    shift_step_s: float = 0.1
    min_onsets: int = 5
    cleanup: bool = True

    def __post_init__(self) -> None:
        self.alpha = check("alpha", self.alpha, LEVEL)
        if not (0 < self.shift_step_s and 0 < self.min_shift_s <= self.max_shift_s):
            raise InputError("need 0 < shift_step_s and 0 < min_shift_s <= max_shift_s, got "
                             f"{self.shift_step_s}, {self.min_shift_s}, {self.max_shift_s}")
        if int(self.min_onsets) != self.min_onsets or self.min_onsets < 1:
            raise InputError(f"min_onsets must be a positive integer, got {self.min_onsets!r}")

    # --- streaming --------------------------------------------------------------------------
    def start(self, fps: float, height: int, width: int) -> "RegionSelfDetector":
        """Reset the state for frames of (height, width) pixels at ``fps`` (Hz)."""
        self._motion = self.motion.stream(fps, height, width)
        self.fps_ = float(fps)
        shifts = np.unique(np.round(np.arange(self.min_shift_s, self.max_shift_s + 1e-9, self.shift_step_s)
                                    * fps).astype(np.int64))
        self.shifts_frames_ = shifts[shifts >= 1]
        if self.shifts_frames_.size == 0:
            raise InputError(f"no shift of at least one frame at {fps} fps")
        k = self.shifts_frames_.size
        self._n_tables = 2 * k + 1
        n_bins = self.binning.n_bins
        self._history = int(self.shifts_frames_.max()) + 1
        self._delay_ring = np.full(self._history, -1, dtype=np.int64)
        self._moved_ring: list[np.ndarray | None] = [None] * self._history  # row offsets of M_t = 1
        self._row_stride = self._n_tables * n_bins
        self._total = np.zeros((self._n_tables, n_bins), dtype=np.int64)
        self._moved = np.zeros((INITIAL_ROWS, self._n_tables, n_bins), dtype=np.int32)
        n_regions = self._motion.n_regions
        self._row_of = np.full(n_regions, -1, dtype=np.int64)
        self._n_rows = 0
        self._previous = np.zeros(n_regions, dtype=bool)
        self._onsets = np.zeros(n_regions, dtype=np.int64)
        self._last_command_s = -np.inf
        self._t0_s = None
        self._frame = 0
        self._looks: list[tuple[float, np.ndarray, np.ndarray]] = []
        self._next_look = 0
        self._look_times = look_times(LOOK_HORIZON_S)
        return self

    @property
    def nbytes(self) -> int:
        """Bytes held by the stream's state (counts, rings, looks): bounded whatever the video's length."""
        arrays = [self._moved, self._total, self._delay_ring, self._row_of, self._previous, self._onsets]
        arrays += [a for a in self._moved_ring if a is not None]
        arrays += [a for look in self._looks for a in look[1:]]
        return int(sum(a.nbytes for a in arrays)) + self._motion.nbytes

    def command(self, t_s: float) -> None:
        """A motor command at ``t_s`` (s, on the frames' clock)."""
        self._last_command_s = max(self._last_command_s, float(t_s))

    def update(self, t_s: float, frame: np.ndarray) -> None:
        """Take the grey frame shown at ``t_s`` (s); frames in time order."""
        if self._t0_s is None:
            self._t0_s = self._previous_t_s = float(t_s)
        elif not t_s > self._previous_t_s:
            raise InputError(f"frame {self._frame} at {t_s:.9g} s is not after the previous frame "
                             f"({self._previous_t_s:.9g} s)")
        self._previous_t_s = float(t_s)
        while (self._next_look < self._look_times.size
               and t_s - self._t0_s >= self._look_times[self._next_look] - 0.5 / self.fps_):
            self._look(float(self._look_times[self._next_look]))
            self._next_look += 1
        changed = self._motion.update(frame)
        delay = t_s - self._last_command_s
        code = int(self.binning.bin(np.array([delay]))[0]) if np.isfinite(delay) else -1
        slot = self._frame % self._history
        self._delay_ring[slot] = code
        offsets = None
        if changed is not None:
            now = np.zeros(self._onsets.size, dtype=bool)
            now[changed] = True
            self._onsets += now & ~self._previous
            self._previous = now
            offsets = self._rows(changed) * self._row_stride
        self._moved_ring[slot] = offsets
        self._count_pairs(offsets, code)
        self._frame += 1

    def _rows(self, regions: np.ndarray) -> np.ndarray:
        new = regions[self._row_of[regions] < 0]
        if new.size:
            needed = self._n_rows + new.size
            if needed > self._moved.shape[0]:
                capacity = min(max(needed, 2 * self._moved.shape[0]), self._row_of.size)
                grown = np.zeros((capacity, *self._moved.shape[1:]), dtype=np.int32)
                grown[: self._n_rows] = self._moved[: self._n_rows]
                self._moved = grown
            self._row_of[new] = np.arange(self._n_rows, needed)
            self._n_rows = needed
        return self._row_of[regions]

    def _count_pairs(self, offsets: np.ndarray | None, code: int) -> None:
        """Add every pair whose later frame is the current one (t = ``self._frame``).

        ``offsets``: the changed regions' row offsets into the flat counts (None: M_t undefined);
        ``code``: D_t's bin (-1: undefined).  Tables 0 .. k pair M_t with D_t and with D_{t-s}
        (the delays are known); tables k+1 .. 2k pair D_t with M_{t-s} (the frames' changed
        regions are kept for s_max frames).  Each pair is counted once, when its later frame
        arrives, so the counts are complete after every frame.  One scatter per frame: the
        cells are distinct (distinct regions x distinct tables), so ``+= 1`` counts each once.
        """
        t, k, n_bins = self._frame, self.shifts_frames_.size, self.binning.n_bins
        cells = []
        if offsets is not None:
            earlier = t - self.shifts_frames_
            codes = np.concatenate([[code], np.where(earlier >= 0, self._delay_ring[earlier % self._history], -1)])
            tables = np.arange(k + 1)[codes >= 0]
            codes = codes[codes >= 0]
            self._total[tables, codes] += 1
            cells.append((offsets[:, None] + (tables * n_bins + codes)[None, :]).ravel())
        if code >= 0:
            past = [self._moved_ring[u % self._history] if u >= 0 else None for u in t - self.shifts_frames_]
            defined = np.array([p is not None for p in past])
            if defined.any():
                tables = 1 + k + np.flatnonzero(defined)
                self._total[tables, code] += 1
                parts = [p for p in past if p is not None]
                sizes = np.array([p.size for p in parts])
                cells.append(np.concatenate(parts) + np.repeat(tables * n_bins + code, sizes))
        if cells:
            index = np.concatenate(cells)
            if index.size:
                flat = self._moved.reshape(-1)
                flat[index] += 1

    # --- testing ----------------------------------------------------------------------------
    def _null_order(self) -> np.ndarray:
        """Table indices of the shifts in shift order: -max .. -min, +min .. +max."""
        k = self.shifts_frames_.size
        return np.concatenate([1 + k + np.arange(k)[::-1], 1 + np.arange(k)])

    def _test(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int, int]:
        """p, q, MI (bits), mask and tested flags for every region; pairs; null shifts used."""
        n_regions = self._onsets.size
        p = np.ones(n_regions)
        q = np.ones(n_regions)
        mi_bits = np.zeros(n_regions)
        tested = (self._onsets >= self.min_onsets) & (self._row_of >= 0)
        order = self._null_order()
        moved, total = self._moved[: self._n_rows], self._total
        pairs = total.sum(axis=1)
        n_pairs = int(pairs[0])
        usable = order[pairs[order] >= MIN_PAIR_FRACTION * max(n_pairs, 1)]
        if n_pairs == 0 or usable.size == 0 or not tested.any():
            none = np.zeros(n_regions, dtype=bool)
            return p, q, mi_bits, none, none, n_pairs, int(usable.size)
        regions = np.flatnonzero(tested)
        rows = self._row_of[regions]
        observed = np.empty(rows.size)
        null = np.empty((rows.size, usable.size))
        for start in range(0, rows.size, STATISTIC_CHUNK):
            chunk = rows[start : start + STATISTIC_CHUNK]
            stats, _ = g_statistics(moved[chunk][:, np.concatenate([[0], usable])],
                                    total[np.concatenate([[0], usable])])
            observed[start : start + chunk.size] = stats[:, 0]
            null[start : start + chunk.size] = stats[:, 1:]
        p[regions] = declustered_p_values(observed, null)
        mi_bits[regions] = observed / n_pairs / np.log(2.0)
        reject, q_tested = benjamini_hochberg(p[regions], self.alpha)
        q[regions] = q_tested
        mask = np.zeros(n_regions, dtype=bool)
        mask[regions] = reject
        return p, q, mi_bits, mask, tested, n_pairs, int(usable.size)

    def _final_mask(self, bh_mask: np.ndarray) -> np.ndarray:
        if not self.cleanup:
            return bh_mask
        return clean_mask(bh_mask.reshape(self._motion.shape)).ravel()

    def _look(self, t_s: float) -> None:
        p, _, _, bh_mask, _, _, _ = self._test()
        self._looks.append((t_s, p.astype(np.float32), self._final_mask(bh_mask)))

    def results(self) -> RegionResults:
        """The final test on everything seen, with the evidence at the looks."""
        if getattr(self, "_motion", None) is None or self._frame == 0:
            raise InputError("no frames: call start() and update() first")
        p, q, mi_bits, bh_mask, tested, n_pairs, n_null = self._test()
        mask = self._final_mask(bh_mask)
        shape = self._motion.shape
        times = np.array([t for t, _, _ in self._looks], dtype=float)
        masks = np.array([m for _, _, m in self._looks] or np.zeros((0, shape[0] * shape[1]), bool))
        p_looks = np.array([pl for _, pl, _ in self._looks] or np.zeros((0, shape[0] * shape[1]), np.float32))
        decided = np.full(mask.size, np.nan)
        if times.size:
            stays = mask.copy()
            for index in range(times.size - 1, -1, -1):
                stays &= masks[index]
                decided[stays] = times[index]
        duration = (self._frame - 1) / self.fps_
        decided[mask & np.isnan(decided)] = duration
        return RegionResults(
            shape=shape, patch_px=self.motion.patch_px, mask=mask.reshape(shape), bh_mask=bh_mask.reshape(shape),
            p_value=p.reshape(shape), q_value=q.reshape(shape), mi_bits=mi_bits.reshape(shape),
            n_onsets=self._onsets.reshape(shape).copy(), tested=tested.reshape(shape),
            decided_at_s=decided.reshape(shape), look_times_s=times,
            look_p_values=p_looks.reshape(-1, *shape), look_masks=masks.reshape(-1, *shape),
            n_frames=self._frame, n_pairs=n_pairs, n_null_shifts=n_null, alpha=self.alpha)

    # --- batch ------------------------------------------------------------------------------
    def fit(self, frames, command_times_s, fps: float) -> "RegionSelfDetector":
        """Run the stream over ``frames`` (iterable of (t_s, grey frame)) and ``command_times_s``.

        Sets ``results_`` (:class:`RegionResults`).
        """
        commands = np.sort(np.asarray(command_times_s, dtype=float))
        next_command = 0
        started = False
        for t_s, frame in frames:
            if not started:
                self.start(fps, *frame.shape[:2])
                started = True
            while next_command < commands.size and commands[next_command] <= t_s + 1e-9:
                self.command(commands[next_command])
                next_command += 1
            self.update(t_s, frame)
        if not started:
            raise InputError("the video has no frames")
        self.results_ = self.results()
        return self
