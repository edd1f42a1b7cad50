"""The phase study of a sweep: per-config summaries, coincidence of two metrics, the report."""

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from thomas.analysis.generators import logistic_jump
from thomas.analysis.study import analyse_sweep, sweep_curves
from thomas.cli import app

LAG = 15


def _two_metric_sweep(n_seeds=12, n_steps=200):
    rows = []
    for config, lag in (("lagged", LAG), ("smooth", None)):
        for seed in range(n_seeds):
            rng = np.random.default_rng(seed)
            onset = float(rng.uniform(60, 120))
            first, _ = logistic_jump(n_steps, onset=onset, width=2, seed=rng)
            if lag is None:
                second = np.linspace(0.1, 0.9, n_steps) + rng.normal(0, 0.05, n_steps)
            else:
                second, _ = logistic_jump(n_steps, onset=onset + lag, width=2, direction="fall",
                                          seed=rng)
            rows.append(pd.DataFrame({"config_id": config, "seed": seed, "step": np.arange(n_steps),
                                      "success": first, "entropy": second}))
    return pd.concat(rows, ignore_index=True)


def test_coincidence_recovers_the_lag_and_summary_counts():
    study = analyse_sweep(_two_metric_sweep(), metrics=["success", "entropy"], flags=False)
    summary = study.summary.set_index(["config_id", "metric"])
    assert summary.loc[("lagged", "success"), "n_transitions"] == 12
    assert summary.loc[("smooth", "entropy"), "n_transitions"] == 0
    pair = study.coincidence.set_index("config_id")
    assert abs(pair.loc["lagged", "median_lag"] - LAG) < 1.5
    assert pair.loc["lagged", "lag_ci"][0] <= LAG <= pair.loc["lagged", "lag_ci"][1] + 1
    assert pair.loc["lagged", "wilcoxon_p"] < 0.01 and pair.loc["lagged", "spearman_rho"] > 0.9
    assert pair.loc["smooth", "n_both"] == 0 and pd.isna(pair.loc["smooth", "median_lag"])


def test_report_and_cli(tmp_path):
    table = _two_metric_sweep(n_seeds=6)
    table.to_parquet(tmp_path / "results.parquet")
    result = CliRunner().invoke(app, ["phase", "study", str(tmp_path), "-m", "success",
                                      "-m", "entropy", "--out", str(tmp_path / "report"), "--no-flags"])
    assert result.exit_code == 0, result.output
    report = (tmp_path / "report" / "report.md").read_text()
    assert "Do the transitions coincide?" in report and "Catastrophe flags" not in report
    assert len(list((tmp_path / "report").glob("phase-*.png"))) == 4
    assert pd.read_parquet(tmp_path / "report" / "runs.parquet").shape[0] == 24
    bad = CliRunner().invoke(app, ["phase", "study", str(tmp_path), "-m", "nope",
                                   "--out", str(tmp_path / "r2")])
    assert bad.exit_code == 2 and "nope" in bad.output


def test_steps_where_a_measure_was_not_taken_are_left_out_of_its_curves():
    results = pd.DataFrame({"config_id": "c", "seed": [0, 0, 0, 0, 1, 1, 1, 1],
                            "training_pushes": [1, 2, 3, 4, 1, 2, 3, 4],
                            "success_rate": [np.nan, 0.5, np.nan, 1.0, np.nan, 0.25, np.nan, 0.75]})
    curves = sweep_curves(results, metric="success_rate", step="training_pushes", config_id="c")
    assert curves["step"].tolist() == [2, 4, 2, 4]
    assert curves["value"].tolist() == [0.5, 1.0, 0.25, 0.75]
    with_inf = results.assign(success_rate=results["success_rate"].fillna(np.inf))
    with pytest.raises(ValueError, match="finite"):
        sweep_curves(with_inf, metric="success_rate", step="training_pushes", config_id="c")


def _one_run_sweep(tmp_path, values):
    path = tmp_path / "results.parquet"
    pd.DataFrame({"config_id": "c", "seed": 0, "step": np.arange(len(values)),
                  "value": values}).to_parquet(path)
    return path


def test_phase_study_says_how_many_rows_it_left_out(tmp_path):
    values, _ = logistic_jump(120, onset=60.0, width=2, sd=0.02, seed=0)
    values[::3] = np.nan  # a third of the steps without a measurement
    path = _one_run_sweep(tmp_path, values)
    result = CliRunner().invoke(app, ["phase", "study", str(path), "-m", "value", "--no-flags",
                                      "--out", str(tmp_path / "study")])
    assert result.exit_code == 0, result.output
    assert "warning: --metric value: 40 of 120 rows have no value" in " ".join(result.stderr.split())
    summary = pd.read_csv(tmp_path / "study" / "summary.csv")
    assert summary["rows_without_value"].tolist() == [40]


def test_phase_study_refuses_a_run_without_any_value(tmp_path):
    from tests.cli_contract import error_line

    path = _one_run_sweep(tmp_path, np.full(50, np.nan))
    out = tmp_path / "study"
    result = CliRunner().invoke(app, ["phase", "study", str(path), "-m", "value", "--no-flags",
                                      "--out", str(out)])
    assert result.exit_code == 2
    assert "metric 'value' has no value at all in seed 0" in error_line(result)
    assert not out.exists()
