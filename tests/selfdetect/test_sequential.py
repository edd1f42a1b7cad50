"""The anytime-valid schedule-redraw test, the schedule laws, which joints, the estimator protocol."""

import math

import numpy as np
import pandas as pd
import pytest
from scipy.stats import binomtest, ks_2samp

from thomas.errors import InputError
from thomas.selfdetect import SelfDetector, ShiftedExponentialGaps, UniformGaps, synthetic_recording
from thomas.selfdetect.estimator import frames_from_tables
from thomas.selfdetect.joints import joint_p_values
from thomas.selfdetect.schedule import EmpiricalGaps
from thomas.selfdetect.sequential import RedrawBetting
from thomas.selfdetect.variables import position_grid

ALPHA = 0.05


def null_recording(seed, **options):
    """No self features: other robots on their own schedules, agents, static and drifting markers."""
    defaults = dict(n_arm=0, n_hand=0, n_other_robot=4, n_other_agent=2, duration_s=45.0, fps=15.0)
    return synthetic_recording(seed, **{**defaults, **options})


# ---------------------------------------------------------------------------- schedule laws


@pytest.mark.parametrize(
    "law", [UniformGaps(0.8, 2.5), ShiftedExponentialGaps(0.5, 1.0)], ids=["uniform", "shifted-exponential"]
)
@pytest.mark.parametrize("elapsed", [0.3, 1.2])
def test_continuation_is_the_conditional_law(law, elapsed):
    """Next command given ``elapsed`` s without one: against whole schedules filtered by rejection."""
    rng = np.random.default_rng(0)
    # oracle: many whole schedules; keep the gaps longer than `elapsed`, the residual is gap - elapsed
    gaps = law.sample_gaps(200_000, rng)
    oracle = gaps[gaps > elapsed] - elapsed
    start = 10.0
    drawn = law.continuations(start - elapsed, start, start + 100.0, 4000, rng)
    first = drawn[:, 0] - start
    assert ks_2samp(first, oracle).pvalue > 1e-3
    later = np.diff(drawn[:, :11], axis=1).ravel()  # 10 gaps (< 100 s): none cut off by the window
    assert np.all(np.isfinite(later))
    assert later.min() >= law.min_gap_s - 1e-12
    assert ks_2samp(later, law.sample_gaps(20_000, rng)).pvalue > 1e-3


def test_empirical_gaps_resample_and_bad_laws():
    law = EmpiricalGaps.from_times(np.array([0.0, 1.0, 3.0, 4.5]))
    assert law.gaps_s == (1.0, 1.5, 2.0)
    residual = law.sample_residual(np.full(1000, 1.2), np.random.default_rng(1))
    assert set(np.round(residual, 9)) == {0.3, 0.8}  # gaps 1.5 and 2.0 exceed 1.2
    with pytest.raises(InputError, match="min_s <= max_s"):
        UniformGaps(2.0, 1.0)
    with pytest.raises(InputError, match="at least 2 distinct"):
        EmpiricalGaps.from_times(np.array([1.0]))
    with pytest.raises(InputError, match="RenewalLaw"):
        SelfDetector(test="schedule-redraw", law=lambda rng: np.zeros(3)).fit(
            pd.DataFrame({"t": [0.0, 1.0]}), pd.DataFrame({"t": [0.0], "feature": ["a"], "x": [0.0], "y": [0.0]})
        )


# ------------------------------------------------------------------------ the martingale


def test_wealth_is_a_fair_game_without_self_features():
    """Under the null the wealth ratios W_b / W_(b-1) have conditional mean 1 (checked on the mean).

    Martingale increments are uncorrelated, so the mean ratio over many blocks has standard error
    sd / sqrt(n); it must not exceed 1 by more than 4 of them. And no feature is ever declared.
    """
    ratios = []
    declared = 0
    for seed in range(6):
        recording = null_recording(900 + seed)
        features, frames, positions = position_grid(recording.tracks)
        commands = np.unique(recording.commands["t"].to_numpy())
        betting = RedrawBetting(recording.law, alpha=ALPHA, n_redraws=19, seed=seed)
        betting.advance(features, frames, positions, commands)
        declared += len(betting.decided())
        previous = {name: 0.0 for name in features}
        for _, wealth in betting.history:
            for name, log_wealth in wealth.items():
                ratios.append(math.exp(log_wealth - previous[name]))
                previous[name] = log_wealth
    ratios = np.array(ratios)
    assert ratios.size > 2000
    assert ratios.mean() <= 1.0 + 4 * ratios.std() / math.sqrt(ratios.size)
    assert declared == 0


def test_any_false_self_within_alpha_quick():
    """P(any not-self feature ever declared) <= alpha: 10 null recordings, two-sided 99% interval."""
    hits = 0
    n = 10
    for seed in range(n):
        recording = null_recording(1000 + seed, duration_s=40.0, fps=12.0)
        detector = SelfDetector(test="schedule-redraw", law=recording.law, estimate_delay=False, joints=False)
        detector.fit(recording.commands, recording.tracks)
        hits += any(r.decision == "self" for r in detector.results_)
    assert binomtest(hits, n).proportion_ci(confidence_level=0.99).low <= ALPHA  # two-sided interval


@pytest.mark.slow
def test_any_false_self_within_alpha_long():
    """100 null recordings (60-120 s, 15-40 fps): two-sided 99% interval of the rate reaches <= alpha."""
    hits = 0
    n = 100
    for seed in range(n):
        rng = np.random.default_rng(seed)
        recording = null_recording(
            5000 + seed, duration_s=float(rng.uniform(60, 120)), fps=float(rng.uniform(15, 40)),
            law=UniformGaps(0.8, 2.5) if seed % 2 else None,
        )
        detector = SelfDetector(test="schedule-redraw", law=recording.law, estimate_delay=False, joints=False)
        detector.fit(recording.commands, recording.tracks)
        hits += any(r.decision == "self" for r in detector.results_)
    low = binomtest(hits, n).proportion_ci(confidence_level=0.99).low
    assert low <= ALPHA


def test_true_law_decides_self_features_early_and_stream_agrees():
    recording = synthetic_recording(21, duration_s=60.0, fps=20.0, law=UniformGaps(0.8, 2.5))
    batch = SelfDetector(test="schedule-redraw", law=recording.law, estimate_delay=False, joints=False)
    batch.fit(recording.commands, recording.tracks)
    decided = {r.feature: r for r in batch.results_ if r.decision == "self"}
    assert set(decided) == {f for f, is_self in recording.is_self.items() if is_self}
    for result in decided.values():
        assert result.decided_at_s < 40.0
        n_commands = int(np.sum(np.unique(recording.commands["t"]) <= result.decided_at_s))
        assert result.n_commands_at_decision == n_commands
    stream = SelfDetector(test="schedule-redraw", law=recording.law, estimate_delay=False, joints=False)
    seen: set[str] = set()
    for frame in frames_from_tables(recording.commands, recording.tracks):
        results = stream.update(frame)
        if results is not None:
            now = {r.feature for r in results if r.decision == "self"}
            assert seen <= now
            seen = now
    assert stream.decided_at == {name: r.decided_at_s for name, r in decided.items()}


def test_stream_needs_the_law():
    recording = synthetic_recording(2, duration_s=20.0, fps=10.0)
    detector = SelfDetector(test="schedule-redraw")
    with pytest.raises(InputError, match="law"):
        for frame in frames_from_tables(recording.commands, recording.tracks):
            detector.update(frame)


# ------------------------------------------------------------------------------- bad input


def test_commands_and_tracks_that_never_overlap_are_an_error():
    recording = synthetic_recording(4, duration_s=30.0, fps=10.0)
    late = recording.commands.assign(t=recording.commands["t"] + 1000.0)
    with pytest.raises(InputError, match="never overlap"):
        SelfDetector().fit(late, recording.tracks)


@pytest.mark.parametrize(
    "table, column, value, message",
    [
        ("tracks", "x", np.nan, r"tracks table, row 4, column 'x'.*value must be finite, got 'nan'"),
        ("tracks", "y", np.inf, r"tracks table, row 4, column 'y'.*value must be finite, got 'inf'"),
        ("tracks", "t", -0.5, r"tracks table, row 4, column 't'.*negative time"),
        ("commands", "t", np.nan, r"commands table, row 4, column 't'.*value must be finite, got 'nan'"),
        ("commands", "t", -1.0, r"commands table, row 4, column 't'.*negative time"),
    ],
)
def test_non_finite_or_negative_values_are_refused_with_row_and_column(table, column, value, message):
    recording = synthetic_recording(4, duration_s=20.0, fps=10.0)
    tables = {"commands": recording.commands.copy(), "tracks": recording.tracks.copy()}
    tables[table][column] = tables[table][column].astype(float)
    tables[table].iloc[3, tables[table].columns.get_loc(column)] = value
    with pytest.raises(InputError, match=message):
        SelfDetector().fit(tables["commands"], tables["tracks"])


def test_one_track_row_on_another_clock_is_refused_not_absorbed():
    recording = synthetic_recording(4, duration_s=20.0, fps=10.0)
    stray = recording.tracks.iloc[[0]].assign(t=1e12)
    tracks = pd.concat([recording.tracks, stray], ignore_index=True)
    with pytest.raises(InputError, match=r"frames jump from t = .* to t = 1e\+12 s.*same clock"):
        SelfDetector().fit(recording.commands, tracks)
    # a pause of a few minutes between frames is a recording, not a clock error
    late = recording.tracks.assign(t=recording.tracks["t"] + 0.0)
    late.loc[late["t"] > 10.0, "t"] += 300.0
    commands = recording.commands.copy()
    commands.loc[commands["t"] > 10.0, "t"] += 300.0
    SelfDetector().fit(commands, late)


@pytest.mark.parametrize("alpha", [0.0, 1.0, -0.1, 2.0, float("nan")])
def test_alpha_outside_the_unit_interval_is_an_error(alpha):
    recording = synthetic_recording(4, duration_s=20.0, fps=10.0)
    with pytest.raises(InputError, match=r"alpha: must be a finite number in \(0, 1\)"):
        SelfDetector(alpha=alpha).fit(recording.commands, recording.tracks)


def test_unknown_test_is_an_error():
    recording = synthetic_recording(4, duration_s=20.0, fps=10.0)
    with pytest.raises(InputError, match="test: must be one of gap-permutation, .*got 'bogus'"):
        SelfDetector(test="bogus").fit(recording.commands, recording.tracks)


# ----------------------------------------------------------------------------------- joints


def test_joints_against_the_generators_truth():
    right = total = 0
    for seed in (31, 32):
        recording = synthetic_recording(seed, n_arm=3, duration_s=120.0, fps=30.0)
        detector = SelfDetector(test="schedule-redraw", law=recording.law).fit(recording.commands, recording.tracks)
        names = sorted(set(recording.commands["joint"]))
        for result in detector.results_:
            truth = set(recording.joints[result.feature]) if result.decision == "self" else set()
            if not recording.is_self[result.feature]:
                assert result.joints == ()
            for joint in names:
                total += 1
                right += (joint in truth) == (joint in result.joints)
    assert right / total >= 0.9


def test_joint_test_is_calibrated_for_joints_that_do_not_move_the_feature():
    """arm0 moves with j0 only: the p-values of j1 and j2 are (super-)uniform."""
    p = []
    for seed in range(12):
        recording = synthetic_recording(700 + seed, n_arm=3, duration_s=60.0, fps=15.0)
        features, _, positions = position_grid(recording.tracks)
        detector = SelfDetector(test="circular-shift", estimate_delay=False, joints=False).fit(recording.commands, recording.tracks)
        joints, values = joint_p_values(
            recording.commands, detector.variables_, positions, ["arm0"], n_permutations=199, seed=seed
        )
        p.extend(values[0, [joints.index("j1"), joints.index("j2")]])
    p = np.array(p)
    assert binomtest(int(np.sum(p <= 0.1)), p.size, 0.1, alternative="greater").pvalue > 0.01


def test_constructor_does_not_validate_and_fit_does():
    detector = SelfDetector(alpha=7.0, min_frames=-3)  # stored as given
    assert detector.get_params()["alpha"] == 7.0
    recording = synthetic_recording(5, duration_s=20.0, fps=10.0)
    with pytest.raises(InputError, match="alpha"):
        detector.fit(recording.commands, recording.tracks)
    with pytest.raises(ValueError, match="Invalid parameter 'bogus'"):  # scikit-learn's check
        detector.set_params(bogus=1)


def test_transfer_entropy_test_finds_self_features_and_keeps_others_out():
    recording = synthetic_recording(12, duration_s=90.0, fps=20.0)
    detector = SelfDetector(test="transfer-entropy", estimate_delay=False, joints=False)
    detector.fit(recording.commands, recording.tracks)
    called = {r.feature for r in detector.results_ if r.decision == "self"}
    selves = {f for f, is_self in recording.is_self.items() if is_self}
    assert len(called & selves) >= len(selves) - 1
    assert len(called - selves) <= 1


def test_parse_law():
    from thomas.selfdetect.schedule import parse_law

    assert parse_law("uniform:0.8,2.5") == UniformGaps(0.8, 2.5)
    assert parse_law("shifted-exponential:0.5,1") == ShiftedExponentialGaps(0.5, 1.0)
    with pytest.raises(InputError, match="uniform:MIN,MAX"):
        parse_law("poisson:1")


def test_a_feature_moving_in_every_frame_keeps_its_rates_inside_the_clip():
    """Model probabilities stay in [MIN_RATE, 1 - MIN_RATE]: a marker that jumps 20 px in every
    frame has a smoothed background rate within 1e-5 of 1, which must be clipped to 1 - MIN_RATE;
    its wealth stays finite and it is never declared (it moves whatever the robot does)."""
    from thomas.selfdetect.sequential import MIN_RATE

    law = UniformGaps(0.8, 2.5)
    rng = np.random.default_rng(0)
    frames = np.arange(0.0, 120.0, 0.05)
    commands = np.cumsum(law.sample_gaps(120, rng))
    commands = commands[commands < 120.0]
    positions = np.zeros((2, frames.size, 2))
    positions[0, :, 0] = 20.0 * np.arange(frames.size)
    positions[1] = 100.0
    betting = RedrawBetting(law, alpha=ALPHA, n_redraws=19, seed=0)
    betting.advance(("mover", "still"), frames, positions, commands)
    assert betting.decided() == {}
    assert all(math.isfinite(w) for _, wealth in betting.history for w in wealth.values())
    log_keep, log_keep_background, _ = betting._lag_weights(("mover", "still"), betting.binning.n_bins - 1)
    assert log_keep_background[0] == pytest.approx(math.log(MIN_RATE), rel=1e-12)  # h0 = 1 - MIN_RATE
    assert np.all(log_keep >= math.log(MIN_RATE) - 1e-12)


def test_empirical_gaps_from_two_command_times_is_their_one_gap():
    law = EmpiricalGaps.from_times(np.array([0.5, 2.0, 2.0]))  # distinct times 0.5 and 2.0
    assert law.gaps_s == (1.5,)
    assert np.all(law.sample_gaps(5, np.random.default_rng(0)) == 1.5)


def test_weak_marker_at_a_high_frame_rate_is_declared_with_m_on_a_fixed_time_scale():
    """The benchmark's arm0 of a 6-joint arm at 59 fps: a few pixels per reach spread over many
    frames, below the per-frame threshold, so the per-frame M never declared it; M over 0.1 s does."""
    from thomas.selfdetect import MovementThreshold

    recording = synthetic_recording(40038, n_arm=6, law=UniformGaps(0.8, 2.5))
    assert recording.fps > 55
    decided = {}
    for window_s in (0.0, 0.1):
        detector = SelfDetector(test="schedule-redraw", law=recording.law, estimate_delay=False, joints=False,
                                threshold=MovementThreshold(window_s=window_s))
        detector.fit(recording.commands, recording.tracks)
        decided[window_s] = {r.feature for r in detector.results_ if r.decision == "self"}
    selves = {f for f, is_self in recording.is_self.items() if is_self}
    assert "arm0" not in decided[0.0]
    assert decided[0.1] == selves
