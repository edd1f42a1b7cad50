"""The self-detection estimator: is a tracked feature part of my body? ``I(M; D) > 0``.

For every feature, M (moved in this frame) and D (binned delay since my last motor command) are
computed (:mod:`thomas.selfdetect.variables`), and a test (:mod:`thomas.selfdetect.tests`, by
name from :data:`~thomas.selfdetect.tests.TESTS`) decides. :class:`SelfDetector` runs the test's
:class:`~thomas.selfdetect.procedure.Procedure` the same way for every test, on a whole recording
(:meth:`SelfDetector.fit`, which replays the stream to report ``decided_at_s``) or frame by frame
(:meth:`SelfDetector.update`):

* the default ``gap-permutation`` test (and ``schedule-redraw``, with the babbling law) is
  sequential and anytime-valid: P(any not-self feature ever declared self) <= alpha however long
  the stream runs; ``self`` is "declared by the end", ``p_value`` the anytime-valid ``1 / max_t
  W_t``, ``q_value`` its Bonferroni adjustment;
* the fixed-sample tests (``circular-shift``, ...) run at pre-set looks on a stream
  (:mod:`thomas.selfdetect.looks`); ``self`` is their decision on the whole recording at level
  ``alpha`` with the correction across features.

**Which joints** (:mod:`thomas.selfdetect.joints`): for every self feature, the commanded joints
whose commands it responds to, by a conditional randomisation test per (feature, joint) with its
own correction.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from typing import Mapping, Sequence

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator

from thomas.errors import InputError
from thomas.information.significance import CORRECTIONS
from thomas.params import Choice, Constraint, Flag, Integer, Optional, Real, Refused, Seed, check
from thomas.selfdetect.delay import efferent_afferent_delay
from thomas.selfdetect.looks import LookSchedule
from thomas.selfdetect.procedure import Procedure, Setup
from thomas.selfdetect.recording import Recording
from thomas.selfdetect.results import FeatureResult, feature_results
from thomas.selfdetect.schedule import RenewalLaw, clock_tolerance_s
from thomas.selfdetect.tests import TESTS, SelfTest, make_test
from thomas.selfdetect.validation import check_overlap, check_recording
from thomas.selfdetect.variables import (
    FRAME_TIME_TOLERANCE_S,
    DelayBinning,
    MovementThreshold,
    frame_times,
    position_grid,
    variables_from_grid,
)

__all__ = ["DEFAULT_ALPHA", "DEFAULT_MIN_FRAMES", "DEFAULT_MIN_ONSETS", "DEFAULT_TEST", "Frame", "SelfDetector",
           "frames_from_tables"]

DEFAULT_TEST = "gap-permutation"
"""The default test, of the library and of ``thomas selfdetect``: anytime-valid, no law needed."""
DEFAULT_ALPHA = 0.05
"""Default error level (FDR for ``bh``, FWER for ``holm`` and the sequential tests)."""
DEFAULT_MIN_FRAMES = 100
"""Fewer frames with M and D defined than this: the feature is undecided."""
DEFAULT_MIN_ONSETS = 5
"""Fewer movement onsets than this: p = 1 (no evidence of movement beyond jitter)."""
CLOCK_FRAMES = 100
"""The stream's clock tolerance comes from its last this many frames."""


@dataclass(frozen=True)
class _Instance(Constraint):
    """An instance of ``kind`` (a parameter that is an object, e.g. a :class:`LookSchedule`)."""

    kind: type
    example: str

    def convert(self, value):
        if not isinstance(value, self.kind):
            raise Refused
        return value

    def describe(self) -> str:
        return f"a {self.kind.__name__} (e.g. {self.example})"


@dataclass(frozen=True)
class _TestChoice(Constraint):
    """A registered test name or a test instance."""

    def convert(self, value):
        if isinstance(value, SelfTest) or (isinstance(value, str) and value in TESTS):
            return value
        raise Refused

    def describe(self) -> str:
        return f"one of {', '.join(TESTS)} or a test instance (thomas.selfdetect.tests)"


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
    """What a stream keeps: the frames its test still reads, the commands, the procedure."""

    procedure: Procedure
    grid: _GrowingGrid = field(default_factory=_GrowingGrid)
    commands: list[float] = field(default_factory=list)
    distinct_commands: list[float] = field(default_factory=list)
    last: list[FeatureResult] = field(default_factory=list)


class SelfDetector(BaseEstimator):
    """Decide, per tracked feature, whether it is part of the robot (batch or stream).

    A scikit-learn estimator: the constructor only stores its arguments (keyword-only;
    :func:`sklearn.base.clone`, ``get_params`` / ``set_params`` and the repr come from
    :class:`sklearn.base.BaseEstimator`), everything is checked against
    :attr:`_parameter_constraints` in :meth:`fit` (or at the first :meth:`update`), and learned
    state ends in ``_``.

    Parameters
    ----------
    test : str or SelfTest
        ``"gap-permutation"`` (default: sequential, anytime-valid, no law), ``"schedule-redraw"``
        (sequential, anytime-valid, re-draws from ``law``), ``"circular-shift"``, ``"g-test"``,
        ``"p-star"``, ``"transfer-entropy"``; or an instance (:mod:`thomas.selfdetect.tests`).
    alpha : float
        Error level in (0, 1): for the sequential tests P(any false self) <= alpha; for the
        fixed-sample tests the false discovery rate with ``correction="bh"``, the family-wise
        error rate with ``"holm"``.
    correction : str
        Correction across features of the fixed-sample tests, a key of
        :data:`thomas.information.significance.CORRECTIONS`. The sequential tests use Bonferroni
        over their martingales.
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
        The law the robot's command times were drawn by (a recording's ``law``). The
        schedule-redraw test re-draws from it; with any test, a recording whose gaps contradict
        it is refused (:meth:`RenewalLaw.check_gaps`).
    joints : bool
        Also find which joints move every self feature (needs a ``joint`` column in the commands).
    estimate_delay : bool
        Estimate the efferent-afferent delay (with bootstrap CI) of every feature.
    seed : int
        Seeds the test (given by name), the joint test and the delay bootstrap.

    Attributes
    ----------
    results_ : list of FeatureResult
        After :meth:`fit`.
    variables_ : FrameVariables
        After :meth:`fit`.
    looks_ : list of Look
        Stream looks (fixed-sample tests).
    test_ : SelfTest
        The test used.
    binning_ : DelayBinning
    threshold_ : MovementThreshold
    """

    _parameter_constraints: dict[str, Constraint] = {
        "test": _TestChoice(),
        "alpha": Real(0.0, 1.0, closed="neither"),
        "correction": Choice(sorted(CORRECTIONS)),
        "min_frames": Integer(2),
        "min_onsets": Integer(0),
        "threshold": Optional(_Instance(MovementThreshold, "MovementThreshold(window_s=0.1)")),
        "binning": Optional(_Instance(DelayBinning, "DelayBinning(0.1, 2.0)")),
        "looks": Optional(_Instance(LookSchedule, "LookSchedule(40, 2, 2)")),
        "law": Optional(_Instance(RenewalLaw, "UniformGaps(0.8, 2.5)")),
        "joints": Flag(),
        "estimate_delay": Flag(),
        "seed": Seed(),
    }
    """Declared constraints of every parameter (:mod:`thomas.params`)."""

    def __init__(
        self,
        *,
        test=DEFAULT_TEST,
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

    def _check(self) -> None:
        """Validate the parameters and build the fitted helpers (``test_``, ``binning_``, ...)."""
        for name, constraint in self._parameter_constraints.items():
            check(name, getattr(self, name), constraint)
        if isinstance(self.test, SelfTest):
            self.test_ = self.test
        else:  # a test given by name draws from the detector's seed, if it draws at all
            seeded = "seed" in {f.name for f in fields(TESTS[self.test])}
            self.test_ = make_test(self.test, **({"seed": int(self.seed)} if seeded else {}))
        self.threshold_ = self.threshold or MovementThreshold()
        self.binning_ = self.binning or DelayBinning()
        self.look_schedule_ = self.looks or LookSchedule()

    def _setup(self, commands: pd.DataFrame | None = None, command_times: np.ndarray | None = None) -> Setup:
        return Setup(alpha=float(self.alpha), threshold=self.threshold_, binning=self.binning_,
                     correction=self.correction, looks=self.look_schedule_, min_frames=int(self.min_frames),
                     min_onsets=int(self.min_onsets), law=self.law, commands=commands,
                     command_times_s=command_times)

    # ------------------------------------------------------------------------------- batch

    def fit(self, commands: pd.DataFrame | Recording, tracks: pd.DataFrame | None = None) -> "SelfDetector":
        """Test every feature on a whole recording.

        Parameters
        ----------
        commands : pandas.DataFrame or Recording
            Column ``t`` (seconds), at least one row; column ``joint`` (names) for the joints.
            Or a :class:`~thomas.selfdetect.recording.Recording` (its commands and tracks; its
            law is not read: pass ``law=recording.law`` to the detector).
        tracks : pandas.DataFrame
            Columns ``t, feature, x, y`` (seconds, pixels); omitted with a ``Recording``.

        Returns
        -------
        self

        Raises
        ------
        InputError
            Bad parameters, no commands, no tracks, or commands and tracks that never overlap in
            time (nothing could be decided: no answer is better than a confident wrong one).
        """
        if isinstance(commands, Recording):
            if tracks is not None:
                raise InputError("a Recording holds its tracks: give it alone", option="tracks")
            commands, tracks = commands.commands, commands.tracks
        self._check()
        command_times, tracks = check_recording(commands, tracks)
        try:
            features, frames_s, positions = position_grid(tracks)
        except ValueError as error:
            raise InputError(str(error)) from None
        check_overlap(command_times, frames_s)
        if self.law is not None:
            self.law.check_gaps(command_times, tolerance_s=clock_tolerance_s(frames_s))
        procedure = self.test_.start(self._setup(commands, command_times))
        self._stream = _Stream(procedure)
        procedure.advance(features, frames_s, positions, command_times)
        variables = variables_from_grid(features, frames_s, positions, command_times, self.threshold_, self.binning_)
        self.variables_ = variables
        decision = procedure.decide(variables)
        delays = {}
        if self.estimate_delay:
            for k, name in enumerate(variables.features):
                if decision.testable[k]:
                    estimate = efferent_afferent_delay(variables, k, seed=int(self.seed))
                    if estimate is not None:
                        delays[name] = (estimate.delay_s, estimate.ci_s)
        results = feature_results(variables, decision, procedure.decided(), delays)
        if self.joints and "joint" in commands.columns:
            results = self._with_joints(results, commands, variables, positions)
        self.results_ = results
        self.looks_ = procedure.looks
        return self

    def to_frame(self) -> pd.DataFrame:
        """The results as a table (one row per feature)."""
        return pd.DataFrame([r.to_dict() for r in self.results_])

    def _with_joints(self, results, commands, variables, positions) -> list[FeatureResult]:
        from thomas.selfdetect.joints import joint_sets

        selves = [r.feature for r in results if r.decision == "self"]
        delays = {r.feature: r.delay_s for r in results if r.delay_s is not None}
        found = joint_sets(
            commands, variables, positions, selves, alpha=float(self.alpha), seed=int(self.seed), delays=delays
        )
        return [replace(r, joints=tuple(found.get(r.feature, ()))) for r in results]

    # ------------------------------------------------------------------------------ stream

    def _open_stream(self) -> _Stream:
        if getattr(self, "_stream", None) is None:
            self._check()
            self._stream = _Stream(self.test_.start(self._setup()))
        return self._stream

    def update(self, frame: Frame) -> list[FeatureResult] | None:
        """Add one frame; when a test ran (a look, or a scored block), return the results.

        Parameters
        ----------
        frame : Frame

        Returns
        -------
        list of FeatureResult or None
        """
        stream = self._open_stream()
        grid = stream.grid
        if grid.n and not frame.t > grid.frames[-1]:
            raise InputError(f"frame times must increase: {frame.t} after {grid.frames[-1]}")
        for c in frame.commands:
            self.command(c)
        grid.append(float(frame.t), frame.positions)
        features, frames_s, positions = grid.view()
        results = stream.procedure.advance(features, frames_s, positions, stream.distinct_commands)
        if results is None:
            return None
        # keep only the frames a later block, look or threshold refresh reads
        grid.drop_before(stream.procedure.keep_from_s(float(frame.t)))
        stream.last = results
        return results

    def command(self, t: float) -> None:
        """Record a motor command issued at time ``t`` (seconds, non-decreasing)."""
        stream = self._open_stream()
        commands = stream.commands
        if commands and t < commands[-1]:
            raise InputError(f"command times must not decrease: {t} after {commands[-1]}")
        if self.law is not None and commands and t > commands[-1]:
            recent = stream.grid.frames[-CLOCK_FRAMES:]
            self.law.check_gaps([commands[-1], t], tolerance_s=clock_tolerance_s(recent))
        if not commands or t > commands[-1]:
            stream.distinct_commands.append(float(t))
        commands.append(float(t))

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
        return {name: t for name, (t, _) in stream.procedure.decided().items()}

    # ------------------------------------------------------------------------------ evidence

    def evidence(self, times_s: Sequence[float] | None = None, n_points: int = 40) -> pd.DataFrame:
        """Nominal evidence over time (for Fig. 4c): MI and p-value per feature at given times.

        Fixed-sample tests: each row is a prefix of the recording up to ``t_s`` tested at the
        full ``alpha`` (nominal, not the stream's levels). Sequential tests: the anytime-valid
        p-value ``1 / max W`` of the blocks scored by ``t_s`` (valid as it is).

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
        return self._stream.procedure.evidence(variables, np.asarray(times_s, dtype=np.float64))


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
