"""One command line: choices from the registries, --json where a command prints results, one
duration name, one message shape for ranges, tables whole at 80 columns and in a pipe."""

from __future__ import annotations

import io
import json

import numpy as np
import pandas as pd
import pytest
from rich.console import Console
from rich.table import Table
from typer.testing import CliRunner

from tests.recordings import write_recording
from thomas.cli import app
from thomas.cli.tables import print_table
from thomas.information.significance import available_corrections
from thomas.selfdetect import TESTS

runner = CliRunner()


@pytest.fixture(scope="module")
def recording_files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("recording")
    write_recording(folder, 3, duration_s=60.0, fps=20.0)
    return folder


def test_test_and_correction_choices_are_the_registries(recording_files):
    commands, tracks = str(recording_files / "commands.csv"), str(recording_files / "tracks.csv")
    result = runner.invoke(app, ["selfdetect", commands, tracks, "--correction", "fdr"])
    assert result.exit_code == 2
    assert f"choose one of {', '.join(available_corrections())}" in result.output
    assert {"bh", "by", "holm", "bonferroni"} <= set(available_corrections())
    result = runner.invoke(app, ["selfdetect", commands, tracks, "--test", "nope"])
    offered = result.output.split("choose one of ")[1].strip().split(", ")
    assert set(offered) == set(TESTS) - {"transfer-entropy"}


@pytest.mark.parametrize("correction", ["by", "bonferroni"])
def test_every_registered_correction_runs_and_controls_what_it_says(recording_files, correction):
    commands, tracks = str(recording_files / "commands.csv"), str(recording_files / "tracks.csv")
    result = runner.invoke(app, ["selfdetect", commands, tracks, "--test", "circular-shift",
                                 "--correction", correction, "--json"])
    assert result.exit_code == 0, result.output
    payload = json.loads(result.stdout)
    assert payload["correction"] == correction
    table = runner.invoke(app, ["selfdetect", commands, tracks, "--test", "circular-shift",
                                "--correction", correction])
    level = {"by": "BY FDR", "bonferroni": "FWER"}[correction]
    assert f"circular-shift, {level} 0.05" in " ".join(table.stdout.split())


def test_babble_alpha_says_its_default_test_controls_the_family_wise_error():
    import typer

    babble = typer.main.get_command(app).commands["babble"]
    alpha = next(p for p in babble.params if "--alpha" in p.opts)
    assert "The default test (schedule-redraw) and gap-permutation control the family-wise error" \
        in alpha.help
    assert next(p for p in babble.params if "--test" in p.opts).default == "schedule-redraw"


@pytest.mark.parametrize("arguments, message", [
    (["--pushes", "0"], "--pushes: must be an integer in [1, 1000000], got 0"),
    (["--candidates", "0"], "--candidates: must be an integer in [1, 100000], got 0"),
    (["--eval-pushes", "-1"], "--eval-pushes: must be an integer in [0, 10000], got -1"),
    (["--switch-patience", "0"], "--switch-patience: must be an integer >= 1, got 0"),
    (["--refine", "-1"], "--refine: must be an integer in [0, 100000], got -1"),
    (["--pushes", "10", "--checkpoints", "5,11"], "--checkpoints: must be an integer in [0, 10], got 11"),
    (["--checkpoints", "a,b"], "--checkpoints: must be comma-separated integers, got 'a,b'"),
])
def test_buttons_ranges_in_the_one_message_shape(tmp_path, arguments, message):
    result = runner.invoke(app, ["buttons", *arguments, "--out", str(tmp_path / "out")])
    assert result.exit_code == 2
    assert result.output.strip() == f"error: {message}"
    assert not (tmp_path / "out").exists()


def test_demo_takes_the_duration_as_babble_does_and_the_old_name_still(tmp_path):
    out = str(tmp_path / "out")
    for arguments, line in ((["--duration", "-1"], "error: --duration: must be a finite number in (0, "
                                                   "86400], got -1.0"),
                            (["--babbling-s", "0"], "error: --babbling-s: must be a finite number in "
                                                    "(0, 86400], got 0.0"),
                            (["--babbling-s", "5", "--duration", "3"],
                             "error: --babbling-s: the old name of --duration; give one of them")):
        result = runner.invoke(app, ["demo", *arguments, "--out", out])
        assert result.exit_code == 2 and result.output.strip() == line, result.output
    help_text = runner.invoke(app, ["demo", "--help"]).stdout
    assert "--duration" in help_text and "--babbling-s" not in help_text  # the old name is hidden


def _sweep_file(tmp_path):
    from thomas.analysis.generators import logistic_jump

    rows = [pd.DataFrame({"config_id": "c", "seed": seed, "step": np.arange(120),
                          "value": logistic_jump(120, onset=60.0, width=2, sd=0.02, seed=seed)[0]})
            for seed in range(4)]
    path = tmp_path / "results.parquet"
    pd.concat(rows, ignore_index=True).to_parquet(path)
    return path


def test_phase_study_json_is_the_tables_it_writes(tmp_path):
    path = _sweep_file(tmp_path)
    out = tmp_path / "study"
    result = runner.invoke(app, ["phase", "study", str(path), "-m", "value", "--no-flags",
                                 "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    payload = json.loads(result.stdout)
    assert payload["report"] == str(out / "report.md") and (out / "report.md").is_file()
    written = pd.read_csv(out / "summary.csv")
    assert [row["n_transitions"] for row in payload["summary"]] == written["n_transitions"].tolist()
    assert payload["summary"][0]["n_runs"] == 4


def _wide_table():
    table = Table(title="a table wider than 80 columns")
    headers = ["training pushes", "exploitation success", "landed in chosen patch", "novel AUC",
               "novel AUC board", "novel AUC in buttons", "look-alike AP", "H(M|V) (S, bits)"]
    for header in headers:
        table.add_column(header, justify="right")
    table.add_row("200", "92%", "85%", "0.912", "0.871", "0.655", "0.301", "0.0123")
    return table, headers


def test_a_table_in_a_pipe_is_whole_one_line_per_row():
    table, headers = _wide_table()
    buffer = io.StringIO()
    print_table(table, Console(file=buffer, width=80))  # a file: not a terminal
    lines = buffer.getvalue().splitlines()
    assert "…" not in buffer.getvalue()
    header = next(line for line in lines if "training pushes" in line)
    assert all(h in header for h in headers)  # every header whole, on one line
    row = next(line for line in lines if "0.0123" in line)
    assert row.split() == ["200", "92%", "85%", "0.912", "0.871", "0.655", "0.301", "0.0123"]
    assert all(line == line.rstrip() for line in lines)


def test_a_table_in_an_80_column_terminal_folds_but_never_cuts_a_number():
    table, _ = _wide_table()
    buffer = io.StringIO()
    print_table(table, Console(file=buffer, width=80, force_terminal=True, color_system=None))
    text = buffer.getvalue()
    assert "…" not in text
    assert all(len(line) <= 80 for line in text.splitlines())
    for number in ("0.912", "0.871", "0.655", "0.301", "0.0123", "92%"):
        assert number in text  # whole, not folded over two lines


def test_selfdetect_table_in_a_pipe_has_no_cut_cells(recording_files):
    result = runner.invoke(app, ["selfdetect", str(recording_files / "commands.csv"),
                                 str(recording_files / "tracks.csv"), "--test", "circular-shift"])
    assert result.exit_code == 0, result.output
    assert "…" not in result.stdout
    header = next(line for line in result.stdout.splitlines() if "feature" in line)
    assert "I bits" in header and "delay s [95% CI]" in header


@pytest.mark.slow
def test_buttons_json(tmp_path):
    pytest.importorskip("mujoco")
    out = tmp_path / "run"
    result = runner.invoke(app, ["buttons", "--pushes", "2", "--candidates", "5", "--eval-pushes", "1",
                                 "--checkpoints", "2", "--json", "--out", str(out)])
    assert result.exit_code == 0, result.output
    payload = json.loads(result.stdout)
    assert payload["summary"] == json.loads((out / "summary.json").read_text())
    evaluation = pd.read_parquet(out / "evaluation.parquet")
    assert [row["training_pushes"] for row in payload["evaluation"]] == evaluation["training_pushes"].tolist()
    assert str(out / "pushes.parquet") in payload["files"]


def test_every_out_option_has_the_short_name():
    import typer

    group = typer.main.get_command(app)
    commands = []
    for name, command in group.commands.items():
        commands += list(command.commands.values()) if hasattr(command, "commands") else [command]
    outs = [p for c in commands for p in c.params if "--out" in p.opts]
    assert len(outs) >= 8
    assert all("-o" in p.opts for p in outs), [p.opts for p in outs]


@pytest.mark.slow
def test_demo_json_lists_what_it_wrote(tmp_path):
    pytest.importorskip("mujoco")
    pytest.importorskip("mcap")
    out = tmp_path / "demo"
    result = runner.invoke(app, ["demo", "--duration", "5", "--pushes", "3", "--json", "--out", str(out)])
    assert result.exit_code == 0, result.output
    payload = json.loads(result.stdout)  # nothing but the JSON on stdout: no progress bars
    assert payload["report"] == str(out / "report.md") and (out / "report.md").is_file()
    assert "report.md" in payload["files"]
    assert all((out / name).is_file() for name in payload["files"])
