"""``thomas/MotorBabbling-v0``: command the robot's joints, watch the world through its eye.

The world: the robot's arm, a second arm babbling on its own schedule (drawn from the env's
``np_random`` at reset, :class:`thomas.sim.babbling.Babbler`) and static distractor markers,
filmed by the ``eye_wide`` camera.  This env is the one stepping loop of babbling:
:func:`thomas.experiments.babbling.record_babbling` records by stepping it.

Action: normalised joint targets in ``[-1, 1]^5`` (waist, shoulder, elbow, wrist pitch,
wrist roll; with ``robot=``, another body's hinge joints, :mod:`thomas.sim.robot_model`), mapped affinely onto the babbling box of :mod:`thomas.sim.babbling`
(:meth:`MotorBabblingEnv.joint_targets`; :meth:`MotorBabblingEnv.action_for_targets` is the
inverse).  An action that differs from the current goal is a *motor command*, issued at the
start of the step: the controller moves there along a minimum-jerk trajectory
(:data:`~thomas.sim.babbling.MOVE_DURATION_S`) and holds.  Step k ends at simulated time
k / ``fps`` s (to the nearest physics step).  Reward is 0; the episode is truncated by the registered
``max_episode_steps`` (900 steps; 30 s at the default 30 fps).

Observation, by ``obs_type``:

``"rgb"`` (default)
    The (480, 640, 3) uint8 image of the camera.  The stillness rule: a frame is re-rendered
    only when some joint of the world moved by more than :data:`STILL_QPOS_RAD` since the last
    rendered frame (far below a thousandth of a pixel); otherwise the last frame is returned.
``"markers"``
    Projected tracking, no rendering (~100x faster): ``{"markers_px": (n_markers, 2) float64,
    "visible": (n_markers,) int8}``: the marker centres projected into the image plus Gaussian
    jitter of :data:`PROJECTED_JITTER_PX` pixels (from ``np_random``); a marker is visible when
    in front of the camera, inside the image and in the line of sight
    (:meth:`thomas.sim.camera.EyeCamera.markers_in_sight`); invisible rows are (0, 0).

``info``: ``t`` (s, after the step), ``command`` (the (n_joints,) target in rad if this step issued
one, else None), ``rendered`` (whether the rgb observation was rendered anew this step),
``joint_positions`` (rad), ``markers_px`` (dict feature -> projected (x, y) pixels of the
marker centres in front of the camera, ground truth, no jitter) and ``truth`` (feature ->
role).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from thomas.sim.babbling import (
    OTHER_BABBLE_HIGH,
    OTHER_BABBLE_LOW,
    ROBOT_BABBLE_HIGH,
    ROBOT_BABBLE_LOW,
    Babbler,
    MinJerkMove,
    draw_command_times,
)
from thomas.sim.camera import IMAGE_HEIGHT, IMAGE_WIDTH, EyeCamera
from thomas.sim.world import World

#: Observation types (see the module docstring).
OBS_TYPES = ("rgb", "markers")
#: Camera the env films with.
BABBLING_CAMERA = "eye_wide"
#: Length of the second arm's pre-drawn schedule (s); it babbles until then.
OTHER_SCHEDULE_S = 3600.0
#: Joint change since the last rendered frame (rad, or m for slides) below which the scene counts
#: as still and the last frame is reused.
STILL_QPOS_RAD = 1e-6
#: Standard deviation of the jitter of the ``"markers"`` observation (pixels).
PROJECTED_JITTER_PX = 0.3
#: Tolerance on the action bounds (float32 round-off of a value on the boundary).
ACTION_TOLERANCE = 1e-6


class MotorBabblingEnv(gym.Env):
    """Motor babbling in the world with a second agent and distractors (see the module docstring).

    Parameters
    ----------
    fps : float
        Frames per second (Hz); each step lasts 1 / fps s.
    render_mode : {"rgb_array", None}
        ``render()`` returns the current camera image (rendered if needed).
    obs_type : {"rgb", "markers"}
        What the observation is.
    robot : RobotModel, optional
        Another body in place of the robot's arm (:func:`thomas.sim.robot_model.load_robot_model`):
        the action has one component per hinge joint, mapped onto its babbling box.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, fps: float = 30.0, render_mode: str | None = None, obs_type: str = "rgb",
                 robot=None) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array' (headless), got {render_mode!r}")
        if obs_type not in OBS_TYPES:
            raise ValueError(f"unknown obs_type {obs_type!r}; valid: {list(OBS_TYPES)}")
        if not fps > 0:
            raise ValueError(f"fps must be positive, got {fps}")
        self.render_mode = render_mode
        self.obs_type = obs_type
        self.fps = float(fps)
        self.world = World(second_arm=True, static_markers=True, robot=robot, marker_camera=BABBLING_CAMERA)
        self.camera = EyeCamera(self.world, BABBLING_CAMERA)
        low, high = (ROBOT_BABBLE_LOW, ROBOT_BABBLE_HIGH) if robot is None else (self.world.robot.low,
                                                                                 self.world.robot.high)
        n_markers = len(self.world.markers)
        if obs_type == "rgb":
            self.observation_space = spaces.Box(0, 255, (IMAGE_HEIGHT, IMAGE_WIDTH, 3), np.uint8)
        else:
            size = np.array([IMAGE_WIDTH, IMAGE_HEIGHT], dtype=np.float64)
            self.observation_space = spaces.Dict({
                "markers_px": spaces.Box(np.zeros((n_markers, 2)), np.broadcast_to(size, (n_markers, 2)),
                                         dtype=np.float64),
                "visible": spaces.MultiBinary(n_markers),
            })
        self.action_space = spaces.Box(-1.0, 1.0, (len(low),), np.float32)
        self._centre = 0.5 * (low + high)
        self._half = 0.5 * (high - low)
        self._frame: np.ndarray | None = None
        self._rendered_qpos: np.ndarray | None = None
        self._move: MinJerkMove | None = None
        self._other: Babbler | None = None
        self._jitter: np.random.Generator | None = None
        self._n_steps = 0

    # --- actions -------------------------------------------------------------------------------
    def joint_targets(self, action) -> np.ndarray:
        """Map a normalised (n_joints,) action to joint targets (rad); ValueError if outside the space."""
        a = np.asarray(action, dtype=float)
        n = len(self._centre)
        if a.shape != (n,) or not np.all(np.isfinite(a)):
            raise ValueError(f"action must be {n} finite numbers, got {a!r}")
        outside = np.flatnonzero(np.abs(a) > 1.0 + ACTION_TOLERANCE)
        if outside.size:
            k = int(outside[0])
            raise ValueError(f"action outside the action space [-1, 1]^{n}: component {k} = {a[k]:.6g}")
        return self._centre + self._half * np.clip(a, -1.0, 1.0)

    def action_for_targets(self, q: np.ndarray) -> np.ndarray:
        """The normalised (n_joints,) float64 action whose joint targets are ``q`` (rad, inside the box)."""
        return (np.asarray(q, dtype=float) - self._centre) / self._half

    # --- observations --------------------------------------------------------------------------
    def _image(self) -> tuple[np.ndarray, bool]:
        """The camera image under the stillness rule, and whether it was rendered anew."""
        qpos = self.world.configuration()
        if self._frame is None or np.abs(qpos - self._rendered_qpos).max() > STILL_QPOS_RAD:
            self._frame = self.camera.render()
            self._rendered_qpos = qpos
            return self._frame, True
        return self._frame, False

    def _markers(self) -> dict[str, np.ndarray]:
        positions = self.world.marker_positions_m()
        pixels, _ = self.camera.project(positions)
        pixels = pixels + self._jitter.normal(0.0, PROJECTED_JITTER_PX, size=pixels.shape)
        visible = self.camera.in_image(pixels)
        visible &= self.camera.markers_in_sight(positions, self.world.marker_radii_m)
        return {"markers_px": np.where(visible[:, None], pixels, 0.0), "visible": visible.astype(np.int8)}

    def _observe(self) -> tuple[Any, bool]:
        if self.obs_type == "rgb":
            image, rendered = self._image()
            return image.copy(), rendered
        return self._markers(), False

    def _info(self, command, rendered: bool) -> dict[str, Any]:
        pixels, depth = self.camera.project(self.world.marker_positions_m())
        return {
            "t": self.world.time_s,
            "command": command,
            "rendered": rendered,
            "joint_positions": self.world.robot_qpos(),
            "markers_px": {m.name: (float(p[0]), float(p[1])) for m, p, d in zip(self.world.markers, pixels, depth)
                           if d > 0},
            "truth": {m.name: m.role for m in self.world.markers},
        }

    # --- gymnasium API -------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        schedule_rng, target_rng, self._jitter = self.np_random.spawn(3)
        self.world.reset()
        self.world.place_robot(self._centre)
        other_start = 0.5 * (OTHER_BABBLE_LOW + OTHER_BABBLE_HIGH)
        self.world.place_other(other_start)
        schedule = draw_command_times(OTHER_SCHEDULE_S, schedule_rng)
        self._other = Babbler(schedule, OTHER_BABBLE_LOW, OTHER_BABBLE_HIGH, target_rng, other_start)
        self._move = MinJerkMove(self._centre, self._centre, 0.0)
        self._n_steps = 0
        self._frame = self._rendered_qpos = None
        obs, rendered = self._observe()
        return obs, self._info(None, rendered)

    def step(self, action):
        if self._move is None:
            raise RuntimeError("call reset() before step()")
        goal = self.joint_targets(action)
        world = self.world
        command = None
        if not np.allclose(goal, self._move.goal, rtol=0.0, atol=1e-9):
            command = goal
            self._move = MinJerkMove(self._move(world.time_s), goal, world.time_s)
        # Steps end on the frame grid k / fps (to the nearest physics step), so frame times do
        # not drift when 1 / fps is no multiple of the timestep.
        self._n_steps += 1
        t_end = self._n_steps / self.fps
        dt = world.timestep_s
        while world.time_s < t_end - 0.5 * dt:
            t_next = world.time_s + dt
            self._other.update(t_next)
            world.set_robot_targets(self._move(t_next))
            world.set_other_targets(self._other.reference(t_next))
            world.step()
        obs, rendered = self._observe()
        return obs, 0.0, False, False, self._info(command, rendered)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return self._image()[0].copy()

    def close(self) -> None:
        self.camera.close()
