"""Parameterised pushes: behaviour vector b -> a press of the finger against the panel.

A behaviour is ``b = (waist, lift, reach, depth)`` in ``[-1, 1]^4``:

* ``waist, lift, reach`` are a normalised *pre-press joint configuration*: an affine map
  ``q = q_centre + A b[:3]`` of (waist, shoulder, elbow) whose columns are joint-space
  synergies (waist alone; shoulder+elbow moving the level finger up; shoulder+elbow moving
  it out).  The wrist pitch keeps the finger level, the wrist roll stays at 0.  The box
  is the "small region in front of the panel" where the proposal's robot pressed buttons.
* ``depth`` sets how far (m) the finger then advances along its own axis,
  :data:`DEPTH_RANGE_M`.

Which part of the finger touches is set by the controller's ``contacts`` (:data:`CONTACT_MODES`):

* ``"tip"`` (default): as above, the finger level and advancing along its own axis, so the tip
  leads;
* ``"any"``: the approach is tilted.  The wrist pitches the finger by
  ``APPROACH_PITCH_HALF_RANGE_RAD * reach`` (tip down for reach > 0, up for reach < 0) about the
  same pre-press fingertip point, and the finger advances *horizontally* along the same push line,
  so a steep finger meets the panel with its side, its pad or its knuckle (the hand's flange and
  wrist hub) instead of its tip.  The behaviour space is unchanged.

Every push records which finger part touched a cap (:data:`CONTACT_PARTS`), read from MuJoCo's
contacts at the moment the touched cap was pressed deepest: ``"tip"`` or ``"pad"`` on the finger's
end sphere (within / beyond :data:`TIP_HALF_ANGLE_RAD` of the finger's axis), ``"side"`` on the
finger's shaft, ``"knuckle"`` on the hand or wrist, ``"none"`` when no finger part touched a cap.

The push is executed by the robot's low-level controller (:mod:`thomas.sim.kinematics`):
the arm is placed at the pre-press configuration (the approach through free space is not
simulated), a straight-line reference advances at :data:`PUSH_SPEED_M_PER_S` and stops
early when the servo tracking error (read from joint encoders, a guarded move) exceeds
:data:`GUARD_ERROR_M`; the finger holds, retracts, and the cap springs back.  Everything is
physics: whether the cap passes its ring threshold depends on where the finger lands
(cap, housing rim, board or air) and how deep it pushes.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from thomas.sim.kinematics import ArmGeometry
from thomas.sim.panel import PANEL_CENTRE_Z_M, PANEL_FRONT_X_M

#: Dimension of a behaviour vector.
BEHAVIOUR_DIM = 4
#: Names of the behaviour components, in order.
BEHAVIOUR_NAMES = ("waist", "lift", "reach", "depth")
#: Centre of the pre-press region: fingertip radius and height (m) in the arm plane.
PRE_PRESS_CENTRE_R_M = 0.395
PRE_PRESS_CENTRE_Z_M = PANEL_CENTRE_Z_M
#: Half-ranges of the region the synergies span: waist (rad), lift (m), reach (m).
WAIST_HALF_RANGE_RAD = 0.19
LIFT_HALF_RANGE_M = 0.07
REACH_HALF_RANGE_M = 0.02
#: Finger advance along its axis for depth = -1 .. +1 (m).
DEPTH_RANGE_M = (0.02, 0.09)
PUSH_SPEED_M_PER_S = 0.25
#: Guarded move: stop advancing the reference when the fingertip (from joint encoders) lags
#: it by more than GUARD_ERROR_M and moves slower than GUARD_STALL_FRACTION of the push speed.
GUARD_ERROR_M = 0.006
GUARD_STALL_FRACTION = 0.3
#: Durations (s): settle at pre-press, hold at the deepest point, retract, settle after.
SETTLE_S, HOLD_S, RETRACT_S, RELEASE_S = 0.04, 0.15, 0.15, 0.10
#: Advance (m) by which the fingertip must beat its deepest point so far to count as deeper.
DEEPEST_RESOLUTION_M = 1e-6
#: Time the caps are let settle against their stops once, to find their rest state (s).
CAP_SETTLE_S = 0.3
#: Parked configuration (rad): arm turned away and folded, out of the eye's view.
PARK_CONFIG_RAD = np.array([1.9, -0.35, 1.9, 0.0, 0.0])
#: Which parts of the finger may make contact (module docstring).
CONTACT_MODES = ("tip", "any")
#: ``contacts="any"``: finger pitch (rad, tip down) at reach = +1; -1 pitches it up as much.
APPROACH_PITCH_HALF_RANGE_RAD = 1.35
#: Parts of the finger a push can touch a cap with, in the per-push ``contact_part``.
CONTACT_PARTS = ("tip", "pad", "side", "knuckle", "none")
#: A contact on the finger's end sphere within this angle (rad) of the finger axis is the tip.
TIP_HALF_ANGLE_RAD = np.deg2rad(45.0)
#: Robot geoms (``sim/assets/arm.xml``) of the tip sphere and the finger's shaft; every other
#: robot geom touching a cap is the knuckle.
TIP_GEOM, SHAFT_GEOM = "fingertip_pad", "finger"
#: Fraction of the arm's full stretch a tilted push line may reach (beyond it, it is cut).
STRETCH_FRACTION = 0.995


@dataclass
class PushTrace:
    """What happened during one push, sampled every physics step.

    Attributes
    ----------
    dt_s : float
        Physics timestep (s).
    cap_displacement_m : ndarray, shape (n_steps, n_buttons)
        How far each cap was pressed in (m).
    ringing : ndarray of bool, shape (n_steps, n_buttons)
        Cap past its threshold (the buzzer's ground truth).
    joint_speed_rad_s : ndarray, shape (n_steps,)
        Sum of absolute robot joint velocities (drives the motor noise).
    deepest_qpos : ndarray
        Full ``qpos`` at the moment the fingertip was furthest along the push axis.
    deepest_fingertip_m : ndarray, shape (3,)
        Fingertip world position at that moment.
    deepest_step : int
        Step index of that moment.
    fingertip_marker_m : ndarray, shape (n_steps, 3)
        World position of the centre of the fingertip's colour marker (the point the eye tracks)
        at every step (m).
    contact_part : str
        The finger part that touched the cap pressed deepest (:data:`CONTACT_PARTS`).
    contact_point_m : ndarray, shape (3,)
        World position of that contact at the moment the cap was deepest (NaN for ``"none"``).
    """

    dt_s: float
    cap_displacement_m: np.ndarray
    ringing: np.ndarray
    joint_speed_rad_s: np.ndarray
    deepest_qpos: np.ndarray
    deepest_fingertip_m: np.ndarray
    deepest_step: int
    phases: dict = field(default_factory=dict)
    fingertip_marker_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    contact_part: str = "none"
    contact_point_m: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))

    @property
    def duration_s(self) -> float:
        return self.dt_s * len(self.joint_speed_rad_s)

    @property
    def buzzer_true(self) -> bool:
        return bool(self.ringing.any())

    @property
    def pressed_button(self) -> int:
        """Index of the button that rang (the deepest one if several), or -1."""
        if not self.ringing.any():
            return -1
        depth = np.where(self.ringing, self.cap_displacement_m, -np.inf).max(axis=0)
        return int(np.argmax(depth))


class PushController:
    """Maps behaviour vectors to pre-press configurations and executes pushes.

    Parameters
    ----------
    world : thomas.sim.world.World
        A world with the robot (and usually a panel).
    contacts : {"tip", "any"}
        Which finger parts the approach lets touch (module docstring).
    """

    def __init__(self, world, contacts: str = "tip") -> None:
        if contacts not in CONTACT_MODES:
            raise ValueError(f"unknown contacts mode {contacts!r}; valid: {', '.join(CONTACT_MODES)}")
        self.world = world
        self.contacts = contacts
        self.geometry = ArmGeometry.from_model(world.model)
        self._cap_of, self._part_of, self._tip_geom = self._contact_lookup()
        s0, e0 = self.geometry.level_ik(PRE_PRESS_CENTRE_R_M, PRE_PRESS_CENTRE_Z_M)
        self.centre = np.array([0.0, s0, e0])
        jac = self._level_jacobian(s0, e0)  # d(r, z) / d(s, e)
        inverse = np.linalg.inv(jac)
        lift = inverse @ np.array([0.0, LIFT_HALF_RANGE_M])
        reach = inverse @ np.array([REACH_HALF_RANGE_M, 0.0])
        #: (3, 3) synergy matrix: joint offsets (waist, shoulder, elbow) per unit of b[:3].
        self.synergies = np.array(
            [[WAIST_HALF_RANGE_RAD, 0.0, 0.0], [0.0, lift[0], reach[0]], [0.0, lift[1], reach[1]]]
        )
        # Where the preloaded caps rest against their stops (a hair past 0: soft contact).
        world.data.qpos[world.cap_qpos_addresses] = 0.0
        world.place_robot(PARK_CONFIG_RAD)
        world.step(int(round(CAP_SETTLE_S / world.timestep_s)))
        self.cap_rest_qpos = world.data.qpos[world.cap_qpos_addresses].copy()

    def _level_jacobian(self, s: float, e: float, step: float = 1e-6) -> np.ndarray:
        r0, z0 = self.geometry.level_fingertip(s, e)
        rs, zs = self.geometry.level_fingertip(s + step, e)
        re, ze = self.geometry.level_fingertip(s, e + step)
        return np.array([[rs - r0, re - r0], [zs - z0, ze - z0]]) / step

    # --- behaviour <-> configuration --------------------------------------------------------
    def pre_press_config(self, behaviour: np.ndarray) -> np.ndarray:
        """(5,) joint configuration (rad) of the pre-press pose of behaviour b."""
        waist, shoulder, elbow = self.centre + self.synergies @ np.asarray(behaviour[:3], float)
        pitch = self.approach_pitch_rad(behaviour)
        if pitch == 0.0:
            return np.array([waist, shoulder, elbow, -(shoulder + elbow), 0.0])
        r_m, z_m = self.geometry.level_fingertip(shoulder, elbow)
        return self._targets(waist, np.array([r_m]), z_m, pitch)[0]

    def approach_pitch_rad(self, behaviour: np.ndarray) -> float:
        """Pitch of the finger (rad, tip down) during the push of behaviour b: 0 with
        ``contacts="tip"``, :data:`APPROACH_PITCH_HALF_RANGE_RAD` times the reach with ``"any"``."""
        if self.contacts == "tip":
            return 0.0
        return float(APPROACH_PITCH_HALF_RANGE_RAD * float(behaviour[2]))

    @staticmethod
    def depth_m(behaviour: np.ndarray) -> float:
        """Finger advance (m) of behaviour b."""
        low, high = DEPTH_RANGE_M
        return float(low + (high - low) * (float(behaviour[3]) + 1.0) / 2.0)

    def behaviour_for_point(self, y_m: float, z_m: float, depth: float = 0.5,
                            standoff_m: float | None = None) -> np.ndarray:
        """Behaviour whose push line hits the world point (PANEL_FRONT_X_M, y, z).

        Uses the controller's kinematics: for tests and ground-truth aiming only, never for
        the learner.  Raises ValueError if the point lies outside the behaviour box.
        """
        phi = float(np.arctan2(y_m, PANEL_FRONT_X_M))
        r0 = PRE_PRESS_CENTRE_R_M if standoff_m is None else np.hypot(PANEL_FRONT_X_M, y_m) - standoff_m
        s, e = self.geometry.level_ik(r0, z_m)
        b = np.empty(BEHAVIOUR_DIM)
        b[:3] = np.linalg.solve(self.synergies, np.array([phi, s, e]) - self.centre)
        b[3] = depth
        if np.any(np.abs(b) > 1.0 + 1e-9):
            raise ValueError(f"point y={y_m:.3f}, z={z_m:.3f} m needs b={np.round(b, 3)} outside [-1, 1]^4")
        return np.clip(b, -1.0, 1.0)

    # --- execution -----------------------------------------------------------------------------
    def park(self) -> None:
        """Put the arm at :data:`PARK_CONFIG_RAD`, caps at rest, velocities zero."""
        import mujoco

        world = self.world
        mujoco.mj_resetData(world.model, world.data)
        world.data.qpos[world.cap_qpos_addresses] = self.cap_rest_qpos
        world.place_robot(PARK_CONFIG_RAD)

    def _level_targets(self, waist: float, r_m: np.ndarray, z_m: float) -> np.ndarray:
        """(n, 5) joint targets putting the level fingertip at radii ``r_m`` and height ``z_m``."""
        shoulder, elbow = self.geometry.level_ik(np.atleast_1d(r_m), np.full(np.shape(np.atleast_1d(r_m)), z_m))
        targets = np.zeros((len(shoulder), 5))
        targets[:, 0] = waist
        targets[:, 1] = shoulder
        targets[:, 2] = elbow
        targets[:, 3] = -(shoulder + elbow)
        return targets

    def _targets(self, waist: float, r_m: np.ndarray, z_m: float, pitch_rad: float) -> np.ndarray:
        """(n, 5) joint targets putting the fingertip at radii ``r_m`` and height ``z_m`` with the
        finger pitched by ``pitch_rad`` (tip down); the level targets for a pitch of 0."""
        if pitch_rad == 0.0:
            return self._level_targets(waist, r_m, z_m)
        # The wrist axis lies hand_m behind the tip along the finger; the level IK of the point
        # hand_m in front of the wrist places the wrist, and the wrist joint adds the pitch.
        geometry = self.geometry
        wrist_r = np.atleast_1d(r_m) - geometry.hand_m * np.cos(pitch_rad)
        wrist_z = z_m + geometry.hand_m * np.sin(pitch_rad)
        # A push line beyond the arm's reach ends where the stretched arm does (a miss).
        height = wrist_z - geometry.shoulder_height_m
        reach = STRETCH_FRACTION * (geometry.upper_arm_m + geometry.forearm_m)
        wrist_r = np.minimum(wrist_r, np.sqrt(max(reach ** 2 - height ** 2, 0.0)))
        targets = self._level_targets(waist, wrist_r + self.geometry.hand_m, wrist_z)
        targets[:, 3] += pitch_rad
        return targets

    def _contact_lookup(self) -> tuple[np.ndarray, np.ndarray, int]:
        """Per geom of the model: the cap index (-1: not a cap) and the finger part code (index
        into :data:`CONTACT_PARTS`, the tip sphere as ``"tip"``; -1: not the robot's); and the
        tip sphere's geom id. The model does not change, so this is built once."""
        import mujoco

        model = self.world.model
        cap_of = np.full(model.ngeom, -1)
        cap_of[self.world.cap_geom_ids] = np.arange(len(self.world.cap_geom_ids))
        part_of = np.full(model.ngeom, -1)
        base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "base")
        robot = model.body_rootid[model.geom_bodyid] == base
        part_of[robot] = CONTACT_PARTS.index("knuckle")
        for name, part in ((SHAFT_GEOM, "side"), (TIP_GEOM, "tip")):
            part_of[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)] = CONTACT_PARTS.index(part)
        return cap_of, part_of, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, TIP_GEOM)

    def push(self, behaviour: np.ndarray) -> PushTrace:
        """Execute one push from behaviour b (already validated) and return its trace."""
        import mujoco

        world = self.world
        model, data = world.model, world.data
        dt = world.timestep_s
        q0 = self.pre_press_config(behaviour)
        waist, shoulder, elbow = self.centre + self.synergies @ np.asarray(behaviour[:3], float)
        r0, z0 = self.geometry.level_fingertip(shoulder, elbow)
        pitch = self.approach_pitch_rad(behaviour)
        travel = self.depth_m(behaviour)
        axis = np.array([np.cos(waist), np.sin(waist), 0.0])

        # Start from a clean state (solver warm start included): a push is a pure function
        # of the behaviour and the panel, whatever happened before.
        mujoco.mj_resetData(model, data)
        data.qpos[world.cap_qpos_addresses] = self.cap_rest_qpos
        world.place_robot(q0)
        start_tip = world.fingertip_position_m()

        n_settle = int(round(SETTLE_S / dt))
        n_hold = int(round(HOLD_S / dt))
        n_retract = int(round(RETRACT_S / dt))
        n_release = int(round(RELEASE_S / dt))
        n_press_max = int(np.ceil(travel / (PUSH_SPEED_M_PER_S * dt)))
        references = np.minimum(travel, PUSH_SPEED_M_PER_S * dt * np.arange(1, n_press_max + 1))
        press_targets = self._targets(waist, r0 + references, z0, pitch)
        n_max = n_settle + n_press_max + n_hold + n_retract + n_release
        cap_adr = world.cap_qpos_addresses
        dof_adr = world.robot_addresses[1]
        act_adr = world.robot_addresses[2]
        site = world.fingertip_site_id
        site_xpos = data.site_xpos
        caps = np.zeros((n_max, len(cap_adr)))
        speed = np.zeros(n_max)
        progress = np.zeros(n_max)
        phase_steps = {}
        deepest = {"progress": -np.inf, "step": 0, "qpos": data.qpos.copy(), "tip": start_tip}
        tips = np.zeros((n_max, 3))
        marker = world.marker_geom_ids[world.fingertip_marker_index]
        geom_xpos = data.geom_xpos
        cap_of, part_of, tip_geom = self._cap_of, self._part_of, self._tip_geom
        touch_depth = np.full(len(cap_adr), -np.inf)  # deepest press of each cap while touched
        touch_part = np.full(len(cap_adr), -1)
        touch_point = np.full((len(cap_adr), 3), np.nan)

        def touch():
            """Record the finger part touching each cap when that cap is deeper than before."""
            g1, g2 = data.contact.geom1, data.contact.geom2
            for k in np.flatnonzero((cap_of[g1] >= 0) & (part_of[g2] >= 0) | (cap_of[g2] >= 0) & (part_of[g1] >= 0)):
                cap, finger = (cap_of[g1[k]], g2[k]) if cap_of[g1[k]] >= 0 else (cap_of[g2[k]], g1[k])
                depth = -data.qpos[cap_adr[cap]]
                if depth > touch_depth[cap]:
                    point = data.contact.pos[k].copy()
                    part = part_of[finger]
                    if finger == tip_geom:
                        offset = point - data.geom_xpos[tip_geom]
                        along = data.geom_xmat[tip_geom].reshape(3, 3)[:, 0] @ offset
                        angle = np.arccos(np.clip(along / max(np.linalg.norm(offset), 1e-12), -1.0, 1.0))
                        part = CONTACT_PARTS.index("tip" if angle <= TIP_HALF_ANGLE_RAD else "pad")
                    touch_depth[cap], touch_part[cap], touch_point[cap] = depth, part, point

        def run(n_steps, first, targets=None):
            for k in range(n_steps):
                if targets is not None:
                    data.ctrl[act_adr] = targets[k]
                mujoco.mj_step(model, data)
                i = first + k
                caps[i] = data.qpos[cap_adr]
                tips[i] = geom_xpos[marker]
                if data.ncon:
                    touch()
                speed[i] = np.abs(data.qvel[dof_adr]).sum()
                progress[i] = (site_xpos[site] - start_tip) @ axis
                if progress[i] > deepest["progress"] + DEEPEST_RESOLUTION_M:
                    deepest.update(progress=progress[i], step=i, qpos=data.qpos.copy(), tip=site_xpos[site].copy())
            return first + n_steps

        step = run(n_settle, 0)
        phase_steps["press"] = step
        guard_hit = False
        held = references[-1]
        stall_speed = GUARD_STALL_FRACTION * PUSH_SPEED_M_PER_S * dt  # m per step
        for k in range(n_press_max):
            data.ctrl[act_adr] = press_targets[k]
            step = run(1, step)
            moved = progress[step - 1] - progress[step - 2]
            if references[k] - progress[step - 1] > GUARD_ERROR_M and moved < stall_speed:
                guard_hit = True  # a guarded move: hold the reference where it is
                held = references[k]
                break
        phase_steps["hold"] = step
        step = run(n_hold, step)
        phase_steps["retract"] = step
        retract = self._targets(waist, r0 + held * (1.0 - np.arange(1, n_retract + 1) / n_retract), z0, pitch)
        step = run(n_retract, step, retract)
        phase_steps["release"] = step
        step = run(n_release, step)
        phase_steps["guard_hit"] = guard_hit

        caps, speed = -caps[:step], speed[:step]
        thresholds = world.thresholds_m()
        ringing = caps >= thresholds[None, :] if len(cap_adr) else np.zeros((step, 0), bool)
        trace = PushTrace(dt, caps, ringing, speed, deepest["qpos"], deepest["tip"], deepest["step"], phase_steps,
                          tips[:step])
        touched = trace.pressed_button if trace.buzzer_true else \
            (int(np.argmax(touch_depth)) if np.isfinite(touch_depth).any() else -1)
        if touched >= 0 and touch_part[touched] >= 0:
            trace.contact_part = CONTACT_PARTS[touch_part[touched]]
            trace.contact_point_m = touch_point[touched]
        return trace
