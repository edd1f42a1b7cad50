"""Self-detection: variables, detector (batch and stream), tests' calibration, delay, baseline."""

import numpy as np
import pandas as pd
import pytest

from thomas.selfdetect.delay import StoytchevClassifier, efferent_afferent_delay
from scipy.stats import binomtest

from thomas.errors import InputError
from thomas.selfdetect import TESTS, LookSchedule, SelfDetector, make_test
from thomas.selfdetect.estimator import frames_from_tables
from thomas.selfdetect.synthetic import DELAY_JITTER_S, REACH_DISTANCE_RANGE_PX, REACH_DURATION_RANGE_S, synthetic_recording
from thomas.selfdetect.variables import (
    DelayBinning,
    MovementThreshold,
    frame_variables,
    jitter_scale,
    consecutive_frames,
)


def tracks_of(name, t, xy):
    return pd.DataFrame({"t": t, "feature": name, "x": xy[:, 0], "y": xy[:, 1]})


# ------------------------------------------------------------------------------- variables


@pytest.mark.parametrize("sigma", [0.3, 1.0])
def test_jitter_estimate_ignores_steady_drift(sigma):
    rng = np.random.default_rng(0)
    t = np.arange(3000) / 30.0
    drift = np.stack([2.0 * np.arange(3000), 0.5 * np.arange(3000)], axis=1)  # 2 px/frame
    positions = (drift + rng.normal(0, sigma, drift.shape))[None]
    estimate = jitter_scale(positions, consecutive_frames(t))[0]
    assert estimate == pytest.approx(sigma, rel=0.08)


@pytest.mark.parametrize("window_s", [0.0, 0.1, 0.5])
def test_static_jitter_moves_at_the_false_move_rate(window_s):
    # the difference of two independently jittered positions is Rayleigh(sqrt 2 sigma) whatever
    # their distance in frames: the same threshold gives the same false-move rate for any window
    rng = np.random.default_rng(1)
    t = np.arange(20000) / 30.0
    xy = 100 + rng.normal(0, 1.0, size=(t.size, 2))
    variables = frame_variables(
        pd.DataFrame({"t": [0.0]}), tracks_of("s", t, xy), threshold=MovementThreshold(window_s=window_s)
    )
    rate = variables.moved[0, variables.defined[0]].mean()
    assert rate == pytest.approx(0.01, abs=0.004)
    assert 3.8 < variables.threshold_px[0] < 4.8  # ~4.3 px for 1 px jitter


def test_no_differencing_across_gaps():
    t = np.arange(10) / 10.0
    xy = np.zeros((10, 2))
    xy[5:] = 50.0  # the feature "jumps" while it is not seen in frame 4
    tracks = tracks_of("a", np.delete(t, 4), np.delete(xy, 4, axis=0))
    other = tracks_of("b", t, np.zeros((10, 2)))  # keeps frame 4 in the recording
    variables = frame_variables(pd.DataFrame({"t": [0.0]}), pd.concat([tracks, other]))
    k = variables.features.index("a")
    assert not variables.defined[k, 4] and not variables.defined[k, 5]
    assert not variables.moved[k].any()


@pytest.mark.parametrize(("window_s", "interval_s", "expected"), [
    (0.0, 1 / 60, 1), (0.1, 1 / 60, 6), (0.1, 1 / 15, 2), (0.1, 1 / 30, 3), (0.1, 0.5, 1), (0.25, 0.1, 3),
])
def test_lag_frames_spans_the_window(window_s, interval_s, expected):
    from thomas.selfdetect.variables import lag_frames

    assert lag_frames(window_s, interval_s) == expected
    assert MovementThreshold(window_s=window_s).lag(interval_s) == expected


def test_lagged_steps_match_a_loop_over_frames():
    from thomas.selfdetect.variables import lagged_steps

    rng = np.random.default_rng(4)
    t = np.cumsum(np.where(rng.random(60) < 0.1, 0.3, 0.1))  # some camera gaps (0.3 s > 1.5 x 0.1 s)
    positions = rng.normal(0, 5, size=(2, 60, 2))
    positions[0, rng.random(60) < 0.2] = np.nan
    for lag in (1, 3):
        step, defined = lagged_steps(positions, t, lag, 0.15, start=2, stop=50)
        for column, i in enumerate(range(max(2, lag), 50)):
            for k in range(2):
                gap_free = all(t[u] - t[u - 1] <= 0.15 for u in range(i - lag + 1, i + 1))
                seen = np.isfinite(positions[k, i, 0]) and np.isfinite(positions[k, i - lag, 0])
                assert defined[k, column] == (gap_free and seen)
                if seen:
                    assert step[k, column] == pytest.approx(np.hypot(*(positions[k, i] - positions[k, i - lag])))


def test_slow_motion_at_a_high_frame_rate_moves_on_a_fixed_time_scale():
    # 30 px/s at 60 fps: 0.5 px per frame, below a 1 px threshold; 3 px per 0.1 s, above it
    t = np.arange(600) / 60.0
    xy = np.stack([30.0 * t, np.zeros_like(t)], axis=1)
    commands = pd.DataFrame({"t": [0.0]})
    per_frame = MovementThreshold(min_threshold_px=1.0, window_s=0.0)
    windowed = MovementThreshold(min_threshold_px=1.0, window_s=0.1)
    assert not frame_variables(commands, tracks_of("a", t, xy), threshold=per_frame).moved.any()
    variables = frame_variables(commands, tracks_of("a", t, xy), threshold=windowed)
    assert variables.moved[0, 6:].all() and not variables.defined[0, :6].any()
    with pytest.raises(ValueError, match="window_s must be"):
        MovementThreshold(window_s=-0.1)


def test_camera_gap_is_not_differenced():
    t = np.concatenate([np.arange(5), np.arange(8, 12)]) / 10.0  # camera skipped 3 frames
    xy = np.zeros((t.size, 2))
    xy[5:] = 30.0
    variables = frame_variables(pd.DataFrame({"t": [0.0]}), tracks_of("a", t, xy))
    assert not variables.defined[0, 5]
    assert not variables.moved[0].any()


def test_delay_bins_and_undefined_before_first_command():
    binning = DelayBinning(bin_width_s=0.1, cap_s=0.5)
    assert binning.n_bins == 6
    bins = binning.bin(np.array([np.nan, 0.0, 0.0999, 0.1, 0.49, 0.5, 7.0]))
    assert bins.tolist() == [-1, 0, 0, 1, 4, 5, 5]
    t = np.arange(10) / 10.0
    variables = frame_variables(pd.DataFrame({"t": [0.35]}), tracks_of("a", t, np.zeros((10, 2))))
    assert np.isnan(variables.delay_s[:4]).all()
    assert variables.delay_s[4] == pytest.approx(0.05)
    assert not variables.defined[0, :4].any()


def binomial_interval(hits: int, n: int, level: float = 0.99) -> tuple[float, float]:
    """Two-sided Clopper-Pearson interval of a rate from ``hits`` out of ``n``."""
    interval = binomtest(hits, n).proportion_ci(confidence_level=level, method="exact")
    return interval.low, interval.high


def test_bad_options_raise():
    with pytest.raises(ValueError, match="false_move_rate"):
        MovementThreshold(false_move_rate=0.0)
    with pytest.raises(ValueError, match="cap_s"):
        DelayBinning(bin_width_s=0.5, cap_s=0.1)
    with pytest.raises(ValueError, match="circular-shift"):
        make_test("bogus")
    assert set(TESTS) == {"gap-permutation", "circular-shift", "schedule-redraw", "g-test", "p-star", "transfer-entropy"}


# -------------------------------------------------------------------------------- detector


@pytest.mark.parametrize("seed", [11, 12])
def test_synthetic_recordings_classified(seed):
    recording = synthetic_recording(seed, duration_s=90.0)
    detector = SelfDetector(test="circular-shift").fit(recording.commands, recording.tracks)
    decisions = {r.feature: r.self for r in detector.results_}
    wrong = [f for f, is_self in recording.is_self.items() if decisions[f] != is_self]
    assert len(wrong) <= 1, wrong
    for result in detector.results_:
        if recording.is_self[result.feature]:
            assert result.mi_bits > 0.05


def test_g_test_calls_independent_babbler_self_circular_shift_does_not():
    recording = synthetic_recording(5, n_other_robot=6, n_other_agent=2, duration_s=120.0, fps=30.0)
    others = [f for f, kind in recording.truth.items() if kind in {"other_robot", "other_agent"}]
    g = SelfDetector(test="g-test", estimate_delay=False).fit(recording.commands, recording.tracks)
    shift = SelfDetector(test="circular-shift", estimate_delay=False).fit(recording.commands, recording.tracks)
    g_calls = sum(r.decision == "self" for r in g.results_ if r.feature in others)
    shift_calls = sum(r.decision == "self" for r in shift.results_ if r.feature in others)
    assert g_calls >= len(others) // 2
    assert shift_calls <= 1


def test_few_frames_is_undecided():
    recording = synthetic_recording(3, duration_s=60.0, fps=30.0)
    tracks = recording.tracks
    rare = tracks[tracks["feature"] == "hand0"].iloc[:40].assign(feature="rare")
    detector = SelfDetector(estimate_delay=False).fit(recording.commands, pd.concat([tracks, rare]))
    result = {r.feature: r for r in detector.results_}["rare"]
    assert result.decision == "undecided" and result.self is None
    assert result.to_dict()["self"] is None


def test_no_commands_is_an_error():
    recording = synthetic_recording(3, duration_s=60.0)
    with pytest.raises(ValueError, match="no motor commands"):
        SelfDetector().fit(recording.commands.iloc[:0], recording.tracks)


def test_schedule_redraw_with_true_law():
    recording = synthetic_recording(21, duration_s=80.0, fps=20.0)
    detector = SelfDetector(test="schedule-redraw", law=recording.law)
    detector.fit(recording.commands, recording.tracks)
    for result in detector.results_:
        if recording.is_self[result.feature]:
            assert result.decision == "self"
    others = [r for r in detector.results_ if recording.truth[r.feature] == "other_robot"]
    assert sum(r.decision == "self" for r in others) <= 1


def test_stream_matches_batch_replay_and_decisions_stick():
    recording = synthetic_recording(8, duration_s=100.0, fps=30.0)  # both default looks (40, 80 s)
    batch = SelfDetector(test="circular-shift", estimate_delay=False).fit(recording.commands, recording.tracks)
    stream = SelfDetector(test="circular-shift", estimate_delay=False)
    seen_self: set[str] = set()
    n_looks = 0
    for frame in frames_from_tables(recording.commands, recording.tracks):
        results = stream.update(frame)
        if results is not None:
            n_looks += 1
            now = {r.feature for r in results if r.decision == "self"}
            assert seen_self <= now  # a decision, once made, stays
            seen_self = now
    assert n_looks == len(batch.looks_) == 2
    assert stream.decided_at == {r.feature: r.decided_at_s for r in batch.results_ if r.decided_at_s}
    assert any(recording.is_self[f] for f in stream.decided_at)
    assert all(recording.is_self[f] for f in stream.decided_at)


def test_look_schedule_levels_sum_to_alpha():
    looks = LookSchedule(first_s=5.0, ratio=2.0, n_looks=4)
    assert [looks.time(k) for k in range(1, 6)] == [5.0, 10.0, 20.0, 40.0, np.inf]
    assert sum(looks.alpha(k, 0.05) for k in range(1, 5)) == pytest.approx(0.05)


def test_calibration_on_recordings_without_self_features():
    """Per-feature P(p <= alpha) ~ alpha for the circular shift; the iid G-test is far off."""
    shift_p, g_p = [], []
    for seed in range(12):
        recording = synthetic_recording(
            500 + seed, n_arm=0, n_hand=0, n_other_robot=4, n_other_agent=2, duration_s=60.0, fps=15.0
        )
        for test, store in (("circular-shift", shift_p), ("g-test", g_p)):
            detector = SelfDetector(test=test, estimate_delay=False)
            detector.fit(recording.commands, recording.tracks)
            store.extend(r.p_value for r in detector.results_ if r.decision != "undecided")
    shift_p, g_p = np.array(shift_p), np.array(g_p)
    assert len(shift_p) >= 100
    # a valid test: the observed rate is compatible with at most alpha (the interval reaches
    # below 0.05); not required to reach alpha itself (resampling p-values are conservative)
    low, _ = binomial_interval(int(np.sum(shift_p <= 0.05)), shift_p.size)
    assert low <= 0.05
    assert np.mean(g_p <= 0.05) > 0.2


# ---------------------------------------------------------------------------------- delay


def test_delay_estimate_and_interval_near_truth():
    recording = synthetic_recording(4, delay_s=0.4, duration_s=90.0, fps=30.0, jitter_px=0.5)
    variables = frame_variables(recording.commands, recording.tracks)
    k = variables.features.index("hand0")
    estimate = efferent_afferent_delay(variables, k, seed=0)
    # onsets are detected once the reach covers the threshold: a little late, never early
    assert 0.38 <= estimate.delay_s <= 0.55
    low, high = estimate.ci_s
    assert low <= estimate.delay_s <= high and high - low < 0.3


def test_stoytchev_learns_the_delay_and_classifies_hand():
    recording = synthetic_recording(4, delay_s=0.4, duration_s=90.0, fps=30.0, jitter_px=0.5)
    variables = frame_variables(recording.commands, recording.tracks)
    baseline = StoytchevClassifier().fit(variables)
    # expectation from the generator: a reach starts at the delay (+- 2 s.d. of its jitter) and
    # the onset is seen once one frame's displacement of a minimum-jerk reach exceeds the
    # threshold; the slowest reach (shortest distance, longest duration) crosses 2.2 px/frame
    # (0.5 px jitter) at phase tau with 30 tau^2 (1 - tau)^2 d / (T fps) = 2.2 -> the bound below
    true_delay, fps, threshold_px = 0.4, 30.0, 2.2
    distance = 1.2 * REACH_DISTANCE_RANGE_PX[0]
    duration = REACH_DURATION_RANGE_S[1]
    phase = np.linspace(0.0, 0.5, 5001)
    crossing = phase[np.argmax(30 * phase**2 * (1 - phase) ** 2 * distance / (duration * fps) > threshold_px)]
    latest = true_delay + 2 * DELAY_JITTER_S + crossing * duration + 1.0 / fps
    assert true_delay - 2 * DELAY_JITTER_S <= baseline.delay_s_ <= latest
    assert baseline.decisions_["hand0"] == "self"
    assert baseline.decisions_["static0"] in {"not self", "undecided"}


@pytest.mark.slow
def test_false_positive_rates_without_self_features():
    """Recording-level false "self" (batch BH, stream) near or below alpha; per-feature ~ alpha."""
    per_feature, batch, stream = [], [], []
    for seed in range(150):
        recording = synthetic_recording(
            7000 + seed, n_arm=0, n_hand=0, n_other_robot=4, n_other_agent=2, duration_s=70.0, fps=20.0
        )
        detector = SelfDetector(test="circular-shift", estimate_delay=False).fit(recording.commands, recording.tracks)
        tested = [r for r in detector.results_ if r.decision != "undecided"]
        per_feature.extend(r.p_value for r in tested)
        batch.append(any(r.decision == "self" for r in tested))
        stream.append(bool(detector.decided_at))
    per_feature = np.array(per_feature)
    low, high = binomial_interval(int(np.sum(per_feature <= 0.05)), per_feature.size)
    assert low <= 0.05 and high >= 0.03  # calibrated: compatible with alpha, not far below it
    for hits in (batch, stream):
        low, _ = binomial_interval(int(np.sum(hits)), len(hits))
        assert low <= 0.05


def test_holm_is_stricter_than_bh():
    from thomas.information.significance import benjamini_hochberg, holm

    p = np.array([0.001, 0.012, 0.02, 0.03, 0.5])
    holm_reject, adjusted = holm(p, 0.05)
    bh_reject, _ = benjamini_hochberg(p, 0.05)
    assert holm_reject.tolist() == [True, True, False, False, False]  # 0.012 * 4 <= 0.05 < 0.02 * 3
    assert bh_reject.tolist() == [True, True, True, True, False]
    assert adjusted[0] == pytest.approx(0.005)
    recording = synthetic_recording(3, duration_s=30.0)
    with pytest.raises(InputError, match="bh"):
        SelfDetector(correction="bogus").fit(recording.commands, recording.tracks)


# ------------------------------------------------------------------- pinned by hand (mutants)


def _plugin_mi_bits_by_hand(table):
    table = np.asarray(table, dtype=float)
    p = table / table.sum()
    outer = p.sum(axis=1, keepdims=True) * p.sum(axis=0, keepdims=True)
    keep = p > 0
    return float(np.sum(p[keep] * np.log2(p[keep] / outer[keep])))


def test_delay_profile_tables_are_the_hand_counts():
    from thomas.selfdetect.delay import _bin_mi_profile

    # 20 frames in 3 lag bins (5, 10, 5) with onsets (3, 1, 0): only bin 0 has onsets more often
    # than overall (3/5 > 4/20); its table is [[onset & bin, no onset & bin], [onset & other, rest]]
    frames, onsets = np.array([[5, 10, 5]]), np.array([[3, 1, 0]])
    profile = _bin_mi_profile(onsets, frames)
    expected_bin_0 = _plugin_mi_bits_by_hand([[3, 2], [1, 14]])
    np.testing.assert_allclose(profile, [[expected_bin_0, 0.0, 0.0]], rtol=1e-12, atol=0)


def _hand_variables(moved, delay_bin, n_bins):
    from thomas.selfdetect.variables import FrameVariables

    n = delay_bin.size
    return FrameVariables(
        features=("a",), frame_times=np.arange(n) / 10.0, moved=moved[None, :],
        defined=(delay_bin >= 0)[None, :], delay_s=np.where(delay_bin >= 0, 0.1 * delay_bin, np.nan),
        delay_bin=delay_bin, n_delay_bins=n_bins, threshold_px=np.ones(1), jitter_px=np.ones(1),
        command_times=np.array([0.0]), binning=DelayBinning(0.1, 0.1 * (n_bins - 1)),
        defined_motion=np.ones((1, n), dtype=bool),
    )


def test_circular_shift_test_counts_frames_in_delay_bin_zero():
    from sklearn.metrics import mutual_info_score

    from thomas.selfdetect.tests import CircularShiftTest

    rng = np.random.default_rng(5)
    delay_bin = rng.integers(0, 3, size=200)
    delay_bin[:7] = -1  # before the first command
    moved = (delay_bin == 0) | (rng.random(200) < 0.2)
    mi, p = CircularShiftTest(min_shift_s=0.5, min_shift_fraction=0.05).p_values(
        _hand_variables(moved, delay_bin, 3), np.array([True])
    )
    defined = delay_bin >= 0
    assert mi[0] == pytest.approx(mutual_info_score(moved[defined], delay_bin[defined]) / np.log(2), rel=1e-9)
    assert 0.0 < p[0] <= 1.0


def test_g_test_default_has_no_williams_correction():
    import scipy.stats

    from thomas.selfdetect.tests import GTest

    moved = np.array([1, 0, 0, 1, 1, 0, 0, 0, 1, 0, 1, 1, 0, 0, 0, 1, 0, 0, 1, 0] * 3, dtype=bool)
    delay_bin = np.array([0, 1, 2, 0, 0, 1, 2, 2, 1, 0, 0, 2, 1, 1, 2, 0, 2, 1, 1, 2] * 3)
    table = np.array([[np.sum(~moved & (delay_bin == b)) for b in range(3)],
                      [np.sum(moved & (delay_bin == b)) for b in range(3)]])
    _, p = GTest().p_values(_hand_variables(moved, delay_bin, 3), np.array([True]))
    expected = scipy.stats.chi2_contingency(table, lambda_="log-likelihood", correction=False).pvalue
    assert p[0] == pytest.approx(expected, rel=1e-10)


def test_joint_drive_is_zero_where_the_joint_is_not_commanded():
    from thomas.selfdetect.joints import _drive

    # commands 0, 2, 3 set targets 1.0, 4.0, 2.5; the first change is from the mean target 2.5
    commanded = np.array([True, False, True, True])
    targets = np.array([1.0, np.nan, 4.0, 2.5])
    np.testing.assert_allclose(_drive(commanded, targets), [1.5, 0.0, 3.0, 1.5], rtol=0, atol=1e-15)
    np.testing.assert_allclose(_drive(commanded, targets, signed=True), [-1.5, 0.0, 3.0, -1.5], rtol=0, atol=1e-15)


def test_synthetic_tracks_without_jitter_keep_x_and_y():
    recording = synthetic_recording(3, duration_s=5.0, fps=10.0, jitter_px=0.0, max_dropout=0.0)
    tracks = recording.tracks
    for name, kind in recording.truth.items():
        rows = tracks[tracks["feature"] == name]
        if kind == "static":  # one point, its x and y drawn independently
            assert rows["x"].nunique() == 1 and rows["y"].nunique() == 1
    assert not np.allclose(tracks["x"].to_numpy(), tracks["y"].to_numpy())


def test_synthetic_agents_move_at_speeds_inside_the_documented_range():
    high = 300.0  # px/s, synthetic.py's AGENT_SPEED_RANGE_PX_S = (80, 300)
    recording = synthetic_recording(
        7, duration_s=20.0, fps=20.0, jitter_px=0.0, max_dropout=0.0, n_arm=0, n_hand=0, n_other_robot=0,
        n_other_agent=12, n_static=0, n_drift=0,
    )
    for name, rows in recording.tracks.groupby("feature"):
        step = np.hypot(np.diff(rows["x"].to_numpy()), np.diff(rows["y"].to_numpy()))
        speed = step[step > 0] / np.diff(rows["t"].to_numpy())[step > 0]
        assert speed.size > 0, name
        # a constant speed per agent while it moves (clipping at the image border only slows it)
        assert speed.max() <= high * (1 + 1e-9), name


@pytest.mark.parametrize("cap_s", [float("inf"), 101.0])
def test_delay_binning_refuses_more_bins_than_the_bound(cap_s):
    from thomas.selfdetect.variables import MAX_DELAY_BINS, DelayBinning

    assert DelayBinning(0.1, 0.1 * MAX_DELAY_BINS).n_bins == MAX_DELAY_BINS + 1  # at the bound: fine
    with pytest.raises(InputError, match="delay bins; at most 1000"):
        DelayBinning(0.1, cap_s)


# ---------------------------------------------------------------- declustered circular shift


def test_cluster_quantile_outside_the_unit_interval_is_refused():
    from thomas.selfdetect.tests import CircularShiftTest

    with pytest.raises(InputError, match="cluster_quantile must be in"):
        CircularShiftTest(cluster_quantile=1.0)


@pytest.mark.slow
def test_declustered_tail_and_stream_within_alpha_without_self_features():
    """The declustered p-values are calibrated far in the tail (where the stream's looks test) and
    the look-based stream stays within alpha."""
    from thomas.selfdetect.tests import CircularShiftTest
    from thomas.selfdetect.schedule import UniformGaps

    declustered, stream = [], []
    for seed in range(60):
        recording = synthetic_recording(
            9100 + seed, n_arm=0, n_hand=0, n_other_robot=4, n_other_agent=2, law=UniformGaps(0.8, 2.5)
        )
        detector = SelfDetector(test=CircularShiftTest(), estimate_delay=False, joints=False)
        detector.fit(recording.commands, recording.tracks)
        declustered.extend(r.p_value for r in detector.results_ if r.decision != "undecided")
        stream.append(bool(detector.decided_at))
    declustered = np.array(declustered)
    for level in (0.002, 0.01, 0.05):
        low, _ = binomial_interval(int(np.sum(declustered <= level)), declustered.size)
        assert low <= level
    low, _ = binomial_interval(int(np.sum(stream)), len(stream))
    assert low <= 0.05
