"""Motor babbling: schedules, time-locked movement of the robot's markers, recordings."""

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from thomas.experiments.babbling import redraw_command_times
from thomas.sim.babbling import MAX_GAP_S, MIN_GAP_S, MOVE_DURATION_S, draw_command_times


def test_schedule_gaps_follow_the_documented_distribution():
    times = draw_command_times(3000.0, np.random.default_rng(0))
    gaps = np.diff(np.concatenate([[0.0], times]))
    assert gaps.min() >= MIN_GAP_S and gaps.max() <= MAX_GAP_S
    assert stats.kstest(gaps, stats.uniform(MIN_GAP_S, MAX_GAP_S - MIN_GAP_S).cdf).pvalue > 0.01
    redrawn = redraw_command_times(3000.0, 1)
    assert stats.ks_2samp(np.diff(times), np.diff(redrawn)).pvalue > 0.01
    assert MOVE_DURATION_S < MIN_GAP_S
    with pytest.raises(ValueError, match="duration_s must be positive"):
        draw_command_times(-1.0, np.random.default_rng(0))


@pytest.fixture(scope="module")
def run():
    pytest.importorskip("mujoco")
    from thomas.experiments.babbling import record_babbling

    return record_babbling(20.0, 30.0, seed=4, tracking="projected")


def _moved_fraction_by_delay(run, feature, threshold_px=1.5):
    commands = np.unique(run.commands["t"].to_numpy())
    track = run.tracks[run.tracks.feature == feature].sort_values("t")
    t = track["t"].to_numpy()
    consecutive = np.isclose(np.diff(t), 1.0 / run.fps)
    moved = np.hypot(np.diff(track["x"]), np.diff(track["y"]))[consecutive] > threshold_px
    frame_t = t[1:][consecutive]
    last = np.searchsorted(commands, frame_t, side="right") - 1
    delay = np.where(last >= 0, frame_t - commands[np.maximum(last, 0)], np.inf)
    return moved[delay < MOVE_DURATION_S].mean(), moved[delay > MOVE_DURATION_S + 0.1].mean()


def test_recording_contract(run):
    assert list(run.commands.columns) == ["t", "joint", "target"]
    assert list(run.tracks.columns) == ["t", "feature", "x", "y"]
    assert set(run.truth.values()) == {"self", "other", "static"}
    assert sum(r == "self" for r in run.truth.values()) == 7
    assert set(run.commands["joint"]) == {"waist", "shoulder", "elbow", "wrist_pitch", "wrist_roll"}
    assert set(run.tracks["feature"]) <= set(run.truth)
    assert run.tracks["x"].between(0, 640).all() and run.tracks["y"].between(0, 480).all()


def test_self_markers_move_time_locked_others_do_not(run):
    for feature, role in run.truth.items():
        if (run.tracks.feature == feature).sum() < 200:
            continue
        early, late = _moved_fraction_by_delay(run, feature)
        if role == "self":
            assert early - late > 0.15 and late < 0.05, (feature, early, late)
        elif role == "static":
            assert early < 0.05 and late < 0.05, (feature, early, late)
        else:  # the second arm moves on its own schedule, unrelated to the robot's delay
            assert abs(early - late) < 0.35, (feature, early, late)


def test_commands_are_sent_on_frames_by_the_schedule(run):
    """record_babbling steps the env: commands go out at frame times, one per due schedule entry."""
    sent = np.unique(run.commands["t"].to_numpy())
    assert np.allclose(sent * run.fps, np.round(sent * run.fps), atol=1e-9)
    gaps = np.diff(sent)
    assert gaps.min() >= MIN_GAP_S - 1.0 / run.fps and gaps.max() <= MAX_GAP_S + 1.0 / run.fps
    assert (run.commands.groupby("t").size() == 5).all()  # the default sets all five joints


def test_recording_with_joint_subsets_logs_only_the_joints_set():
    pytest.importorskip("mujoco")
    from thomas.experiments.babbling import record_babbling

    subsets = record_babbling(20.0, 30.0, seed=4, tracking="projected", babbling="subset")
    per_command = subsets.commands.groupby("t").size()
    assert per_command.between(1, 5).all() and per_command.min() < 5
    assert set(subsets.commands["joint"]) == {"waist", "shoulder", "elbow", "wrist_pitch", "wrist_roll"}
    # the schedule is the robot's, whatever it sets: the same command times as with all joints
    full = record_babbling(20.0, 30.0, seed=4, tracking="projected", babbling="all")
    np.testing.assert_array_equal(np.unique(subsets.commands["t"]), np.unique(full.commands["t"]))


def test_babbler_sets_a_random_subset_and_keeps_the_other_goals():
    from thomas.sim.babbling import ROBOT_BABBLE_HIGH, ROBOT_BABBLE_LOW, Babbler
    from thomas.sim.world import JOINTS

    probability = 0.6
    times = draw_command_times(4000.0, np.random.default_rng(2))
    start = 0.5 * (ROBOT_BABBLE_LOW + ROBOT_BABBLE_HIGH)
    robot = Babbler(times, ROBOT_BABBLE_LOW, ROBOT_BABBLE_HIGH, np.random.default_rng(3), start,
                    babbling="subset", joint_probability=probability)
    previous = robot.move.goal.copy()
    set_counts = np.zeros(len(JOINTS))
    sizes = []
    for t in times:
        rows = robot.update(t)
        names = [joint for _, joint, _ in rows]
        chosen = np.array([j in names for j in JOINTS])
        assert chosen.any()
        goal = robot.move.goal
        np.testing.assert_array_equal(goal[~chosen], previous[~chosen])  # unset joints keep their goal
        np.testing.assert_allclose([target for _, _, target in rows], goal[chosen])
        set_counts += chosen
        sizes.append(chosen.sum())
        previous = goal.copy()
    # each joint: Bernoulli(0.6) conditioned on "not all five unset" (the empty draw sets one of five)
    p_all_unset = (1 - probability) ** len(JOINTS)
    expected = probability + p_all_unset / len(JOINTS)
    for count in set_counts:
        assert stats.binomtest(int(count), len(times), expected).pvalue > 0.001
    # joints are set independently of each other: subset sizes ~ Binomial(5, 0.6), 0 -> 1
    observed = np.bincount(sizes, minlength=6)[1:]
    probability = stats.binom.pmf(np.arange(1, 6), len(JOINTS), probability)
    probability[0] += p_all_unset
    assert stats.chisquare(observed, probability * len(times)).pvalue > 0.001
    with pytest.raises(ValueError, match="joint_probability"):
        Babbler(times, ROBOT_BABBLE_LOW, ROBOT_BABBLE_HIGH, np.random.default_rng(3), start, joint_probability=0.0)
    with pytest.raises(ValueError, match="unknown babbling"):
        Babbler(times, ROBOT_BABBLE_LOW, ROBOT_BABBLE_HIGH, np.random.default_rng(3), start, babbling="some")


def test_single_joint_babbler_sets_one_uniform_joint_per_command():
    from thomas.sim.babbling import ROBOT_BABBLE_HIGH, ROBOT_BABBLE_LOW, Babbler
    from thomas.sim.world import JOINTS

    times = draw_command_times(3000.0, np.random.default_rng(5))
    start = 0.5 * (ROBOT_BABBLE_LOW + ROBOT_BABBLE_HIGH)
    robot = Babbler(times, ROBOT_BABBLE_LOW, ROBOT_BABBLE_HIGH, np.random.default_rng(6), start, babbling="single")
    previous = robot.move.goal.copy()
    counts = dict.fromkeys(JOINTS, 0)
    for t in times:
        rows = robot.update(t)
        assert len(rows) == 1
        (_, joint, target), = rows
        counts[joint] += 1
        chosen = np.array([j == joint for j in JOINTS])
        np.testing.assert_array_equal(robot.move.goal[~chosen], previous[~chosen])
        assert robot.move.goal[chosen][0] == target
        previous = robot.move.goal.copy()
    # uniform over the five joints (chi-square against n / 5 each)
    assert stats.chisquare(list(counts.values())).pvalue > 0.001


def test_babbler_with_all_joints_draws_as_before():
    from thomas.sim.babbling import ROBOT_BABBLE_HIGH, ROBOT_BABBLE_LOW, Babbler
    from thomas.sim.world import JOINTS

    times = draw_command_times(30.0, np.random.default_rng(2))
    start = 0.5 * (ROBOT_BABBLE_LOW + ROBOT_BABBLE_HIGH)
    robot = Babbler(times, ROBOT_BABBLE_LOW, ROBOT_BABBLE_HIGH, np.random.default_rng(3), start, babbling="all")
    plain = np.random.default_rng(3)  # the targets alone: one uniform draw per command
    for t in times:
        rows = robot.update(t)
        assert [joint for _, joint, _ in rows] == list(JOINTS)
        np.testing.assert_array_equal([target for _, _, target in rows], plain.uniform(ROBOT_BABBLE_LOW, ROBOT_BABBLE_HIGH))


def test_same_seed_same_recording_and_csv(run, tmp_path):
    from thomas.experiments.babbling import record_babbling

    again = record_babbling(20.0, 30.0, seed=4, tracking="projected")
    pd.testing.assert_frame_equal(run.commands, again.commands)
    pd.testing.assert_frame_equal(run.tracks, again.tracks)
    commands_csv, tracks_csv = run.write_csv(tmp_path)
    back = pd.read_csv(tracks_csv)
    assert list(back.columns) == ["t", "feature", "x", "y"]
    assert np.allclose(back["x"], run.tracks["x"], atol=1e-5)
    assert len(pd.read_csv(commands_csv)) == len(run.commands)


def test_image_tracking_and_mcap_export(tmp_path):
    pytest.importorskip("mujoco")
    pytest.importorskip("mcap")
    from thomas.experiments.babbling import record_babbling
    from thomas.io.mcap import read_commands_tracks

    path = tmp_path / "babble.mcap"
    run = record_babbling(3.0, 30.0, seed=1, tracking="image", mcap_path=path)
    assert run.tracks["feature"].nunique() >= 9
    commands, tracks = read_commands_tracks(path)  # the reader returns rows in (t, feature) order

    def canonical(frame, keys):
        return frame.sort_values(keys, kind="stable").reset_index(drop=True)

    pd.testing.assert_frame_equal(canonical(commands, ["t"]), canonical(run.commands, ["t"]))
    pd.testing.assert_frame_equal(canonical(tracks, ["t", "feature"]), canonical(run.tracks, ["t", "feature"]))
    with pytest.raises(ValueError, match="tracking"):
        record_babbling(1.0, tracking="magic")
