"""A robot that lives through changes: world changes, appearance-keyed memory, swappable models,
the saved robot (:mod:`thomas.buttons.changes`, :mod:`thomas.buttons.robot`)."""

import json

import numpy as np
import pytest

from thomas.buttons import ButtonsConfig
from thomas.buttons.changes import Scene, apply_change, parse_change
from thomas.buttons.learner import (
    APPEARANCE_CHANGE_THRESHOLD,
    APPEARANCE_FEATURES,
    PRIOR_VISUAL_BUZZER,
    ButtonLearner,
)
from thomas.errors import InputError
from thomas.learning.memory import OUTCOME_BUZZER, OUTCOME_SILENT, VisuospatialMemory, appearance_distance
from thomas.learning.visual_model import VisualModel
from thomas.vision.features import patch_features

HEIGHT, WIDTH = 60, 80  # 6 x 8 patches of 10 px


@pytest.mark.parametrize("text, kind, value", [
    ("0:panel=7", "panel", 7),
    ("150:move=20,-40", "move", (20.0, -40.0)),
    ("10:lights=off", "lights", 0.0),
    ("10:lights=on", "lights", 1.0),
    ("10:lights=0.25", "lights", 0.25),
    ("3:forget=visual", "forget", "visual"),
    ("3:forget=memory", "forget", "memory"),
    ("3:forget=forward", "forget", "forward"),
])
def test_parse_change_reads_every_kind(text, kind, value):
    change = parse_change(text)
    assert (change.push, change.kind, change.value) == (int(text.split(":")[0]), kind, value)
    assert change.what == text.split(":", 1)[1]


@pytest.mark.parametrize("text", ["panel=3", "x:panel=3", "-1:panel=3", "5:colour=red", "5:panel=a",
                                  "5:move=3", "5:move=a,b", "5:move=nan,1", "5:lights=1.5", "5:lights=dim",
                                  "5:forget=all", "5:panel"])
def test_parse_change_rejects_bad_specs_naming_the_option(text):
    with pytest.raises(InputError, match="--change"):
        parse_change(text)


def test_changes_compose_into_the_scene():
    scene = Scene(4)
    for text in ("1:move=10,0", "2:move=5,-3", "3:lights=off", "4:forget=visual"):
        scene = apply_change(scene, parse_change(text))
    assert scene == Scene(4, shift_px=(15.0, -3.0), light_level=0.0)
    assert apply_change(scene, parse_change("5:panel=9")) == Scene(9, light_level=0.0)  # a new panel is unmoved


def test_appearance_distance_is_the_rms_of_log_energy_differences():
    rng = np.random.default_rng(0)
    a, b = rng.uniform(0, 1e6, (5, 17)), rng.uniform(0, 1e6, (5, 17))
    expected = [np.sqrt(np.mean([(np.log(1 + x) - np.log(1 + y)) ** 2 for x, y in zip(ra, rb)]))
                for ra, rb in zip(a, b)]
    np.testing.assert_allclose(appearance_distance(a, b), expected, rtol=1e-12)
    np.testing.assert_array_equal(appearance_distance(a, a), 0.0)


def test_memory_forgets_exactly_the_places_that_look_different():
    memory = VisuospatialMemory(6)
    looks = np.full((6, 3), 100.0)
    for patch in (0, 1, 2):
        memory.record(patch, OUTCOME_BUZZER, looks[patch])
    memory.record(3, OUTCOME_SILENT)  # pressed, appearance unknown: never judged changed
    now = looks.copy()
    now[1] *= np.e ** 2  # log1p distance ~ 2
    now[2] *= 1.01  # ~ 0.01
    assert memory.changed(now, 1.0).tolist() == [1]
    assert memory.changed(now, 0.001).tolist() == [1, 2]
    memory.forget([1])
    assert memory.counts_[1].sum() == 0 and memory.counts_[0, OUTCOME_BUZZER] == 1
    assert memory.changed(now, 1.0).size == 0
    with pytest.raises(ValueError):
        memory.record(4, OUTCOME_BUZZER, np.ones(5))  # a different appearance length


def _learner(frame, seed=0):
    config = ButtonsConfig(n_candidates=20, novel_panel_seeds=(), push_depth=None)
    features = patch_features(frame, dtype=np.float64)
    return ButtonLearner(features, frame.shape[:2], -np.ones(2), np.ones(2), config,
                         np.random.default_rng(seed), frame=frame)


def _frame(seed):
    return np.random.default_rng(seed).integers(20, 256, (HEIGHT, WIDTH, 3), dtype=np.uint8)


def test_a_swapped_visual_model_never_leaves_stale_predictions():
    frame = _frame(1)
    learner = _learner(frame)
    np.testing.assert_array_equal(learner.visual_buzzer_probability(), PRIOR_VISUAL_BUZZER)
    features = patch_features(frame, dtype=np.float64)
    labels = np.arange(features.shape[0]) % 2
    models = []
    for seed, flip in ((0, False), (1, True)):
        model = VisualModel(random_state=seed)
        for _ in range(5):
            model.partial_fit(features, 1 - labels if flip else labels, classes=[0, 1])
        models.append(model)
    for model in models:
        learner.visual_model = model
        column = int(np.flatnonzero(model.classes_ == OUTCOME_BUZZER)[0])
        np.testing.assert_array_equal(learner.visual_buzzer_probability(), model.predict_proba(features)[:, column])
    learner.forget("visual")
    np.testing.assert_array_equal(learner.visual_buzzer_probability(), PRIOR_VISUAL_BUZZER)
    with pytest.raises(InputError):
        learner.forget("everything")


def test_observe_computes_features_once_per_frame_and_forgets_changed_places():
    frame = _frame(2)
    learner = _learner(frame)
    for patch in (0, 9, 20):
        learner.memory.record(patch, OUTCOME_BUZZER, learner.features[patch, APPEARANCE_FEATURES])
    features = learner.features
    assert learner.observe(frame.copy()) == 0 and learner.features is features  # same frame: nothing redone
    changed = frame.copy()
    changed[20:30, 40:50] = 128  # patch 2 * 8 + 4 = 20 becomes plain grey; the rest is as it was
    assert learner.observe(changed) == 1
    assert learner.memory.n_presses([0, 9, 20]).tolist() == [1, 1, 0]
    np.testing.assert_array_equal(learner.features, patch_features(changed, dtype=np.float64))
    assert learner.noticed_ == [(1, 1)]


def test_in_the_dark_memory_is_kept_and_vision_falls_back_to_the_prior():
    frame = _frame(4)
    learner = _learner(frame)
    features = patch_features(frame, dtype=np.float64)
    model = VisualModel(random_state=0)
    model.partial_fit(features, np.arange(features.shape[0]) % 2, classes=[0, 1])
    learner.visual_model = model
    learner.memory.record(1, OUTCOME_BUZZER, learner.features[1, APPEARANCE_FEATURES])  # left half
    learner.memory.record(6, OUTCOME_BUZZER, learner.features[6, APPEARANCE_FEATURES])  # right half
    dark = frame.copy()
    dark[:, : WIDTH // 2] = 0  # the left half shows nothing
    assert learner.observe(dark) == 0  # a dark place is no evidence of change
    assert learner.memory.n_presses([1, 6]).tolist() == [1, 1]
    probability = learner.visual_buzzer_probability().reshape(HEIGHT // 10, WIDTH // 10)
    np.testing.assert_array_equal(probability[:, :4], PRIOR_VISUAL_BUZZER)
    assert np.all(probability[:, 4:] != PRIOR_VISUAL_BUZZER)


def test_saved_robot_round_trips_and_bad_files_are_refused(tmp_path):
    from thomas.buttons.robot import SavedRobot, load_robot, save_robot

    frame = _frame(5)
    learner = _learner(frame)
    features = learner.features
    model = VisualModel(random_state=0)
    model.partial_fit(features, np.arange(features.shape[0]) % 3 == 0, classes=[False, True])
    learner.visual_model = model
    learner.memory.record(7, OUTCOME_BUZZER, features[7, APPEARANCE_FEATURES])
    learner.forward_model.partial_fit(np.zeros((1, 2)), np.array([[40.0, 30.0]]))
    learner.n_forward_samples = 1
    save_robot(SavedRobot.of(learner), tmp_path)
    other = _learner(frame, seed=9)
    load_robot(tmp_path).install(other)
    np.testing.assert_array_equal(other.visual_buzzer_probability(), learner.visual_buzzer_probability())
    np.testing.assert_array_equal(other.memory.counts_, learner.memory.counts_)
    behaviours = np.random.default_rng(0).uniform(-1, 1, (5, 2))
    np.testing.assert_array_equal(other.forward_model.predict(behaviours), learner.forward_model.predict(behaviours))
    header = json.loads((tmp_path / "robot.json").read_text())
    (tmp_path / "robot.json").write_text(json.dumps({**header, "version": 99}))
    with pytest.raises(InputError, match="--robot-from: .*version 99"):
        load_robot(tmp_path)
    (tmp_path / "robot.json").write_text(json.dumps(header))
    with open(tmp_path / "robot.pkl", "ab") as handle:
        handle.write(b"x")
    with pytest.raises(InputError, match="--robot-from: .*corrupt"):
        load_robot(tmp_path)
    with pytest.raises(InputError, match="--robot-from: .*not found"):
        load_robot(tmp_path / "nowhere")


def test_lights_and_moves_change_what_the_camera_sees_and_nothing_else():
    pytest.importorskip("mujoco")
    pytest.importorskip("gymnasium")
    from thomas.buttons.changes import build_env

    env, lit = build_env(Scene(0), seed=0)
    mask = env.unwrapped.functional_mask()
    env.unwrapped.set_light_level(0.0)
    dark, _ = env.reset()
    assert dark.max() == 0  # arm parked out of view: nothing emits light in the picture
    env.unwrapped.set_light_level(1.0)
    again, _ = env.reset()
    np.testing.assert_array_equal(again, lit)  # lights back on: the same picture
    features = patch_features(lit, dtype=np.float64)[:, APPEARANCE_FEATURES]
    rows, cols = np.nonzero(mask)
    moved_env, moved = build_env(Scene(0, shift_px=(20.0, 0.0)), seed=0)
    moved_rows, moved_cols = np.nonzero(moved_env.unwrapped.functional_mask())
    assert abs((moved_cols.mean() - cols.mean()) - 20.0) < 2.0 and abs(moved_rows.mean() - rows.mean()) < 2.0
    # the threshold: a re-rendered panel is the same everywhere; after the move most cap patches differ
    _, rerendered = build_env(Scene(0), seed=1)
    distance_same = appearance_distance(patch_features(rerendered, dtype=np.float64)[:, APPEARANCE_FEATURES], features)
    assert distance_same.max() <= APPEARANCE_CHANGE_THRESHOLD / 10
    caps = np.flatnonzero(mask.reshape(48, 10, 64, 10).mean(axis=(1, 3)) > 0.5)
    distance_moved = appearance_distance(patch_features(moved, dtype=np.float64)[caps][:, APPEARANCE_FEATURES],
                                         features[caps])
    assert np.mean(distance_moved > APPEARANCE_CHANGE_THRESHOLD) > 0.5
    for e in (env, moved_env):
        e.close()


def test_cli_rejects_bad_changes_and_robots_before_any_work(tmp_path):
    pytest.importorskip("mujoco")  # without the sim extra, `thomas buttons` stops earlier (exit 3)
    from typer.testing import CliRunner

    from thomas.cli import app

    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "robot.json").write_text(json.dumps({"format": "thomas-buttons-robot", "version": 0}))
    runner = CliRunner()
    for arguments, message in (
        (["--change", "5:colour=red"], "--change"),
        (["--change", "50:panel=3", "--pushes", "10"], "--change 50:panel=3"),
        (["--change", "5:move=500,0", "--pushes", "10"], "moves the panel too far"),
        (["--robot-from", str(bad)], "--robot-from"),
        (["--robot-from", str(tmp_path / "none")], "--robot-from"),
        (["--checkpoints", "5,x"], "--checkpoints"),
    ):
        out = tmp_path / "out"
        result = runner.invoke(app, ["buttons", *arguments, "--out", str(out)])
        assert result.exit_code == 2, result.output
        assert message in result.output
        assert not out.exists()


@pytest.mark.slow
def test_a_run_with_changes_checkpoints_after_each_and_reports_them(tmp_path):
    pytest.importorskip("mujoco")
    from thomas.buttons import run_buttons

    config = ButtonsConfig(n_pushes=8, seed=0, checkpoints=(4, 8), n_eval_pushes=2, novel_panel_seeds=(),
                           n_candidates=50)
    changes = tuple(parse_change(t) for t in ("4:move=20,0", "6:lights=off", "8:forget=memory"))
    result = run_buttons(config, novel_panels=[], changes=changes)
    frame = result.evaluation
    assert frame.after_change.tolist() == ["", "4:move=20,0", "6:lights=off", "", "8:forget=memory"]
    assert [c["push"] for c in result.summary["changes"]] == [4, 6, 8]
    moved, dark, forgot = result.summary["changes"]
    assert (moved["noticed_push"] == 4) == (moved["forgotten_cells"] > 0)
    assert dark["forgotten_cells"] == 0 and dark["noticed_push"] is None
    assert forgot["what"] == "forget=memory" and result.robot.memory_counts.sum() == 0


def test_forgetting_the_memory_also_forgets_audio_density_labels():
    frame = _frame(3)
    config = ButtonsConfig(n_candidates=20, novel_panel_seeds=(), push_depth=None, labels="audio-density")
    learner = ButtonLearner(patch_features(frame, dtype=np.float64), frame.shape[:2], -np.ones(2),
                            np.ones(2), config, np.random.default_rng(0), frame=frame)
    track = np.tile([[55.0, 35.0]], (40, 1))  # 40 tracked frames of buzzing at one place
    learner.label_source.update(None, True, track)
    patches, _ = learner.label_source.labels(learner.memory)
    assert patches.size > 0
    learner.forget("memory")
    patches, _ = learner.label_source.labels(learner.memory)
    assert patches.size == 0
    assert not learner.label_source.scores().any()
