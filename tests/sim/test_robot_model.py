"""Another body: an MJCF arm written here (3 links, hinge joints, no actuators) in place of the robot's arm."""

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from tests.cli_contract import error_line
from thomas.cli import app
from thomas.errors import InputError

mujoco = pytest.importorskip("mujoco")

from thomas.experiments.babbling import record_babbling  # noqa: E402
from thomas.experiments.babbling_video import NOBODY, OTHERS, OURS, geom_owner  # noqa: E402
from thomas.sim.robot_model import (  # noqa: E402
    BABBLE_HALF_WIDTH_RAD,
    MARKER_RADIUS_M,
    ROBOT_PREFIX,
    SERVO_NATURAL_FREQUENCY_RAD_S,
    load_robot_model,
)
from thomas.sim.world import World  # noqa: E402

runner = CliRunner()

#: Link lengths and capsule radius of the test arm (m).
UPPER_M, FORE_M, HAND_M, RADIUS_M = 0.30, 0.25, 0.10, 0.03

ARM = f"""
<mujoco model="three_link">
  <compiler angle="radian"/>
  <worldbody>
    <light pos="0 0 3"/>
    <geom name="ground" type="plane" size="2 2 0.1"/>
    <body name="pedestal">
      <geom name="pedestal" type="cylinder" size="0.06 0.15" pos="0 0 0.15"/>
      <body name="turn" pos="0 0 0.3">
        <joint name="yaw" type="hinge" axis="0 0 1"/>
        <geom name="turn_hub" type="sphere" size="0.05"/>
        <body name="upper">
          <joint name="lift" type="hinge" axis="0 1 0" range="-0.8 0.8"/>
          <geom name="upper" type="capsule" fromto="0 0 0 0 0 {UPPER_M}" size="{RADIUS_M}"/>
          <body name="fore" pos="0 0 {UPPER_M}">
            <joint name="bend" type="hinge" axis="0 1 0" range="0 2.4"/>
            <geom name="fore" type="capsule" fromto="0 0 0 {FORE_M} 0 0" size="{RADIUS_M}"/>
            <body name="hand" pos="{FORE_M} 0 0">
              <joint name="flex" type="hinge" axis="0 1 0" range="-1.5 1.5"/>
              <geom name="hand" type="capsule" fromto="0 0 0 {HAND_M} 0 0" size="{RADIUS_M}"/>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""
#: The bodies of the test arm that move, and the capsule (from, to) each carries (body frame, m).
CAPSULES = {"upper": ((0, 0, 0), (0, 0, UPPER_M)), "fore": ((0, 0, 0), (FORE_M, 0, 0)),
            "hand": ((0, 0, 0), (HAND_M, 0, 0))}


@pytest.fixture(scope="module")
def arm_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("arm") / "three_link.xml"
    path.write_text(ARM)
    return path


@pytest.fixture(scope="module")
def world(arm_path):
    return World(robot=load_robot_model(arm_path), second_arm=True, static_markers=True)


def test_box_is_the_central_part_of_each_range(arm_path):
    robot = load_robot_model(arm_path)
    assert robot.joints == ("yaw", "lift", "bend", "flex")
    # half-widths: min(0.5, range / 4); an unlimited joint gets 0.5 around 0 before framing
    half = np.array([BABBLE_HALF_WIDTH_RAD, 0.4, 0.5, 0.5])
    centre = np.array([0.0, 0.0, 1.2, 0.0])
    np.testing.assert_allclose(robot.low, centre - half)
    np.testing.assert_allclose(robot.high, centre + half)


def test_keyframe_centres_the_box(tmp_path):
    path = tmp_path / "keyed.xml"
    path.write_text(ARM.replace("</worldbody>", "</worldbody><keyframe><key qpos='0.3 0.7 0.2 -1.4'/></keyframe>"))
    robot = load_robot_model(path)
    # lift 0.7 is clipped to 0.8 - 0.4; flex -1.4 to -1.5 + 0.5
    np.testing.assert_allclose(0.5 * (robot.low + robot.high), [0.3, 0.4, 0.5, -1.0])
    assert robot.from_keyframe


def test_framed_box_stays_inside_the_joint_ranges(world):
    robot = world.robot
    ranges = np.array([[-np.inf, np.inf], [-0.8, 0.8], [0.0, 2.4], [-1.5, 1.5]])
    assert np.all(robot.low >= ranges[:, 0] - 1e-12) and np.all(robot.high <= ranges[:, 1] + 1e-12)
    np.testing.assert_allclose(robot.high - robot.low, [1.0, 0.8, 1.0, 1.0])


def test_world_has_a_servo_per_hinge_and_the_second_arm(world):
    model = world.model
    names = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in range(model.nu)}
    assert {ROBOT_PREFIX + j for j in ("yaw", "lift", "bend", "flex")} <= names
    assert "other_waist" in names and "waist" not in names
    # the file's ground plane and light stay out of the world
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, ROBOT_PREFIX + "ground") < 0


def test_servo_gains_follow_the_joint_inertia(world):
    """kp = I w^2 and kv = 2 I w, I read independently from the dense inertia matrix (mj_fullM)."""
    model, data = world.model, world.data
    world.place_robot(0.5 * (world.robot.low + world.robot.high))
    dense = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, dense)
    w = SERVO_NATURAL_FREQUENCY_RAD_S
    for dof, actuator in zip(world.robot_addresses[1], world.robot_addresses[2]):
        inertia = dense[dof, dof]
        assert model.actuator_gainprm[actuator, 0] == pytest.approx(inertia * w ** 2, rel=1e-9)
        assert -model.actuator_biasprm[actuator, 2] == pytest.approx(2 * inertia * w, rel=1e-9)


def test_arm_reaches_a_target_and_holds_still(world):
    """A 0.3-rad step on every joint: settled (error < 5 mrad, speed < 0.02 rad/s) within 0.8 s."""
    centre = 0.5 * (world.robot.low + world.robot.high)
    world.reset()
    world.place_robot(centre)
    target = np.clip(centre + 0.3, world.robot.low, world.robot.high)
    world.set_robot_targets(target)
    world.step(int(round(0.8 / world.timestep_s)))
    assert np.abs(world.robot_qpos() - target).max() < 5e-3
    assert np.abs(world.robot_qvel()).max() < 0.02
    # gravity is compensated: held for another second, the arm does not sag
    before = world.robot_qpos()
    world.step(int(round(1.0 / world.timestep_s)))
    assert np.abs(world.robot_qpos() - before).max() < 1e-3


def _distance_to_segment(point, a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    t = np.clip(np.dot(point - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return float(np.linalg.norm(point - (a + t * (b - a))))


def test_markers_sit_on_the_link_surfaces(world):
    model = world.model
    names = [m.name for m in world.markers if m.role == "self"]
    assert set(CAPSULES) <= set(names) and "pedestal" not in names
    for name, (a, b) in CAPSULES.items():
        geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"marker_{name}")
        assert mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[geom]) == ROBOT_PREFIX + name
        centre = model.geom_pos[geom]
        assert abs(_distance_to_segment(centre, a, b) - RADIUS_M) <= MARKER_RADIUS_M
        assert model.geom_size[geom, 0] == MARKER_RADIUS_M
    hues = [m.hue_deg for m in world.markers]
    assert len(set(np.round(hues, 6))) == len(hues)


def test_segmentation_truth_is_the_loaded_arm(world):
    model = world.model
    owner = geom_owner(model, world.robot_joints[0])
    for g in range(model.ngeom):
        body = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.geom_bodyid[g])
        if body in {ROBOT_PREFIX + b for b in ("turn", "upper", "fore", "hand")}:
            assert owner[g] == OURS, body
        elif body.startswith("other_") and body not in ("other_mount", "other_base"):
            assert owner[g] == OTHERS, body
        else:
            assert owner[g] == NOBODY, body


def test_record_babbling_with_another_body(arm_path):
    robot = load_robot_model(arm_path)
    run = record_babbling(6.0, 30.0, 3, tracking="projected", robot=robot)
    assert set(run.commands["joint"]) == set(robot.joints)
    assert {n for n, role in run.truth.items() if role == "self"} == {"turn", "upper", "fore", "hand"}
    assert set(run.tracks["feature"]) <= set(run.truth)
    assert set(run.tracks["feature"]) & {"upper", "fore", "hand"}


def test_cli_babble_robot(arm_path, tmp_path):
    out = tmp_path / "run"
    result = runner.invoke(app, ["babble", "--robot", str(arm_path), "--duration", "4", "--tracking", "projected",
                                 "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    commands = pd.read_csv(out / "commands.csv")
    assert set(commands["joint"]) <= {"yaw", "lift", "bend", "flex"} and len(commands) > 0


BAD_MODELS = {
    "not MJCF": ("this is not xml", "not an MJCF model"),
    "no joints": ("<mujoco><worldbody><body name='b'><geom size='0.1'/></body></worldbody></mujoco>",
                  "no hinge joint"),
    "slide joint": ("<mujoco><worldbody><body name='b'><joint name='s' type='slide'/><joint name='h'/>"
                    "<geom size='0.1'/></body></worldbody></mujoco>", "slide joint"),
    "free joint": ("<mujoco><worldbody><body name='b'><freejoint name='f'/><geom size='0.1'/>"
                   "<body name='c'><joint name='h'/><geom size='0.1'/></body></body></worldbody></mujoco>",
                   "free joint"),
    "two arms": ("<mujoco><worldbody><body name='a'><joint name='h1'/><geom size='0.1'/></body>"
                 "<body name='b'><joint name='h2'/><geom size='0.1'/></body></worldbody></mujoco>",
                 "2 separate bodies"),
}


@pytest.mark.parametrize("case", sorted(BAD_MODELS))
def test_bad_models_are_input_errors(case, tmp_path):
    text, words = BAD_MODELS[case]
    path = tmp_path / "bad.xml"
    path.write_text(text)
    with pytest.raises(InputError, match=words):
        load_robot_model(path)
    out = tmp_path / "out"
    result = runner.invoke(app, ["babble", "--robot", str(path), "--duration", "2", "--out", str(out)])
    assert result.exit_code == 2
    line = error_line(result)
    assert "--robot" in line and words in line
    assert not out.exists()


def test_missing_robot_file(tmp_path):
    out = tmp_path / "out"
    result = runner.invoke(app, ["babble", "--robot", str(tmp_path / "absent.xml"), "--out", str(out)])
    assert result.exit_code == 2
    line = error_line(result)
    assert "--robot" in line and "absent.xml" in line
    assert not out.exists()


@pytest.mark.slow
def test_record_video_truth_counts_the_loaded_arm(arm_path, tmp_path):
    """truth.npz's self_share counts the loaded arm: every pixel whose segmentation (rendered
    here, independently of the recorder) shows one of its geoms at rest is counted."""
    pytest.importorskip("imageio_ffmpeg")
    from thomas.envs.babbling import BABBLING_CAMERA
    from thomas.sim.camera import EyeCamera

    out = tmp_path / "run"
    result = runner.invoke(app, ["babble", "--robot", str(arm_path), "--duration", "3", "--out", str(out),
                                 "--record-video", "--json", "--test", "circular-shift"])
    assert result.exit_code == 0, result.output
    truth = np.load(out / "truth.npz")
    world = World(robot=load_robot_model(arm_path), second_arm=True, static_markers=True)
    world.place_robot(0.5 * (world.robot.low + world.robot.high))
    camera = EyeCamera(world, BABBLING_CAMERA)
    ids = camera.segmentation()
    bodies = np.array([mujoco.mj_id2name(world.model, mujoco.mjtObj.mjOBJ_BODY, b) for b in world.model.geom_bodyid])
    ours = np.isin(bodies, [ROBOT_PREFIX + b for b in ("turn", "upper", "fore", "hand")])
    first = np.where(ids >= 0, ours[np.maximum(ids, 0)], False)
    assert first.mean() > 0.005
    # frame 0 (the arm at rest at the box centre) is one of the counted frames
    n = int(truth["n_frames"])
    assert n == 91
    assert (truth["self_share"][first] >= 1 / n - 1e-12).all()
    # until the first command (frame k1 onwards moves) the arm is still: pixels it did not cover at
    # rest it covers in at most n - k1 frames
    k1 = int(round(pd.read_csv(out / "commands.csv")["t"].min() * 30))
    assert truth["self_share"][~first].max() <= (n - k1) / n + 1e-12
    camera.close()


def test_env_action_has_one_component_per_hinge(arm_path):
    from thomas.envs.babbling import MotorBabblingEnv

    env = MotorBabblingEnv(obs_type="markers", robot=load_robot_model(arm_path))
    try:
        assert env.action_space.shape == (4,)
        robot = env.world.robot
        q = robot.low + 0.25 * (robot.high - robot.low)
        np.testing.assert_allclose(env.joint_targets(env.action_for_targets(q)), q)
        np.testing.assert_allclose(env.action_for_targets(q), -0.5)
        with pytest.raises(ValueError, match="4 finite numbers"):
            env.joint_targets(np.zeros(5))
    finally:
        env.close()


def test_babbler_names_the_joints_it_is_given():
    from thomas.sim.babbling import Babbler

    rng = np.random.default_rng(0)
    babbler = Babbler(np.array([1.0]), -np.ones(3), np.ones(3), rng, np.zeros(3), joints=("a", "b", "c"))
    assert [row[1] for row in babbler.update(1.0)] == ["a", "b", "c"]
    with pytest.raises(ValueError, match="2 joint names for a 3-joint"):
        Babbler(np.array([1.0]), -np.ones(3), np.ones(3), rng, np.zeros(3), joints=("a", "b"))
