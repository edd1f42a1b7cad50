"""Active babbling: the evidence per (feature, joint), the policy's choices, the block structure."""

import numpy as np
import pytest
from scipy import stats

from thomas.sim.active_babbling import (
    EFFECT_GRID,
    EFFECT_SHARE,
    EXPLORATION_SHARE,
    TARGET_BINS,
    ActiveBabbler,
    BabblingPolicy,
    EvidencePolicy,
    ResponseEvidence,
    make_policy,
)
from thomas.sim.babbling import draw_command_times

N_JOINTS = 5
LOW, HIGH = np.full(N_JOINTS, -1.0), np.full(N_JOINTS, 1.0)
FPS = 30.0


def _feed(evidence, joint, moving, seen, t0, window=1.0):
    """A command of ``joint`` at t0 + 0.5 s, preceded by a rest; ``moving``/``seen``: feature -> bool."""
    frames = np.arange(t0, t0 + 0.5 + window + 0.2, 1.0 / FPS)
    t_command = t0 + 0.5
    rng = np.random.default_rng(int(t0 * 1000))
    commanded = False
    for t in frames:
        if not commanded and t >= t_command:
            evidence.command(t, joint)
            commanded = True
        detections = {}
        for name in seen:
            if not seen[name]:
                continue
            shift = 40.0 * min(1.0, max(0.0, t - t_command)) if moving[name] else 0.0
            detections[name] = (100.0 + shift + rng.normal(0, 0.3), 200.0 + rng.normal(0, 0.3))
        evidence.observe(t, detections)
    return frames[-1] + 1.0 / FPS


def test_log_ratio_is_the_binomial_mixture_against_the_base_rate():
    evidence = ResponseEvidence(N_JOINTS, window_s=0.4)
    t = 0.0
    # a still feature "s", and "x" that moves after commands of joint 0 only
    for repeat in range(3):
        for joint in range(N_JOINTS):
            t = _feed(evidence, joint, {"s": False, "x": joint == 0}, {"s": True, "x": True}, t, window=0.4)
    ratio = evidence.log_ratio()
    trials, moves = evidence.trials, evidence.moves
    q = evidence.base_rates()
    for k, name in enumerate(evidence.features):
        for j in range(N_JOINTS):
            n, m = int(trials[k, j]), int(moves[k, j])
            share = EFFECT_SHARE + (1 - EFFECT_SHARE) * (np.arange(EFFECT_GRID) + 0.5) / EFFECT_GRID
            p = q[k] + (1 - q[k]) * share
            oracle = np.log(stats.binom.pmf(m, n, p).mean()) - np.log(stats.binom.pmf(m, n, q[k]))
            assert ratio[k, j] == pytest.approx(oracle, rel=1e-9, abs=1e-9)
    x = evidence.features.index("x")
    assert trials[x].tolist() == [3.0] * N_JOINTS
    assert moves[x].tolist() == [3.0, 0.0, 0.0, 0.0, 0.0]
    assert ratio[x, 0] > 5 and (ratio[x, 1:] < -2).all()
    # rest windows: every command after a rest gave a base-rate trial, none moved
    s = evidence.features.index("s")
    assert evidence.rest_trials[s] == 3 * N_JOINTS and evidence.rest_moves[s] == 0


def _drift_oracle(evidence, k=0, j=0):
    """P(H1) KL(p1 || q) and P(H0) KL(q || p1) of pair (k, j), from scipy."""
    q = evidence.base_rates()[k]
    share = EFFECT_SHARE + (1 - EFFECT_SHARE) * (np.arange(EFFECT_GRID) + 0.5) / EFFECT_GRID
    p = q + (1 - q) * share
    weights = stats.binom.pmf(int(evidence.moves[k, j]), int(evidence.trials[k, j]), p)
    p1 = (weights * p).sum() / weights.sum()
    posterior = 1 / (1 + np.exp(-evidence.log_ratio()[k, j]))
    return (posterior * stats.entropy([p1, 1 - p1], [q, 1 - q]),
            (1 - posterior) * stats.entropy([q, 1 - q], [p1, 1 - p1]))


def test_value_is_the_expected_drift_of_the_log_ratio():
    from thomas.sim.active_babbling import DECIDED_LOG_RATIO, SELF_LOG_RATIO

    evidence = ResponseEvidence(1, window_s=0.4)
    t = _feed(evidence, 0, {"x": True}, {"x": True}, 0.0, window=0.4)
    assert evidence.log_ratio()[0, 0] < DECIDED_LOG_RATIO  # undecided: both drifts count
    assert evidence.value()[0] == pytest.approx(sum(_drift_oracle(evidence)), rel=1e-9)
    while evidence.log_ratio()[0, 0] < DECIDED_LOG_RATIO:
        t = _feed(evidence, 0, {"x": True}, {"x": True}, t, window=0.4)
    # decided, but x not yet surely self: only the drift towards H1 counts
    assert evidence.log_ratio()[0, 0] < SELF_LOG_RATIO
    assert evidence.value()[0] == pytest.approx(_drift_oracle(evidence)[0], rel=1e-9)
    while evidence.log_ratio()[0, 0] < SELF_LOG_RATIO:
        t = _feed(evidence, 0, {"x": True}, {"x": True}, t, window=0.4)
    assert evidence.value()[0] == 0.0
    # a feature that never moves: decided against every joint, nothing to learn
    still = ResponseEvidence(1, window_s=0.4)
    t = 0.0
    for _ in range(12):
        t = _feed(still, 0, {"s": False}, {"s": True}, t, window=0.4)
    assert still.log_ratio()[0, 0] <= -DECIDED_LOG_RATIO and still.value()[0] == 0.0


def test_the_policy_commands_the_joint_whose_pair_is_undecided():
    """Known answer: feature x is seen in the windows of joints 1..4 (it never moves there) but
    not in those of joint 0; a second feature never moves. Only (x, joint 0) is undecided, so the
    plan puts all but the exploration share on joint 0; it stays there while x, seen moving after
    joint 0, is not yet surely self, and once it is nothing is left to learn: the plan is uniform."""
    from thomas.sim.active_babbling import SELF_LOG_RATIO

    evidence = ResponseEvidence(N_JOINTS, window_s=0.4)
    t = 0.0
    for repeat in range(10):
        for joint in range(N_JOINTS):
            t = _feed(evidence, joint, {"x": False, "s": False}, {"x": joint != 0, "s": True}, t, window=0.4)
    expected = np.full(N_JOINTS, EXPLORATION_SHARE / N_JOINTS)
    expected[0] += 1 - EXPLORATION_SHARE
    # (x, 1..4) are decided against, but x is not settled: their drift towards H1 still counts,
    # at posterior ~exp(-9) (below 1e-3 of the choice)
    np.testing.assert_allclose(EvidencePolicy().probabilities(evidence), expected, atol=1e-3)
    x = evidence.features.index("x")
    for repeat in range(4):
        t = _feed(evidence, 0, {"x": True, "s": False}, {"x": True, "s": True}, t, window=0.4)
    assert evidence.log_ratio()[x, 0] < SELF_LOG_RATIO
    np.testing.assert_allclose(EvidencePolicy().probabilities(evidence), expected, atol=1e-3)
    while evidence.log_ratio()[x, 0] < SELF_LOG_RATIO:
        t = _feed(evidence, 0, {"x": True, "s": False}, {"x": True, "s": True}, t, window=0.4)
    np.testing.assert_allclose(EvidencePolicy().probabilities(evidence), np.full(N_JOINTS, 1 / N_JOINTS))


class _Cycling(BabblingPolicy):
    """Plan b puts all its mass on joint b mod J (to see which plan each command drew from)."""

    name = "cycling"

    def __init__(self):
        self.calls = 0

    def probabilities(self, evidence):
        out = np.zeros(evidence.n_joints)
        out[self.calls % evidence.n_joints] = 1.0
        self.calls += 1
        return out


def _babble(babbler, duration_s, body):
    """Step a babbler on the frame grid; ``body(reference) -> detections``."""
    joints = []
    for t in np.arange(0.0, duration_s, 1.0 / FPS):
        for _, joint, _ in babbler.update(t):
            joints.append(babbler.joints.index(joint))
        babbler.observe(t, body(babbler.reference(t)))
    return np.array(joints)


def test_plans_change_only_at_the_gap_permutation_anchors():
    times = draw_command_times(120.0, np.random.default_rng(0))
    babbler = ActiveBabbler(times, LOW, HIGH, np.random.default_rng(1), np.zeros(N_JOINTS),
                            policy_rng=np.random.default_rng(2), policy=_Cycling(), joints=tuple("abcde"),
                            block_gaps=5, first_block_gaps=1)
    joints = _babble(babbler, 120.0, lambda q: {"x": (100 * q[0], 0.0)})
    issued = times[times < 120.0 - 1 / FPS]
    anchors = [0] + list(range(1, issued.size, 5))
    assert [t for t, _ in babbler.plans] == pytest.approx(list(issued[anchors]), abs=1 / FPS)
    # command 0 draws uniformly (no plan yet); command 1 from plan 0; block b (commands 5b-3 .. 5b+1) from plan b
    assert joints[1] == 0
    for b in range(1, len(anchors)):
        block = joints[anchors[b] + 1: anchors[b] + 6]
        assert (block == b % N_JOINTS).all(), (b, block)


def _sight_body(rng):
    """Feature x on joint 0's link, seen only while joint 0 is in the lowest fifth of its range;
    feature y on the last link (every joint moves it), always seen."""

    def body(q):
        detections = {"y": (300 + 60 * q.sum() + rng.normal(0, 0.3), 200 + rng.normal(0, 0.3))}
        if q[0] < LOW[0] + (HIGH[0] - LOW[0]) / TARGET_BINS:
            detections["x"] = (100 + 200 * q[0] + rng.normal(0, 0.3), 100 + rng.normal(0, 0.3))
        return detections

    return body


def _x_decided_s(babbler, body, duration_s, fps=10.0):
    """When every pair of feature x is decided (inf if never), checked every second."""
    from thomas.sim.active_babbling import DECIDED_LOG_RATIO

    for t in np.arange(0.0, duration_s, 1.0 / fps):
        babbler.update(t)
        babbler.observe(t, body(babbler.reference(t)))
        evidence = babbler.evidence
        if "x" in evidence.features and round(t * fps) % round(fps) == 0:
            if (np.abs(evidence.log_ratio()[evidence.features.index("x")]) >= DECIDED_LOG_RATIO).all():
                return t
    return np.inf


@pytest.mark.slow
def test_targets_go_where_the_undecided_feature_is_seen():
    """Known answer: x is seen only in joint 0's lowest bin, so an active babbler that chooses its
    targets holds joint 0 there while x is undecided, and decides every pair of x sooner than with
    uniform targets (paired over seeds: same schedule, same joint draws)."""
    decided = {False: [], True: []}
    for seed in range(4):
        times = draw_command_times(300.0, np.random.default_rng(seed))
        for choose in (False, True):
            babbler = ActiveBabbler(times, LOW, HIGH, np.random.default_rng(10 + seed), np.zeros(N_JOINTS),
                                    policy_rng=np.random.default_rng(20 + seed), joints=tuple("abcde"),
                                    choose_targets=choose)
            decided[choose].append(_x_decided_s(babbler, _sight_body(np.random.default_rng(30 + seed)), 300.0))
    assert all(a <= r for a, r in zip(decided[True], decided[False])), decided
    assert sum(a < r for a, r in zip(decided[True], decided[False])) >= 3, decided
    assert np.median(decided[True]) < 0.6 * np.median(decided[False]), decided


def test_policy_registry_and_checks():
    assert make_policy("evidence").name == "evidence"
    assert make_policy("uniform").probabilities(ResponseEvidence(4)).tolist() == [0.25] * 4
    with pytest.raises(ValueError, match="unknown babbling policy"):
        make_policy("greedy")
    with pytest.raises(ValueError, match="exploration"):
        EvidencePolicy(exploration=1.5)
    with pytest.raises(ValueError, match="joint must be"):
        ResponseEvidence(2).command(0.0, 2)


@pytest.fixture(scope="module")
def runs():
    pytest.importorskip("mujoco")
    from thomas.experiments.babbling import record_babbling

    return {b: record_babbling(20.0, 30.0, seed=5, tracking="projected", babbling=b) for b in ("single", "active")}


def test_active_recording_pairs_with_random_babbling(runs):
    """Same seed: the same command times (the schedule is not chosen), one joint per command, and
    every target inside the babbling box."""
    from thomas.sim.babbling import ROBOT_BABBLE_HIGH, ROBOT_BABBLE_LOW
    from thomas.sim.world import JOINTS

    single, active = runs["single"].commands, runs["active"].commands
    np.testing.assert_array_equal(single["t"].to_numpy(), active["t"].to_numpy())
    assert active.groupby("t").size().eq(1).all()
    low = dict(zip(JOINTS, ROBOT_BABBLE_LOW))
    high = dict(zip(JOINTS, ROBOT_BABBLE_HIGH))
    assert all(low[j] <= v <= high[j] for j, v in zip(active["joint"], active["target"]))
    assert runs["active"].tracks.equals(runs["active"].tracks.sort_values(["t"], kind="stable"))


def _null_recording(seed, duration_s=60.0, fps=15.0):
    """An active babbler on a body with one self feature (moved by joint 0) and three features
    that move in bursts on their own schedule (independent of the commands: the null)."""
    import pandas as pd

    rng = np.random.default_rng(seed)
    times = draw_command_times(duration_s, rng)
    babbler = ActiveBabbler(times, LOW, HIGH, np.random.default_rng(rng.integers(2**31)), np.zeros(N_JOINTS),
                            policy_rng=np.random.default_rng(rng.integers(2**31)), joints=tuple("abcde"))
    position = np.array([[100.0, 100.0], [300.0, 100.0], [500.0, 100.0]])
    velocity = np.zeros((3, 2))
    moving = np.zeros(3, dtype=bool)
    commands, tracks = [], []
    for t in np.arange(0.0, duration_s, 1.0 / fps):
        commands += babbler.update(t)
        q = babbler.reference(t)
        moving ^= rng.random(3) < np.where(moving, 1.0 / (0.8 * fps), 1.0 / (2.0 * fps))  # bursts ~0.8 s, rests ~2 s
        velocity = np.where(moving[:, None], 0.8 * velocity + rng.normal(0.0, 20.0, (3, 2)), 0.0)
        position = position + velocity / fps
        seen = {"self": (300.0 + 80.0 * q[0] + rng.normal(0, 0.3), 300.0 + rng.normal(0, 0.3))}
        seen.update({f"null{k}": (position[k, 0] + rng.normal(0, 0.3), position[k, 1] + rng.normal(0, 0.3))
                     for k in range(3)})
        babbler.observe(t, seen)
        tracks += [(t, name, x, y) for name, (x, y) in seen.items()]
    return pd.DataFrame(commands, columns=["t", "joint", "target"]), pd.DataFrame(tracks, columns=["t", "feature", "x", "y"])


@pytest.mark.slow
def test_gap_permutation_stays_within_alpha_on_active_recordings():
    """The null features' motion feeds the policy's choices (their pairs look undecided), yet the
    plan is fixed within each block of the test, so a null feature is declared self in at most
    alpha of the recordings (binomial bound), while the self feature is found (power)."""
    from thomas.selfdetect import SelfDetector

    n, alpha = 60, 0.05
    false, found = 0, 0
    for seed in range(n):
        commands, tracks = _null_recording(1000 + seed)
        results = SelfDetector(test="gap-permutation", alpha=alpha, seed=seed).fit(commands, tracks).results_
        false += any(r.decision == "self" for r in results if r.feature != "self")
        found += any(r.decision == "self" for r in results if r.feature == "self")
    assert stats.binom.sf(false - 1, n, alpha) > 0.01, false  # not more false selves than alpha allows
    assert found >= 0.9 * n, found


def test_babble_active_on_the_command_line(tmp_path):
    """``thomas babble --babbling active`` records one joint per command; an unknown design is
    one error line naming the option, exit 2, nothing written."""
    import json

    from typer.testing import CliRunner

    from thomas.cli import app

    runner = CliRunner()
    refused = runner.invoke(app, ["babble", "--babbling", "greedy", "--out", str(tmp_path / "no")])
    assert refused.exit_code == 2
    assert "--babbling" in refused.output and "active" in refused.output
    assert not (tmp_path / "no").exists()
    pytest.importorskip("mujoco")
    pytest.importorskip("mcap")
    out = tmp_path / "active"
    result = runner.invoke(app, ["babble", "--duration", "10", "--seed", "2", "--tracking", "projected",
                                 "--babbling", "active", "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    payload = json.loads(result.stdout[result.stdout.index("{"):])
    assert {f["feature"] for f in payload["features"]} <= set(payload["truth"])
    import pandas as pd

    commands = pd.read_csv(out / "commands.csv")
    assert commands.groupby("t").size().eq(1).all() and len(commands) > 3
