"""Another body: any MJCF arm with hinge joints, loaded in place of the robot's own arm.

:func:`load_robot_model` reads an MJCF file written by someone else (the Kinova Jaco arm that
ships in the dm-control wheel, a mujoco-menagerie arm, your own) and checks it is usable;
:meth:`RobotModel.attach` puts it into a world :class:`mujoco.MjSpec` where the robot's arm
stands (base at the world origin), every name prefixed :data:`ROBOT_PREFIX`.  On the way:

* the arm is the top-level body of the model's worldbody that carries its hinge joints (floors,
  lights and other bodies of the file are left out);
* its own actuators are replaced by one position servo per hinge joint, critically damped with
  natural frequency :data:`SERVO_NATURAL_FREQUENCY_RAD_S` for the joint's inertia at the centre
  of the babbling box (:meth:`RobotModel.tune_servos`), and gravity is compensated on every body,
  as on the robot's own arm, so the babbling controller (:mod:`thomas.sim.babbling`) drives any
  arm the same way: it reaches each target and is still before the next command;
* its geoms collide with the world but not with each other;
* its babbling box has, per joint, half-width the smaller of :data:`BABBLE_HALF_WIDTH_RAD` and a
  quarter of the joint's range, and is centred on the model's first keyframe (``<key>``) where it
  has one; otherwise :meth:`RobotModel.framed` picks the centre that keeps the arm in the camera's
  view (the middle of each range, or 0 for a joint without limits, then joint by joint, base to
  tip, twice over, the level of :data:`FRAMING_LEVELS` that puts the most links inside the image
  and above the floor, ties going to the level that brings them closest to the image's centre).

Colour markers are placed on its links by :meth:`RobotModel.marker_placements`: one per moving
body with geoms, on the surface the camera sees when the arm is at the centre of its box.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from thomas.errors import InputError
from thomas.sim.camera import IMAGE_HEIGHT, IMAGE_WIDTH

#: Prefix of every name of a loaded arm inside the world.
ROBOT_PREFIX = "robot_"
#: Natural frequency (rad/s) of the position servo added on each hinge joint (damping ratio 1).
SERVO_NATURAL_FREQUENCY_RAD_S = 20.0
#: Largest half-width of a joint's babbling box (rad).
BABBLE_HALF_WIDTH_RAD = 0.5
#: Candidate centres tried per joint by :meth:`RobotModel.framed`, as fractions of the span the
#: centre may take (a limited joint), or angles (rad, a joint without limits).
FRAMING_LEVELS = (0.0, 0.25, 0.5, 0.75, 1.0)
FRAMING_ANGLES_RAD = (-np.pi / 2, 0.0, np.pi / 2, np.pi)
#: Part of the image (from its centre, per axis) a link's centre of mass must be in to count as in
#: view, and its least height above the floor (m); sweeps over the joints.
FRAMING_MARGIN = 0.8
FRAMING_MIN_HEIGHT_M = 0.1
FRAMING_SWEEPS = 2
#: Radius of the colour markers placed on the links (m).
MARKER_RADIUS_M = 0.013
#: How many occluding surfaces a marker ray may pass through to reach its link.
_MAX_RAY_HOPS = 8
_OPTION = "--robot"


def _one_line(error: Exception) -> str:
    lines = [line.strip().rstrip(":") for line in str(error).splitlines() if line.strip()]
    return "; ".join(lines) if lines else type(error).__name__


@dataclass(frozen=True)
class RobotModel:
    """An MJCF arm checked by :func:`load_robot_model`.

    Attributes
    ----------
    path : Path
        The MJCF file.
    body : str
        The arm's top-level body (name in the file).
    joints : tuple of str
        Its hinge joints, in the file's order (base to tip for a chain); the names of the
        commands in ``commands.csv``.
    low, high : ndarray, shape (n_joints,)
        Babbling box (rad).
    range_low, range_high : ndarray, shape (n_joints,)
        Where the box's centre may go (rad; -inf, inf for a joint without limits).
    from_keyframe : bool
        Whether the box is centred on the model's keyframe (else :meth:`framed` may move it).
    """

    path: Path
    body: str
    joints: tuple[str, ...]
    low: np.ndarray
    high: np.ndarray
    range_low: np.ndarray
    range_high: np.ndarray
    from_keyframe: bool = False

    def _moving_bodies(self, model) -> np.ndarray:
        import mujoco

        first = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, self.world_joints[0])
        moving = np.zeros(model.nbody, dtype=bool)
        moving[model.jnt_bodyid[first]] = True
        for b in range(1, model.nbody):  # parents come before children in MuJoCo's body order
            moving[b] |= moving[model.body_parentid[b]]
        return moving

    def framed(self, model, data, camera: str) -> "RobotModel":
        """This arm with its babbling box centred where ``camera`` sees it (see the module docstring).

        Parameters
        ----------
        model, data : mujoco.MjModel, mujoco.MjData
            A compiled world holding this arm (``data`` is changed).
        camera : str
            The camera that films the arm.

        Returns
        -------
        RobotModel
            ``self`` if centred on a keyframe, else a copy with the box moved.
        """
        import mujoco

        if self.from_keyframe:
            return self
        obj = mujoco.mjtObj
        cam = mujoco.mj_name2id(model, obj.mjOBJ_CAMERA, camera)
        tan_y = np.tan(np.deg2rad(model.cam_fovy[cam]) / 2)
        tan_x = tan_y * IMAGE_WIDTH / IMAGE_HEIGHT
        moving = np.flatnonzero(self._moving_bodies(model))
        mujoco.mj_forward(model, data)
        cam_pos, cam_mat = data.cam_xpos[cam].copy(), data.cam_xmat[cam].reshape(3, 3).copy()
        qpos = model.jnt_qposadr[[mujoco.mj_name2id(model, obj.mjOBJ_JOINT, j) for j in self.world_joints]]
        half = 0.5 * (self.high - self.low)
        lo, hi = self.range_low + half, self.range_high - half

        def score(q):
            data.qpos[qpos] = q
            mujoco.mj_kinematics(model, data)
            local = (data.xipos[moving] - cam_pos) @ cam_mat
            depth = -local[:, 2]
            u = np.abs(local[:, 0]) / np.maximum(depth, 1e-9) / tan_x
            v = np.abs(local[:, 1]) / np.maximum(depth, 1e-9) / tan_y
            inside = (depth > 0) & (u < FRAMING_MARGIN) & (v < FRAMING_MARGIN)
            inside &= data.xipos[moving, 2] > FRAMING_MIN_HEIGHT_M
            return int(inside.sum()), -float(np.mean(np.hypot(u, v)))

        centre = 0.5 * (self.low + self.high)
        for k in [*range(len(self.joints))] * FRAMING_SWEEPS:
            if np.isfinite(lo[k]):
                levels = [lo[k] + f * (hi[k] - lo[k]) for f in FRAMING_LEVELS]
            else:
                levels = list(FRAMING_ANGLES_RAD)
            best = max(levels, key=lambda value: score(np.where(np.arange(len(centre)) == k, value, centre)))
            centre[k] = best
        return RobotModel(self.path, self.body, self.joints, centre - half, centre + half,
                          self.range_low, self.range_high)

    @property
    def world_joints(self) -> tuple[str, ...]:
        """Joint names inside the world (prefixed; also the servo names)."""
        return tuple(ROBOT_PREFIX + j for j in self.joints)

    def attach(self, spec) -> None:
        """Add the arm (servos, gravity compensation, collision bits) to the world ``spec``.

        Parameters
        ----------
        spec : mujoco.MjSpec
            The world, without an arm of the robot's own.
        """
        import mujoco

        child = mujoco.MjSpec.from_file(str(self.path))
        for actuator in list(child.actuators):
            child.delete(actuator)
        body = child.body(self.body)
        for node in [body, *body.find_all(mujoco.mjtObj.mjOBJ_BODY)]:
            node.gravcomp = 1.0
        for geom in body.find_all(mujoco.mjtObj.mjOBJ_GEOM):
            geom.contype, geom.conaffinity = 2, 4
        spec.worldbody.add_frame().attach_body(body, ROBOT_PREFIX, "")
        for name in self.world_joints:
            servo = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            servo.set_to_position(kp=1.0, kv=0.0)  # gains set by tune_servos

    def tune_servos(self, spec, model, data) -> None:
        """Set each servo's gains in ``spec`` for the joint's inertia in ``data``'s configuration.

        With ``I`` the joint's diagonal entry of the joint-space inertia matrix (armature included),
        ``kp = I w^2`` and ``kv = 2 I w`` for ``w`` = :data:`SERVO_NATURAL_FREQUENCY_RAD_S`.

        Parameters
        ----------
        spec : mujoco.MjSpec
            The world spec the arm was attached to.
        model, data : mujoco.MjModel, mujoco.MjData
            Its compiled model, and data after ``mj_forward`` at the configuration to tune for.
        """
        import mujoco

        w = SERVO_NATURAL_FREQUENCY_RAD_S
        unit, column = np.zeros(model.nv), np.zeros(model.nv)
        for name in self.world_joints:
            dof = model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)]
            unit[:] = 0.0
            unit[dof] = 1.0
            mujoco.mj_mulM(model, data, column, unit)
            inertia = float(column[dof])
            spec.actuator(name).set_to_position(kp=inertia * w ** 2, kv=2.0 * inertia * w)

    def marker_placements(self, model, data, camera: str) -> list[tuple[str, int, np.ndarray]]:
        """Where to put a colour marker on each moving link.

        With the arm at the centre of its babbling box (set in ``data`` by the caller), for each
        moving body with visible geoms, a ray from ``camera`` towards the centre of the body's
        geoms gives the point of the body the camera sees; the marker sits there, half sunk in.

        Parameters
        ----------
        model, data : mujoco.MjModel, mujoco.MjData
            The compiled world holding this arm, after ``mj_forward``.
        camera : str
            Name of the camera that films the arm.

        Returns
        -------
        list of (name, body_id, pos)
            Marker name (the body's name in the file), body id in the world, and position (3,)
            in the body's frame (m).
        """
        import mujoco

        obj = mujoco.mjtObj
        camera_xpos = data.cam_xpos[mujoco.mj_name2id(model, obj.mjOBJ_CAMERA, camera)].copy()
        moving = self._moving_bodies(model)
        visible_groups = np.array([1, 0, 1, 0, 0, 0], dtype=np.uint8)
        placements = []
        for b in np.flatnonzero(moving):
            geoms = [g for g in np.flatnonzero(model.geom_bodyid == b)
                     if model.geom_group[g] in (0, 2) and model.geom_rgba[g, 3] > 0]
            if not geoms:
                continue
            centres = [data.geom_xpos[g] + data.geom_xmat[g].reshape(3, 3) @ model.geom_aabb[g, :3] for g in geoms]
            target = np.mean(centres, axis=0)
            point = target
            start = camera_xpos.copy()
            for _ in range(_MAX_RAY_HOPS):
                direction = target - start
                geom_id = np.array([-1], dtype=np.int32)
                distance = mujoco.mj_ray(model, data, start, direction, visible_groups, 1, -1, geom_id)
                if geom_id[0] < 0 or distance < 0:
                    break
                hit = start + distance * direction
                if model.geom_bodyid[geom_id[0]] == b:
                    point = hit + MARKER_RADIUS_M * 0.5 * (camera_xpos - hit) / np.linalg.norm(camera_xpos - hit)
                    break
                start = hit + 1e-4 * direction / np.linalg.norm(direction)
            local = data.xmat[b].reshape(3, 3).T @ (point - data.xpos[b])
            name = mujoco.mj_id2name(model, obj.mjOBJ_BODY, int(b))[len(ROBOT_PREFIX):]
            placements.append((name, int(b), local))
        return placements


def load_robot_model(path: str | os.PathLike) -> RobotModel:
    """Read and check an MJCF arm (see the module docstring).

    Parameters
    ----------
    path : path
        MJCF file (``.xml``); meshes and includes are found relative to it, as MuJoCo does.

    Returns
    -------
    RobotModel

    Raises
    ------
    InputError
        (option ``--robot``) The file is missing, is not an MJCF model MuJoCo compiles, has no
        hinge joint, has joints of another kind (free, ball, slide) on the arm, or has its hinge
        joints on more than one top-level body.
    """
    import mujoco

    path = Path(path)
    if not path.is_file():
        raise InputError(f"no such MJCF file: {path}", option=_OPTION)
    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except Exception as error:  # noqa: BLE001 - every compile failure is the file's fault
        raise InputError(f"{path} is not an MJCF model MuJoCo can load: {_one_line(error)}",
                         option=_OPTION) from None
    obj = mujoco.mjtObj
    hinges = np.flatnonzero(model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE)
    if hinges.size == 0:
        raise InputError(f"{path} has no hinge joint to babble with", option=_OPTION)
    others = np.flatnonzero(model.jnt_type != mujoco.mjtJoint.mjJNT_HINGE)
    if others.size:
        j = int(others[0])
        kind = mujoco.mjtJoint(model.jnt_type[j]).name.removeprefix("mjJNT_").lower()
        raise InputError(f"{path}: joint {mujoco.mj_id2name(model, obj.mjOBJ_JOINT, j)!r} is a {kind} joint; "
                         "only arms with hinge joints are supported", option=_OPTION)
    roots = sorted({int(model.body_rootid[model.jnt_bodyid[j]]) for j in hinges})
    if len(roots) > 1:
        names = ", ".join(repr(mujoco.mj_id2name(model, obj.mjOBJ_BODY, r)) for r in roots)
        raise InputError(f"{path}: hinge joints on {len(roots)} separate bodies ({names}); need one arm",
                         option=_OPTION)
    names = tuple(mujoco.mj_id2name(model, obj.mjOBJ_JOINT, int(j)) for j in hinges)
    if any(not n for n in names):
        raise InputError(f"{path}: every hinge joint needs a name (commands are logged by joint name)",
                         option=_OPTION)
    ranges = model.jnt_range[hinges]
    limited = model.jnt_limited[hinges].astype(bool) & (ranges[:, 1] > ranges[:, 0])
    range_low = np.where(limited, ranges[:, 0], -np.inf)
    range_high = np.where(limited, ranges[:, 1], np.inf)
    half = np.where(limited, np.minimum(BABBLE_HALF_WIDTH_RAD, 0.25 * (ranges[:, 1] - ranges[:, 0])),
                    BABBLE_HALF_WIDTH_RAD)
    if model.nkey > 0:
        centre = np.clip(model.key_qpos[0][model.jnt_qposadr[hinges]], range_low + half, range_high - half)
    else:
        centre = np.where(limited, ranges.mean(axis=1), 0.0)
    body = mujoco.mj_id2name(model, obj.mjOBJ_BODY, roots[0])
    if not body:
        raise InputError(f"{path}: the arm's top-level body needs a name", option=_OPTION)
    robot = RobotModel(path.resolve(), body, names, centre - half, centre + half, range_low, range_high,
                       from_keyframe=model.nkey > 0)
    try:  # attached alone (servos, prefixes) it must still compile
        bare = mujoco.MjSpec()
        robot.attach(bare)
        bare.compile()
    except Exception as error:  # noqa: BLE001 - the file's arm does not survive being attached
        raise InputError(f"{path}: its arm {body!r} does not compile once attached: {_one_line(error)}",
                         option=_OPTION) from None
    return robot
