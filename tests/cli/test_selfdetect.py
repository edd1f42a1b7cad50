"""`thomas selfdetect`: table, JSON, plot, and exit code 2 with a clear message on bad input."""

import json

import pytest
from typer.testing import CliRunner

from tests.recordings import write_recording
from thomas.cli import app

runner = CliRunner()


@pytest.fixture(scope="module")
def recording_files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("recording")
    return folder, write_recording(folder, 3, duration_s=60.0, fps=20.0)


def test_json_output(recording_files):
    folder, recording = recording_files
    result = runner.invoke(app, ["selfdetect", str(folder / "commands.csv"), str(folder / "tracks.csv"), "--json"])
    assert result.exit_code == 0, result.output
    payload = json.loads(result.stdout)
    features = {f["feature"]: f for f in payload["features"]}
    assert set(features) == set(recording.truth)
    for entry in features.values():
        assert {"feature", "self", "mi_bits", "p_value", "n_frames", "decided_at_s", "delay_s"} <= set(entry)
    assert features["hand0"]["self"] is True
    assert features["static1"]["self"] is False


def test_table_and_plot(recording_files, tmp_path):
    folder, _ = recording_files
    figure = tmp_path / "fig.png"
    result = runner.invoke(
        app, ["selfdetect", str(folder / "commands.csv"), str(folder / "tracks.csv"), "--plot", str(figure)]
    )
    assert result.exit_code == 0, result.output
    assert "hand0" in result.stdout
    assert figure.stat().st_size > 1000


@pytest.mark.parametrize(
    "commands, tracks, words",
    [
        ("t,joint,target\n", None, "no motor commands"),
        ("t,joint\n0,j0\n", None, "missing column"),
        ("t,joint,target\n0,j0,x\n", None, "row 1, column 'target'"),
        (None, "t,feature,x,y\n0,a,1,2\n-1,a,1,2\n", "row 2, column 't'"),
        (None, "t,feature,x,y\n0,a,1,2\n0,a,1,2\n", "duplicate"),
        (None, "", "empty file"),
    ],
)
def test_bad_input_exit_code_2(recording_files, tmp_path, commands, tracks, words):
    folder, _ = recording_files
    commands_path = folder / "commands.csv"
    tracks_path = folder / "tracks.csv"
    if commands is not None:
        commands_path = tmp_path / "bad_commands.csv"
        commands_path.write_text(commands)
    if tracks is not None:
        tracks_path = tmp_path / "bad_tracks.csv"
        tracks_path.write_text(tracks)
    result = runner.invoke(app, ["selfdetect", str(commands_path), str(tracks_path)])
    assert result.exit_code == 2
    assert words in " ".join(result.output.split())  # rich wraps long lines
    assert "Traceback" not in result.output


def test_unknown_test_is_exit_2(recording_files):
    folder, _ = recording_files
    result = runner.invoke(
        app, ["selfdetect", str(folder / "commands.csv"), str(folder / "tracks.csv"), "--test", "magic"]
    )
    assert result.exit_code == 2
    assert "circular-shift" in result.output


@pytest.mark.sim
def test_babble_records_and_reports(tmp_path):
    pytest.importorskip("mujoco")
    pytest.importorskip("mcap")
    out = tmp_path / "babble"
    result = runner.invoke(
        app, ["babble", "--duration", "15", "--seed", "1", "--tracking", "projected", "--out", str(out), "--json"]
    )
    assert result.exit_code == 0, result.output
    payload = json.loads(result.stdout[result.stdout.index("{"):])
    assert {f["feature"] for f in payload["features"]} <= set(payload["truth"])
    assert (out / "commands.csv").exists() and (out / "tracks.csv").exists()
    again = runner.invoke(app, ["selfdetect", str(out / "babbling.mcap"), "--json"])
    assert again.exit_code == 0, again.output
    assert json.loads(again.stdout)["n_frames"] == payload["n_frames"]


def test_schedule_redraw_as_the_readme_shows(recording_files, tmp_path):
    """The README's `--test schedule-redraw` example runs (it crashed: seed passed twice)."""
    folder, recording = recording_files
    result = runner.invoke(
        app,
        ["selfdetect", str(folder / "commands.csv"), str(folder / "tracks.csv"),
         "--test", "schedule-redraw", "--json", "--seed", "3"],
    )
    assert result.exit_code == 0, result.output
    payload = json.loads(result.stdout)
    assert payload["test"] == "schedule-redraw"
    assert {f["feature"] for f in payload["features"]} == set(recording.truth)


@pytest.mark.sim
def test_babble_schedule_redraw(tmp_path):
    pytest.importorskip("mujoco")
    pytest.importorskip("mcap")
    result = runner.invoke(
        app, ["babble", "--duration", "8", "--tracking", "projected", "--out", str(tmp_path / "b"),
              "--test", "schedule-redraw", "--json"],
    )
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout[result.stdout.index("{"):])["test"] == "schedule-redraw"


def test_sequential_json_has_decision_times_commands_and_joints(recording_files):
    folder, recording = recording_files
    result = runner.invoke(app, ["selfdetect", str(folder / "commands.csv"), str(folder / "tracks.csv"), "--json",
                                 "--test", "schedule-redraw", "--law", "shifted-exponential:0.5,1.0"])
    assert result.exit_code == 0, result.output
    features = {f["feature"]: f for f in json.loads(result.stdout)["features"]}
    command_times = sorted(set(recording.commands["t"]))
    joint_names = set(recording.commands["joint"])
    for name, entry in features.items():
        assert set(entry["joints"]) <= joint_names
        if entry["self"]:
            assert entry["n_commands_at_decision"] == sum(t <= entry["decided_at_s"] for t in command_times)
        else:
            assert entry["joints"] == [] and entry["decided_at_s"] is None


def test_commands_and_tracks_on_different_clocks_exit_2(recording_files, tmp_path):
    folder, recording = recording_files
    late = recording.commands.assign(t=recording.commands["t"] + 5000.0)
    late.to_csv(tmp_path / "late.csv", index=False)
    result = runner.invoke(app, ["selfdetect", str(tmp_path / "late.csv"), str(folder / "tracks.csv")])
    assert result.exit_code == 2
    assert "never overlap" in result.output
    error_line = [line for line in result.output.splitlines() if line.startswith("error:")]
    assert len(error_line) == 1
    assert str(tmp_path / "late.csv") in error_line[0] and str(folder / "tracks.csv") in error_line[0]


def test_times_in_milliseconds_warn_once_and_seconds_do_not(recording_files, tmp_path):
    folder, recording = recording_files
    recording.commands.assign(t=recording.commands["t"] * 1000.0).to_csv(tmp_path / "c_ms.csv", index=False)
    recording.tracks.assign(t=recording.tracks["t"] * 1000.0).to_csv(tmp_path / "t_ms.csv", index=False)
    result = runner.invoke(app, ["selfdetect", str(tmp_path / "c_ms.csv"), str(tmp_path / "t_ms.csv"), "--json"])
    warnings = [line for line in result.stderr.splitlines() if line.startswith("warning:")]
    # 20 fps frames are 50 apart in milliseconds, beyond the 2 s delay cap
    assert len(warnings) == 1 and "median frame interval is 50 s" in warnings[0], result.stderr
    plain = runner.invoke(app, ["selfdetect", str(folder / "commands.csv"), str(folder / "tracks.csv"), "--json"])
    assert plain.exit_code == 0 and "warning:" not in plain.stderr


def test_bad_law_exit_2(recording_files):
    folder, _ = recording_files
    result = runner.invoke(app, ["selfdetect", str(folder / "commands.csv"), str(folder / "tracks.csv"),
                                 "--test", "schedule-redraw", "--law", "uniform:2"])
    assert result.exit_code == 2
    assert "uniform:MIN,MAX" in result.output


def test_default_test_needs_no_law_and_reports_decision_times(recording_files):
    folder, recording = recording_files
    result = runner.invoke(app, ["selfdetect", str(folder / "commands.csv"), str(folder / "tracks.csv"), "--json"])
    assert result.exit_code == 0, result.output
    payload = json.loads(result.stdout)
    assert payload["test"] == "gap-permutation"
    for entry in payload["features"]:
        assert (entry["decided_at_s"] is not None) == bool(entry["self"])


def test_transfer_entropy_is_not_offered(recording_files):
    folder, _ = recording_files
    result = runner.invoke(app, ["selfdetect", str(folder / "commands.csv"), str(folder / "tracks.csv"),
                                 "--test", "transfer-entropy"])
    assert result.exit_code == 2
    assert "unknown --test 'transfer-entropy'" in result.output


def test_g_test_warns_once_on_stderr_that_it_is_the_iid_baseline(recording_files):
    folder, _ = recording_files
    result = runner.invoke(app, ["selfdetect", str(folder / "commands.csv"), str(folder / "tracks.csv"),
                                 "--test", "g-test", "--json"])
    assert result.exit_code == 0, result.output
    warnings = [line for line in result.stderr.splitlines() if line.startswith("warning:")]
    assert len(warnings) == 1 and "iid baseline" in warnings[0]
    json.loads(result.stdout)  # stdout stays clean JSON
    plain = runner.invoke(app, ["selfdetect", str(folder / "commands.csv"), str(folder / "tracks.csv"), "--json"])
    assert "warning:" not in plain.stderr
