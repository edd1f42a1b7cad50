"""MCAP recorder and reader: round trip, Foxglove schemas, atomic writes, bad files."""

import json

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("mcap")

from thomas.errors import InputError  # noqa: E402
from thomas.io.mcap import (  # noqa: E402
    CAMERA_TOPIC,
    COMMANDS_TOPIC,
    McapRecorder,
    read_commands_tracks,
)


def _write(path):
    commands = [(0.5, "waist", 0.25), (0.5, "elbow", -1.0), (2.25, "waist", 0.0)]
    tracks = [(0.0, "fingertip", 10.5, 20.25), (0.0333, "wrist", 1.0, 2.0), (0.0667, "fingertip", 11.0, 21.0)]
    with McapRecorder(path) as recorder:
        for row in commands:
            recorder.command(*row)
        for row in tracks:
            recorder.track(*row)
        recorder.joint_state(0.0, ["waist", "elbow"], [0.1, 0.2])
        recorder.audio_event(0.7, events=[{"onset_s": 0.1, "offset_s": 0.3, "peak_hz": 2500.0}],
                             detected=np.bool_(True), pressed_button=np.int64(2))
        recorder.image(0.0, np.zeros((48, 64, 3), dtype=np.uint8))
    return commands, tracks


def test_round_trip(tmp_path):
    path = tmp_path / "run.mcap"
    commands, tracks = _write(path)
    got_commands, got_tracks = read_commands_tracks(path)
    pd.testing.assert_frame_equal(got_commands, pd.DataFrame(commands, columns=["t", "joint", "target"]))
    pd.testing.assert_frame_equal(got_tracks, pd.DataFrame(tracks, columns=["t", "feature", "x", "y"]))
    assert [p.name for p in tmp_path.iterdir()] == ["run.mcap"]  # no temp file left


def test_channels_use_json_schemas_foxglove_opens(tmp_path):
    from mcap.reader import make_reader

    path = tmp_path / "run.mcap"
    _write(path)
    with open(path, "rb") as stream:
        summary = make_reader(stream).get_summary()
    channels = {c.topic: c for c in summary.channels.values()}
    assert channels[COMMANDS_TOPIC].message_encoding == "json"
    schema = summary.schemas[channels[CAMERA_TOPIC].schema_id]
    assert schema.name == "foxglove.CompressedImage" and schema.encoding == "jsonschema"
    assert "data" in json.loads(schema.data)["properties"]


def test_failed_recording_leaves_no_file(tmp_path):
    path = tmp_path / "run.mcap"
    with pytest.raises(RuntimeError):
        with McapRecorder(path) as recorder:
            recorder.command(0.0, "waist", 0.0)
            raise RuntimeError("crash mid-run")
    assert list(tmp_path.iterdir()) == []


def test_bad_files_raise_input_error(tmp_path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    with pytest.raises(InputError, match="junk.mcap"):
        read_commands_tracks(junk)
    path = tmp_path / "run.mcap"
    _write(path)
    with pytest.raises(InputError, match="no messages on topic"):
        read_commands_tracks(path, commands_topic="/nope")
    with pytest.raises(ValueError, match="time"):
        with McapRecorder(tmp_path / "x.mcap") as recorder:
            recorder.command(-1.0, "waist", 0.0)


def test_doorbell_pushes_recorded_with_audio_events(tmp_path):
    gym = pytest.importorskip("gymnasium")
    pytest.importorskip("mujoco")
    import thomas.envs  # noqa: F401
    from mcap.reader import make_reader

    from thomas.io.mcap import AUDIO_EVENTS_TOPIC

    path = tmp_path / "pushes.mcap"
    env = gym.make("thomas/DoorbellPanel-v0", mcap_path=path).unwrapped
    env.reset(seed=0)
    verdicts = [env.step(env.action_space.sample())[4]["buzzer_detected"] for _ in range(3)]
    env.close()
    commands, tracks = read_commands_tracks(path)
    assert len(commands) == 3 * 5 and commands["t"].is_monotonic_increasing
    assert set(tracks["feature"]) == {"fingertip"}
    with open(path, "rb") as stream:
        events = [json.loads(m.data) for _, _, m in make_reader(stream).iter_messages(topics=[AUDIO_EVENTS_TOPIC])]
    assert [e["detected"] for e in events] == verdicts
