"""``thomas phase control-study``: the flags of the self-detection control experiment from the
command line, its inputs checked before the analysis."""

from __future__ import annotations

import json

import pandas as pd
import pytest
from typer.testing import CliRunner

from thomas.cli import app

from tests.experiments.test_perturbation import _built_move, _built_sweep  # noqa: E402


def _write_tables(folder):
    paths = []
    for name, table in (("sweep", _built_sweep()), ("move", _built_move()),
                        ("delay", _built_move("delay"))):
        path = folder / f"{name}.parquet"
        table.to_parquet(path)
        paths.append(str(path))
    return paths


def test_a_table_without_the_study_columns_is_exit_2_naming_it_before_the_analysis(tmp_path):
    sweep, move, delay = _write_tables(tmp_path)
    wrong = tmp_path / "curve.csv"
    pd.DataFrame({"seed": [0], "step": [0], "value": [1.0]}).to_csv(wrong, index=False)
    result = CliRunner().invoke(app, ["phase", "control-study", sweep, str(wrong), delay,
                                      "--out", str(tmp_path / "out")])
    assert result.exit_code == 2, result.output
    assert "curve.csv" in result.output and "no column 't_s'" in result.output
    assert not (tmp_path / "out").exists()  # nothing half-written


def test_a_missing_input_and_a_bad_seed_are_exit_2(tmp_path):
    sweep, move, delay = _write_tables(tmp_path)
    for arguments, named in (([sweep, move, str(tmp_path / "none.parquet")], "none.parquet"),
                             ([sweep, move, delay, "--seed", "-1"], "--seed")):
        result = CliRunner().invoke(app, ["phase", "control-study", *arguments,
                                          "--out", str(tmp_path / "out")])
        assert result.exit_code == 2 and named in result.output, result.output


@pytest.mark.slow
def test_the_command_writes_the_flags_the_library_computes(tmp_path):
    from thomas.experiments.control_flags import analyse_selfdetect_control_study

    sweep, move, delay = _write_tables(tmp_path)
    out = tmp_path / "study"
    result = CliRunner().invoke(app, ["phase", "control-study", sweep, move, delay, "--out", str(out),
                                      "--json"])
    assert result.exit_code == 0, result.output
    payload = json.loads(result.stdout)
    expected = analyse_selfdetect_control_study(_built_sweep(), _built_move(), _built_move("delay"),
                                                seed=0).flags
    written = pd.read_csv(out / "flags.csv")
    assert len(payload["flags"]) == len(expected) == len(written)
    assert [row["flag"] for row in payload["flags"]] == expected["flag"].tolist()
    pd.testing.assert_series_equal(written["p_value"], expected["p_value"].astype(float),
                                   check_names=False)
    for name in ("report.md", "hysteresis.png", "move.png", "loops.csv", "controls.csv"):
        assert (out / name).is_file(), name
    assert "| flag |" in (out / "report.md").read_text()
