"""Control-parameter and perturbation experiments for the self-detector (issue 14 items 3-4).

Oracles: the source recording generated again independently (the probe's displacements must be
its carrier's, frame by frame), the generator's own time-shift structure (a longer delay is the
same path, later), exact ground-truth flips at a block boundary, and closed-form curves for the
loop, switch and recovery statistics.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from thomas.errors import InputError
from thomas.analysis.control_response import (
    fall_time,
    half_recovery_time,
    loop_area,
    settle_time,
    switch_index,
)
from thomas.experiments.perturbation import (
    BASE_DELAY_S,
    FPS,
    PERTURBED_DELAY_S,
    PROBE,
    CouplingProtocol,
    coupling_sweep,
    cumulative_evidence,
    move_perturbation,
    probe_recording,
    windowed_evidence,
)
from thomas.selfdetect.synthetic import synthetic_recording


def _sources(seed, duration_s, delay_s=BASE_DELAY_S):
    """Our hand and the other robot's marker, generated independently of the probe code."""
    recording = synthetic_recording(seed, duration_s=duration_s, fps=FPS, n_arm=1, n_hand=1,
                                    n_other_robot=1, n_other_agent=0, n_static=0, n_drift=0,
                                    jitter_px=0.0, max_dropout=0.0, delay_s=delay_s)
    tracks = recording.tracks
    hand = tracks[tracks["feature"] == "hand0"][["x", "y"]].to_numpy()
    other = tracks[tracks["feature"] == "robot2_0"][["x", "y"]].to_numpy()
    return recording, hand, other


# ------------------------------------------------------------------------------ protocols


def test_sweep_protocol_ramps_up_and_down():
    protocol = CouplingProtocol.sweep(10.0, 100.0, 10.0)
    q = protocol([0.0, 10.0, 35.0, 60.0, 110.0, 160.0, 210.0, 300.0])
    np.testing.assert_allclose(q, [0, 0, 0.25, 0.5, 1.0, 0.5, 0.0, 0.0])


def test_step_protocol_switches_at_t0_and_back_at_t1():
    protocol = CouplingProtocol.step(0.7, 0.0, 80.0, 160.0)
    np.testing.assert_allclose(protocol([79.0, 80.0, 81.0, 159.0, 160.0, 161.0]),
                               [0.7, 0.0, 0.0, 0.0, 0.7, 0.7])


def test_protocol_rejects_couplings_outside_the_unit_interval():
    with pytest.raises(InputError, match="couplings must lie in"):
        CouplingProtocol((0.0, 1.0), (0.0, 1.5))(0.5)


# ------------------------------------------------------------------------- probe recording


def test_probe_displacement_is_its_carriers_frame_by_frame():
    protocol = CouplingProtocol((0.0,), (0.4,))
    probe = probe_recording(3, protocol, 30.0, jitter_px=0.0)
    _, hand, other = _sources(3, 30.0)
    step = np.diff(probe.tracks[["x", "y"]].to_numpy(), axis=0)
    expected = np.where(probe.ours[1:, None], np.diff(hand, axis=0), np.diff(other, axis=0))
    np.testing.assert_allclose(step, expected, atol=1e-9)
    assert probe.tracks["feature"].eq(PROBE).all()


def test_constant_coupling_is_the_fraction_of_frames_ours():
    for q in (0.0, 0.25, 0.5, 1.0):
        probe = probe_recording(1, CouplingProtocol((0.0,), (q,)), 60.0, jitter_px=0.0)
        # every 2-s block holds 60 frames, of which the first ceil(q * 60) are ours (frame 0
        # counts as ours by convention)
        per_block = math.ceil(q * 60 - 1e-9)
        expected = (per_block * 30 + (1 if per_block == 0 else 0)) / probe.frames_s.size
        assert probe.ours.mean() == pytest.approx(expected, abs=1e-12)


def test_move_flips_the_ground_truth_exactly_at_t0():
    probe = probe_recording(2, CouplingProtocol.step(1.0, 0.0, 40.0, 80.0), 100.0)
    t = probe.frames_s
    assert probe.ours[t < 40.0 - 1e-9].all()
    assert not probe.ours[(t >= 40.0 - 1e-9) & (t < 80.0 - 1e-9)].any()
    assert probe.ours[t >= 80.0 - 1e-9].all()


def test_a_longer_delay_is_the_same_hand_path_later():
    """With the delay perturbed throughout, the probe is the hand path 0.6 s (18 frames) later."""
    shift = round((PERTURBED_DELAY_S - BASE_DELAY_S) * FPS)
    probe = probe_recording(4, CouplingProtocol((0.0,), (1.0,)), 40.0, jitter_px=0.0,
                            perturbed_delay=(0.0, 41.0))
    _, hand, _ = _sources(4, 40.0)
    path = probe.tracks[["x", "y"]].to_numpy()
    same = np.all(np.isclose(path[shift:], hand[:-shift], atol=1e-6), axis=1)
    assert same.mean() > 0.99
    np.testing.assert_allclose(probe.delay_s, PERTURBED_DELAY_S)


# -------------------------------------------------------------------------------- detectors


def test_windowed_detector_reports_the_move_after_t0_and_not_before():
    t0, window = 60.0, 20.0
    probe = probe_recording(0, CouplingProtocol.step(1.0, 0.0, t0, 1000.0), 100.0)
    times = probe.frames_s[np.searchsorted(probe.frames_s, [t0 - 2.0, t0 + window + 2.0])]
    table = windowed_evidence(probe, times, window)
    np.testing.assert_allclose(table["q_window"], [1.0, 0.0])
    assert table["detected"].tolist() == [1.0, 0.0]
    assert table["decision"].tolist() == table["detected"].tolist()


def test_cumulative_stream_decision_is_absorbing_after_the_move():
    t0 = 50.0  # after the stream's 40-s look (its looks are at 20, 40 and 80 s)
    probe = probe_recording(0, CouplingProtocol.step(1.0, 0.0, t0, 1000.0), 120.0)
    times = probe.frames_s[np.searchsorted(probe.frames_s, [49.0, 110.0])]
    table = cumulative_evidence(probe, times)
    assert table["decision"].tolist() == [1.0, 1.0]  # declared while ours, never taken back
    assert table["q_window"].iloc[1] == pytest.approx(
        probe.ours[probe.frames_s <= times[1] + 1e-9].mean())


def test_experiment_config_is_checked_before_any_work():
    with pytest.raises(InputError, match="windw_s: unknown key of selfdetect_coupling_sweep"):
        coupling_sweep({"windw_s": 20.0}, 0)
    with pytest.raises(InputError, match="memory: must be one of window, cumulative"):
        move_perturbation({"memory": "forever"}, 0)
    with pytest.raises(InputError, match="perturbation: must be one of move, delay"):
        move_perturbation({"perturbation": "swap"}, 0)
    with pytest.raises(InputError, match="window_s < t0_s"):
        move_perturbation({"window_s": 90.0}, 0)
    with pytest.raises(InputError, match=r"coupling: must be a finite number in \[0, 1\], got 2.0"):
        move_perturbation({"coupling": 2.0}, 0)


@pytest.mark.parametrize("experiment, option, value, message", [
    ("selfdetect_coupling_sweep", "window_s", "inf", "window_s: must be a finite number in (0, 86400], got 'inf'"),
    ("selfdetect_coupling_sweep", "ramp_s", "0", "ramp_s: must be a finite number in (0, 86400], got 0"),
    ("selfdetect_coupling_sweep", "step_s", "abc", "step_s: must be a finite number in (0, 86400], got 'abc'"),
    ("selfdetect_move", "coupling", "1.5", "coupling: must be a finite number in [0, 1], got 20"),
    ("selfdetect_move", "t1_s", "300", "need 0 < t0_s < t1_s < duration_s"),
    ("selfdetect_move", "memory", "forever", "memory: must be one of window, cumulative"),
])
def test_bad_grid_values_are_exit_2_before_any_run(tmp_path, experiment, option, value, message):
    from typer.testing import CliRunner

    from thomas.cli import app

    out = tmp_path / "never"
    result = CliRunner().invoke(app, ["sweep", "run", experiment, "--out", str(out), "--seeds", "2",
                                      "--grid", f"{option}=20,{value}"])
    assert result.exit_code == 2, result.output
    assert message in result.output and "--set/--grid" in result.output
    assert not out.exists()


# ----------------------------------------------------------------------- per-run statistics


def test_loop_area_of_shifted_branches_is_the_shift():
    x = np.linspace(0, 1, 51)
    assert loop_area(x, x**2, x[::-1], x[::-1] ** 2 + 0.1) == pytest.approx(0.1)


def test_loop_area_of_a_lagged_linear_response_is_twice_the_lag():
    # a response that follows the control with a lag: up = q - d, down = q + d
    q = np.linspace(0, 1, 101)
    assert loop_area(q, q - 0.05, q[::-1], q[::-1] + 0.05) == pytest.approx(0.1)


def test_loop_area_averages_repeated_controls_and_ignores_the_outside():
    x_up = np.array([0.0, 0.5, 0.5, 1.0])
    y_up = np.array([0.0, 0.4, 0.6, 1.0])  # the mean at 0.5 is 0.5: the line y = x
    x_down = np.array([0.6, 0.3])  # only [0.3, 0.6] is inside both branches
    y_down = np.array([0.6, 0.3])
    assert loop_area(x_up, y_up, x_down, y_down) == pytest.approx(0.0, abs=1e-12)
    assert math.isnan(loop_area(x_up, y_up, [0.95, 0.99], [1.0, 1.0]))


def test_switch_index_needs_persistent_runs():
    assert switch_index([0, 1, 1, 0, 1, 1, 1, 1, 1, 0], 5) == 4
    assert switch_index([1, 1, 1, 1, 0, 1], 5) is None
    with pytest.raises(InputError, match="persistence"):
        switch_index([1], 0)


def test_settle_time_is_the_start_of_the_last_run_of_the_target():
    t = np.arange(10.0)
    decided = [1, 1, 0, 1, 0, 0, 0, 0, 0, 0]
    assert settle_time(t, decided, 0.0, 10.0, target=False) == 4.0
    assert math.isnan(settle_time(t, decided, 0.0, 10.0, target=True))  # censored
    assert settle_time(t, decided, 4.0, 10.0, target=False) == 0.0


def test_recovery_and_fall_times_of_a_linear_ramp():
    t = np.arange(0.0, 60.0, 0.5)
    rise = np.clip((t - 10.0) / 20.0, 0.0, 1.0)  # 0 -> 1 between 10 s and 30 s
    assert half_recovery_time(t, rise, 10.0, 60.0, 0.0, 1.0) == pytest.approx(10.0)
    # 10-90 % of a linear 20-s fall: 0.8 * 20 s
    assert fall_time(t, 1.0 - rise, 10.0, 60.0, 1.0, 0.0) == pytest.approx(16.0)
    assert math.isnan(half_recovery_time(t, rise, 10.0, 60.0, 1.0, 1.0))


@pytest.mark.slow
def test_move_experiment_table_end_to_end():
    table = move_perturbation({"coupling": 1.0, "t0_s": 50.0, "t1_s": 100.0, "duration_s": 150.0,
                               "window_s": 20.0, "step_s": 5.0}, 0)
    assert set(table["segment"]) == {"before", "during", "after"}
    assert np.isfinite(table.select_dtypes("number").to_numpy()).all()
    during = table[(table["t_s"] >= 75.0) & (table["t_s"] < 100.0)]  # window fully moved
    np.testing.assert_allclose(during["q_window"], 0.0)
    assert isinstance(table, pd.DataFrame)


# ------------------------------------------------------------------ the study, on built tables


def _built_sweep(n_seeds=6):
    """A collected-sweep-like table with known loops (threshold 0.4; absorbing if cumulative)."""
    rng = np.random.default_rng(5)
    rows = []
    up = np.round(np.arange(0, 41) * 0.025, 6)
    q = np.concatenate([np.zeros(10), up, up[::-1][1:], np.zeros(10)])
    branch = ["lead"] * 10 + ["up"] * 41 + ["down"] * 40 + ["tail"] * 10
    for memory, window in ((None, 20.0), (None, 40.0), ("cumulative", None)):
        for seed in range(n_seeds):
            on = q > 0.4 + 1e-9
            if memory == "cumulative":
                on = np.maximum.accumulate(on)
            frame = pd.DataFrame({
                "config.memory": memory, "config.window_s": window, "seed": seed,
                "t_s": 2.0 * np.arange(q.size), "q": q, "branch": branch, "q_window": q,
                "mi_bits": 0.5 * q**2 + rng.normal(0, 0.01, q.size), "log10p": -3 * q,
                "detected": on.astype(float), "decision": on.astype(float)})
            rows.append(frame)
    return pd.concat(rows, ignore_index=True)


def _built_move(perturbation=None, n_seeds=6):
    """Decisions that leave 'self' 20 s after the move and return 10 s after t1; MI steps."""
    rng = np.random.default_rng(6)
    t = np.arange(40.0, 240.0, 2.0)
    rows = []
    for memory in (None, "cumulative"):
        for coupling in (0.0, 0.5, 1.0):
            for seed in range(n_seeds):
                level = 0.4 * coupling
                # back over 41 s: half of it at 20.5 s, between two 2-s steps
                mi = np.where(t < 80, level, np.where(t < 160, 0.0,
                                                      level * np.minimum(1, (t - 160) / 41)))
                on = (t < 100) | (t >= 170) if coupling > 0 else np.zeros(t.size, bool)
                rows.append(pd.DataFrame({
                    "config.coupling": coupling, "config.memory": memory,
                    "config.perturbation": perturbation, "seed": seed, "t_s": t,
                    "q": coupling, "q_window": coupling,
                    "mi_bits": mi + rng.normal(0, 1e-4, t.size), "log10p": -5 * mi,
                    "detected": on.astype(float), "decision": on.astype(float)}))
    return pd.concat(rows, ignore_index=True)


@pytest.mark.slow
def test_study_statistics_on_built_tables():
    from thomas.analysis.catastrophe import GILMORE_FLAGS
    from thomas.analysis.control_response import DEFAULT_LOOP_GRID
    from thomas.experiments.control_flags import analyse_selfdetect_control_study

    study = analyse_selfdetect_control_study(_built_sweep(), _built_move(), _built_move("delay"),
                                             seed=0)
    loops = study.loops.set_index(["memory", "measure", "x"])
    # absorbing decision: down = 1 everywhere, up = 0 up to q = 0.4 -> grid points <= 0.4 count
    expected = np.mean(DEFAULT_LOOP_GRID <= 0.4 + 1e-12)
    np.testing.assert_allclose(loops.loc[("cumulative", "decision", "q"), "area"], expected)
    np.testing.assert_allclose(loops.loc[("W=20", "decision", "q"), "area"], 0.0)
    np.testing.assert_allclose(study.switches["q_up"], 0.425)
    moved = study.recovery[study.recovery["coupling"] > 0]
    np.testing.assert_allclose(moved["tau_off_s"].where(moved["memory"] == "W=40").dropna(), 20.0)
    np.testing.assert_allclose(moved["tau_on_s"], 10.0)
    np.testing.assert_allclose(moved["chi"], 0.4, atol=1e-3)
    np.testing.assert_allclose(moved["half_recovery_s"], 22.0)  # first step after 20.5 s
    flags = study.flags
    assert set(GILMORE_FLAGS) <= set(flags.loc[flags["tested"], "flag"])
    ratchet = flags[flags["statistic"].str.startswith("fraction of runs declared self")]
    assert ratchet["value"].tolist() == [1.0]
