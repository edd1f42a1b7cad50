"""Active babbling: the robot commands the joint it expects to learn the most about its body from.

Random single-joint babbling (:class:`thomas.sim.babbling.Babbler`, ``babbling="single"``) picks
each command's joint uniformly. An active babbler picks it from its own evidence so far: which of
the features it tracks move after commands of which joint. The St. Thomas principle applied to
the body: act where the remaining uncertainty about "which features are me, and which joints
move them" is largest.

**Evidence per (feature, joint) pair** (:class:`ResponseEvidence`). After each command of joint
``j`` the robot looks at the *response window* ``[t_c, t_c + window_s)`` (cut at the next
command) and notes, per feature, whether its net displacement over the window exceeds its
movement threshold (``y = 1``). Before a command that follows a long enough rest it looks at the
*rest window* ``[t_c - window_s, t_c)`` the same way: the feature's base rate ``q_f`` of moving
with no command of the robot under way (Beta(1, 1) prior, posterior mean). For the pair two
hypotheses:

* ``H0``: joint ``j`` does not move feature ``f``: ``y ~ Bernoulli(q_f)``;
* ``H1``: it does: ``y ~ Bernoulli(p)``, ``p`` uniform on ``[q_f + EFFECT_SHARE (1 - q_f), 1]``
  (a joint that carries a feature moves it after most commands), discretised on
  :data:`EFFECT_GRID` points.

With ``n`` response windows and ``k`` moves the log-likelihood ratio is

    Lambda = log mean_g p_g^k (1 - p_g)^(n - k) - [k log q_f + (n - k) log(1 - q_f)]

and ``P(H1 | data) = 1 / (1 + exp(-Lambda))`` (prior odds 1).

**Choice: Chernoff's sequential design of experiments** (H. Chernoff, *Ann. Math. Statist.*
30 (1959) 755-770). One more command of joint ``j`` changes ``Lambda`` of pair ``(f, j)`` by
``KL(p1 || q_f)`` in expectation if ``H1`` holds and by ``-KL(q_f || p1)`` if ``H0`` holds
(``p1`` the posterior mean of ``p`` under ``H1``). The *progress* of a command of ``j`` on pair
``(f, j)`` is that drift, counted while the pair is undecided (``|Lambda| <``
:data:`DECIDED_LOG_RATIO`); its ``H1`` part also while the feature's self-ness is not settled
(its largest ``Lambda`` below :data:`SELF_LOG_RATIO` and above ``-DECIDED_LOG_RATIO``: the
self-detection test needs many more responses than this model to declare a feature, and only
commands of joints that move it give them)::

    progress_fj = P(H1) KL(p1 || q_f) [undecided or unsettled] + P(H0) KL(q_f || p1) [undecided]
    v_j = sum_f progress_fj

Decided pairs of settled features, and features that never move, add nothing; a joint with
nothing left adds nothing and is commanded only by the exploration share. The policy
(:class:`EvidencePolicy`) draws the joint with probability ``eps / J + (1 - eps) w_j / sum w``,
``w_j = v_j^beta`` (``eps`` = :data:`EXPLORATION_SHARE`, ``beta`` = :data:`PLAN_SHARPNESS`: a
soft argmax, since a whole block draws from one plan).

**Which target.** A feature can only be learnt from while it is in sight, and whether it is
depends on where the joints are (a marker near the base hides behind the arm in most of its
poses). Each joint's range is cut into :data:`TARGET_BINS` bins, and the evidence counts, per
feature, the frames it was seen in while the joint's goal was in each bin (:meth:`ResponseEvidence.sight`).
A bin's value is the progress still to be made on each feature (summed over all joints: a feature
in sight can be learnt from with every later command) weighted by the chance of seeing it there.
The target is drawn uniformly over the bins worth at least :data:`TARGET_VALUE_SHARE` of the best
one: where sight hardly depends on the joint that is the whole range (moves as large as random
babbling's), where an unsettled feature is seen in one bin only it is that bin; a share
:data:`TARGET_EXPLORATION_SHARE` of targets is uniform over the whole range.

**Validity of the tests on an active recording.** The robot's choices react to what it saw, so
the recording is not the i.i.d. joint sets that the tests' nulls assume unless the choice is
organised around them:

* The *timing* is not chosen: the gaps are the same renewal law as random babbling
  (:func:`thomas.sim.babbling.draw_command_times`), independent of everything seen. The
  schedule-redraw test scores command times only, so it stays exact.
* The *joint* distribution is re-planned only at the anchors of the gap-permutation test's blocks
  (:mod:`thomas.selfdetect.gap_permutation`: commands ``0``, ``F``, ``F + K``, ``F + 2K``, ...),
  from the evidence up to the anchor, and the block's ``K`` commands draw their joints i.i.d. from
  it. Under the null hypothesis (the feature's track does not depend on the commands), given the
  track and everything up to the anchor, the block's joint sets are then i.i.d., so every order is
  equally likely: the gap-permutation test stays exact, at the price of choosing for ``K``
  commands at a time.
* The *target* does not enter the timing tests (gap-permutation, schedule-redraw): under their
  null hypothesis the feature's track does not depend on the commands at all, so they stay exact
  whatever the targets. It does enter the joint test (:mod:`thomas.selfdetect.joints`), whose
  target shuffle assumes joint ``j``'s targets exchangeable across its commands; chosen targets
  are not (they depend on what was seen), so on an active recording that part of the joint test
  is approximate; its binomial test of the commands that set ``j`` alone is unaffected (its null
  rate is an assumption either way). ``choose_targets=False`` keeps uniform targets and the joint
  test exact.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections import deque

import numpy as np

from thomas.selfdetect.gap_permutation import DEFAULT_BLOCK_GAPS, DEFAULT_FIRST_BLOCK_GAPS
from thomas.sim.babbling import MOVE_DURATION_S, Babbler
from thomas.sim.world import JOINTS

__all__ = [
    "BABBLING_POLICIES",
    "ActiveBabbler",
    "BabblingPolicy",
    "EvidencePolicy",
    "ResponseEvidence",
    "UniformPolicy",
    "make_policy",
]

#: Response window after a command (s): the commanded move lasts MOVE_DURATION_S; the servo
#: settles within a few frames more.
RESPONSE_WINDOW_S = MOVE_DURATION_S + 0.2
#: Under H1 the chance of moving is at least q + EFFECT_SHARE (1 - q).
EFFECT_SHARE = 0.5
#: Points of the uniform H1 prior on the moving chance.
EFFECT_GRID = 16
#: A pair is decided once |log-likelihood ratio| reaches this (natural log): about three
#: responses of a still-standing feature, what the joint test needs to name a joint.
DECIDED_LOG_RATIO = 9.0
#: A feature's self-ness is settled once some joint's log-likelihood ratio reaches this: about a
#: dozen responses, roughly what the gap-permutation test needed to declare a marker on the
#: development seeds.
SELF_LOG_RATIO = 40.0
#: Share of each choice drawn uniformly over the joints.
EXPLORATION_SHARE = 0.1
#: Joints are drawn with probability proportional to their value to this power (a soft argmax:
#: a joint twice as valuable is drawn this power of 2 times as often).
PLAN_SHARPNESS = 3.0
#: Moved: net displacement above JITTER_FACTOR x the jitter of a difference of two positions.
JITTER_FACTOR = 4.0
#: ... and above this (pixels), whatever the jitter.
MIN_MOVE_PX = 0.5
#: Second differences kept per feature for its jitter estimate.
JITTER_SAMPLES = 900
#: Until a feature has this many second differences its threshold is MIN_MOVE_PX.
MIN_JITTER_SAMPLES = 20
#: Floor and ceiling of the base rate q (keeps the log-likelihoods finite).
RATE_FLOOR = 1e-3
#: Each joint's babbling range is cut into this many equal bins for the sight statistics.
TARGET_BINS = 5
#: Share of each target drawn uniformly over the joint's whole range.
TARGET_EXPLORATION_SHARE = 0.2
#: The target is drawn uniformly over the bins worth at least this share of the best bin (all
#: of them where sight hardly depends on the joint: a uniform target, a move as large as random
#: babbling's; one bin where an unsettled feature is seen only there).
TARGET_VALUE_SHARE = 0.5


def _kl_bernoulli(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """KL(Bernoulli(a) || Bernoulli(b)) in nats, elementwise."""
    a = np.clip(a, RATE_FLOOR, 1.0 - RATE_FLOOR)
    b = np.clip(b, RATE_FLOOR, 1.0 - RATE_FLOOR)
    return a * np.log(a / b) + (1.0 - a) * np.log((1.0 - a) / (1.0 - b))


class ResponseEvidence:
    """Per (feature, joint) evidence: does the feature move after commands of the joint?

    Feed it the robot's commands (:meth:`command`) and every frame's detections
    (:meth:`observe`), in time order; read :meth:`log_ratio` and :meth:`value` (module docstring).

    Parameters
    ----------
    n_joints : int
        Joints the robot commands (indices ``0 .. n_joints - 1``).
    window_s : float
        Length of the response and rest windows (s).
    low, high : ndarray, shape (n_joints,), optional
        The joints' ranges (rad), for the sight statistics of :meth:`sight` (default: no sight
        statistics).

    Attributes
    ----------
    features : list of str
        Features in order of first sighting (the rows of every array below).
    trials, moves : ndarray, shape (n_features, n_joints)
        Response windows of each joint's commands in which the feature was seen at both ends, and
        those in which it moved.
    rest_trials, rest_moves : ndarray, shape (n_features,)
        The same for the rest windows.
    """

    def __init__(self, n_joints: int, *, window_s: float = RESPONSE_WINDOW_S, low: np.ndarray | None = None,
                 high: np.ndarray | None = None) -> None:
        if n_joints < 1:
            raise ValueError(f"n_joints must be at least 1, got {n_joints}")
        if not window_s > 0:
            raise ValueError(f"window_s must be positive, got {window_s}")
        self.n_joints = int(n_joints)
        self.window_s = float(window_s)
        self.features: list[str] = []
        self.trials = np.zeros((0, self.n_joints))
        self.moves = np.zeros((0, self.n_joints))
        self.rest_trials = np.zeros(0)
        self.rest_moves = np.zeros(0)
        self._frames: deque[tuple[float, dict[str, tuple[float, float]]]] = deque()
        self._pending: list[tuple[float, int, dict[str, tuple[float, float]]]] = []
        self._last_command_s = -math.inf
        self._rows: dict[str, int] = {}
        self._recent: dict[str, list[tuple[int, np.ndarray]]] = {}
        self._second_differences: dict[str, deque[float]] = {}
        self._n_frames = 0
        self.low = None if low is None else np.asarray(low, float)
        self.high = None if high is None else np.asarray(high, float)
        self._bin_frames = np.zeros((self.n_joints, TARGET_BINS))
        self._bin_seen = np.zeros((0, self.n_joints, TARGET_BINS))

    # --- input ---------------------------------------------------------------------------------
    def _index(self, name: str) -> int:
        if name not in self._rows:
            self._rows[name] = len(self.features)
            self.features.append(name)
            self._second_differences[name] = deque(maxlen=JITTER_SAMPLES)
            self.trials = np.vstack([self.trials, np.zeros(self.n_joints)])
            self.moves = np.vstack([self.moves, np.zeros(self.n_joints)])
            self.rest_trials = np.append(self.rest_trials, 0.0)
            self.rest_moves = np.append(self.rest_moves, 0.0)
            self._bin_seen = np.concatenate([self._bin_seen, np.zeros((1, self.n_joints, TARGET_BINS))])
        return self._rows[name]

    def bins(self, goal: np.ndarray) -> np.ndarray:
        """The sight bin of each joint's goal, shape (n_joints,) int."""
        share = (np.asarray(goal, float) - self.low) / (self.high - self.low)
        return np.clip((share * TARGET_BINS).astype(np.int64), 0, TARGET_BINS - 1)

    def observe(self, t_s: float, detections: dict[str, tuple[float, float]], goal: np.ndarray | None = None) -> None:
        """One frame: feature -> (x, y) pixels of the features seen at time ``t_s`` (s), and the
        joints' goal (rad, shape (n_joints,)) while it was filmed (for :meth:`sight`)."""
        positions = {name: (float(x), float(y)) for name, (x, y) in detections.items()}
        if goal is not None and self.low is not None:
            where = self.bins(goal)
            self._bin_frames[np.arange(self.n_joints), where] += 1.0
            for name in positions:
                k = self._index(name)  # before indexing: it may grow the arrays
                self._bin_seen[k, np.arange(self.n_joints), where] += 1.0
        for name, xy in positions.items():
            self._index(name)
            history = self._recent.setdefault(name, [])  # the last three sightings (frame index, position)
            history.append((self._n_frames, np.asarray(xy)))
            del history[:-3]
            if len(history) == 3 and history[0][0] == self._n_frames - 2 and history[1][0] == self._n_frames - 1:
                second = history[2][1] - 2.0 * history[1][1] + history[0][1]
                self._second_differences[name].extend(np.abs(second))
        self._n_frames += 1
        self._frames.append((float(t_s), positions))
        while self._frames and self._frames[0][0] < t_s - 2.0 * self.window_s - 1.0:
            self._frames.popleft()
        still = []
        for t_command, joint, start in self._pending:
            if t_s >= t_command + self.window_s:
                self._resolve(joint, start, positions)
            else:
                still.append((t_command, joint, start))
        self._pending = still

    def command(self, t_s: float, joint: int) -> None:
        """The robot commands ``joint`` at ``t_s`` (s), after the frames up to ``t_s`` were observed."""
        if not 0 <= joint < self.n_joints:
            raise ValueError(f"joint must be in 0..{self.n_joints - 1}, got {joint}")
        latest = self._frames[-1][1] if self._frames else {}
        for _, pending_joint, start in self._pending:  # the window is cut at the next command
            self._resolve(pending_joint, start, latest)
        self._pending = []
        rest_start = t_s - self.window_s
        if self._frames and rest_start >= self._last_command_s + self.window_s and rest_start >= self._frames[0][0]:
            times = np.array([t for t, _ in self._frames])
            before = self._frames[int(np.searchsorted(times, rest_start + 1e-9, side="right")) - 1][1]
            for name, moved in self._moved(before, latest).items():
                k = self._index(name)
                self.rest_trials[k] += 1.0
                self.rest_moves[k] += moved
        self._pending.append((float(t_s), int(joint), dict(latest)))
        self._last_command_s = float(t_s)

    def _threshold_px(self, name: str) -> float:
        sample = self._second_differences[name]
        if len(sample) < MIN_JITTER_SAMPLES:
            return MIN_MOVE_PX
        # |second difference| of i.i.d. jitter sigma: median = 0.6745 sigma sqrt(6)
        sigma = float(np.median(np.fromiter(sample, float))) / (0.6745 * math.sqrt(6.0))
        return max(MIN_MOVE_PX, JITTER_FACTOR * math.sqrt(2.0) * sigma)

    def _moved(self, start: dict, end: dict) -> dict[str, bool]:
        return {name: bool(np.hypot(end[name][0] - xy[0], end[name][1] - xy[1]) > self._threshold_px(name))
                for name, xy in start.items() if name in end}

    def _resolve(self, joint: int, start: dict, end: dict) -> None:
        for name, moved in self._moved(start, end).items():
            k = self._index(name)
            self.trials[k, joint] += 1.0
            self.moves[k, joint] += moved

    # --- evidence ------------------------------------------------------------------------------
    def base_rates(self) -> np.ndarray:
        """Posterior mean of each feature's base rate ``q_f`` of moving, shape (n_features,)."""
        q = (self.rest_moves + 1.0) / (self.rest_trials + 2.0)
        return np.clip(q, RATE_FLOOR, 1.0 - RATE_FLOOR)

    def _grid(self) -> tuple[np.ndarray, np.ndarray]:
        """H1's moving chances (F, G) and the log-likelihood of each grid point (F, J, G)."""
        q = self.base_rates()
        share = EFFECT_SHARE + (1.0 - EFFECT_SHARE) * (np.arange(EFFECT_GRID) + 0.5) / EFFECT_GRID
        p = np.clip(q[:, None] + (1.0 - q[:, None]) * share[None, :], RATE_FLOOR, 1.0 - RATE_FLOOR)
        k, n = self.moves[:, :, None], self.trials[:, :, None]
        loglik = k * np.log(p[:, None, :]) + (n - k) * np.log1p(-p[:, None, :])
        return p, loglik

    def log_ratio(self) -> np.ndarray:
        """Log-likelihood ratio of H1 (the joint moves the feature) against H0, shape (n_features, n_joints)."""
        q = self.base_rates()[:, None]
        _, loglik = self._grid()
        top = loglik.max(axis=2, keepdims=True)
        h1 = top[..., 0] + np.log(np.exp(loglik - top).mean(axis=2))
        h0 = self.moves * np.log(q) + (self.trials - self.moves) * np.log1p(-q)
        return h1 - h0

    def sight(self) -> np.ndarray:
        """Chance of each feature being seen while each joint's goal is in each bin, shape
        (n_features, n_joints, TARGET_BINS) (Beta(1, 1) prior: 1/2 where the joint never was)."""
        frames = np.broadcast_to(self._bin_frames, self._bin_seen.shape)
        return (self._bin_seen + 1.0) / (frames + 2.0)

    def pair_values(self) -> np.ndarray:
        """Expected progress towards a decision of one more command, per pair, shape (n_features, n_joints) (nats)."""
        if not self.features:
            return np.zeros((0, self.n_joints))
        q = self.base_rates()[:, None]
        p, loglik = self._grid()
        weights = np.exp(loglik - loglik.max(axis=2, keepdims=True))
        p1 = (weights * p[:, None, :]).sum(axis=2) / weights.sum(axis=2)
        ratio = self.log_ratio()
        posterior = 1.0 / (1.0 + np.exp(-np.clip(ratio, -50.0, 50.0)))
        undecided = np.abs(ratio) < DECIDED_LOG_RATIO
        best = ratio.max(axis=1, keepdims=True)
        unsettled = (best < SELF_LOG_RATIO) & (best > -DECIDED_LOG_RATIO)  # neither surely self nor surely not
        towards_h1 = posterior * _kl_bernoulli(p1, q)
        towards_h0 = (1.0 - posterior) * _kl_bernoulli(q, p1)
        return np.where(undecided | unsettled, towards_h1, 0.0) + np.where(undecided, towards_h0, 0.0)

    def value(self) -> np.ndarray:
        """Expected progress towards a decision of one more command of each joint, shape (n_joints,) (nats)."""
        return self.pair_values().sum(axis=0)

    def target_value(self, joint: int) -> np.ndarray:
        """Value of holding ``joint`` in each bin of its range, shape (TARGET_BINS,): each feature's
        progress still to be made (summed over all joints: a feature in sight can be learnt from
        with every later command) weighted by the chance of seeing it while the joint is there."""
        values = self.pair_values()
        if not values.size:
            return np.zeros(TARGET_BINS)
        return (values.sum(axis=1)[:, None] * self.sight()[:, joint, :]).sum(axis=0)


class BabblingPolicy(ABC):
    """How a babbler distributes its next commands over its joints."""

    #: Registry name.
    name: str = ""

    @abstractmethod
    def probabilities(self, evidence: ResponseEvidence) -> np.ndarray:
        """Chance of commanding each joint, shape (n_joints,), summing to 1."""


class UniformPolicy(BabblingPolicy):
    """Random babbling: every joint equally often, whatever was seen."""

    name = "uniform"

    def probabilities(self, evidence: ResponseEvidence) -> np.ndarray:
        return np.full(evidence.n_joints, 1.0 / evidence.n_joints)


class EvidencePolicy(BabblingPolicy):
    """Chernoff's design: joints in proportion to the evidence one command is expected to add.

    Parameters
    ----------
    exploration : float
        Share of the choice spread uniformly over the joints, in [0, 1].
    sharpness : float
        Joints in proportion to their value to this power (>= 0; 0: uniform).
    """

    name = "evidence"

    def __init__(self, *, exploration: float = EXPLORATION_SHARE, sharpness: float = PLAN_SHARPNESS) -> None:
        if not 0.0 <= exploration <= 1.0:
            raise ValueError(f"exploration must be in [0, 1], got {exploration}")
        if not sharpness >= 0.0:
            raise ValueError(f"sharpness must be >= 0, got {sharpness}")
        self.exploration = exploration
        self.sharpness = sharpness

    def probabilities(self, evidence: ResponseEvidence) -> np.ndarray:
        value = evidence.value()
        n = evidence.n_joints
        total = float(value.sum())
        if not total > 0:
            return np.full(n, 1.0 / n)
        weight = (value / value.max()) ** self.sharpness
        return self.exploration / n + (1.0 - self.exploration) * weight / weight.sum()


#: Babbling policies by name.
BABBLING_POLICIES: dict[str, type[BabblingPolicy]] = {cls.name: cls for cls in (UniformPolicy, EvidencePolicy)}


def make_policy(policy: str | BabblingPolicy) -> BabblingPolicy:
    """A policy from its registry name (:data:`BABBLING_POLICIES`) or an instance."""
    if isinstance(policy, BabblingPolicy):
        return policy
    if policy not in BABBLING_POLICIES:
        raise ValueError(f"unknown babbling policy {policy!r}; choose one of {', '.join(BABBLING_POLICIES)}")
    return BABBLING_POLICIES[policy]()


class ActiveBabbler(Babbler):
    """A single-joint babbler whose joint choices follow a policy over its own evidence.

    Same schedule, targets and moves as :class:`~thomas.sim.babbling.Babbler` with
    ``babbling="single"``; only which joint a command sets differs. The joint distribution is
    re-planned at the anchors of the gap-permutation blocks and the block's commands draw i.i.d.
    from it (module docstring).

    Parameters
    ----------
    command_times, low, high, rng, start, joints
        As :class:`~thomas.sim.babbling.Babbler`.
    policy_rng : numpy.random.Generator
        Draws the joints (a stream of its own, so the targets are those of the same seed's random babbling).
    policy : str or BabblingPolicy
        ``"evidence"`` (default, :class:`EvidencePolicy`) or ``"uniform"``.
    block_gaps, first_block_gaps : int
        The gap-permutation test's blocks (defaults: the test's own).
    window_s : float
        Response window of the evidence (s).
    choose_targets : bool
        Pick the target's bin from the evidence (default); False: uniform targets, as random babbling.

    Attributes
    ----------
    evidence : ResponseEvidence
    plans : list of (float, ndarray)
        Every re-planning: the anchor command's time (s) and the joint probabilities drawn from.
    """

    def __init__(self, command_times: np.ndarray, low: np.ndarray, high: np.ndarray, rng: np.random.Generator,
                 start: np.ndarray, *, policy_rng: np.random.Generator, policy: str | BabblingPolicy = "evidence",
                 joints: tuple[str, ...] = JOINTS, block_gaps: int = DEFAULT_BLOCK_GAPS,
                 first_block_gaps: int = DEFAULT_FIRST_BLOCK_GAPS, window_s: float = RESPONSE_WINDOW_S,
                 choose_targets: bool = True) -> None:
        super().__init__(command_times, low, high, rng, start, babbling="single", joints=joints)
        if block_gaps < 1 or first_block_gaps < 1:
            raise ValueError(f"block sizes must be at least 1, got {block_gaps}, {first_block_gaps}")
        self.policy = make_policy(policy)
        self.policy_rng = policy_rng
        self.block_gaps = int(block_gaps)
        self.first_block_gaps = int(first_block_gaps)
        self.evidence = ResponseEvidence(len(self.joints), window_s=window_s, low=self.low, high=self.high)
        self.choose_targets = bool(choose_targets)
        self.plans: list[tuple[float, np.ndarray]] = []
        self._probabilities = np.full(len(self.joints), 1.0 / len(self.joints))

    def _is_anchor(self, index: int) -> bool:
        """Whether command ``index`` anchors a block (0, F, F + K, F + 2K, ...)."""
        return index == 0 or (index >= self.first_block_gaps and (index - self.first_block_gaps) % self.block_gaps == 0)

    def next_command(self, t_command: float) -> tuple[np.ndarray, np.ndarray]:
        """Command ``self.next_index``: its joint (one-hot, shape (n_joints,)), drawn from the current
        block's plan, and the new goal (rad): the joint's target drawn uniformly over the bins of
        its range worth at least :data:`TARGET_VALUE_SHARE` of the best one
        (:meth:`ResponseEvidence.target_value`; a share :data:`TARGET_EXPLORATION_SHARE` uniformly
        over the whole range)."""
        index = self.next_index
        n = len(self.joints)
        joint = int(self.policy_rng.choice(n, p=self._probabilities))
        chosen = np.zeros(n, dtype=bool)
        chosen[joint] = True
        goal = self.move.goal.copy()
        goal[joint] = self._target(joint)
        self.evidence.command(t_command, joint)
        if self._is_anchor(index):  # plan the block this command anchors, from the evidence up to now
            self._probabilities = self.policy.probabilities(self.evidence)
            self.plans.append((t_command, self._probabilities.copy()))
        return chosen, goal

    def _target(self, joint: int) -> float:
        low, high = self.low[joint], self.high[joint]
        value = self.evidence.target_value(joint) if self.choose_targets else np.zeros(TARGET_BINS)
        if not value.max(initial=0.0) > 0 or self.rng.random() < TARGET_EXPLORATION_SHARE:
            return float(self.rng.uniform(low, high))
        good = np.flatnonzero(value >= TARGET_VALUE_SHARE * value.max())
        width = (high - low) / TARGET_BINS
        where = int(good[self.rng.integers(good.size)])
        return float(low + width * (where + self.rng.random()))

    def observe(self, t_s: float, detections: dict[str, tuple[float, float]]) -> None:
        """Take in one frame's detections (feature -> (x, y) pixels) at time ``t_s`` (s)."""
        self.evidence.observe(t_s, detections, self.move.goal)
