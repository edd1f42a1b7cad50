"""The error contract of the command line (README, "Errors and exit codes"), case by case.

Bad input: exit 2, one ``error:`` line naming the file or option (row and column where they
apply), no traceback, nothing written. A missing optional extra: exit 3 and the pip command.
"""

from __future__ import annotations

import os
import sys

import pytest
from typer.testing import CliRunner

from tests.cli_contract import error_line
from tests.recordings import write_recording
from thomas.cli import app
from thomas.errors import EXIT_BAD_INPUT, EXIT_MISSING_EXTRA, EXTRAS

runner = CliRunner()




@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    folder = tmp_path_factory.mktemp("recording")
    write_recording(folder, 1, duration_s=20.0, fps=10.0)
    return folder


@pytest.mark.parametrize("command, extra, module", [
    (["buttons", "--pushes", "2"], "sim", "mujoco"),
    (["babble", "--duration", "1"], "sim", "gymnasium"),
    (["demo", "--pushes", "2"], "sim", "mujoco"),
])
def test_missing_extra_is_exit_3_with_the_pip_command(tmp_path, monkeypatch, command, extra, module):
    monkeypatch.setitem(sys.modules, module, None)  # what an install without the extra sees
    out = tmp_path / "out"
    result = runner.invoke(app, [*command, "--out", str(out)])
    assert result.exit_code == EXIT_MISSING_EXTRA, result.output
    line = error_line(result)
    assert f"pip install 'thomas[{extra}]'" in line
    assert any(f"({name} is not installed)" in line for name in EXTRAS[extra])
    assert not out.exists()


def test_mcap_without_the_io_extra_is_exit_3(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "mcap", None)
    path = tmp_path / "run.mcap"
    path.write_bytes(b"not read")
    result = runner.invoke(app, ["selfdetect", str(path)])
    assert result.exit_code == EXIT_MISSING_EXTRA
    assert "pip install 'thomas[io]'" in error_line(result)


def test_ray_engine_without_ray_is_exit_3(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)
    out = tmp_path / "sweep"
    result = runner.invoke(app, ["sweep", "run", "synthetic_curve", "--engine", "ray",
                                 "--out", str(out)])
    assert result.exit_code == EXIT_MISSING_EXTRA
    assert "pip install 'thomas[ray]'" in error_line(result)
    assert not out.exists()


def test_paths_with_markup_characters_are_printed_as_given(tmp_path, recording):
    missing = tmp_path / "T[bold].csv"
    result = runner.invoke(app, ["selfdetect", str(missing), str(recording / "tracks.csv")])
    assert result.exit_code == EXIT_BAD_INPUT
    assert str(missing) in error_line(result)
    bad = tmp_path / "x[bold red].csv"
    bad.write_text("t,feature,x,y\n0,a,1,[red]\n")
    result = runner.invoke(app, ["selfdetect", str(recording / "commands.csv"), str(bad)])
    line = error_line(result)
    assert f"{bad}, row 1, column 'y': not a number: '[red]'" in line


@pytest.mark.parametrize("command", [
    ["buttons", "--pushes", "2"],
    ["babble", "--duration", "1"],
    ["demo", "--pushes", "2"],
])
def test_an_existing_file_as_output_folder_is_refused_before_the_run(tmp_path, command):
    target = tmp_path / "taken"
    target.write_text("keep me")
    result = runner.invoke(app, [*command, "--out", str(target)])
    assert result.exit_code == EXIT_BAD_INPUT
    assert "--out" in error_line(result) and "not a folder" in result.stderr
    assert target.read_text() == "keep me"


def test_phase_study_output_that_is_a_file_is_refused(tmp_path):
    target = tmp_path / "report.md"
    target.write_text("keep")
    result = runner.invoke(app, ["phase", "study", str(tmp_path / "nothing"), "-m", "value",
                                 "-o", str(target)])
    assert result.exit_code == EXIT_BAD_INPUT and "--out" in error_line(result)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_output_folder_is_refused_before_the_run(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        result = runner.invoke(app, ["buttons", "--pushes", "2", "--out", str(locked / "run")])
        assert result.exit_code == EXIT_BAD_INPUT and "permission" in error_line(result)
    finally:
        locked.chmod(0o700)


def test_output_file_in_a_folder_below_a_file_is_refused(tmp_path, recording):
    blocker = tmp_path / "file"
    blocker.write_text("")
    result = runner.invoke(app, ["selfdetect", str(recording / "commands.csv"),
                                 str(recording / "tracks.csv"), "--plot", str(blocker / "f.png")])
    assert result.exit_code == EXIT_BAD_INPUT and "--plot" in error_line(result)


def test_mcap_with_a_tracks_csv_is_refused_not_ignored(tmp_path, recording):
    path = tmp_path / "run.mcap"
    path.write_bytes(b"")
    result = runner.invoke(app, ["selfdetect", str(path), str(recording / "tracks.csv")])
    assert result.exit_code == EXIT_BAD_INPUT
    assert "drop the TRACKS argument" in error_line(result)


def test_selfdetect_huge_delay_binning_is_refused_before_reading(tmp_path):
    never = tmp_path / "never.csv"
    for options, words in ((["--cap", "inf"], "--cap"), (["--bin-width", "1e-9"], "delay bins"),
                           (["--cap", "0.05"], "--cap")):
        result = runner.invoke(app, ["selfdetect", str(never), str(never), *options])
        assert result.exit_code == EXIT_BAD_INPUT and words in error_line(result)


def test_bad_rows_are_counted_by_data_row_and_file_line(tmp_path, recording):
    tracks = tmp_path / "tracks.csv"
    tracks.write_text('t,feature,x,y\n0,a,1,2\n\n"0.1",a,1,2\n\n0.2,"b\nc",1,2\n0.3,a,oops,2\n')
    result = runner.invoke(app, ["selfdetect", str(recording / "commands.csv"), str(tracks)])
    assert "row 4 (line 8), column 'x': not a number: 'oops'" in error_line(result)


def test_duplicate_times_are_shown_as_written(tmp_path, recording):
    tracks = tmp_path / "tracks.csv"
    tracks.write_text("t,feature,x,y\n0.266667,a,1,2\n0.266667,a,1,2\n")
    result = runner.invoke(app, ["selfdetect", str(recording / "commands.csv"), str(tracks)])
    line = error_line(result)
    assert "t=0.266667, feature='a'" in line and "np.float64" not in line


def test_buttons_figures_on_a_corrupt_parquet_is_exit_2(tmp_path):
    for name in ("pushes.parquet", "evaluation.parquet", "summary.json", "images.npz"):
        (tmp_path / name).write_bytes(b"PAR1 broken")
    before = sorted(p.name for p in tmp_path.iterdir())
    result = runner.invoke(app, ["buttons-figures", str(tmp_path)])
    assert result.exit_code == EXIT_BAD_INPUT
    assert "parquet" in error_line(result).lower()
    assert sorted(p.name for p in tmp_path.iterdir()) == before
