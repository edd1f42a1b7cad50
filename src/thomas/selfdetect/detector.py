"""Self-detection: is a tracked feature part of my body? ``I(M; D) > 0``.

For every feature, M (moved in this frame) and D (binned delay since my last motor command) are
computed (:mod:`thomas.selfdetect.variables`), and a test of independence decides. Tests
(registry :data:`TESTS`) are thin adapters over the significance engine
:mod:`thomas.information.significance` (one implementation of each null):

``circular-shift`` (default; the law of the schedule is not known)
    null = plug-in MI of ``(M_t, D_{t+s})`` over all circular shifts ``s`` away from 0 on the full
    frame grid (:func:`thomas.information.significance.circular_shift_mi` with masks: frames
    where M or D is undefined drop out of each shifted table). Valid for autocorrelated, bursty
    features as long as one of the series is roughly stationary.
``gap-permutation`` (the default of ``thomas selfdetect``; no law needed)
    an anytime-valid sequential test that bets, block by block of commands, that the real order
    of the command gaps and joint sets explains the feature's motion better than random orders
    of the same gaps and sets (:mod:`thomas.selfdetect.gap_permutation`): exact whenever the gaps
    are i.i.d. from *any* law; one delay model per joint.
``schedule-redraw`` (the robot knows the law it babbles by)
    an anytime-valid sequential test: a test martingale per feature that bets, block by block,
    that the real schedule explains the feature's motion better than continuations re-drawn from
    the law (:mod:`thomas.selfdetect.sequential`). Exact when the law is right, no p-value floor,
    and a decision may be taken at any block; P(any not-self feature ever declared self) <= alpha
    however long the stream runs. Pass the law (``law=``, a
    :class:`~thomas.selfdetect.schedule.RenewalLaw`); without it the recording's own gaps are
    resampled (:class:`~thomas.selfdetect.schedule.EmpiricalGaps`: an assumption, approximate).
``g-test``
    asymptotic ``G = 2 N ln(2) I ~ chi^2`` for *iid* frames. Frames are not iid: kept as a
    documented baseline that calls autocorrelated independent movers "self".
``p-star``
    the seed's McDiarmid bound ``p*(n, a)`` (Prop. 7) on ``P(I_hat >= a)`` under independence:
    distribution-free for iid samples but loose (needs ~1e5 frames); also assumes iid frames.
``transfer-entropy``
    ``T(D -> M) = I(M_t; D_{t-1} | M_{t-1})`` (the command history beyond the feature's own last
    frame), circular-shift null (:class:`TransferEntropyTest`).

**Fixed-sample tests** (all but ``schedule-redraw``). Resampling p-values are the exact
``(k + 1) / (n_null + 1)`` (:func:`thomas.information.significance.resampling_p_values`); across
features a correction from the engine's registry
(:data:`thomas.information.significance.CORRECTIONS`: ``bh`` FDR by default, ``holm`` FWER, ...).
A feature with fewer than ``min_frames`` frames where M and D are defined is *undecided*.
The **stream** (:meth:`SelfDetector.update`) tests them at ``n_looks`` pre-set *looks*
(:class:`LookSchedule`, 40 and 80 s), each at ``alpha / n_looks``: the union of the
look-wise discoveries has FDR (and, with no self feature, P(any false self)) at most ``alpha``.
Circular-shift p-values count the null in clusters of neighbouring shifts
(:func:`thomas.information.significance.declustered_p_values`): they cannot go below ``c / (n_null + c)`` (``c`` the cluster size,
about 0.1-0.3 s of shifts), which is why these decisions need 40-80 s.

**The sequential tests** (``gap-permutation``, ``schedule-redraw``) need no looks: the stream and :meth:`fit` score the
same blocks (1 s), and a feature is declared self at the first block whose wealth reaches
``m / alpha``. Its ``self`` column is "declared by the end of the recording"; ``p_value`` is the
anytime-valid ``1 / max_t W_t`` and ``q_value`` its Bonferroni adjustment.

:meth:`SelfDetector.fit` replays the recording through the stream to report ``decided_at_s``
(and ``n_commands_at_decision``, the distinct commands issued by then). For the fixed-sample
tests its ``self`` column is the decision on the whole recording at level ``alpha``.

**Which joints** (:mod:`thomas.selfdetect.joints`): for every self feature, the commanded joints
whose commands it responds to, by a conditional randomisation test per (feature, joint) with its
own correction.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import asdict, dataclass, field
from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from thomas.errors import InputError
from thomas.information.bounds import p_star
from thomas.information.mutual_information import mutual_information_table
from thomas.information.significance import (
    CORRECTIONS,
    DEFAULT_CLUSTER_QUANTILE,
    circular_shift_mi,
    correct,
    declustered_p_values,
    exceedance_cluster_size,
    g_test,
    resampling_p_values,
)
from thomas.selfdetect.delay import efferent_afferent_delay
from thomas.selfdetect.gap_permutation import (
    DEFAULT_BLOCK_GAPS,
    DEFAULT_FIRST_BLOCK_GAPS,
    DEFAULT_N_PERMUTATIONS as DEFAULT_GAP_PERMUTATIONS,
    GapPermutationBetting,
)
from thomas.selfdetect.schedule import EmpiricalGaps, RenewalLaw, clock_tolerance_s
from thomas.selfdetect.sequential import (
    DEFAULT_BETS,
    DEFAULT_BLOCK_S,
    DEFAULT_N_BET_REDRAWS,
    DEFAULT_PRIOR_FRAMES,
    RedrawBetting,
)
from thomas.selfdetect.variables import (
    DelayBinning,
    FrameVariables,
    MovementThreshold,
    FRAME_TIME_TOLERANCE_S,
    frame_times,
    position_grid,
    variables_from_grid,
)

__all__ = [
    "DEFAULT_ALPHA",
    "DEFAULT_MIN_FRAMES",
    "TESTS",
    "Frame",
    "FeatureResult",
    "Look",
    "LookSchedule",
    "IndependenceTest",
    "CircularShiftTest",
    "DEFAULT_CLUSTER_QUANTILE",
    "declustered_p_values",
    "exceedance_cluster_size",
    "ScheduleRedrawTest",
    "GapPermutationTest",
    "GTest",
    "PStarTest",
    "TransferEntropyTest",
    "SelfDetector",
    "make_test",
    "frames_from_tables",
]

DEFAULT_ALPHA = 0.05
"""Default error level (FDR for ``bh``, FWER for ``holm`` and the sequential test)."""
DEFAULT_MIN_FRAMES = 100
"""Fewer frames with M and D defined than this: the feature is undecided."""
DEFAULT_MIN_ONSETS = 5
"""Fewer movement onsets than this: p = 1 (no evidence of movement beyond jitter)."""
DEFAULT_FIRST_LOOK_S = 40.0
"""Stream: seconds from the first frame to the first look."""
DEFAULT_LOOK_RATIO = 2.0
"""Stream: each look comes this many times later than the previous one."""
DEFAULT_N_LOOKS = 2
"""Stream: number of looks (alpha is split equally between them)."""
DEFAULT_MIN_SHIFT_S = 4.0
"""Circular shift: shifts shorter than this are left out of the null, seconds."""
DEFAULT_MIN_SHIFT_FRACTION = 0.05
"""Circular shift: ... and shifts closer than this fraction of N to 0."""


# --------------------------------------------------------------------------------------- tests


class IndependenceTest(ABC):
    """A fixed-sample test of ``M`` independent of ``D``, applied to every feature at once."""

    name: str = ""
    valid_for_autocorrelated: bool = False
    sequential: bool = False

    @abstractmethod
    def p_values(self, variables: FrameVariables, testable: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Statistic and p-value per feature.

        Parameters
        ----------
        variables : FrameVariables
        testable : ndarray of bool, shape (K,)
            Features to test (the others get MI NaN and p-value 1).

        Returns
        -------
        mi_bits : ndarray, shape (K,)
            Plug-in I(M; D), bits.
        p_value : ndarray, shape (K,)
        """


def _tables(variables: FrameVariables) -> np.ndarray:
    """Joint counts of (M, D) per feature, shape (K, 2, n_delay_bins)."""
    n_features = len(variables.features)
    n_bins = variables.n_delay_bins
    k_index, frame_index = np.nonzero(variables.defined)
    flat = (k_index * 2 + variables.moved[k_index, frame_index]) * n_bins + variables.delay_bin[frame_index]
    counts = np.bincount(flat, minlength=n_features * 2 * n_bins)
    return counts.reshape(n_features, 2, n_bins)


def _plugin_mi_bits(tables: np.ndarray) -> np.ndarray:
    """Plug-in MI (bits) of a stack of tables, NaN for empty ones."""
    out = np.full(tables.shape[0], np.nan)
    nonempty = tables.sum(axis=(1, 2)) > 0
    if nonempty.any():
        out[nonempty] = np.atleast_1d(mutual_information_table(tables[nonempty]))
    return out


@dataclass
class CircularShiftTest(IndependenceTest):
    """Circular-shift test on the full frame grid (adapter over the engine's masked shift).

    Parameters
    ----------
    min_shift_s : float
        Shifts shorter than this (either direction) are left out of the null, seconds. A shift
        shorter than the efferent-afferent delay plus a movement (up to ~2 s) still lines M up
        with its causing command, and while no new command comes a shift only relabels D; both
        keep real dependence in the null (for self features: lost power, not validity).
        Default 4 s (twice the default D cap).
    min_shift_fraction : float
        ... and shifts closer than this fraction of N to 0.
    extrapolate_tail : bool
        Gamma tail beyond the largest null value (approximate; off by default).
    cluster_quantile : float or None
        p-values count the null in clusters of neighbouring shifts
        (:func:`thomas.information.significance.declustered_p_values`, clusters = runs above
        this quantile of the null; default
        0.9); ``None``: the plain ``(k + 1) / (n + 1)``, whose tail is anti-conservative on
        recordings without self features (``docs/selfdetect.md``).

    Notes
    -----
    Calls :func:`thomas.information.significance.circular_shift_mi` with ``x_mask`` = "M and D
    defined" and ``y_mask`` = "D defined"; the null is the shifts ``min_shift .. N - min_shift``.
    A recording with fewer than ``2 min_shift + 1`` frames cannot be tested (p-value NaN:
    undecided).
    """

    min_shift_s: float = DEFAULT_MIN_SHIFT_S
    min_shift_fraction: float = DEFAULT_MIN_SHIFT_FRACTION
    extrapolate_tail: bool = False
    cluster_quantile: float | None = DEFAULT_CLUSTER_QUANTILE
    name = "circular-shift"
    valid_for_autocorrelated = True

    def __post_init__(self) -> None:
        if self.cluster_quantile is not None and not 0.0 < self.cluster_quantile < 1.0:
            raise InputError(f"cluster_quantile must be in (0, 1) or None, got {self.cluster_quantile!r}")

    def p_values(self, variables, testable):
        n_features = len(variables.features)
        mi = np.full(n_features, np.nan)
        p = np.ones(n_features)
        times = variables.frame_times
        size = times.size
        rate = (size - 1) / (times[-1] - times[0]) if size > 1 and times[-1] > times[0] else 0.0
        min_shift = max(1, int(size * self.min_shift_fraction), int(math.ceil(self.min_shift_s * rate)))
        rows = np.flatnonzero(testable)
        if rows.size == 0:
            return mi, p
        if size - min_shift < min_shift + 1:
            p[rows] = np.nan
            return mi, p
        shifted = circular_shift_mi(
            variables.moved[rows].astype(np.int64),
            variables.delay_bin,
            n_x=2,
            n_y=variables.n_delay_bins,
            x_mask=variables.defined[rows],
            y_mask=variables.delay_bin >= 0,
        )
        shifted = np.atleast_2d(shifted)
        null = shifted[:, min_shift : size - min_shift + 1]
        mi[rows] = shifted[:, 0]
        if self.cluster_quantile is None or self.extrapolate_tail:
            p[rows] = resampling_p_values(shifted[:, 0], null, extrapolate_tail=self.extrapolate_tail)
        else:
            p[rows] = declustered_p_values(shifted[:, 0], null, self.cluster_quantile)
        return mi, p


@dataclass
class ScheduleRedrawTest:
    """The anytime-valid schedule-redraw test (betting; :mod:`thomas.selfdetect.sequential`).

    Parameters
    ----------
    law : RenewalLaw, optional
        The law the robot's schedule was drawn from; default: the recording's own gaps resampled
        (:class:`~thomas.selfdetect.schedule.EmpiricalGaps`, approximate).
    n_redraws : int
        Re-drawn continuations per block.
    seed : int
        Seeds the re-draws.
    block_s : float
        Block length, seconds.
    bets : tuple of float
        Bet sizes mixed in the wealth.
    prior_frames : float
        Smoothing of the predictive model.
    n_features : int, optional
        Features of the Bonferroni split (default: those seen so far).
    redraw : RenewalLaw, optional
        Alias of ``law`` (a whole-schedule callable is not enough for a sequential test).
    """

    law: RenewalLaw | None = None
    n_redraws: int = DEFAULT_N_BET_REDRAWS
    seed: int = 0
    block_s: float = DEFAULT_BLOCK_S
    bets: tuple[float, ...] = DEFAULT_BETS
    prior_frames: float = DEFAULT_PRIOR_FRAMES
    n_features: int | None = None
    redraw: RenewalLaw | None = None
    name = "schedule-redraw"
    valid_for_autocorrelated = True
    sequential = True

    def __post_init__(self) -> None:
        for option, value in (("law", self.law), ("redraw", self.redraw)):
            if value is not None and not isinstance(value, RenewalLaw):
                raise InputError(
                    f"schedule-redraw: {option}= must be a RenewalLaw (thomas.selfdetect.schedule, e.g. "
                    f"UniformGaps(0.8, 2.5)), got {value!r}: the sequential test re-draws the schedule's "
                    "continuation given its past, which a whole-schedule sampler cannot do"
                )

    def monitor(self, command_times: np.ndarray, alpha: float, threshold: MovementThreshold,
                binning: DelayBinning, commands: pd.DataFrame | None = None) -> RedrawBetting:
        """A fresh test martingale for a recording with these command times (``commands``, the
        table, is not used: the law re-draws times only)."""
        law = self.law or self.redraw
        if law is None:
            law = EmpiricalGaps.from_times(command_times)
        return RedrawBetting(
            law, alpha=alpha, threshold=threshold, binning=binning, block_s=self.block_s,
            n_redraws=self.n_redraws, bets=tuple(self.bets), prior_frames=self.prior_frames,
            n_features=self.n_features, seed=self.seed,
        )


@dataclass
class GapPermutationTest:
    """The anytime-valid gap-permutation test: no law needed (:mod:`thomas.selfdetect.gap_permutation`).

    Parameters
    ----------
    block_gaps : int
        Command gaps per block (>= 2).
    first_block_gaps : int
        Command gaps of the first block (>= 1).
    n_permutations : int
        Random (gap order, joint-set order) pairs per block.
    seed : int
        Seeds the permutations.
    bets : tuple of float
        Bet sizes mixed in the wealth.
    prior_frames : float
        Smoothing of the predictive model.
    n_features : int, optional
        Features of the Bonferroni split (default: those seen so far).
    """

    block_gaps: int = DEFAULT_BLOCK_GAPS
    first_block_gaps: int = DEFAULT_FIRST_BLOCK_GAPS
    n_permutations: int = DEFAULT_GAP_PERMUTATIONS
    seed: int = 0
    bets: tuple[float, ...] = DEFAULT_BETS
    prior_frames: float = DEFAULT_PRIOR_FRAMES
    n_features: int | None = None
    name = "gap-permutation"
    valid_for_autocorrelated = True
    sequential = True

    def monitor(self, command_times: np.ndarray, alpha: float, threshold: MovementThreshold,
                binning: DelayBinning, commands: pd.DataFrame | None = None) -> GapPermutationBetting:
        """A fresh test martingale; with a ``joint`` column in ``commands``, one model per joint."""
        sets = None
        if commands is not None and "joint" in commands.columns:
            from thomas.selfdetect.joints import command_matrix

            times, _, sets, _ = command_matrix(commands)
            if not np.array_equal(times, np.asarray(command_times, dtype=np.float64)):
                sets = None  # the stream's commands are times only
        return GapPermutationBetting(
            alpha=alpha, threshold=threshold, binning=binning, block_gaps=self.block_gaps,
            first_block_gaps=self.first_block_gaps,
            n_permutations=self.n_permutations, bets=tuple(self.bets), prior_frames=self.prior_frames,
            n_features=self.n_features, command_sets=sets, seed=self.seed,
        )


@dataclass
class GTest(IndependenceTest):
    """G-test of independence (iid frames assumed; see module docstring).

    Parameters
    ----------
    williams : bool
        Williams' correction.
    """

    williams: bool = False
    name = "g-test"

    def p_values(self, variables, testable):
        tables = _tables(variables)
        mi = _plugin_mi_bits(tables)
        p = np.ones(len(variables.features))
        for k in np.flatnonzero(testable):
            p[k] = g_test(tables[k], williams=self.williams).p_value
        mi[~testable] = np.nan
        return mi, p


@dataclass
class PStarTest(IndependenceTest):
    """The seed's McDiarmid bound ``p*(n, a)`` (Prop. 7) as a p-value (iid frames assumed)."""

    name = "p-star"

    def p_values(self, variables, testable):
        tables = _tables(variables)
        mi = _plugin_mi_bits(tables)
        p = np.ones(len(variables.features))
        n = tables.sum(axis=(1, 2))
        for k in np.flatnonzero(testable):
            p[k] = p_star(int(n[k]), float(mi[k]), n_x=2, n_y=variables.n_delay_bins)
        mi[~testable] = np.nan
        return mi, p


@dataclass
class TransferEntropyTest(IndependenceTest):
    """Transfer entropy from the command history to the feature's motion, circular-shift null.

    ``T(D -> M) = I(M_t; D_{t-1} | M_{t-1})`` in bits, D the binned delay since the last command
    (which summarises the command history) -- does the command history predict the next frame's
    motion beyond the feature's own last frame? The null shifts the delay series circularly
    (:func:`thomas.information.transfer_entropy_test`, shifts of at least ``min_shift_s``), as for
    :class:`CircularShiftTest`; p-values go to the detector's correction.

    Parameters
    ----------
    min_shift_s : float
        Smallest shift of the null, seconds.
    """

    min_shift_s: float = DEFAULT_MIN_SHIFT_S
    name = "transfer-entropy"
    valid_for_autocorrelated = True

    def p_values(self, variables, testable):
        from thomas.information import transfer_entropy_test

        n_features = len(variables.features)
        mi = np.full(n_features, np.nan)
        p = np.ones(n_features)
        rows = np.flatnonzero(testable)
        times = variables.frame_times
        size = times.size
        if rows.size == 0 or size < 3:
            return mi, p
        rate = (size - 1) / (times[-1] - times[0]) if times[-1] > times[0] else 0.0
        min_shift = max(1, int(math.ceil(self.min_shift_s * rate)))
        if size - 1 - min_shift < min_shift + 1:
            p[rows] = np.nan
            return mi, p
        motion = variables.defined_motion if variables.defined_motion is not None else variables.defined
        result = transfer_entropy_test(
            np.maximum(variables.delay_bin, 0),
            variables.moved[rows].astype(np.int64),
            k=1, l=1, delay=1, test="circular-shift", min_shift=min_shift,
            source_mask=variables.delay_bin >= 0, target_mask=motion[rows],
        )
        mi[rows] = np.atleast_1d(result.statistic)
        p[rows] = np.atleast_1d(result.p_value)
        return mi, p


TESTS: dict[str, type] = {
    "gap-permutation": GapPermutationTest,
    "circular-shift": CircularShiftTest,
    "schedule-redraw": ScheduleRedrawTest,
    "g-test": GTest,
    "p-star": PStarTest,
    "transfer-entropy": TransferEntropyTest,
}
"""Test name -> class."""


def make_test(test, **options):
    """Build a test from its registry name (or pass an instance through).

    Raises
    ------
    InputError
        For an unknown name (the message lists the valid ones) or bad options.
    """
    if isinstance(test, (IndependenceTest, ScheduleRedrawTest, GapPermutationTest)):
        return test
    if not isinstance(test, str) or test not in TESTS:
        raise InputError(f"unknown test {test!r}; choose one of {', '.join(sorted(TESTS))}")
    try:
        return TESTS[test](**options)
    except TypeError as error:
        raise InputError(f"bad options for test {test!r}: {error}") from None


# ------------------------------------------------------------------------------------ results


@dataclass(frozen=True)
class FeatureResult:
    """Self-detection outcome for one feature.

    Attributes
    ----------
    feature : str
    decision : {"self", "not self", "undecided"}
    mi_bits : float
        Plug-in I(M; D), bits (NaN if untestable).
    p_value, q_value : float
        Test p-value and its adjustment across features (BH q-value by default; Bonferroni for
        the sequential test, whose p-value is the anytime-valid ``1 / max_t W_t``).
    n_frames : int
        Frames with M and D defined.
    n_moved : int
        Of those, frames with M = 1.
    decided_at_s : float or None
        Time (s, the recording's clock) at which the stream declared the feature self (None if
        it did not).
    n_commands_at_decision : int or None
        Distinct motor commands issued by ``decided_at_s``.
    delay_s : float or None
        Efferent-afferent delay estimate, seconds (lag maximising I(onset; command)).
    delay_ci_s : tuple of float or None
        Bootstrap 95% interval of the delay, seconds.
    threshold_px : float
        Movement threshold used, pixels.
    joints : tuple of str
        Commanded joints whose commands move the feature (empty unless self;
        :mod:`thomas.selfdetect.joints`).
    """

    feature: str
    decision: str
    mi_bits: float
    p_value: float
    q_value: float
    n_frames: int
    n_moved: int
    decided_at_s: float | None
    delay_s: float | None
    delay_ci_s: tuple[float, float] | None
    threshold_px: float
    n_commands_at_decision: int | None = None
    joints: tuple[str, ...] = ()

    @property
    def self(self) -> bool | None:
        """True (self), False (not self) or None (undecided)."""
        return None if self.decision == "undecided" else self.decision == "self"

    def to_dict(self) -> dict:
        """JSON-ready dict (NaN -> None)."""
        out = asdict(self)
        out["self"] = self.self
        for key, value in out.items():
            if isinstance(value, float) and not math.isfinite(value):
                out[key] = None
        if out["delay_ci_s"] is not None:
            out["delay_ci_s"] = list(out["delay_ci_s"])
        out["joints"] = list(out["joints"])
        order = ["feature", "self", "decision", "mi_bits", "p_value", "q_value", "n_frames",
                 "n_moved", "decided_at_s", "n_commands_at_decision", "delay_s", "delay_ci_s",
                 "threshold_px", "joints"]
        return {key: out[key] for key in order}


@dataclass(frozen=True)
class Look:
    """One stream look: its time, frame count, level and per-feature evidence."""

    index: int
    n_frames: int
    t_s: float
    alpha: float
    features: tuple[str, ...]
    mi_bits: np.ndarray
    p_value: np.ndarray
    rejected: np.ndarray


@dataclass(frozen=True)
class LookSchedule:
    """Stream looks at geometric times with a Bonferroni split of alpha.

    Look ``k = 1 .. n_looks`` happens at the first frame at least ``first_s * ratio^(k-1)``
    seconds after the stream's first frame and tests at level ``alpha / n_looks``. After the last
    look no new decisions are made (the results stay as they were).

    Parameters
    ----------
    first_s : float
        Time of look 1 after the first frame, seconds (> 0).
    ratio : float
        Growth of the look time per look (> 1).
    n_looks : int
        Number of looks (>= 1). Defaults: 40 and 80 s (2 looks at ``alpha / 2``): with the
        declustered circular-shift p-values (:func:`declustered_p_values`) and M on a 0.1 s time
        scale, fewer, later looks decide sooner than many early ones (measured in
        ``docs/selfdetect.md``: median 40 s against 80 s with looks at 20, 40 and 80 s; the old
        10 s x 1.5^k, 8 looks with the plain p-values decided at 33.8 s but called a not-self
        feature self in 14 of 200 null recordings).
    """

    first_s: float = DEFAULT_FIRST_LOOK_S
    ratio: float = DEFAULT_LOOK_RATIO
    n_looks: int = DEFAULT_N_LOOKS

    def __post_init__(self) -> None:
        if not self.first_s > 0:
            raise InputError(f"first look must be > 0 s, got {self.first_s}")
        if not self.ratio > 1.0:
            raise InputError(f"look ratio must be > 1, got {self.ratio}")
        if self.n_looks < 1:
            raise InputError(f"n_looks must be >= 1, got {self.n_looks}")

    def time(self, k: int) -> float:
        """Elapsed time of look ``k`` (1-based), seconds; ``inf`` after the last look."""
        return self.first_s * self.ratio ** (k - 1) if k <= self.n_looks else math.inf

    def alpha(self, k: int, alpha: float) -> float:
        """Level of look ``k``: ``alpha / n_looks`` (the levels sum to ``alpha``)."""
        return alpha / self.n_looks


@dataclass(frozen=True)
class Frame:
    """One camera frame for the stream.

    Attributes
    ----------
    t : float
        Frame time, seconds (increasing from frame to frame).
    positions : mapping of str to (x, y)
        Features seen in this frame, pixels.
    commands : sequence of float
        Times (seconds, ``<= t``) of motor commands issued since the previous frame.
    """

    t: float
    positions: Mapping[str, tuple[float, float]]
    commands: Sequence[float] = ()


# ----------------------------------------------------------------------------------- detector


class _GrowingGrid:
    """A stream's frame times and positions, appended in place (amortised O(features) per frame:
    the arrays double when full, so no frame rebuilds the grid). :meth:`drop_before` forgets
    old frames; their space is reused once they fill half the arrays, so a stream that drops
    what its test no longer reads keeps bounded memory."""

    def __init__(self) -> None:
        self.names: list[str] = []
        self.rows: dict[str, int] = {}
        self.n = 0  # end of the kept frames in the arrays
        self.start = 0  # first kept frame
        self._frames = np.zeros(1024)
        self._positions = np.full((8, 1024, 2), np.nan)

    def drop_before(self, t: float) -> None:
        """Forget the frames before time ``t`` (seconds)."""
        self.start += int(np.searchsorted(self._frames[self.start : self.n], t, side="left"))

    def append(self, t: float, positions: Mapping[str, tuple[float, float]]) -> None:
        if self.n == self._frames.size:
            if 2 * self.start >= self._frames.size:  # reuse the dropped half
                live = self.n - self.start
                self._frames[:live] = self._frames[self.start : self.n]
                self._positions[:, :live] = self._positions[:, self.start : self.n]
                self._positions[:, live:] = np.nan
                self.n, self.start = live, 0
            else:
                self._frames = np.concatenate([self._frames, np.zeros(self._frames.size)])
                grown = np.full((self._positions.shape[0], 2 * self._positions.shape[1], 2), np.nan)
                grown[:, : self.n] = self._positions[:, : self.n]
                self._positions = grown
        self._frames[self.n] = t
        for name, (x, y) in positions.items():
            row = self.rows.get(str(name))
            if row is None:
                row = self.rows[str(name)] = len(self.names)
                self.names.append(str(name))
                if row == self._positions.shape[0]:
                    more = np.full(self._positions.shape, np.nan)
                    self._positions = np.concatenate([self._positions, more], axis=0)
            self._positions[row, self.n] = (x, y)
        self.n += 1

    @property
    def frames(self) -> np.ndarray:
        return self._frames[self.start : self.n]

    def view(self) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
        """Features (in order of appearance), kept frame times (N,) and positions (K, N, 2):
        views, no copy."""
        return (tuple(self.names), self._frames[self.start : self.n],
                self._positions[: len(self.names), self.start : self.n])


@dataclass
class _Stream:
    grid: _GrowingGrid = field(default_factory=_GrowingGrid)
    commands: list[float] = field(default_factory=list)
    distinct_commands: list[float] = field(default_factory=list)
    decided_at: dict[str, float] = field(default_factory=dict)
    looks: list[Look] = field(default_factory=list)
    last: list[FeatureResult] = field(default_factory=list)
    monitor: RedrawBetting | None = None


CLOCK_FRAMES = 100
"""The stream's clock tolerance comes from its last this many frames."""


def _check_alpha(alpha) -> float:
    if isinstance(alpha, bool) or not isinstance(alpha, (int, float, np.floating, np.integer)) or not 0.0 < alpha < 1.0:
        raise InputError(f"alpha must be in (0, 1), got {alpha!r}")
    return float(alpha)


class SelfDetector:
    """Decide, per tracked feature, whether it is part of the robot (batch or stream).

    A scikit-learn style estimator: the constructor only stores its arguments (keyword-only;
    :func:`sklearn.base.clone` and ``get_params`` / ``set_params`` work), everything is checked in
    :meth:`fit` (or at the first :meth:`update`), and learned state ends in ``_``.

    Parameters
    ----------
    test : str or test instance
        ``"circular-shift"`` (default), ``"gap-permutation"`` (sequential, anytime-valid, no law),
        ``"schedule-redraw"`` (sequential, anytime-valid, with ``law``), ``"g-test"`` or
        ``"p-star"``; or an instance from :data:`TESTS`.
    alpha : float
        Error level in (0, 1): false discovery rate with ``correction="bh"``, family-wise error
        rate with ``"holm"``; for the sequential test always P(any false self) <= alpha.
    correction : str
        Correction across features for the fixed-sample tests, a key of
        :data:`thomas.information.significance.CORRECTIONS` (``"bh"``, ``"by"``, ``"holm"``,
        ``"bonferroni"``). The sequential test uses Bonferroni over its martingales.
    min_frames : int
        Features with fewer frames (M and D defined) are undecided (>= 2).
    min_onsets : int
        Fixed-sample tests: features with fewer movement onsets (M going 0 -> 1) get p = 1.
        The rule uses only the feature's own track, so it keeps every test valid.
    threshold : MovementThreshold, optional
    binning : DelayBinning, optional
    looks : LookSchedule, optional
        Stream looks of the fixed-sample tests.
    law : RenewalLaw, optional
        With ``test="schedule-redraw"``: the law of the robot's schedule.
    joints : bool
        Also find which joints move every self feature (needs a ``joint`` column in the commands).
    estimate_delay : bool
        Estimate the efferent-afferent delay (with bootstrap CI) of every feature.
    seed : int
        Seeds the re-draws of the sequential test (when given by name), the joint test and the
        delay bootstrap.

    Attributes
    ----------
    results_ : list of FeatureResult
        After :meth:`fit`.
    variables_ : FrameVariables
        After :meth:`fit`.
    looks_ : list of Look
        Stream looks (fixed-sample tests).
    test_ : test instance
        The test used.
    binning_ : DelayBinning
    threshold_ : MovementThreshold
    """

    def __init__(
        self,
        *,
        test="circular-shift",
        alpha: float = DEFAULT_ALPHA,
        correction: str = "bh",
        min_frames: int = DEFAULT_MIN_FRAMES,
        min_onsets: int = DEFAULT_MIN_ONSETS,
        threshold: MovementThreshold | None = None,
        binning: DelayBinning | None = None,
        looks: LookSchedule | None = None,
        law: RenewalLaw | None = None,
        joints: bool = True,
        estimate_delay: bool = True,
        seed: int = 0,
    ) -> None:
        self.test = test
        self.alpha = alpha
        self.correction = correction
        self.min_frames = min_frames
        self.min_onsets = min_onsets
        self.threshold = threshold
        self.binning = binning
        self.looks = looks
        self.law = law
        self.joints = joints
        self.estimate_delay = estimate_delay
        self.seed = seed

    # ------------------------------------------------------------------- sklearn protocol

    _PARAMETERS = ("test", "alpha", "correction", "min_frames", "min_onsets", "threshold", "binning",
                   "looks", "law", "joints", "estimate_delay", "seed")

    def get_params(self, deep: bool = True) -> dict:
        """Constructor arguments as stored (scikit-learn protocol)."""
        return {name: getattr(self, name) for name in self._PARAMETERS}

    def set_params(self, **params) -> "SelfDetector":
        """Set constructor arguments (scikit-learn protocol); checked at the next fit."""
        for name, value in params.items():
            if name not in self._PARAMETERS:
                raise InputError(f"SelfDetector has no parameter {name!r}; valid: {', '.join(self._PARAMETERS)}")
            setattr(self, name, value)
        return self

    def __repr__(self) -> str:
        changed = {k: v for k, v in self.get_params().items() if v != _DEFAULTS.get(k)}
        return "SelfDetector(" + ", ".join(f"{k}={v!r}" for k, v in changed.items()) + ")"

    def _check(self) -> None:
        """Validate the parameters and build the fitted helpers (``test_``, ``binning_``, ...)."""
        _check_alpha(self.alpha)
        if isinstance(self.min_frames, bool) or not isinstance(self.min_frames, (int, np.integer)) or self.min_frames < 2:
            raise InputError(f"min_frames must be an integer >= 2, got {self.min_frames!r}")
        if isinstance(self.min_onsets, bool) or not isinstance(self.min_onsets, (int, np.integer)) or self.min_onsets < 0:
            raise InputError(f"min_onsets must be an integer >= 0, got {self.min_onsets!r}")
        if self.correction not in CORRECTIONS:
            raise InputError(
                f"unknown correction {self.correction!r}; choose one of {', '.join(sorted(CORRECTIONS))}"
            )
        if self.law is not None and not isinstance(self.law, RenewalLaw):
            raise InputError(f"law must be a RenewalLaw (thomas.selfdetect.schedule), got {self.law!r}")
        for name, kind in (("threshold", MovementThreshold), ("binning", DelayBinning), ("looks", LookSchedule)):
            value = getattr(self, name)
            if value is not None and not isinstance(value, kind):
                raise InputError(f"{name} must be a {kind.__name__}, got {value!r}")
        if self.test == "schedule-redraw":
            self.test_ = ScheduleRedrawTest(law=self.law, seed=int(self.seed))
        elif self.test == "gap-permutation":
            self.test_ = GapPermutationTest(seed=int(self.seed))
        else:
            self.test_ = make_test(self.test)
        self.threshold_ = self.threshold or MovementThreshold()
        self.binning_ = self.binning or DelayBinning()
        self.look_schedule_ = self.looks or LookSchedule()

    @property
    def _sequential(self) -> bool:
        return bool(getattr(self.test_, "sequential", False))

    # ------------------------------------------------------------------------------- batch

    def fit(self, commands: pd.DataFrame, tracks: pd.DataFrame) -> "SelfDetector":
        """Test every feature on a whole recording.

        Parameters
        ----------
        commands : pandas.DataFrame
            Column ``t`` (seconds), at least one row; column ``joint`` (names) for the joints.
        tracks : pandas.DataFrame
            Columns ``t, feature, x, y`` (seconds, pixels).

        Returns
        -------
        self

        Raises
        ------
        InputError
            Bad parameters, no commands, no tracks, or commands and tracks that never overlap in
            time (nothing could be decided: no answer is better than a confident wrong one).
        """
        self._check()
        _check_recording(commands, tracks)
        command_times = np.unique(commands["t"].to_numpy(dtype=np.float64))
        if command_times.size == 0:
            raise InputError("no motor commands: self-detection needs the robot to act")
        try:
            features, frames_s, positions = position_grid(tracks)
        except InputError:
            raise
        except ValueError as error:
            raise InputError(str(error)) from None
        if frames_s.size == 0:
            raise InputError("no tracks: self-detection needs tracked features")
        if command_times[0] > frames_s[-1] or command_times[-1] < frames_s[0]:
            raise InputError(
                f"the commands (t = {command_times[0]:g} .. {command_times[-1]:g} s) and the tracks "
                f"(t = {frames_s[0]:g} .. {frames_s[-1]:g} s) never overlap in time: are they on the same clock?"
            )
        law = self._given_law()
        if law is not None:
            law.check_gaps(command_times, tolerance_s=clock_tolerance_s(frames_s))
        self._stream = _Stream()
        if self._sequential:
            monitor = self.test_.monitor(command_times, float(self.alpha), self.threshold_, self.binning_,
                                         commands=commands)
            monitor.advance(features, frames_s, positions, command_times)
            self._stream.monitor = monitor
        else:
            # replay the stream's looks on the growing recording (same decisions as update())
            k = 1
            while (n := int(np.searchsorted(frames_s, frames_s[0] + self.look_schedule_.time(k) - 1e-9))) < len(frames_s):
                n += 1  # include the first frame at or after the look time
                t_look = frames_s[n - 1]
                k += 1
                self._look(features, frames_s[:n], positions[:, :n], command_times[command_times <= t_look])
        variables = variables_from_grid(
            features, frames_s, positions, command_times, self.threshold_, self.binning_
        )
        self.variables_ = variables
        results = self._decide(variables, final=True)
        if self.joints and "joint" in commands.columns:
            results = self._with_joints(results, commands, variables, positions)
        self.results_ = results
        self.looks_ = list(self._stream.looks)
        return self

    def to_frame(self) -> pd.DataFrame:
        """The results as a table (one row per feature)."""
        return pd.DataFrame([r.to_dict() for r in self.results_])

    def _with_joints(self, results, commands, variables, positions) -> list[FeatureResult]:
        from dataclasses import replace

        from thomas.selfdetect.joints import joint_sets

        selves = [r.feature for r in results if r.decision == "self"]
        delays = {r.feature: r.delay_s for r in results if r.delay_s is not None}
        found = joint_sets(
            commands, variables, positions, selves, alpha=float(self.alpha), seed=int(self.seed), delays=delays
        )
        return [replace(r, joints=tuple(found.get(r.feature, ()))) for r in results]

    # ------------------------------------------------------------------------------ stream

    def update(self, frame: Frame) -> list[FeatureResult] | None:
        """Add one frame; when a test ran (a look, or a scored block), return the results.

        Parameters
        ----------
        frame : Frame

        Returns
        -------
        list of FeatureResult or None
        """
        if getattr(self, "_stream", None) is None:
            self._check()
            self._stream = _Stream()
        stream = self._stream
        grid = stream.grid
        if grid.n and not frame.t > grid.frames[-1]:
            raise InputError(f"frame times must increase: {frame.t} after {grid.frames[-1]}")
        for c in frame.commands:
            self.command(c)
        grid.append(float(frame.t), frame.positions)
        if self._sequential:
            if not stream.commands:
                return None
            if stream.monitor is None:
                if isinstance(self.test_, ScheduleRedrawTest) and self.test_.law is None and self.test_.redraw is None:
                    raise InputError("a schedule-redraw stream needs the schedule's law (law=...)")
                stream.monitor = self.test_.monitor(
                    np.asarray(stream.commands), float(self.alpha), self.threshold_, self.binning_
                )
                stream.monitor.keep_history = False  # constant memory: the stream keeps no history
            if frame.t < stream.monitor.next_due_s(stream.commands[0], stream.distinct_commands):
                return None
            features, frames_s, positions = grid.view()
            if not stream.monitor.advance(features, frames_s, positions, np.asarray(stream.distinct_commands)):
                return None
            # keep only the frames a later block or threshold refresh reads
            grid.drop_before(stream.monitor.keep_from_s(float(frame.t)))
            stream.last = self._stream_results(features)
            return stream.last
        if frame.t - grid.frames[0] < self.look_schedule_.time(len(stream.looks) + 1) - 1e-9:
            return None
        features, frames_s, positions = self._grid()
        return self._look(features, frames_s, positions, np.asarray(stream.commands))

    def _grid(self):
        """The stream so far with the features sorted by name (a copy: for the looks)."""
        names, frames_s, positions = self._stream.grid.view()
        order = np.argsort(np.asarray(names, dtype=object)) if names else np.zeros(0, np.int64)
        return tuple(names[i] for i in order), frames_s.copy(), positions[order].copy()

    def _stream_results(self, features) -> list[FeatureResult]:
        """Results of the sequential stream from its monitor alone (constant cost per block):
        ``n_frames`` / ``n_moved`` are the frames the test has scored, ``mi_bits`` is left to
        :meth:`fit`."""
        monitor = self._stream.monitor
        decided = monitor.decided()
        p_values = monitor.p_values()
        m = max(len(p_values), 1)
        out = []
        for name in sorted(features):
            state = monitor._states.get(name)
            n_frames = 0 if state is None else state.n_frames
            n_moved = 0 if state is None else state.n_moved
            at, n_at = decided.get(name, (None, None))
            p = p_values.get(name, 1.0)
            decision = "self" if at is not None else ("not self" if n_frames >= self.min_frames else "undecided")
            out.append(FeatureResult(
                feature=name, decision=decision, mi_bits=math.nan, p_value=p, q_value=min(1.0, p * m),
                n_frames=n_frames, n_moved=n_moved, decided_at_s=at, delay_s=None, delay_ci_s=None,
                threshold_px=float(monitor._thresholds.get(name, math.nan)), n_commands_at_decision=n_at,
            ))
        return out

    def command(self, t: float) -> None:
        """Record a motor command issued at time ``t`` (seconds, non-decreasing)."""
        if getattr(self, "_stream", None) is None:
            self._check()
            self._stream = _Stream()
        commands = self._stream.commands
        if commands and t < commands[-1]:
            raise InputError(f"command times must not decrease: {t} after {commands[-1]}")
        law = self._given_law()
        if law is not None and commands and t > commands[-1]:
            recent = self._stream.grid.frames[-CLOCK_FRAMES:]
            law.check_gaps([commands[-1], t], tolerance_s=clock_tolerance_s(recent))
        if not commands or t > commands[-1]:
            self._stream.distinct_commands.append(float(t))
        commands.append(float(t))

    def _given_law(self) -> RenewalLaw | None:
        """The schedule law the sequential test was given (None: not sequential, or no law)."""
        if not self._sequential:
            return None
        return getattr(self.test_, "law", None) or getattr(self.test_, "redraw", None)

    def status(self) -> list[FeatureResult]:
        """Results of the latest test (decisions made so far stay); empty before the first."""
        stream = getattr(self, "_stream", None)
        return [] if stream is None else list(stream.last)

    @property
    def decided_at(self) -> dict[str, float]:
        """Feature -> time (s) at which the stream declared it self."""
        stream = getattr(self, "_stream", None)
        if stream is None:
            return {}
        if stream.monitor is not None:
            return {name: t for name, (t, _) in stream.monitor.decided().items()}
        return dict(stream.decided_at)

    def _look(self, features, frames_s, positions, command_times) -> list[FeatureResult]:
        stream = self._stream
        k = len(stream.looks) + 1
        level = self.look_schedule_.alpha(k, float(self.alpha))
        if command_times.size == 0:
            results = [
                FeatureResult(f, "undecided", math.nan, 1.0, 1.0, 0, 0, None, None, None, math.nan)
                for f in features
            ]
            rejected = np.zeros(len(features), dtype=bool)
            mi = np.full(len(features), np.nan)
            p = np.ones(len(features))
        else:
            variables = variables_from_grid(
                features, frames_s, positions, command_times, self.threshold_, self.binning_
            )
            mi, p, q, rejected, testable = self._test(variables, level)
            t_look = float(frames_s[-1])
            for name, hit in zip(features, rejected):
                if hit and name not in stream.decided_at:
                    stream.decided_at[name] = t_look
            results = self._results(variables, mi, p, q, testable, rejected_any=None, with_delay=False)
        stream.looks.append(
            Look(k, len(frames_s), float(frames_s[-1]), level, tuple(features), mi, p, rejected)
        )
        stream.last = results
        return results

    # ---------------------------------------------------------------------------- decisions

    def _test(self, variables: FrameVariables, level: float):
        n_frames = variables.n_frames
        testable = n_frames >= self.min_frames
        mi, p = self.test_.p_values(variables, testable)
        testable = testable & np.isfinite(p)  # NaN: the test cannot run on this little data
        p = np.where(testable, p, 1.0)
        # a feature that (almost) never starts moving shows no evidence of being moved by me
        p = np.where(_onset_counts(variables) < self.min_onsets, 1.0, p)
        rejected, q = correct(p, self.correction, level)
        rejected &= testable
        return mi, p, q, rejected, testable

    def _decide(self, variables: FrameVariables, final: bool) -> list[FeatureResult]:
        if self._sequential:
            monitor = self._stream.monitor
            mi = _plugin_mi_bits(_tables(variables))
            testable = variables.n_frames >= self.min_frames
            anytime = monitor.p_values() if monitor is not None else {}
            p = np.array([anytime.get(f, 1.0) for f in variables.features])
            q = np.minimum(1.0, p * max(len(variables.features), 1))
            return self._results(variables, mi, p, q, testable, rejected_any=None, with_delay=final)
        mi, p, q, rejected, testable = self._test(variables, float(self.alpha))
        return self._results(variables, mi, p, q, testable, rejected_any=rejected, with_delay=final)

    def _results(self, variables, mi, p, q, testable, rejected_any, with_delay) -> list[FeatureResult]:
        decided = self.decided_at
        counts = (
            {name: n for name, (_, n) in self._stream.monitor.decided().items()}
            if self._stream.monitor is not None
            else {}
        )
        out = []
        for k, name in enumerate(variables.features):
            if rejected_any is None:
                is_self = name in decided
            else:
                is_self = bool(rejected_any[k])
            if not testable[k] and not is_self:
                decision = "undecided"
            else:
                decision = "self" if is_self else "not self"
            delay = None
            ci = None
            if with_delay and self.estimate_delay and testable[k]:
                estimate = efferent_afferent_delay(variables, k, seed=int(self.seed))
                if estimate is not None:
                    delay, ci = estimate.delay_s, estimate.ci_s
            at = decided.get(name)
            n_at = counts.get(name)
            if n_at is None and at is not None:
                n_at = int(np.searchsorted(variables.command_times, at, side="right"))
            out.append(
                FeatureResult(
                    feature=name,
                    decision=decision,
                    mi_bits=float(mi[k]) if testable[k] else math.nan,
                    p_value=float(p[k]),
                    q_value=float(q[k]),
                    n_frames=int(variables.n_frames[k]),
                    n_moved=int((variables.moved[k] & variables.defined[k]).sum()),
                    decided_at_s=at,
                    delay_s=delay,
                    delay_ci_s=ci,
                    threshold_px=float(variables.threshold_px[k]),
                    n_commands_at_decision=n_at,
                )
            )
        return out

    # ------------------------------------------------------------------------------ evidence

    def evidence(self, times_s: Sequence[float] | None = None, n_points: int = 40) -> pd.DataFrame:
        """Nominal evidence over time (for Fig. 4c): MI and p-value per feature at given times.

        Fixed-sample tests: each row is a prefix of the recording up to ``t_s`` tested at the
        full ``alpha`` (nominal, not the stream's spending levels). The sequential test: the
        anytime-valid p-value ``1 / max W`` of the blocks scored by ``t_s`` (valid as it is).

        Parameters
        ----------
        times_s : sequence of float, optional
            Default: ``n_points`` equally spaced times after ``min_frames`` frames.

        Returns
        -------
        pandas.DataFrame
            Columns ``t_s, feature, mi_bits, p_value``.
        """
        variables = self.variables_
        frames_s = variables.frame_times
        if times_s is None:
            start = frames_s[min(self.min_frames, len(frames_s) - 1)]
            times_s = np.linspace(start, frames_s[-1], n_points)
        history = self._stream.monitor.history if self._sequential and self._stream.monitor is not None else None
        rows = []
        for t in times_s:
            n = int(np.searchsorted(frames_s, t, side="right"))
            if n < 2:
                continue
            prefix = _prefix(variables, n)
            if history is not None:
                mi = _plugin_mi_bits(_tables(prefix))
                testable = prefix.n_frames >= self.min_frames
                best = {}
                for due, wealth in history:
                    if due > t:
                        break
                    for name, value in wealth.items():
                        best[name] = max(best.get(name, 0.0), value)
                p = np.array([min(1.0, math.exp(-best.get(f, 0.0))) for f in variables.features])
            else:
                mi, p, _, _, testable = self._test(prefix, float(self.alpha))
            for k, name in enumerate(variables.features):
                if testable[k]:
                    rows.append((float(frames_s[n - 1]), name, float(mi[k]), float(p[k])))
        return pd.DataFrame(rows, columns=["t_s", "feature", "mi_bits", "p_value"])


#: A gap between consecutive track times longer than this (seconds) and than
#: ``MAX_GAP_FRAMES`` median frame intervals is taken for a clock error, not a recording.
MAX_GAP_S = 3600.0
MAX_GAP_FRAMES = 1000


def _check_recording(commands: pd.DataFrame, tracks: pd.DataFrame) -> None:
    """Refuse tables that would give a silently wrong answer.

    Times must be finite and non-negative, positions finite (a feature that is not seen has no
    row, it is not NaN), and the tracks must not jump by hours between frames (one row on another
    clock would stretch the recording and change every p-value). Rows are numbered from 1 in the
    tables' order, as the CSV readers do.

    Raises
    ------
    InputError
        Naming the table, row and column.
    """
    for name, table, columns in (("commands", commands, ("t",)), ("tracks", tracks, ("t", "feature", "x", "y"))):
        missing = [c for c in columns if c not in table.columns]
        if missing:
            raise InputError(f"no column {missing[0]!r}", path=f"{name} table", column=missing[0])
        for column in columns:
            if column == "feature":
                continue
            try:
                values = table[column].to_numpy(dtype=np.float64)
            except (TypeError, ValueError):
                raise InputError("not numeric", path=f"{name} table", column=column) from None
            bad = ~np.isfinite(values) | ((values < 0) if column == "t" else False)
            if bad.any():
                row = int(np.flatnonzero(bad)[0])
                what = "negative time" if column == "t" and np.isfinite(values[row]) else "not a finite number"
                raise InputError(
                    f"{what} ({float(values[row])!r})", path=f"{name} table", row=row + 1, column=column
                )
    times = np.unique(tracks["t"].to_numpy(dtype=np.float64))
    if times.size > 2:
        gaps = np.diff(times)
        limit = max(MAX_GAP_S, MAX_GAP_FRAMES * float(np.median(gaps)))
        if gaps.max() > limit:
            at = int(np.argmax(gaps))
            raise InputError(
                f"the frames jump from t = {float(times[at]):g} s to t = "
                f"{float(times[at + 1]):g} s (more than {limit:g} s): is every row on the same clock?",
                path="tracks table",
                column="t",
            )


_DEFAULTS = SelfDetector().get_params()


def _onset_counts(variables: FrameVariables) -> np.ndarray:
    """Movement onsets (M 0 -> 1 between defined frames, D defined) per feature, shape (K,)."""
    motion = variables.defined_motion if variables.defined_motion is not None else variables.defined
    moved = variables.moved
    onset = moved[:, 1:] & ~moved[:, :-1] & variables.defined[:, 1:] & motion[:, :-1]
    return onset.sum(axis=1)


def _prefix(variables: FrameVariables, n: int) -> FrameVariables:
    """The first ``n`` frames of a recording's variables (same thresholds)."""
    t_end = variables.frame_times[n - 1]
    return FrameVariables(
        features=variables.features,
        frame_times=variables.frame_times[:n],
        moved=variables.moved[:, :n],
        defined=variables.defined[:, :n],
        delay_s=variables.delay_s[:n],
        delay_bin=variables.delay_bin[:n],
        n_delay_bins=variables.n_delay_bins,
        threshold_px=variables.threshold_px,
        jitter_px=variables.jitter_px,
        command_times=variables.command_times[variables.command_times <= t_end],
        binning=variables.binning,
        defined_motion=variables.defined_motion[:, :n],
    )


def frames_from_tables(commands: pd.DataFrame, tracks: pd.DataFrame) -> list[Frame]:
    """Split a recording into stream :class:`Frame` s (commands attached to the next frame)."""
    frames_s = frame_times(tracks["t"].to_numpy(dtype=np.float64))
    command_times = np.unique(commands["t"].to_numpy(dtype=np.float64))
    index = np.searchsorted(frames_s, tracks["t"].to_numpy(dtype=np.float64) + FRAME_TIME_TOLERANCE_S / 2, side="right") - 1
    groups: dict[int, dict[str, tuple[float, float]]] = {}
    for i, name, x, y in zip(index, tracks["feature"].astype(str), tracks["x"], tracks["y"]):
        groups.setdefault(int(i), {})[name] = (float(x), float(y))
    command_frame = np.searchsorted(frames_s, command_times, side="left")
    out = []
    for i, t in enumerate(frames_s):
        issued = tuple(float(c) for c in command_times[command_frame == i])
        out.append(Frame(float(t), groups.get(i, {}), issued))
    return out
