"""The tests of self-detection: is a feature's motion M independent of my commands (D)?

Each test is a recipe (a :class:`SelfTest`, a small dataclass of its options, built by name from
the registry :data:`TESTS` with :func:`make_test`); :meth:`SelfTest.start` turns it into a
:class:`~thomas.selfdetect.procedure.Procedure` running on one recording, the one interface the
estimator uses for both kinds:

**Fixed-sample tests** (:class:`IndependenceTest`: ``circular-shift``, ``transfer-entropy``,
``g-test``, ``p-star``) give a p-value per feature for the frames they are shown, adapters over
the significance engine :mod:`thomas.information.significance` (one implementation of each
null); on a stream they run at pre-set looks (:mod:`thomas.selfdetect.looks`).

``circular-shift``
    null = plug-in MI of ``(M_t, D_{t+s})`` over all circular shifts ``s`` away from 0 on the full
    frame grid (:func:`thomas.information.significance.circular_shift_mi` with masks: frames
    where M or D is undefined drop out of each shifted table), p-values declustered. Valid for
    autocorrelated, bursty features as long as one of the series is roughly stationary.
``transfer-entropy``
    ``T(D -> M) = I(M_t; D_{t-1} | M_{t-1})``, circular-shift null (library only: not within
    alpha on the null benchmark of ``docs/selfdetect.md``).
``g-test``
    asymptotic ``G = 2 N ln(2) I ~ chi^2`` for *iid* frames: the iid baseline, which calls
    autocorrelated independent movers "self".
``p-star``
    the proposal's McDiarmid bound ``p*(n, a)`` (Prop. 7) on ``P(I_hat >= a)`` under
    independence: distribution-free for iid samples but loose (needs ~1e5 frames).

**Sequential tests** (:class:`SequentialTest`: ``gap-permutation``, ``schedule-redraw``) are
test martingales, one per feature, that bet block by block; a feature is declared self at the
first block whose wealth reaches ``m / alpha``, so P(any not-self feature ever declared self)
<= alpha however long the stream runs.

``gap-permutation`` (the default; no law needed)
    bets that the real order of the command gaps and joint sets explains the feature's motion
    better than random orders of the same gaps and sets
    (:mod:`thomas.selfdetect.gap_permutation`): exact whenever the gaps are i.i.d. from *any*
    law; one delay model per joint.
``schedule-redraw`` (the robot knows the law it babbles by)
    bets that the real schedule explains the motion better than continuations re-drawn from the
    law (:mod:`thomas.selfdetect.sequential`); exact when the law is right. The law is the
    estimator's (``SelfDetector(law=...)``, the recording's ``law``); without one a batch fit
    resamples the recording's own gaps (:class:`~thomas.selfdetect.schedule.EmpiricalGaps`:
    an assumption, approximate).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
import pandas as pd

from thomas.errors import InputError
from thomas.registry import Registry
from thomas.information.bounds import p_star
from thomas.information.significance import (
    DEFAULT_CLUSTER_QUANTILE,
    DEFAULT_MIN_SHIFT_FRACTION,
    circular_shift_mi,
    declustered_p_values,
    g_test,
    min_shift_from_seconds,
    resampling_p_values,
    shift_null,
)
from thomas.selfdetect.gap_permutation import (
    DEFAULT_BLOCK_GAPS,
    DEFAULT_FIRST_BLOCK_GAPS,
    DEFAULT_N_PERMUTATIONS as DEFAULT_GAP_PERMUTATIONS,
    GapPermutationBetting,
)
from thomas.selfdetect.looks import LookProcedure
from thomas.selfdetect.procedure import Decision, Procedure, Setup
from thomas.selfdetect.results import FeatureResult
from thomas.selfdetect.schedule import EmpiricalGaps
from thomas.selfdetect.sequential import (
    DEFAULT_BETS,
    DEFAULT_BLOCK_S,
    DEFAULT_N_BET_REDRAWS,
    DEFAULT_PRIOR_FRAMES,
    RedrawBetting,
)
from thomas.selfdetect.variables import FrameVariables, plugin_mi_bits

__all__ = [
    "DEFAULT_MIN_SHIFT_S",
    "TESTS",
    "BettingProcedure",
    "CircularShiftTest",
    "GTest",
    "GapPermutationTest",
    "IndependenceTest",
    "PStarTest",
    "ScheduleRedrawTest",
    "SelfTest",
    "SequentialTest",
    "TransferEntropyTest",
    "make_test",
]

DEFAULT_MIN_SHIFT_S = 4.0
"""Circular shift: shifts shorter than this are left out of the null, seconds (and shifts closer
to 0 than :data:`~thomas.information.significance.DEFAULT_MIN_SHIFT_FRACTION` of N)."""


class SelfTest(ABC):
    """A test of "the feature's motion does not depend on my commands", for every feature.

    Attributes
    ----------
    name : str
        Registry name (:data:`TESTS`).
    uses_law : bool
        The test reads the babbling law (``Setup.law``).
    sequential : bool
        Anytime-valid (P(any false self) <= alpha at every block) rather than fixed-sample; for
        reports, the estimator does not ask.
    """

    name: str = ""
    uses_law: bool = False
    sequential: bool = False

    @abstractmethod
    def start(self, setup: Setup) -> Procedure:
        """The test running on one recording (a fresh procedure each call)."""


class IndependenceTest(SelfTest):
    """A fixed-sample test of ``M`` independent of ``D``, applied to every feature at once; on a
    stream it runs at looks (:class:`~thomas.selfdetect.looks.LookProcedure`)."""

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

    def start(self, setup: Setup) -> LookProcedure:
        return LookProcedure(self, setup)


class SequentialTest(SelfTest):
    """An anytime-valid betting test; :meth:`monitor` builds its test martingales."""

    sequential = True

    @abstractmethod
    def monitor(self, setup: Setup) -> RedrawBetting:
        """Fresh test martingales for one recording."""

    def start(self, setup: Setup) -> "BettingProcedure":
        monitor = self.monitor(setup)
        monitor.keep_history = not setup.stream  # constant memory: a stream keeps no history
        return BettingProcedure(monitor, setup)


class BettingProcedure(Procedure):
    """A sequential test's martingales as a :class:`~thomas.selfdetect.procedure.Procedure`:
    every block is scored as soon as its frames are in, at a cost per block that does not grow
    with the recording."""

    def __init__(self, monitor: RedrawBetting, setup: Setup) -> None:
        self.monitor = monitor
        self.setup = setup

    def advance(self, features, frames_s, positions, command_times_s):
        if not len(command_times_s) or frames_s.size == 0:
            return None
        if frames_s[-1] < self.monitor.next_due_s(command_times_s[0], command_times_s):
            return None
        if not self.monitor.advance(features, frames_s, positions, np.asarray(command_times_s, dtype=np.float64)):
            return None
        return self._results(features)

    def decided(self):
        return self.monitor.decided()

    def keep_from_s(self, latest_s):
        return self.monitor.keep_from_s(latest_s)

    def decide(self, variables):
        testable = variables.n_frames >= self.setup.min_frames
        anytime = self.monitor.p_values()
        p = np.array([anytime.get(f, 1.0) for f in variables.features])
        q = np.minimum(1.0, p * max(len(variables.features), 1))
        decided = self.monitor.decided()
        is_self = np.array([f in decided for f in variables.features], dtype=bool)
        return Decision(plugin_mi_bits(variables.tables()), p, q, is_self, testable)

    def evidence(self, variables, times_s):
        """The anytime-valid p-value ``1 / max W`` of the blocks scored by each time (valid as it
        is); MI of the prefix."""
        frames_s = variables.frame_times
        history = self.monitor.history
        rows = []
        for t in times_s:
            n = int(np.searchsorted(frames_s, t, side="right"))
            if n < 2:
                continue
            prefix = variables.head(n)
            mi = plugin_mi_bits(prefix.tables())
            testable = prefix.n_frames >= self.setup.min_frames
            best: dict[str, float] = {}
            for due, wealth in history:
                if due > t:
                    break
                for name, value in wealth.items():
                    best[name] = max(best.get(name, 0.0), value)
            for k, name in enumerate(variables.features):
                if testable[k]:
                    p = min(1.0, math.exp(-best.get(name, 0.0)))
                    rows.append((float(frames_s[n - 1]), name, float(mi[k]), float(p)))
        return pd.DataFrame(rows, columns=["t_s", "feature", "mi_bits", "p_value"])

    def _results(self, features) -> list[FeatureResult]:
        """Results from the martingales alone (constant cost per block): ``n_frames`` /
        ``n_moved`` are the frames the test has scored, ``mi_bits`` is left to the whole-recording
        decision."""
        monitor = self.monitor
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
            decision = "self" if at is not None else ("not self" if n_frames >= self.setup.min_frames else "undecided")
            out.append(FeatureResult(
                feature=name, decision=decision, mi_bits=math.nan, p_value=p, q_value=min(1.0, p * m),
                n_frames=n_frames, n_moved=n_moved, decided_at_s=at, delay_s=None, delay_ci_s=None,
                threshold_px=float(monitor._thresholds.get(name, math.nan)), n_commands_at_decision=n_at,
            ))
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

    def __post_init__(self) -> None:
        if self.cluster_quantile is not None and not 0.0 < self.cluster_quantile < 1.0:
            raise InputError(f"cluster_quantile must be in (0, 1) or None, got {self.cluster_quantile!r}")

    def p_values(self, variables, testable):
        n_features = len(variables.features)
        mi = np.full(n_features, np.nan)
        p = np.ones(n_features)
        size = variables.frame_times.size
        min_shift = min_shift_from_seconds(variables.frame_times, self.min_shift_s, self.min_shift_fraction)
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
        null = shift_null(shifted, min_shift)
        mi[rows] = shifted[:, 0]
        if self.cluster_quantile is None or self.extrapolate_tail:
            p[rows] = resampling_p_values(shifted[:, 0], null, extrapolate_tail=self.extrapolate_tail)
        else:
            p[rows] = declustered_p_values(shifted[:, 0], null, self.cluster_quantile)
        return mi, p


@dataclass
class ScheduleRedrawTest(SequentialTest):
    """The anytime-valid schedule-redraw test (betting; :mod:`thomas.selfdetect.sequential`).

    The law it re-draws from is the recording's (``Setup.law``: ``SelfDetector(law=...)``);
    without one a batch fit resamples the recording's own gaps
    (:class:`~thomas.selfdetect.schedule.EmpiricalGaps`, approximate) and a stream is refused.

    Parameters
    ----------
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
    """

    n_redraws: int = DEFAULT_N_BET_REDRAWS
    seed: int = 0
    block_s: float = DEFAULT_BLOCK_S
    bets: tuple[float, ...] = DEFAULT_BETS
    prior_frames: float = DEFAULT_PRIOR_FRAMES
    n_features: int | None = None
    name = "schedule-redraw"
    uses_law = True

    def monitor(self, setup: Setup) -> RedrawBetting:
        law = setup.law
        if law is None:
            if setup.stream:
                raise InputError("a schedule-redraw stream needs the schedule's law", option="law")
            law = EmpiricalGaps.from_times(setup.command_times_s)
        return RedrawBetting(
            law, alpha=float(setup.alpha), threshold=setup.threshold, binning=setup.binning,
            block_s=self.block_s, n_redraws=self.n_redraws, bets=tuple(self.bets),
            prior_frames=self.prior_frames, n_features=self.n_features, seed=self.seed,
        )


@dataclass
class GapPermutationTest(SequentialTest):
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

    def monitor(self, setup: Setup) -> GapPermutationBetting:
        """Fresh martingales; with a ``joint`` column in a batch fit's commands, one model per
        joint (a stream's commands are times only)."""
        sets = None
        commands = setup.commands
        if commands is not None and "joint" in commands.columns:
            from thomas.selfdetect.joints import command_matrix

            times, _, sets, _ = command_matrix(commands)
            if not np.array_equal(times, np.asarray(setup.command_times_s, dtype=np.float64)):
                sets = None
        return GapPermutationBetting(
            alpha=float(setup.alpha), threshold=setup.threshold, binning=setup.binning,
            block_gaps=self.block_gaps, first_block_gaps=self.first_block_gaps,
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
        tables = variables.tables()
        mi = plugin_mi_bits(tables)
        p = np.ones(len(variables.features))
        for k in np.flatnonzero(testable):
            p[k] = g_test(tables[k], williams=self.williams).p_value
        mi[~testable] = np.nan
        return mi, p


@dataclass
class PStarTest(IndependenceTest):
    """The proposal's McDiarmid bound ``p*(n, a)`` (Prop. 7) as a p-value (iid frames assumed)."""

    name = "p-star"

    def p_values(self, variables, testable):
        tables = variables.tables()
        mi = plugin_mi_bits(tables)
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
        min_shift = min_shift_from_seconds(times, self.min_shift_s)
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


TESTS: Registry[type] = Registry("test", {
    "gap-permutation": GapPermutationTest,
    "circular-shift": CircularShiftTest,
    "schedule-redraw": ScheduleRedrawTest,
    "g-test": GTest,
    "p-star": PStarTest,
    "transfer-entropy": TransferEntropyTest,
})
"""Test name -> class."""


def make_test(test, **options) -> SelfTest:
    """Build a test from its registry name (or pass an instance through).

    Raises
    ------
    InputError
        For an unknown name (the message lists the valid ones) or bad options.
    """
    if isinstance(test, SelfTest):
        return test
    cls = TESTS.get(test, option="test")
    try:
        return cls(**options)
    except TypeError as error:
        raise InputError(f"bad options for test {test!r}: {error}") from None
