"""Synthetic self-detection recordings with ground truth.

A recording is a camera watching a scene while "the robot" babbles: it issues motor commands at
random times (a renewal process: a refractory minimum plus an exponential wait), and after each
command its body markers move (a minimum-jerk reach that starts after the efferent-afferent delay).
The scene also holds features that are **not** the robot:

=================  ===========  ===========================================================
kind               self?        what it does
=================  ===========  ===========================================================
``arm``            yes          marker on link ``k``: moves when any joint ``<= k`` is commanded,
                                the reach growing with those joints' target changes
``hand``           yes          end effector: moves after every command, larger reaches (growing
                                with every joint's target change)
``other_robot``    no           a second robot's markers, babbling on *its own* random schedule
                                with the same delay law (autocorrelated, bursty, command-like)
``other_agent``    no           alternates rest / smooth random motion (two-state Markov)
``static``         no           fixed marker
``drift``          no           slow steady drift with slowly turning direction (moves always)
=================  ===========  ===========================================================

**Babbling designs** (``babbling=``, :data:`BABBLING_DESIGNS`): which joints a command sets.

``"subset"`` (default)
    each joint independently with probability :data:`ARM_JOINT_PROBABILITY` (at least one);
``"single"``
    one joint, picked uniformly (the commonest design on real robots: the marker on link 0 then
    moves after one command in ``n_arm``);
``"all"``
    every joint at every command.

A command draws a new target for each joint it sets (uniform on +-:data:`TARGET_RANGE_RAD`); a
marker's reach is ``scale x U(50, 200) px x sum_(j carries it) |target change of j| / (k + 1)``,
so with every joint commanded at once the *sizes* of the reaches still tell which joints carry
a marker (the mean target change is 1 rad, so on average a reach is as long as with one unit per
commanded joint).

Every detection gets Gaussian tracking jitter (s.d. up to 1 px per coordinate) and every feature
loses frames in bursts (dropout rate up to 25%). Frame rate 15-60 fps, duration 60-150 s, unless
given. :func:`synthetic_recording` returns a :class:`~thomas.selfdetect.recording.Recording`
(commands and tracks in the formats of :mod:`thomas.io.tables`) that carries its law and ground
truth; :meth:`SyntheticRecording.redraw` draws a new command schedule from that law (for the
schedule-redraw test).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from thomas.errors import InputError
from thomas.selfdetect.recording import SELF_KINDS, Recording
from thomas.selfdetect.schedule import RenewalLaw, ShiftedExponentialGaps

__all__ = [
    "SELF_KINDS",
    "BABBLING_DESIGNS",
    "DEFAULT_LAW",
    "SyntheticRecording",
    "synthetic_recording",
]

IMAGE_SIZE_PX = (640.0, 480.0)
"""Width and height of the simulated image, pixels."""
FPS_RANGE = (15.0, 60.0)
DURATION_RANGE_S = (60.0, 150.0)
DELAY_RANGE_S = (0.1, 1.0)
"""Range of the robot's efferent-afferent delay (drawn once per recording)."""
DELAY_JITTER_S = 0.03
"""s.d. of the per-movement variation of the delay, seconds."""
REACH_DURATION_RANGE_S = (0.25, 0.6)
REACH_DISTANCE_RANGE_PX = (50.0, 200.0)
JITTER_RANGE_PX = (0.0, 1.0)
DROPOUT_RANGE = (0.0, 0.25)
DROPOUT_BURST_RANGE = (1.0, 4.0)
"""Mean length of a dropout burst, frames."""
DRIFT_SPEED_RANGE_PX_S = (3.0, 60.0)
DRIFT_TURN_RATE_RAD_S = 0.2
AGENT_SPEED_RANGE_PX_S = (80.0, 300.0)
AGENT_MEAN_REST_S = 1.5
AGENT_MEAN_MOVE_S = 0.8
ARM_JOINT_PROBABILITY = 0.6
"""Probability that a ``"subset"`` babbling command moves a given joint."""
BABBLING_DESIGNS = ("subset", "single", "all")
"""Which joints each command sets (module docstring)."""
TARGET_RANGE_RAD = 1.5
"""Joint targets are drawn uniformly on [-TARGET_RANGE_RAD, TARGET_RANGE_RAD]."""


DEFAULT_LAW = ShiftedExponentialGaps(0.5, 1.0)
"""The default schedule law: gaps 0.5 s + Exp(1 s), drawn with a random phase (the scene's robots
were babbling before the recording started; :meth:`RenewalLaw.draw`)."""


@dataclass(kw_only=True)
class SyntheticRecording(Recording):
    """A generated :class:`~thomas.selfdetect.recording.Recording` with its generator's parameters.

    Attributes
    ----------
    commands, tracks, law, truth, joints
        As :class:`~thomas.selfdetect.recording.Recording`: ``truth`` maps a feature to its kind
        (module docstring), ``joints`` to the joints that move it (``j0 .. jk`` for ``arm{k}``,
        every joint for the hand, none for the rest), ``law`` is the law the robot's command
        times were drawn from.
    fps : float
    duration_s : float
    delay_s : float
        The robot's efferent-afferent delay, seconds.
    jitter_px : float
        Tracking-jitter s.d., pixels.
    babbling : str
        Which joints each command set (:data:`BABBLING_DESIGNS`).
    random_phase : bool
        Whether the schedules were drawn with a random phase.
    """

    fps: float
    duration_s: float
    delay_s: float
    jitter_px: float
    babbling: str = "subset"
    random_phase: bool = False

    def redraw(self, rng: np.random.Generator) -> np.ndarray:
        """A fresh command schedule (seconds) over the recording's duration, from its law, drawn
        as the real one was."""
        return self.law.draw(self.duration_s, rng, random_phase=self.random_phase)


def synthetic_recording(
    seed: int | np.random.Generator | None = None,
    *,
    duration_s: float | None = None,
    fps: float | None = None,
    n_arm: int = 3,
    n_hand: int = 1,
    n_other_robot: int = 3,
    n_other_agent: int = 1,
    n_static: int = 2,
    n_drift: int = 2,
    jitter_px: float | None = None,
    max_dropout: float = DROPOUT_RANGE[1],
    delay_s: float | None = None,
    law: RenewalLaw | None = None,
    babbling: str = "subset",
    random_phase: bool | None = None,
) -> SyntheticRecording:
    """Generate one recording.

    Parameters
    ----------
    seed : int or numpy.random.Generator, optional
    duration_s, fps : float, optional
        Drawn uniformly from 60-150 s and 15-60 fps when not given.
    n_arm, n_hand : int
        Self features (set both to 0 for a recording with no self features).
    n_other_robot, n_other_agent, n_static, n_drift : int
        Features that are not self.
    jitter_px : float, optional
        Tracking jitter s.d. per coordinate, pixels; drawn from 0-1 px when not given.
    max_dropout : float
        Each feature's dropout rate is drawn from ``[0, max_dropout]``.
    delay_s : float, optional
        Efferent-afferent delay; drawn from 0.1-1 s when not given.
    law : RenewalLaw, optional
        Command-time law (default :data:`DEFAULT_LAW`; e.g.
        :class:`~thomas.selfdetect.schedule.UniformGaps` for the simulated world's 0.8-2.5 s
        gaps); the other robots use the same law.
    babbling : {"subset", "single", "all"}
        Which joints each command sets (module docstring).
    random_phase : bool, optional
        Draw the schedules as if they had started before the recording
        (:meth:`~thomas.selfdetect.schedule.RenewalLaw.draw`); default: yes without ``law``,
        no for a law given (so every seed gives the recording of earlier
        versions).

    Returns
    -------
    SyntheticRecording
    """
    if babbling not in BABBLING_DESIGNS:
        raise InputError(f"unknown babbling design {babbling!r}; choose one of {', '.join(BABBLING_DESIGNS)}",
                         option="babbling")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    duration_s = float(duration_s if duration_s is not None else rng.uniform(*DURATION_RANGE_S))
    fps = float(fps if fps is not None else rng.uniform(*FPS_RANGE))
    jitter = float(jitter_px if jitter_px is not None else rng.uniform(*JITTER_RANGE_PX))
    delay = float(delay_s if delay_s is not None else rng.uniform(*DELAY_RANGE_S))
    if random_phase is None:
        random_phase = law is None
    law = DEFAULT_LAW if law is None else law
    if not isinstance(law, RenewalLaw):
        raise InputError(f"must be a RenewalLaw (thomas.selfdetect.schedule), got {law!r}", option="law")
    times = np.arange(0.0, duration_s, 1.0 / fps)

    n_joints = max(n_arm, 1)
    command_times = law.draw(duration_s, rng, random_phase=random_phase)
    joint_sets = _joint_subsets(len(command_times), n_joints, rng, babbling)
    targets = np.where(joint_sets, rng.uniform(-TARGET_RANGE_RAD, TARGET_RANGE_RAD, size=joint_sets.shape), np.nan)
    rows = [(float(c), f"j{j}", float(targets[i, j])) for i, c in enumerate(command_times)
            for j in np.flatnonzero(joint_sets[i])]
    commands = pd.DataFrame(rows, columns=["t", "joint", "target"])
    change = _target_changes(targets)  # (C, J) rad, 0 where not commanded

    paths: dict[str, np.ndarray] = {}
    truth: dict[str, str] = {}
    joint_truth: dict[str, tuple[str, ...]] = {}
    for k in range(n_arm):
        # a marker on link k moves with joints 0..k; each commanded one adds to the reach
        carried = change[:, : k + 1].sum(axis=1)
        moves = joint_sets[:, : k + 1].any(axis=1)
        scale = (k + 1) / (n_arm + 1)
        paths[f"arm{k}"] = _babbling_path(
            times, command_times[moves], delay, scale, rng, reach_factor=carried[moves] / (k + 1)
        )
        truth[f"arm{k}"] = "arm"
        joint_truth[f"arm{k}"] = tuple(f"j{j}" for j in range(k + 1))
    for k in range(n_hand):
        carried = change.sum(axis=1)
        paths[f"hand{k}"] = _babbling_path(
            times, command_times, delay, 1.2, rng, reach_factor=carried / n_joints
        )
        truth[f"hand{k}"] = "hand"
        joint_truth[f"hand{k}"] = tuple(f"j{j}" for j in range(n_joints))
    robots = int(np.ceil(n_other_robot / 2)) if n_other_robot else 0
    other_schedules = [law.draw(duration_s, rng, random_phase=random_phase) for _ in range(robots)]
    for k in range(n_other_robot):
        own = other_schedules[k % robots]
        paths[f"robot2_{k}"] = _babbling_path(times, own, delay, rng.uniform(0.5, 1.2), rng)
        truth[f"robot2_{k}"] = "other_robot"
    for k in range(n_other_agent):
        paths[f"agent{k}"] = _agent_path(times, rng)
        truth[f"agent{k}"] = "other_agent"
    for k in range(n_static):
        start = rng.uniform(0, 1, size=2) * IMAGE_SIZE_PX
        paths[f"static{k}"] = np.broadcast_to(start, (len(times), 2)).copy()
        truth[f"static{k}"] = "static"
    for k in range(n_drift):
        paths[f"drift{k}"] = _drift_path(times, rng)
        truth[f"drift{k}"] = "drift"

    frames = []
    for name, path in paths.items():
        seen = ~_dropouts(len(times), rng.uniform(0.0, max_dropout), rng)
        noisy = path[seen] + rng.normal(0.0, jitter, size=(int(seen.sum()), 2)) if jitter > 0 else path[seen]
        frames.append(
            pd.DataFrame({"t": times[seen], "feature": name, "x": noisy[:, 0], "y": noisy[:, 1]})
        )
    tracks = pd.concat(frames, ignore_index=True).sort_values(["t", "feature"], kind="stable")
    return SyntheticRecording(
        commands=commands,
        tracks=tracks.reset_index(drop=True),
        truth=truth,
        fps=fps,
        duration_s=duration_s,
        delay_s=delay,
        jitter_px=jitter,
        law=law,
        random_phase=bool(random_phase),
        joints={name: joint_truth.get(name, ()) for name in truth},
        babbling=babbling,
    )


def _joint_subsets(n_commands: int, n_joints: int, rng: np.random.Generator, design: str = "subset") -> np.ndarray:
    """Which joints each command moves, shape (n_commands, n_joints); never empty."""
    if design == "all":
        return np.ones((n_commands, n_joints), dtype=bool)
    if design == "single":
        subsets = np.zeros((n_commands, n_joints), dtype=bool)
        subsets[np.arange(n_commands), rng.integers(0, n_joints, size=n_commands)] = True
        return subsets
    subsets = rng.random((n_commands, n_joints)) < ARM_JOINT_PROBABILITY
    empty = ~subsets.any(axis=1)
    subsets[empty, rng.integers(0, n_joints, size=int(empty.sum()))] = True
    return subsets


def _target_changes(targets: np.ndarray) -> np.ndarray:
    """``|target - previous target|`` of each joint at each command (rad, shape (C, J)).

    NaN targets (joint not commanded) give 0; every joint starts at 0 rad.
    """
    commanded = np.isfinite(targets)
    held = pd.DataFrame(targets).ffill().fillna(0.0).to_numpy()
    previous = np.vstack([np.zeros((1, targets.shape[1])), held[:-1]])
    return np.where(commanded, np.abs(np.where(commanded, targets, 0.0) - previous), 0.0)


def _minimum_jerk(phase: np.ndarray) -> np.ndarray:
    phase = np.clip(phase, 0.0, 1.0)
    return phase**3 * (10.0 - 15.0 * phase + 6.0 * phase**2)


def _babbling_path(
    times: np.ndarray,
    command_times: np.ndarray,
    delay_s: float,
    scale: float,
    rng: np.random.Generator,
    reach_factor: np.ndarray | None = None,
) -> np.ndarray:
    """Positions (N, 2) of a marker that reaches to a new point after each command (+ delay).

    ``reach_factor`` (one per command) scales each reach (e.g. the share of the joints that carry
    the marker commanded by that command).
    """
    width, height = IMAGE_SIZE_PX
    home = rng.uniform([0.2 * width, 0.2 * height], [0.8 * width, 0.8 * height])
    n = len(command_times)
    starts = command_times + np.maximum(0.02, delay_s + rng.normal(0.0, DELAY_JITTER_S, size=n))
    order = np.argsort(starts, kind="stable")
    starts = starts[order]
    durations = rng.uniform(*REACH_DURATION_RANGE_S, size=n)
    distances = scale * rng.uniform(*REACH_DISTANCE_RANGE_PX, size=n)
    if reach_factor is not None:
        distances = distances * np.asarray(reach_factor, dtype=np.float64)
    angles = rng.uniform(0.0, 2 * np.pi, size=n)
    positions = np.broadcast_to(home, (len(times), 2)).copy()
    current = home.copy()
    for i in range(n):
        end = starts[i + 1] if i + 1 < n else np.inf
        step = distances[i] * np.array([np.cos(angles[i]), np.sin(angles[i])])
        target = current + step
        # stay in the image: reflect the reach back towards the home point when it leaves
        outside = (target < 0) | (target > np.array(IMAGE_SIZE_PX))
        target = np.where(outside, current - step, target)
        in_segment = (times >= starts[i]) & (times < end)
        phase = (times[in_segment] - starts[i]) / durations[i]
        positions[in_segment] = current + (target - current) * _minimum_jerk(phase)[:, None]
        reached = _minimum_jerk(np.array([(min(end, starts[i] + durations[i]) - starts[i]) / durations[i]]))[0]
        current = current + (target - current) * reached
        positions[times >= end] = current
    return positions


def _agent_path(times: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """An agent alternating rest and smooth motion (bursty, autocorrelated)."""
    dt = np.diff(times, prepend=times[0])
    position = rng.uniform(0.2, 0.8, size=2) * IMAGE_SIZE_PX
    speed = rng.uniform(*AGENT_SPEED_RANGE_PX_S)
    moving = False
    heading = rng.uniform(0, 2 * np.pi)
    out = np.empty((len(times), 2))
    for i, step in enumerate(dt):
        rate = 1.0 / (AGENT_MEAN_MOVE_S if moving else AGENT_MEAN_REST_S)
        if rng.random() < 1.0 - np.exp(-rate * step):
            moving = not moving
        if moving:
            heading += rng.normal(0.0, 2.0 * np.sqrt(step))
            position = position + speed * step * np.array([np.cos(heading), np.sin(heading)])
            position = np.clip(position, 0.0, IMAGE_SIZE_PX)
        out[i] = position
    return out


def _drift_path(times: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A marker drifting slowly and steadily, its direction turning slowly."""
    speed = rng.uniform(*DRIFT_SPEED_RANGE_PX_S)
    dt = np.diff(times, prepend=times[0])
    heading = rng.uniform(0, 2 * np.pi) + np.cumsum(rng.normal(0.0, DRIFT_TURN_RATE_RAD_S * np.sqrt(dt)))
    velocity = speed * np.stack([np.cos(heading), np.sin(heading)], axis=1)
    start = rng.uniform(0.2, 0.8, size=2) * IMAGE_SIZE_PX
    return start + np.cumsum(velocity * dt[:, None], axis=0)


def _dropouts(n: int, rate: float, rng: np.random.Generator) -> np.ndarray:
    """Bursty missing-frame mask (True = missing) with stationary rate ``rate``."""
    if rate <= 0:
        return np.zeros(n, dtype=bool)
    burst = rng.uniform(*DROPOUT_BURST_RANGE)
    leave = 1.0 / burst
    enter = rate * leave / (1.0 - rate)
    draws = rng.random(n)
    out = np.empty(n, dtype=bool)
    state = rng.random() < rate
    for i in range(n):
        state = (draws[i] >= leave) if state else (draws[i] < enter)
        out[i] = state
    return out
