"""The phase study's sweepable experiments (thomas.experiments.studies), on tiny settings."""

import re

import numpy as np
import pytest

from thomas.errors import InputError

pytest.importorskip("mujoco")

from thomas.experiments import sweep  # noqa: E402
from thomas.experiments.studies import (  # noqa: E402
    BUTTONS_METRIC_SOURCES, BUTTONS_STATE_METRICS,
    FEATURE_CLASSES,
    BUTTONS_CHECKPOINT_METRICS,
    buttons_curve,
    selfdetect_evidence,
)


def test_registered_through_the_self_registering_modules():
    assert "thomas.experiments.studies" in sweep.SELF_REGISTERING_MODULES
    assert sweep.get_experiment("selfdetect_evidence") is selfdetect_evidence
    assert sweep.get_experiment("buttons_curve") is buttons_curve


def test_selfdetect_evidence_columns_and_classes():
    table = selfdetect_evidence({"duration_s": 20.0, "n_points": 4}, seed=1)
    expected = {"t_s", "n_features"} | {f"{c}_{q}" for c in FEATURE_CLASSES
                                        for q in ("mi_bits", "log10p", "detected")}
    assert set(table.columns) == expected
    assert len(table) >= 2
    assert np.all(np.diff(table["t_s"]) > 0) and table["t_s"].iloc[-1] <= 20.0
    assert np.isfinite(table.drop(columns="t_s").to_numpy(dtype=float)).all()
    assert ((table.filter(like="_detected") >= 0) & (table.filter(like="_detected") <= 1)).all().all()
    assert (table.filter(like="_log10p") <= 0).all().all()
    # the robot's own features carry more I(M;D) than the other arm's and the scenery's
    last = table.iloc[-1]
    assert last["self_mi_bits"] > last["other_mi_bits"]
    assert last["self_mi_bits"] > last["static_mi_bits"]


def test_buttons_curve_is_a_trailing_mean_of_the_pushes():
    n_pushes, window = 20, 5
    table = buttons_curve({"n_pushes": n_pushes, "window": window, "strategy": "random"}, seed=3)
    assert list(table.columns) == ["training_pushes", "buzzer", *BUTTONS_METRIC_SOURCES,
                                   *BUTTONS_STATE_METRICS]
    assert table["training_pushes"].tolist() == list(range(window, n_pushes + 1))
    assert np.isfinite(table.to_numpy(dtype=float)).all()
    assert set(np.unique(table["buzzer"])) <= {0.0, 1.0}
    # buzzer_rate recomputed from the 0/1 outcomes (the first window-1 are not in the table)
    full = buttons_curve({"n_pushes": n_pushes, "window": 1, "strategy": "random"}, seed=3)
    rolled = np.convolve(full["buzzer"], np.ones(window) / window, mode="valid")
    np.testing.assert_allclose(table["buzzer_rate"], rolled)
    assert (full["forward_error_px"] >= 0).all()
    # H(M|V) over all patches and over S: at most 1 bit (binary M) and not smoothed by the window
    for metric in BUTTONS_STATE_METRICS:
        assert ((table[metric] > 0) & (table[metric] <= 1.0 + 1e-12)).all()
        np.testing.assert_array_equal(table[metric], full[metric].iloc[window - 1:])


@pytest.mark.parametrize("function, config, message", [
    (selfdetect_evidence, {"durations": 5.0}, "durations: unknown key.*valid: .*duration_s"),
    (buttons_curve, {"pushes": 10}, "pushes: unknown key.*valid: .*n_pushes"),
    (buttons_curve, {"window": 0}, r"window: must be an integer in \[1, 1000000\], got 0"),
    (buttons_curve, {"window": 200}, r"window: must be an integer in \[1, n_pushes = 150\], got 200"),
])
def test_bad_config_raises(function, config, message):
    with pytest.raises(InputError, match=message):
        function(config, seed=0)


def test_buttons_curve_carries_every_checkpoint_measure_of_the_same_run():
    from thomas.buttons import ButtonsConfig, run_buttons

    config = {"n_pushes": 20, "window": 5, "strategy": "random", "checkpoint_every": 10, "eval_pushes": 4}
    table = buttons_curve(config, seed=3)
    # the reference: the same run through run_buttons directly
    reference = run_buttons(ButtonsConfig(strategy="random", n_pushes=20, seed=3, panel_seed=0,
                                          checkpoints=(10, 20), n_eval_pushes=4,
                                          novel_panel_seeds=())).evaluation.set_index("training_pushes")
    at = table.set_index("training_pushes")
    for metric in BUTTONS_CHECKPOINT_METRICS:
        if metric in reference:
            np.testing.assert_array_equal(at.loc[[10, 20], metric].to_numpy(),
                                          reference.loc[[10, 20], metric].astype(float).to_numpy())
    assert at.loc[[10, 20], "success_rate"].between(0, 1).all()
    assert at.drop(index=[10, 20])["success_rate"].isna().all()  # only checkpoints are evaluated
    # training curves are those of the run without checkpoints (evaluation pushes change nothing)
    plain = buttons_curve({k: v for k, v in config.items() if k not in ("checkpoint_every", "eval_pushes")}, seed=3)
    np.testing.assert_array_equal(table["buzzer_rate"], plain["buzzer_rate"])


@pytest.mark.parametrize("experiment, config, message", [
    ("buttons_curve", {"strategy": "nope"}, "strategy: must be one of"),
    ("buttons_curve", {"n_pushes": "ten"}, "n_pushes: must be an integer in [1, 1000000], got 'ten'"),
    ("buttons_curve", {"checkpoint_every": -5}, "checkpoint_every: must be an integer in [0, "),
    ("buttons_curve", {"eval_pushes": 2.5}, "eval_pushes: must be an integer in [0, 10000], got 2.5"),
    ("buttons_curve", {"novel_panel_seeds": 1001}, "novel_panel_seeds: must be a list of distinct"),
    ("buttons_curve", {"smoothing": -1.0}, "smoothing"),
    ("selfdetect_evidence", {"fps": 0}, "fps: must be a finite number in (0, 1000], got 0"),
    ("selfdetect_evidence", {"n_points": 1.5}, "n_points: must be an integer in [1, 100000], got 1.5"),
])
def test_bad_sweep_configs_are_exit_2_before_any_run(tmp_path, experiment, config, message):
    """Every config of a --grid is checked before work: nothing is run or written."""
    from typer.testing import CliRunner

    from thomas.cli import app

    (key, value), = config.items()
    good = {"buttons_curve": "n_pushes=50", "selfdetect_evidence": "duration_s=5"}[experiment]
    bad = value if isinstance(value, str) else repr(value)
    out = tmp_path / "never"
    result = CliRunner().invoke(app, ["sweep", "run", experiment, "--out", str(out), "--seeds", "1",
                                      "--set", good, "--set", f"{key}={bad}"])
    assert result.exit_code == 2, result.output
    assert message in result.output and "--set/--grid" in result.output
    assert not out.exists()
    with pytest.raises(InputError, match=re.escape(message)):
        sweep.check_configs(experiment, [config])


def test_good_sweep_configs_pass_the_check():
    sweep.check_configs("buttons_curve", [{"n_pushes": 100, "window": 1, "checkpoint_every": 5,
                                           "eval_pushes": 10, "novel_panel_seeds": [1001],
                                           "strategy": "random"}])
    sweep.check_configs("selfdetect_evidence", [{"duration_s": 20.0, "n_points": 4}])


@pytest.mark.ray
@pytest.mark.slow  # ~18 s, most of it starting ray
def test_ray_engine_runs_the_h2_sweep_like_the_local_pool(tmp_path):
    """A tiny buttons_curve sweep with checkpoint measures: the ray engine records what the local
    pool records (same experiment, config ids, values)."""
    import shutil
    import tempfile
    from pathlib import Path

    import pandas as pd

    pytest.importorskip("ray")
    spec = sweep.SweepSpec.grid("buttons_curve", base={"n_pushes": 8, "window": 1, "checkpoint_every": 4,
                                                        "eval_pushes": 1},
                                grid={"strategy": ["random", "uncertainty_reduction"]}, seeds=[0])
    short = Path(tempfile.mkdtemp(prefix="thb", dir="/tmp"))  # Unix sockets: paths < 108 bytes
    try:
        on_ray = sweep.run_sweep(spec, short / "r", engine="ray", workers=1)
        local = sweep.run_sweep(spec, tmp_path / "l", workers=1)
        assert on_ray.complete and local.complete
        ray_table = pd.read_parquet(on_ray.results_path)
        pd.testing.assert_frame_equal(ray_table, pd.read_parquet(local.results_path))
        assert set(ray_table["config.strategy"]) == {"random", "uncertainty_reduction"}
        assert ray_table["success_rate"].notna().sum() == 2 * 2  # checkpoints 4 and 8, two configs
    finally:
        shutil.rmtree(short)
