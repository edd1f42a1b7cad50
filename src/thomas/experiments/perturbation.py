"""A control parameter and perturbations for the self-detector (``docs/research-question.md``).

Longitudinal learning curves cannot test hysteresis, divergence or divergence of linear response:
those need a control parameter that is manipulated. For self-detection the natural one is the
**coupling** ``q`` of a marker to the robot's own commands.

**The probe marker.** A synthetic recording
(:func:`thomas.selfdetect.synthetic.synthetic_recording`, no tracking jitter or dropouts in its
sources) holds our hand marker and a marker of a second
robot babbling on its own schedule. A probe marker is carried by our hand for the first
``q * block_s`` seconds of every block of ``block_s`` seconds and by the other robot's arm for
the rest: between frames ``i - 1`` and ``i`` its displacement is its carrier's, so the track is
continuous and ``M`` of the probe at frame ``i`` is caused by us exactly when the frame's
displacement was ours (the per-frame ground truth ``ours``). Gaussian tracking jitter is then
added. (The probe's path is a sum of two carriers' displacements and is not kept inside the
image; the detector does not use image bounds.) ``q`` of a block is the
:class:`CouplingProtocol` at the block's centre, so a protocol can
ramp ``q`` up and down (hysteresis) or step it (a perturbation: the marker moved to the other
arm). Our efferent-afferent delay can be perturbed too: two recordings with the same seed and
different ``delay_s`` share every random draw (the command schedule, every reach), so taking the
hand's displacement from one or the other changes only the delay.

**Two memories of the detector.** :func:`windowed_evidence` refits a
:class:`~thomas.selfdetect.SelfDetector` at each step on the last ``window_s`` seconds of
the probe's track (and the command history up to the step): a detector that forgets.
:func:`cumulative_evidence` fits it once on the whole recording and reads the nominal evidence of
each prefix (:meth:`~thomas.selfdetect.SelfDetector.evidence`) and the stream decision
(declared at a look, absorbing): the detector as designed, whose state is everything seen.

Two experiments are registered for :func:`thomas.experiments.sweep.run_sweep`:

``selfdetect_coupling_sweep``
    ``q`` ramps 0 -> 1 -> 0 in one recording (:func:`coupling_sweep`).
``selfdetect_move``
    the probe, coupled with ``q0``, is moved to the other arm and back, or our delay changes
    (:func:`move_perturbation`).

The detector is fitted on the probe's track alone, so Benjamini-Hochberg over one feature is the
plain ``p <= alpha``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from thomas.errors import InputError
from thomas.experiments.sweep import register_experiment
from thomas.params import BUDGET, Choice, Real, refuse, validate
from thomas.selfdetect.recording import Recording
from thomas.selfdetect.synthetic import DEFAULT_LAW

__all__ = [
    "PROBE",
    "BLOCK_S",
    "PROBE_JITTER_PX",
    "FPS",
    "BASE_DELAY_S",
    "PERTURBED_DELAY_S",
    "SWEEP_DEFAULTS",
    "MOVE_DEFAULTS",
    "PERTURBATIONS",
    "MEMORIES",
    "CouplingProtocol",
    "ProbeRecording",
    "probe_recording",
    "step_times",
    "RESPONSE_COLUMNS",
    "CUMULATIVE_LEAD_S",
    "windowed_evidence",
    "cumulative_evidence",
    "memory_evidence",
    "coupling_sweep",
    "move_perturbation",
]

PROBE = "probe"
"""Feature name of the probe marker."""
OUR_CARRIER = "hand0"
"""Our marker that carries the probe (moves after every one of our commands)."""
OTHER_CARRIER = "robot2_0"
"""The other robot's marker that carries the probe otherwise."""
BLOCK_S = 2.0
"""Length of a coupling block, seconds: the probe is ours for the first ``q * BLOCK_S`` s."""
PROBE_JITTER_PX = 0.5
"""s.d. of the probe's Gaussian tracking jitter per coordinate, pixels."""
FPS = 30.0
"""Frame rate of the recordings, Hz."""
BASE_DELAY_S = 0.3
"""Our efferent-afferent delay, seconds."""
PERTURBED_DELAY_S = 0.9
"""Our delay while it is perturbed (``perturbation="delay"``), seconds."""
MEMORIES = ("window", "cumulative")
"""``window``: the detector refitted on the last ``window_s`` seconds (:func:`windowed_evidence`);
``cumulative``: the detector on everything since the start (:func:`cumulative_evidence`)."""
SWEEP_DEFAULTS = {"memory": "window", "window_s": 40.0, "ramp_s": 160.0, "step_s": 2.0}
"""Config of ``selfdetect_coupling_sweep``: the detector's memory (one of :data:`MEMORIES`), the
window (s; ignored by the cumulative detector), the duration of each ramp of ``q`` (s) and the
spacing of the responses (s)."""
MOVE_DEFAULTS = {"coupling": 1.0, "perturbation": "move", "memory": "window", "window_s": 40.0,
                 "t0_s": 80.0,
                 "t1_s": 160.0, "duration_s": 240.0, "step_s": 2.0}
"""Config of ``selfdetect_move``: ``q0``, what is perturbed, the memory and window (s), the start
and end of
the perturbation (s), the recording length (s) and the spacing of the responses (s)."""
CUMULATIVE_LEAD_S = 40.0
"""Lead-in (and tail) of the coupling sweep for the cumulative detector, seconds."""
RESPONSE_COLUMNS = ("t_s", "q_window", "mi_bits", "log10p", "detected", "decision")
"""Columns of :func:`windowed_evidence` and :func:`cumulative_evidence`."""
PERTURBATIONS = ("move", "delay")
"""``move``: the probe is carried by the other arm (``q = 0``) during ``[t0, t1)``; ``delay``: the
probe stays at ``q0`` and our delay is :data:`PERTURBED_DELAY_S` during ``[t0, t1)``."""
_STEP_EPSILON_S = 1e-6
"""Offset of the second knot of a step in a :class:`CouplingProtocol` (before any block centre)."""
_TIME_TOLERANCE_S = 1e-6


@dataclass(frozen=True)
class CouplingProtocol:
    """A coupling ``q(t)`` in [0, 1], piecewise linear between knots.

    Parameters
    ----------
    knots_s : tuple of float
        Knot times, seconds, non-decreasing; ``q`` is constant before the first and after the
        last. A step is two knots a hair apart (see :meth:`step`).
    couplings : tuple of float
        ``q`` at the knots, each in [0, 1].
    """

    knots_s: tuple[float, ...]
    couplings: tuple[float, ...]

    def __call__(self, times_s) -> np.ndarray:
        """``q`` at the given times (seconds), same shape."""
        knots = np.asarray(self.knots_s, dtype=float)
        values = np.asarray(self.couplings, dtype=float)
        if knots.size == 0 or knots.size != values.size or np.any(np.diff(knots) < 0):
            raise InputError(f"a coupling protocol needs matching, non-decreasing knots; got "
                             f"{self.knots_s} and {self.couplings}", option="knots_s")
        if np.any((values < 0) | (values > 1)):
            raise InputError(f"couplings must lie in [0, 1], got {self.couplings}",
                             option="couplings")
        return np.interp(np.asarray(times_s, dtype=float), knots, values)

    @classmethod
    def sweep(cls, lead_s: float, ramp_s: float, tail_s: float) -> "CouplingProtocol":
        """``q = 0`` for ``lead_s``, up to 1 and back over ``ramp_s`` each, 0 for ``tail_s``."""
        top = lead_s + ramp_s
        return cls((0.0, lead_s, top, top + ramp_s, top + ramp_s + tail_s),
                   (0.0, 0.0, 1.0, 0.0, 0.0))

    @classmethod
    def step(cls, before: float, during: float, t0_s: float, t1_s: float) -> "CouplingProtocol":
        """``q = before``, then ``during`` from ``t0_s`` to ``t1_s``, then ``before`` again."""
        eps = _STEP_EPSILON_S
        return cls((t0_s - eps, t0_s, t1_s - eps, t1_s), (before, during, during, before))


@dataclass(kw_only=True)
class ProbeRecording(Recording):
    """A recording of the probe marker and its ground truth (a
    :class:`~thomas.selfdetect.recording.Recording`).

    Attributes
    ----------
    commands : pandas.DataFrame
        ``t, joint, target`` (our commands).
    tracks : pandas.DataFrame
        ``t, feature, x, y`` of the probe only (seconds, pixels).
    law : RenewalLaw
        The law our commands were drawn by (the synthetic generator's default).
    frames_s : ndarray, shape (N,)
        Frame times, seconds.
    ours : ndarray of bool, shape (N,)
        The probe's displacement into frame ``i`` was our hand's (frame 0: True).
    coupling : ndarray, shape (N,)
        ``q`` of the block holding frame ``i``.
    delay_s : ndarray, shape (N,)
        Our efferent-afferent delay in effect at frame ``i``, seconds.
    """

    frames_s: np.ndarray
    ours: np.ndarray
    coupling: np.ndarray
    delay_s: np.ndarray

    def fraction_ours(self, end_s: float, window_s: float) -> float:
        """Fraction of the frames in ``(end_s - window_s, end_s]`` whose displacement was ours."""
        inside = self._window(end_s, window_s)
        return float(self.ours[inside].mean()) if inside.any() else float("nan")

    def _window(self, end_s: float, window_s: float) -> np.ndarray:
        return ((self.frames_s > end_s - window_s + _TIME_TOLERANCE_S)
                & (self.frames_s <= end_s + _TIME_TOLERANCE_S))


def _carrier_tracks(seed: int, duration_s: float, fps: float, delay_s: float):
    """Positions (N, 2) of our hand and the other robot's marker, and the frame times (N,)."""
    from thomas.selfdetect.synthetic import synthetic_recording

    recording = synthetic_recording(
        seed, duration_s=duration_s, fps=fps, n_arm=1, n_hand=1, n_other_robot=1,
        n_other_agent=0, n_static=0, n_drift=0, jitter_px=0.0, max_dropout=0.0, delay_s=delay_s)
    tracks = recording.tracks
    ours = tracks[tracks["feature"] == OUR_CARRIER]
    other = tracks[tracks["feature"] == OTHER_CARRIER]
    return (recording.commands, ours["t"].to_numpy(float), ours[["x", "y"]].to_numpy(float),
            other[["x", "y"]].to_numpy(float))


def probe_recording(
    seed: int,
    protocol: CouplingProtocol,
    duration_s: float,
    *,
    perturbed_delay: tuple[float, float] | None = None,
    fps: float = FPS,
    block_s: float = BLOCK_S,
    jitter_px: float = PROBE_JITTER_PX,
    delay_s: float = BASE_DELAY_S,
    perturbed_delay_s: float = PERTURBED_DELAY_S,
) -> ProbeRecording:
    """Generate the probe marker's recording under a coupling protocol.

    Parameters
    ----------
    seed : int
        Seeds the source recording and the probe's jitter.
    protocol : CouplingProtocol
        ``q(t)``; each block takes the value at its centre.
    duration_s : float
        Recording length, seconds.
    perturbed_delay : (float, float), optional
        ``(start_s, end_s)``: our delay is ``perturbed_delay_s`` in that span (the hand's
        displacement is taken from a recording with the same seed and that delay).
    fps : float
        Frame rate, Hz.
    block_s : float
        Coupling block, seconds.
    jitter_px : float
        Probe tracking jitter s.d. per coordinate, pixels (>= 0).
    delay_s, perturbed_delay_s : float
        Our delay and its perturbed value, seconds.

    Returns
    -------
    ProbeRecording
    """
    if not duration_s > 0 or not block_s > 0 or not jitter_px >= 0:
        raise InputError(f"need duration_s > 0, block_s > 0, jitter_px >= 0; got {duration_s}, "
                         f"{block_s}, {jitter_px}", option="duration_s")
    commands, frames_s, hand, other = _carrier_tracks(seed, duration_s, fps, delay_s)
    delay = np.full(frames_s.size, float(delay_s))
    if perturbed_delay is not None:
        _, frames_late, hand_late, _ = _carrier_tracks(seed, duration_s, fps, perturbed_delay_s)
        if frames_late.size != frames_s.size:
            raise ValueError("the perturbed-delay recording has a different frame grid")
        late = (frames_s >= perturbed_delay[0]) & (frames_s < perturbed_delay[1])
        delay[late] = perturbed_delay_s
        hand_step = _displacements_from(late, hand, hand_late)
    else:
        hand_step = np.diff(hand, axis=0)
    block = np.floor(frames_s / block_s + _TIME_TOLERANCE_S)
    coupling = protocol(block * block_s + block_s / 2)
    ours = frames_s - block * block_s < coupling * block_s - _TIME_TOLERANCE_S
    ours[0] = True
    steps = np.where(ours[1:, None], hand_step, np.diff(other, axis=0))
    positions = hand[0] + np.concatenate([np.zeros((1, 2)), np.cumsum(steps, axis=0)])
    rng = np.random.default_rng([int(seed), 1])
    if jitter_px > 0:
        positions = positions + rng.normal(0.0, jitter_px, size=positions.shape)
    tracks = pd.DataFrame({"t": frames_s, "feature": PROBE, "x": positions[:, 0],
                           "y": positions[:, 1]})
    return ProbeRecording(commands, tracks, DEFAULT_LAW, frames_s=frames_s, ours=ours,
                          coupling=coupling, delay_s=delay)


def _displacements_from(late: np.ndarray, early_path: np.ndarray, late_path: np.ndarray):
    """Per-frame displacements (N - 1, 2): frame ``i``'s from the path in effect at frame ``i``."""
    early_steps = np.diff(early_path, axis=0)
    late_steps = np.diff(late_path, axis=0)
    return np.where(late[1:, None], late_steps, early_steps)


def step_times(frames_s: np.ndarray, start_s: float, end_s: float, step_s: float) -> np.ndarray:
    """Frame times at or just before ``start_s, start_s + step_s, ... <= end_s`` (seconds).

    Responses are read at frame times, so that the windowed and the cumulative detector see the
    same frames.
    """
    if not step_s > 0:
        raise InputError(f"step_s must be > 0, got {step_s}", option="step_s")
    wanted = np.arange(start_s, end_s + _TIME_TOLERANCE_S, step_s)
    index = np.searchsorted(frames_s, wanted + _TIME_TOLERANCE_S, side="right") - 1
    return frames_s[np.unique(index[index >= 0])]


def _detector(seed: int, options: dict | None, *, stream: bool):
    """A SelfDetector; without ``stream`` it makes no stream looks (one fixed-sample test)."""
    from thomas.selfdetect import LookSchedule, SelfDetector

    defaults = {"test": "circular-shift", "estimate_delay": False, "seed": int(seed)}
    if not stream:
        defaults["looks"] = LookSchedule(first_s=math.inf, n_looks=1)
    return SelfDetector(**{**defaults, **(options or {})})


def windowed_evidence(
    recording: ProbeRecording,
    times_s: np.ndarray,
    window_s: float,
    *,
    seed: int = 0,
    detector_options: dict | None = None,
) -> pd.DataFrame:
    """The self-detector refitted on the last ``window_s`` seconds at each time (it forgets).

    Parameters
    ----------
    recording : ProbeRecording
    times_s : ndarray, shape (T,)
        Ends of the windows, seconds (frame times, see :func:`step_times`).
    window_s : float
        Memory of the detector, seconds: frames in ``(t - window_s, t]``; the command history up
        to ``t`` is known in full. Each window gets one fixed-sample test at the detector's
        ``alpha`` (no stream looks inside the window).
    seed : int
        Seeds the detector.
    detector_options : dict, optional
        Further :class:`~thomas.selfdetect.SelfDetector` arguments.

    Returns
    -------
    pandas.DataFrame
        One row per time, the columns of :data:`RESPONSE_COLUMNS`: ``t_s``; ``q_window`` (true
        fraction of the frames in memory that were ours); ``mi_bits`` (I(M;D), bits; NaN if
        untestable); ``log10p`` (log10 of the p-value); ``detected`` (1.0 if p <= alpha and the
        probe is testable); ``decision`` (1.0 if the detector's decision is "self"; here the
        same as ``detected``).
    """
    if not window_s > 0 or not np.isfinite(window_s):
        raise InputError(f"window_s must be finite and > 0, got {window_s}", option="window_s")
    tracks = recording.tracks
    command_t = recording.commands["t"].to_numpy(float)
    track_t = tracks["t"].to_numpy(float)
    rows = []
    for end in np.asarray(times_s, dtype=float):
        inside = ((track_t > end - window_s + _TIME_TOLERANCE_S)
                  & (track_t <= end + _TIME_TOLERANCE_S))
        commands = recording.commands[command_t <= end + _TIME_TOLERANCE_S]
        fraction = recording.fraction_ours(end, window_s)
        if not inside.any() or commands.empty:
            rows.append((end, fraction, np.nan, 0.0, 0.0, 0.0))
            continue
        detector = _detector(seed, detector_options, stream=False).fit(commands, tracks[inside])
        result = detector.results_[0]
        hit = float(result.decision == "self")
        rows.append((end, fraction, result.mi_bits, float(np.log10(result.p_value)), hit, hit))
    return pd.DataFrame(rows, columns=list(RESPONSE_COLUMNS))


def cumulative_evidence(
    recording: ProbeRecording,
    times_s: np.ndarray,
    *,
    seed: int = 0,
    detector_options: dict | None = None,
) -> pd.DataFrame:
    """The self-detector as designed: everything since the start is its memory.

    Parameters
    ----------
    recording : ProbeRecording
    times_s : ndarray, shape (T,)
        Frame times, seconds.
    seed : int
    detector_options : dict, optional

    Returns
    -------
    pandas.DataFrame
        The columns of :data:`RESPONSE_COLUMNS`: ``q_window`` over the whole prefix;
        ``mi_bits``, ``log10p`` and ``detected`` the nominal evidence of the prefix up to
        ``t_s`` (:meth:`~thomas.selfdetect.SelfDetector.evidence`; NaN, 0, 0 before the
        probe is testable); ``decision`` 1.0 once the stream has declared the probe self at a
        look at or before ``t_s`` (absorbing: a declared feature stays self).
    """
    detector = _detector(seed, detector_options, stream=True).fit(recording.commands,
                                                                recording.tracks)
    times_s = np.asarray(times_s, dtype=float)
    evidence = detector.evidence(times_s=times_s)
    evidence = evidence[evidence["feature"] == PROBE]
    index = np.searchsorted(times_s, evidence["t_s"].to_numpy(float) - _TIME_TOLERANCE_S)
    mi = np.full(times_s.size, np.nan)
    log10p = np.zeros(times_s.size)
    valid = index < times_s.size
    mi[index[valid]] = evidence["mi_bits"].to_numpy(float)[valid]
    log10p[index[valid]] = np.log10(evidence["p_value"].to_numpy(float))[valid]
    decided = detector.decided_at.get(PROBE)
    stream = np.zeros(times_s.size) if decided is None else (
        times_s >= decided - _TIME_TOLERANCE_S).astype(float)
    fraction = [recording.fraction_ours(t, math.inf) for t in times_s]
    return pd.DataFrame({"t_s": times_s, "q_window": fraction, "mi_bits": mi, "log10p": log10p,
                         "detected": (log10p <= np.log10(detector.alpha)).astype(float),
                         "decision": stream})


def memory_evidence(recording: ProbeRecording, times_s: np.ndarray, window_s: float, *,
                    seed: int = 0, detector_options: dict | None = None) -> pd.DataFrame:
    """:func:`windowed_evidence` for a finite ``window_s``, else :func:`cumulative_evidence`."""
    if math.isinf(window_s) and window_s > 0:
        return cumulative_evidence(recording, times_s, seed=seed,
                                   detector_options=detector_options)
    return windowed_evidence(recording, times_s, window_s, seed=seed,
                             detector_options=detector_options)


_SECONDS = Real(0.0, BUDGET.simulated_s, closed="right")
SWEEP_PARAMETERS = {"memory": Choice(MEMORIES), "window_s": _SECONDS, "ramp_s": _SECONDS,
                    "step_s": _SECONDS}
"""Declaration of the ``selfdetect_coupling_sweep`` config (:data:`SWEEP_DEFAULTS`)."""
MOVE_PARAMETERS = {"coupling": Real(0.0, 1.0), "perturbation": Choice(PERTURBATIONS),
                   "memory": Choice(MEMORIES), "window_s": _SECONDS, "t0_s": _SECONDS,
                   "t1_s": _SECONDS, "duration_s": _SECONDS, "step_s": _SECONDS}
"""Declaration of the ``selfdetect_move`` config (:data:`MOVE_DEFAULTS`)."""


def _check_responses(span_s: float, step_s: float) -> None:
    """At most ``BUDGET.evaluations`` responses (each a detector fit) over ``span_s`` seconds."""
    if span_s / step_s > BUDGET.evaluations:
        raise refuse("step_s", f">= {span_s / BUDGET.evaluations:g} s (at most "
                     f"{BUDGET.evaluations} responses over {span_s:g} s)", step_s)


def _window(options: dict) -> float:
    """The memory in seconds: ``window_s``, or ``inf`` for the cumulative detector."""
    return math.inf if options["memory"] == "cumulative" else options["window_s"]


def _sweep_settings(config: dict) -> tuple[float, float, float]:
    """``(window_s, ramp_s, step_s)`` of a ``selfdetect_coupling_sweep`` config."""
    options = validate(config, SWEEP_PARAMETERS, SWEEP_DEFAULTS,
                       where="selfdetect_coupling_sweep")
    window_s, ramp_s, step_s = _window(options), options["ramp_s"], options["step_s"]
    lead = CUMULATIVE_LEAD_S if math.isinf(window_s) else window_s
    if 2 * lead + 2 * ramp_s > BUDGET.simulated_s:
        raise refuse("ramp_s", f"<= {(BUDGET.simulated_s - 2 * lead) / 2:g} s (the recording, "
                     f"2 lead-ins of {lead:g} s and 2 ramps, lasts at most "
                     f"{BUDGET.simulated_s:g} s)", ramp_s)
    _check_responses(lead + 2 * ramp_s, step_s)
    return window_s, ramp_s, step_s


def check_coupling_sweep(config: dict) -> None:
    """Refuse a config ``selfdetect_coupling_sweep`` cannot run (before a sweep starts)."""
    _sweep_settings(config)


@register_experiment("selfdetect_coupling_sweep", check=check_coupling_sweep)
def coupling_sweep(config: dict, seed: int) -> pd.DataFrame:
    """The coupling ramped 0 -> 1 -> 0 in one recording, the detector's data carried over.

    ``q = 0`` for a lead-in (``window_s``, or :data:`CUMULATIVE_LEAD_S` for the cumulative
    detector), up to 1 over ``ramp_s``, back to 0 over ``ramp_s``, then as long again at 0.

    Parameters
    ----------
    config : dict
        Keys of :data:`SWEEP_DEFAULTS`.
    seed : int

    Returns
    -------
    pandas.DataFrame
        One row per response time from the end of the lead-in on: ``t_s``, ``q`` (the protocol
        at ``t_s``), ``branch`` (``lead``, ``up``, ``down``, ``tail``) and the columns of
        :func:`windowed_evidence` / :func:`cumulative_evidence`.
    """
    window_s, ramp_s, step_s = _sweep_settings(config)
    lead = CUMULATIVE_LEAD_S if math.isinf(window_s) else window_s
    protocol = CouplingProtocol.sweep(lead, ramp_s, lead)
    duration = 2 * lead + 2 * ramp_s
    recording = probe_recording(int(seed), protocol, duration)
    times = step_times(recording.frames_s, lead, duration, step_s)
    table = memory_evidence(recording, times, window_s, seed=int(seed))
    t = table["t_s"].to_numpy()
    table.insert(1, "q", protocol(t))
    branch = np.select([t <= lead + _TIME_TOLERANCE_S, t <= lead + ramp_s,
                        t <= lead + 2 * ramp_s], ["lead", "up", "down"], "tail")
    table.insert(2, "branch", branch)
    return _finite(table, "selfdetect_coupling_sweep", seed)


def _move_settings(config: dict) -> dict:
    """The parsed ``selfdetect_move`` config: ``coupling``, ``perturbation``, ``window_s`` (inf
    for the cumulative detector), ``t0_s``, ``t1_s``, ``duration_s``, ``step_s``."""
    options = validate(config, MOVE_PARAMETERS, MOVE_DEFAULTS, where="selfdetect_move")
    settings = {key: options[key] for key in ("coupling", "perturbation", "t0_s", "t1_s",
                                              "duration_s", "step_s")}
    settings["window_s"] = window_s = _window(options)
    t0, t1, duration = settings["t0_s"], settings["t1_s"], settings["duration_s"]
    if not (0 < t0 < t1 < duration and (math.isinf(window_s) or window_s < t0)):
        raise InputError(f"need 0 < t0_s < t1_s < duration_s and window_s < t0_s (or inf), got "
                         f"{window_s}, {t0}, {t1}, {duration}", option="t0_s")
    _check_responses(duration - min(window_s, t0 / 2), settings["step_s"])
    return settings


def check_move_perturbation(config: dict) -> None:
    """Refuse a config ``selfdetect_move`` cannot run (before a sweep starts)."""
    _move_settings(config)


@register_experiment("selfdetect_move", check=check_move_perturbation)
def move_perturbation(config: dict, seed: int) -> pd.DataFrame:
    """A trained detector perturbed: the probe moved to the other arm and back, or a delay change.

    Parameters
    ----------
    config : dict
        Keys of :data:`MOVE_DEFAULTS`; ``perturbation`` one of :data:`PERTURBATIONS`.
    seed : int

    Returns
    -------
    pandas.DataFrame
        One row per response time from ``min(window_s, t0_s / 2)`` on: ``t_s``, ``q``,
        ``segment`` (``before``, ``during``, ``after`` the perturbation span
        ``[t0_s, t1_s)``), ``delay_s`` (ours, in effect at ``t_s``) and the columns of
        :func:`windowed_evidence` / :func:`cumulative_evidence`.
    """
    settings = _move_settings(config)
    q0, kind, window_s = settings["coupling"], settings["perturbation"], settings["window_s"]
    t0, t1, duration = settings["t0_s"], settings["t1_s"], settings["duration_s"]
    first = min(window_s, t0 / 2)
    if kind == "move":
        protocol = CouplingProtocol.step(q0, 0.0, t0, t1)
        recording = probe_recording(int(seed), protocol, duration)
    else:
        protocol = CouplingProtocol((0.0,), (q0,))
        recording = probe_recording(int(seed), protocol, duration, perturbed_delay=(t0, t1))
    times = step_times(recording.frames_s, first, duration, settings["step_s"])
    table = memory_evidence(recording, times, window_s, seed=int(seed))
    t = table["t_s"].to_numpy()
    table.insert(1, "q", protocol(t))
    table.insert(2, "segment", np.select([t < t0, t < t1], ["before", "during"], "after"))
    frame = np.searchsorted(recording.frames_s, t - _TIME_TOLERANCE_S)
    table.insert(3, "delay_s", recording.delay_s[frame])
    return _finite(table, "selfdetect_move", seed)


def _finite(table: pd.DataFrame, experiment: str, seed: int) -> pd.DataFrame:
    """Refuse a response table with non-finite values (the phase analysis rejects NaN)."""
    numeric = table.select_dtypes("number")
    if not np.isfinite(numeric.to_numpy()).all():
        bad = [c for c in numeric if not np.isfinite(numeric[c]).all()]
        raise ValueError(f"{experiment}: non-finite responses in {bad} for seed {seed}")
    return table
