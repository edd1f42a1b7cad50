"""The full demo end to end on tiny settings: every stage runs and the report names its figures."""

import json
import re

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("mujoco")
pytest.importorskip("mcap")

from thomas.experiments.demo import DemoSettings, run_demo  # noqa: E402

#: The demo's figures, each embedded in the report as an image.
FIGURES = ("selfdetect/evidence.png", "buttons/fig8_presses.png", "phase/phase.png")
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: Width of the rolling mean of the button run's learning curve (the demo's documented choice).
ROLLING_PUSHES = 20
SETTINGS = DemoSettings(babbling_s=8.0, fps=20.0, pushes=4, seed=1)


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "demo"
    report = run_demo(out, SETTINGS, progress=False)
    return out, report.read_text()


def test_report_has_all_three_stages_and_embeds_every_figure(demo):
    out, text = demo
    for heading in ("## 1. Self-detection", "## 2. Learning to press", "## 3. Phase transitions"):
        assert heading in text
    for relative in FIGURES:
        assert (out / relative).read_bytes()[:8] == PNG_SIGNATURE, relative
        assert f"]({relative})" in text, relative
    assert not list(out.rglob(".*.tmp")), "temporary files left behind"
    # every placeholder of the report's prose was filled in (no literal "{...}" left)
    assert "{" not in text.split("## 2.")[0], "unformatted placeholder in the self-detection section"
    assert re.search(r"Correct on \d+ of \d+ decided features \(\d+ undecided\)", text)


def test_babbling_files_agree_with_each_other_and_the_settings(demo):
    """commands.csv / tracks.csv read back by the strict readers equal what the MCAP file holds."""
    from thomas.io.mcap import read_commands_tracks
    from thomas.io.tables import read_commands, read_tracks

    out, _ = demo
    commands = read_commands(out / "selfdetect" / "commands.csv")
    tracks = read_tracks(out / "selfdetect" / "tracks.csv")
    assert set(commands["joint"]) == {"waist", "shoulder", "elbow", "wrist_pitch", "wrist_roll"}
    assert commands["t"].between(0.0, SETTINGS.babbling_s).all()
    assert tracks["t"].max() == pytest.approx(SETTINGS.babbling_s)
    frame_index = tracks["t"].to_numpy() * SETTINGS.fps
    assert np.allclose(frame_index, np.round(frame_index), atol=1e-3)  # every detection on a frame
    mcap_commands, mcap_tracks = read_commands_tracks(out / "selfdetect" / "babbling.mcap")
    assert len(mcap_commands) == len(commands) and len(mcap_tracks) == len(tracks)
    assert np.allclose(mcap_commands["target"], commands["target"], atol=1e-6)  # CSV keeps 6 decimals
    assert np.allclose(mcap_tracks[["x", "y"]], tracks[["x", "y"]], atol=1e-6)
    assert list(mcap_tracks["feature"]) == list(tracks["feature"].astype(str))
    results = json.loads((out / "selfdetect" / "results.json").read_text())
    truths = {row["feature"]: row["truth"] for row in results["features"]}
    assert set(truths.values()) >= {"self", "other", "static"}
    assert set(truths) <= set(tracks["feature"].astype(str))


def test_button_pushes_and_the_curves_built_from_them(demo):
    """curves.csv's button curve is the rolling buzzer rate of pushes.parquet's training pushes."""
    out, _ = demo
    pushes = pd.read_parquet(out / "buttons" / "pushes.parquet")
    train = pushes[pushes["phase"] == "train"].sort_values("index")
    assert len(train) == SETTINGS.pushes
    curves = pd.read_csv(out / "phase" / "curves.csv")
    button = curves[curves["run"] == "buttons: rolling buzzer rate"].sort_values("step")
    detected = train["buzzer_detected"].astype(float).to_numpy()
    expected = [detected[max(0, k - ROLLING_PUSHES + 1):k + 1].mean() for k in range(len(detected))]
    assert np.allclose(button["value"], expected)
    assert list(button["step"]) == list(range(SETTINGS.pushes))
    results = json.loads((out / "selfdetect" / "results.json").read_text())
    evidence_runs = {run for run in curves["run"] if run.startswith("selfdetect: ")}
    assert evidence_runs  # features with evidence over time; each is a feature of results.json
    assert evidence_runs <= {f"selfdetect: -log10 p, {row['feature']}" for row in results["features"]}
    phase = json.loads((out / "phase" / "phase.json").read_text())
    assert {run["run"] for run in phase["runs"]} == set(curves["run"])
    assert all("transition" in run for run in phase["runs"])


def test_demo_cli_rejects_bad_settings(tmp_path):
    from typer.testing import CliRunner

    from thomas.cli import app

    result = CliRunner().invoke(app, ["demo", "--out", str(tmp_path), "--pushes", "0"])
    assert result.exit_code == 2
    result = CliRunner().invoke(app, ["demo", "--out", str(tmp_path), "--strategy", "nope"])
    assert result.exit_code == 2 and "uncertainty_reduction" in result.output


def test_atomic_writes_leave_a_complete_file_or_none(tmp_path):
    import os

    from thomas.io.atomic import atomic_path, write_text_atomic

    target = write_text_atomic("first\n", tmp_path / "a" / "report.md")
    assert target.read_text() == "first\n"
    mask = os.umask(0)
    os.umask(mask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~mask
    with pytest.raises(RuntimeError, match="killed mid-write"):
        with atomic_path(target) as temporary:
            temporary.write_text("half")
            raise RuntimeError("killed mid-write")
    assert target.read_text() == "first\n"
    assert sorted(p.name for p in target.parent.iterdir()) == ["report.md"]
