"""Phase detection: power and onset accuracy on jumps, smooth curves rejected, CLI and bad input."""

import json

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from thomas.analysis.ar1_projection import fit_shapes
from thomas.analysis.curves import read_curves
from thomas.analysis.generators import curve_collection, logistic_jump
from thomas.analysis.phase import PhaseDetector, phase_report, results_frame
from thomas.cli import app
from thomas.errors import InputError

ONSET_TOLERANCE = 0.02
"""Onsets must lie within 2 % of the curve's length of the truth."""


def test_projection_matches_direct_least_squares():
    rng = np.random.default_rng(0)
    n = 80
    u = np.linspace(0, 1, n)
    basis = np.vstack([u, np.exp(-u / 0.3), u**2])
    y = 0.2 + 0.7 * np.exp(-u / 0.3) + rng.normal(0, 0.05, n)
    fit = fit_shapes(basis, y[None, :], phis=np.array([0.0]))
    design = np.column_stack([np.ones(n - 1), basis[1][1:]])
    coef, rss, *_ = np.linalg.lstsq(design, y[1:], rcond=None)
    m = n - 1
    assert fit.index[0] == 1
    assert fit.level[0] == pytest.approx(coef[0], rel=1e-9)
    assert fit.amplitude[0] == pytest.approx(coef[1], rel=1e-9)
    assert fit.loglik[0] == pytest.approx(-0.5 * m * (np.log(2 * np.pi * rss[0] / m) + 1), rel=1e-9)


def test_projection_whitening_matches_quasi_differenced_regression():
    rng = np.random.default_rng(1)
    n, phi = 60, 0.7
    u = np.linspace(0, 1, n)
    g = 1 / (1 + np.exp(-(u - 0.5) / 0.05))
    y = 0.1 + 0.8 * g + rng.normal(0, 0.1, n)
    fit = fit_shapes(g[None, :], y[None, :], phis=np.array([phi]))
    design = np.column_stack([np.full(n - 1, 1 - phi), g[1:] - phi * g[:-1]])
    coef, rss, *_ = np.linalg.lstsq(design, y[1:] - phi * y[:-1], rcond=None)
    assert fit.level[0] == pytest.approx(coef[0], rel=1e-8)
    assert fit.amplitude[0] == pytest.approx(coef[1], rel=1e-8)
    assert fit.sigma[0] ** 2 == pytest.approx(rss[0] / (n - 1), rel=1e-8)


@pytest.mark.parametrize(
    ("n_steps", "noise", "options"),
    [
        (150, "gaussian", {"sd": 0.05}),
        (300, "ar1", {"sd": 0.08, "phi": 0.7}),
        (600, "binomial", {"trials": 10}),
    ],
)
@pytest.mark.parametrize("direction", ["rise", "fall"])
def test_clear_jumps_found_with_onset_within_two_percent(n_steps, noise, options, direction):
    curves, truth = curve_collection("logistic_jump", 20, n_steps=n_steps, seed=11, noise=noise,
                                     direction=direction, width=0.01 * n_steps, **options)
    results = PhaseDetector().detect(curves)
    assert [r.run for r in results] == list(truth["run"])
    assert all(r.transition for r in results)
    errors = np.abs(np.array([r.onset for r in results]) - truth["onset"].to_numpy()) / n_steps
    assert errors.max() <= ONSET_TOLERANCE
    assert all(r.direction == direction for r in results)
    assert all(r.ci[0] <= r.onset <= r.ci[1] for r in results)


@pytest.mark.parametrize("kind", ["exponential", "power", "linear"])
def test_smooth_curves_not_called_transitions(kind):
    curves, _ = curve_collection(kind, 30, n_steps=300, seed=5, noise="ar1", sd=0.05, phi=0.5)
    results = PhaseDetector().detect(curves)
    assert np.mean([r.transition for r in results]) <= 0.1


def test_cusp_fold_is_a_transition_at_the_fold():
    curves, truth = curve_collection("cusp_fold", 10, n_steps=300, seed=3, sd=0.05)
    results = PhaseDetector().detect(curves)
    assert all(r.transition for r in results)
    errors = np.abs(np.array([r.onset for r in results]) - truth["onset"].to_numpy()) / 300
    assert errors.max() <= ONSET_TOLERANCE


def test_wide_sigmoid_is_not_abrupt():
    values, _ = logistic_jump(300, onset=150, width=40, sd=0.02, seed=0)
    result = PhaseDetector().detect_curve(np.arange(300), values, run="s")
    assert result.significant and not result.abrupt and not result.transition


def test_onset_interval_covers_truth_at_nominal_rate():
    curves, truth = curve_collection("logistic_jump", 60, n_steps=200, seed=8, width=4, sd=0.1)
    results = PhaseDetector().detect(curves)
    covered = [r.ci[0] <= t <= r.ci[1] for r, t in zip(results, truth["onset"]) if r.transition]
    assert len(covered) >= 55
    assert np.mean(covered) >= 0.85


def test_bootstrap_p_value_separates_jump_from_smooth():
    jump, _ = logistic_jump(150, onset=70, width=2, sd=0.1, seed=1)
    smooth, _ = curve_collection("exponential", 1, n_steps=150, seed=2, sd=0.1)
    detector = PhaseDetector(n_bootstrap=49, seed=0)
    assert detector.detect_curve(np.arange(150), jump).p_smooth == pytest.approx(1 / 50)
    assert detector.detect(smooth)[0].p_smooth > 0.05


def test_irregular_steps_and_short_runs():
    values, truth = logistic_jump(120, onset=60, width=1, sd=0.05, seed=4)
    steps = np.arange(120) * 10.0 + 5
    result = PhaseDetector().detect_curve(steps, values)
    assert abs(result.onset - (5 + 10 * truth.onset)) <= ONSET_TOLERANCE * 1200
    short = PhaseDetector().detect_curve(np.arange(10), np.arange(10.0))
    assert not short.transition and short.note


def test_results_frame_and_report_shapes():
    curves, _ = curve_collection("logistic_jump", 3, n_steps=150, seed=0, width=2)
    results = PhaseDetector().detect(curves)
    frame = results_frame(results)
    assert {"run", "transition", "onset", "ci_low", "ci_high", "bic_logistic"} <= set(frame)
    report = phase_report(results)
    assert report["summary"]["n_transitions"] == 3
    json.dumps(report)


def test_cli_json(tmp_path):
    jumps, _ = curve_collection("logistic_jump", 2, n_steps=200, seed=0, width=2)
    smooth, _ = curve_collection("power", 2, n_steps=200, seed=1)
    path = tmp_path / "curves.csv"
    pd.concat([jumps, smooth]).to_csv(path, index=False)
    result = CliRunner().invoke(app, ["phase", "detect", str(path), "--json",
                                      "--plot", str(tmp_path / "f.png")])
    assert result.exit_code == 0, result.output
    runs = json.loads(result.stdout)["runs"]
    assert [r["run"] for r in runs] == ["logistic_jump-0", "logistic_jump-1", "power-0", "power-1"]
    assert [r["transition"] for r in runs] == [True, True, False, False]
    for r in runs:
        assert {"run", "transition", "onset", "ci", "width", "p_smooth", "best_smooth_model"} <= set(r)
    assert runs[0]["ci"][0] <= runs[0]["onset"] <= runs[0]["ci"][1]
    assert runs[2]["onset"] is None and runs[2]["ci"] is None
    assert (tmp_path / "f.png").stat().st_size > 0


@pytest.mark.parametrize(
    ("text", "row", "column"),
    [
        ("run,step\na,1\n", None, "value"),
        ("run,step,value\na,1,0.5\na,2,oops\n", 2, "value"),
        ("run,step,value\na,1,0.5\na,,0.4\n", 2, "step"),
        ("run,step,value\na,1,0.5\na,2,NaN\n", 2, "value"),
        ("run,step,value\na,1,0.5\na,1,0.4\n", 2, "step"),
    ],
)
def test_bad_input_names_file_row_and_column(tmp_path, text, row, column):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError) as caught:
        read_curves(path)
    assert caught.value.row == row and caught.value.column == column
    assert str(path) in str(caught.value)
    result = CliRunner().invoke(app, ["phase", "detect", str(path), "--json"])
    assert result.exit_code == 2
    assert "Traceback" not in result.output


def test_metric_option_selects_column(tmp_path):
    curves, _ = curve_collection("logistic_jump", 1, n_steps=150, seed=0, width=2)
    curves["other"] = np.linspace(0, 1, len(curves))
    path = tmp_path / "c.csv"
    curves.to_csv(path, index=False)
    ok = CliRunner().invoke(app, ["phase", "detect", str(path), "--json", "--metric", "other"])
    assert ok.exit_code == 0
    assert json.loads(ok.stdout)["runs"][0]["transition"] is False
    missing = CliRunner().invoke(app, ["phase", "detect", str(path), "--metric", "nope"])
    assert missing.exit_code == 2


def test_runs_with_different_step_grids_and_edge_cases():
    short, _ = curve_collection("logistic_jump", 2, n_steps=200, seed=1, onset=100.0, width=1)
    long, _ = curve_collection("logistic_jump", 2, n_steps=300, seed=2, onset=150.0, width=1)
    long["run"] = long["run"] + "-long"
    results = PhaseDetector().detect(pd.concat([short, long]))
    assert [round(r.onset) for r in results] == [100, 100, 150, 150]
    detector = PhaseDetector()
    assert not detector.detect_curve(np.arange(100), np.ones(100)).transition
    step = detector.detect_curve(np.arange(100), np.r_[np.zeros(50), np.ones(50)])
    assert step.transition and step.onset == pytest.approx(49.5, abs=0.5)
    with pytest.raises(ValueError, match="increasing"):
        detector.detect_curve([0, 2, 1] * 10, np.zeros(30))


@settings(max_examples=12, deadline=None)
@given(scale=st.floats(1e-3, 1e3), shift=st.floats(-1e3, 1e3), flip=st.booleans(),
       step_scale=st.floats(0.01, 100.0), step_shift=st.floats(-1e4, 1e4))
def test_decision_invariant_under_affine_changes_of_value_and_time(scale, shift, flip, step_scale,
                                                                    step_shift):
    values, _ = logistic_jump(150, onset=70.0, width=3, sd=0.15, seed=3)
    smooth, _ = curve_collection("exponential", 1, n_steps=150, seed=4, sd=0.05)
    detector = PhaseDetector()
    steps = np.arange(150.0)
    sign = -1.0 if flip else 1.0
    for curve in (values, smooth["value"].to_numpy()):
        base = detector.detect_curve(steps, curve)
        moved = detector.detect_curve(step_shift + step_scale * steps, shift + sign * scale * curve)
        assert moved.transition == base.transition
        # the fit centres each curve, so a large shift over a small scale (91 + 1e-3 x curve: 5 digits)
        # costs no more than rounding; before centring this case was 1.2e-4 relative off
        assert moved.delta_bic == pytest.approx(base.delta_bic, abs=1e-8 * (1 + abs(base.delta_bic)))
        if base.transition:
            assert moved.onset == pytest.approx(step_shift + step_scale * base.onset, rel=1e-9,
                                                abs=1e-6 * step_scale)
            assert (moved.direction == base.direction) != flip


# -- the scikit-learn protocol (issue 12 item 2) and parameter checks (issue 13) ---------------


def test_phase_detector_stores_its_arguments_and_detects_what_it_fits():
    # the estimator protocol itself: tests/contract/test_estimator_battery.py
    curves, _ = curve_collection("logistic_jump", 2, n_steps=80, seed=0, width=2)
    detector = PhaseDetector(smooth_models=["linear", "exponential"], n_bootstrap=9, seed=3,
                             n_onsets=30, n_widths=6).fit(curves)
    assert detector.smooth_models == ["linear", "exponential"]  # stored as given, not a tuple
    assert [r.run for r in detector.results_] == list(dict.fromkeys(curves["run"]))
    assert results_frame(detector.results_).equals(results_frame(detector.detect(curves)))


@pytest.mark.parametrize("params, name", [
    ({"bic_margin": float("nan")}, "bic_margin"),
    ({"bic_margin": "7"}, "bic_margin"),
    ({"max_width_fraction": 0.0}, "max_width_fraction"),
    ({"max_width_fraction": 1.5}, "max_width_fraction"),
    ({"n_bootstrap": -5}, "n_bootstrap"),
    ({"n_bootstrap": 2.5}, "n_bootstrap"),
    ({"n_bootstrap": 10**9}, "n_bootstrap"),
    ({"alpha": 1.0}, "alpha"),
    ({"confidence": 0.0}, "confidence"),
    ({"n_onsets": 1}, "n_onsets"),
    ({"n_onsets": 1000, "n_widths": 1000}, "n_onsets"),
    ({"smooth_models": "linear"}, "smooth_models"),
    ({"smooth_models": ["linear", "cubic"]}, "smooth_models"),
    ({"smooth_models": []}, "smooth_models"),
    ({"seed": -1}, "seed"),
])
def test_bad_parameters_are_refused_in_fit_naming_the_parameter(params, name):
    curves, _ = curve_collection("logistic_jump", 1, n_steps=40, seed=0, width=2)
    detector = PhaseDetector(**params)  # the constructor accepts anything (clone-able)
    with pytest.raises(InputError, match=f"^{name}: "):
        detector.fit(curves)
    with pytest.raises(InputError, match=f"^{name}: "):
        detector.detect_curve(np.arange(40), np.zeros(40))


def test_constant_series_is_reported_without_a_decision():
    curves = pd.DataFrame({"run": ["flat"] * 50 + ["jump"] * 50, "step": list(range(50)) * 2,
                           "value": [2.0] * 50 + [0.0] * 25 + [1.0] * 25})
    flat, jump = PhaseDetector().fit(curves).results_
    assert flat.note == "constant series" and not flat.abrupt and not flat.transition
    assert jump.transition and jump.onset == pytest.approx(24.5, abs=0.5)


@pytest.mark.parametrize("options, words", [
    (["--max-width", "0"], "--max-width"),
    (["--bic-margin", "nan"], "--bic-margin"),
    (["--bootstrap", "-5"], "--bootstrap"),
    (["--seed", "-1"], "--seed"),
    (["--plot", "figure.nope"], "unknown image format"),
])
def test_cli_bad_options_exit_2_before_reading(tmp_path, options, words):
    missing = tmp_path / "not-read.csv"  # options are checked before the file is looked at
    result = CliRunner().invoke(app, ["phase", "detect", str(missing), *options])
    assert result.exit_code == 2 and words in result.output and "Traceback" not in result.output


@pytest.mark.parametrize("content, words", [
    (None, "is a directory"),
    (b"run,step,value\n\xe9,1,2\n", "not UTF-8"),
    (b"", "empty file"),
    (b"run,step,value\na,1,0.5\n\n\na,2,oops\n", "row 2 (line 5)"),
])
def test_cli_unreadable_curves_exit_2(tmp_path, content, words):
    path = tmp_path / "curves[red].csv"
    if content is None:
        path.mkdir()
    else:
        path.write_bytes(content)
    result = CliRunner().invoke(app, ["phase", "detect", str(path)])
    assert result.exit_code == 2, result.output
    flat = " ".join(result.output.split())
    assert words in flat and str(path) in flat and "Traceback" not in result.output
