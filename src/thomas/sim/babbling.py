"""Motor babbling: random joint targets at random times, executed as smooth servo moves.

A *schedule* is a renewal process: the gaps between successive commands are drawn
independently and uniformly from ``[min_gap_s, max_gap_s]`` (the first command comes one
gap after t = 0).  At each command the arm gets new targets for all its joints, a random
subset of them or one of them (:data:`BABBLING_DESIGNS`), drawn uniformly from its babbling box, the other joints keeping their targets, and the
controller moves there along a minimum-jerk
trajectory lasting :data:`MOVE_DURATION_S` (shorter than the smallest gap), then holds
still.  So every marker carried by a joint the command set moves during the first ~0.6 s after
it and is still afterwards: the time-locked structure that gives I(M; D) > 0 for the robot's own
markers.  The second arm babbles the same way on its own, independent schedule (all joints).
"""

from __future__ import annotations

import numpy as np

from thomas.selfdetect.schedule import UniformGaps
from thomas.sim.world import JOINTS

#: Default schedule: command gaps uniform in [MIN_GAP_S, MAX_GAP_S] (s).
MIN_GAP_S, MAX_GAP_S = 0.8, 2.5
#: Babbling designs: which joints a command sets. ``"all"`` (the robot's default): all five;
#: ``"subset"``: each joint independently with probability :data:`SUBSET_JOINT_PROBABILITY` (at
#: least one); ``"single"``: one joint, picked uniformly.
BABBLING_DESIGNS = ("all", "subset", "single")
#: Probability that a ``"subset"`` command sets a given joint.
SUBSET_JOINT_PROBABILITY = 0.6
#: Duration of a commanded move (s); must stay below MIN_GAP_S for the arm to come to rest.
MOVE_DURATION_S = 0.6
#: Babbling boxes (rad), JOINTS order, chosen to keep the markers in the eye_wide view.
ROBOT_BABBLE_LOW = np.array([-0.55, -0.05, 0.25, -0.9, -1.5])
ROBOT_BABBLE_HIGH = np.array([0.55, 0.55, 1.25, 0.9, 1.5])
OTHER_BABBLE_LOW = np.array([-0.5, -0.1, 0.2, -0.9, -1.5])
OTHER_BABBLE_HIGH = np.array([0.5, 0.5, 1.1, 0.9, 1.5])


def draw_command_times(duration_s: float, rng: np.random.Generator, *, min_gap_s: float = MIN_GAP_S,
                       max_gap_s: float = MAX_GAP_S) -> np.ndarray:
    """Command times of one babbling schedule.

    Parameters
    ----------
    duration_s : float
        Length of the recording (s).
    rng : numpy.random.Generator
        Source of randomness.
    min_gap_s, max_gap_s : float
        Gaps between commands are i.i.d. uniform on ``[min_gap_s, max_gap_s]`` (s).

    Returns
    -------
    ndarray, shape (n_commands,)
        Increasing command times in ``(0, duration_s)`` (s), drawn by
        :meth:`UniformGaps.draw <thomas.selfdetect.schedule.RenewalLaw.draw>`.
    """
    if not duration_s > 0:
        raise ValueError(f"duration_s must be positive, got {duration_s}")
    if not 0 < min_gap_s <= max_gap_s:
        raise ValueError(f"need 0 < min_gap_s <= max_gap_s, got {min_gap_s}, {max_gap_s}")
    return UniformGaps(min_gap_s, max_gap_s).draw(duration_s, rng)


class MinJerkMove:
    """Minimum-jerk interpolation from ``start`` to ``goal`` (rad) over ``duration_s``."""

    def __init__(self, start: np.ndarray, goal: np.ndarray, t0_s: float, duration_s: float = MOVE_DURATION_S):
        self.start = np.asarray(start, float).copy()
        self.goal = np.asarray(goal, float).copy()
        self.t0_s = float(t0_s)
        self.duration_s = float(duration_s)

    def __call__(self, t_s: float) -> np.ndarray:
        tau = min(1.0, max(0.0, (t_s - self.t0_s) / self.duration_s))
        if tau >= 1.0:
            return self.goal
        blend = tau ** 3 * (10.0 - 15.0 * tau + 6.0 * tau ** 2)
        return self.start + (self.goal - self.start) * blend


class Babbler:
    """One arm's babbling: a schedule, random targets and the moves executing them.

    Parameters
    ----------
    command_times : ndarray
        When to issue commands (s), increasing.
    low, high : ndarray, shape (n_joints,)
        Babbling box (rad).
    rng : numpy.random.Generator
        Draws the targets.
    start : ndarray, shape (n_joints,)
        Configuration at t = 0 (rad).
    babbling : {"all", "subset", "single"}
        Which joints a command sets (:data:`BABBLING_DESIGNS`); the others keep their goal.
        ``"all"`` (default) draws nothing beyond the targets (the recordings of earlier versions).
    joint_probability : float
        ``"subset"``: each command sets each joint with this probability, independently of the
        others and of the targets (at least one joint: a command that drew none sets one picked
        uniformly).
    joints : tuple of str
        Names of the joints in the issued rows (default: the robot's arm, :data:`~thomas.sim.world.JOINTS`).
    """

    def __init__(self, command_times: np.ndarray, low: np.ndarray, high: np.ndarray,
                 rng: np.random.Generator, start: np.ndarray, *, babbling: str = "all",
                 joint_probability: float = SUBSET_JOINT_PROBABILITY, joints: tuple[str, ...] = JOINTS) -> None:
        if babbling not in BABBLING_DESIGNS:
            raise ValueError(f"unknown babbling {babbling!r}; choose one of {', '.join(BABBLING_DESIGNS)}")
        if not 0.0 < joint_probability <= 1.0:
            raise ValueError(f"joint_probability must be in (0, 1], got {joint_probability}")
        self.command_times = np.asarray(command_times, float)
        self.low, self.high = np.asarray(low, float), np.asarray(high, float)
        self.babbling = babbling
        self.joint_probability = float(joint_probability)
        self.joints = tuple(joints)
        if len(self.joints) != len(self.low):
            raise ValueError(f"{len(self.joints)} joint names for a {len(self.low)}-joint babbling box")
        self.rng = rng
        self.move = MinJerkMove(start, start, 0.0)
        self.next_index = 0

    def update(self, t_s: float) -> list[tuple[float, str, float]]:
        """Issue the commands due by ``t_s``; return them as (t, joint, target) rows (set joints only)."""
        issued = []
        while self.next_index < len(self.command_times) and self.command_times[self.next_index] <= t_s:
            t_command = float(self.command_times[self.next_index])
            chosen, goal = self.next_command(t_command)
            self.move = MinJerkMove(self.move(t_command), goal, t_command)
            issued.extend((t_command, joint, float(target))
                          for joint, target, set_ in zip(self.joints, goal, chosen) if set_)
            self.next_index += 1
        return issued

    def next_command(self, t_command: float) -> tuple[np.ndarray, np.ndarray]:
        """The command at ``t_command`` (s): which joints it sets, shape (n_joints,) bool (the design's
        rule), and the new goal, shape (n_joints,) rad (uniform targets for those, the others kept)."""
        drawn = self.rng.uniform(self.low, self.high)
        n = len(self.joints)
        if self.babbling == "single":
            chosen = np.zeros(n, dtype=bool)
            chosen[self.rng.integers(n)] = True
        elif self.babbling == "subset":
            chosen = self.rng.random(n) < self.joint_probability
            if not chosen.any():
                chosen[self.rng.integers(n)] = True
        else:
            chosen = np.ones(n, dtype=bool)
        return chosen, np.where(chosen, drawn, self.move.goal)

    def observe(self, t_s: float, detections: dict[str, tuple[float, float]]) -> None:
        """One frame's detections (feature -> (x, y) pixels) at ``t_s`` (s); random babbling ignores them
        (:class:`thomas.sim.active_babbling.ActiveBabbler` learns from them)."""

    def reference(self, t_s: float) -> np.ndarray:
        """Servo reference (rad) at time ``t_s``."""
        return self.move(t_s)
