"""Physics truth of a doorbell panel, patch by patch: what rings, what only looks like a button.

The functional label of an image patch is a physical fact, not a share of cap pixels: does a
full-depth press at the patch centre ring?  For a doorbell env, :func:`patch_truth`

1. casts the eye camera's ray through the centre of every 10 x 10 patch (arm parked) and takes
   the first surface it hits;
2. keeps the patches whose hit lies on the panel (board, buttons, look-alikes; never walls or
   floor) *and* on a push line of the behaviour box: the proposal's S, :attr:`PatchTruth.reachable`.
   A point at world (x, y, z) is on the push line of waist angle ``atan2(y, x)`` at height
   ``z``; it is reachable when that line's behaviour (reach component at the centre of its
   range, as :meth:`thomas.sim.push.PushController.behaviour_for_point` aims) lies inside
   ``[-1, 1]^3``;
3. presses every reachable patch once with a probe shaped like the robot's finger pad (a
   :data:`PROBE_RADIUS_M` sphere) in a copy of the panel without the arm: the probe starts
   :data:`PROBE_STANDOFF_M` before the hit point on that push line, is driven along it at the
   arm's push speed by a force-limited servo (:data:`PROBE_FORCE_N`) to
   :data:`PROBE_OVERTRAVEL_M` beyond the point -- so it stops wherever the panel stops it, as
   the arm's guarded move does -- and holds; the patch is *live* when a cap passes its ring
   threshold.  Dead buttons have rigid caps and no buzzer, so they never ring;
4. marks as *look-alike* the patches whose hit is on a look-alike (a dead button or a
   decoration: name plate, speaker grille, screw, LED, sticker).

The result is cached per panel spec (which holds the pose and lighting), so the novel panels
of many runs are pressed once per process.  Patch p = r * C + c with R = H // 10 and
C = W // 10, the indexing of :func:`thomas.vision.features.patch_features`.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from thomas.sim.camera import RAY_GEOM_GROUPS
from thomas.sim.panel import PanelSpec, panel_elements
from thomas.sim.push import PRE_PRESS_CENTRE_R_M
from thomas.vision.features import PATCH_SIZE_PX

__all__ = ["PatchTruth", "patch_truth", "press_rings", "clear_truth_cache", "PROBE_RADIUS_M"]

#: Probe: radius of the robot's finger pad (m, ``sim/assets/arm.xml``), start distance before the
#: target point and overtravel beyond it along the push line (m), push speed (m/s), servo
#: stiffness (N/m) and force limit (N), hold time at the end (s), control period (steps).
PROBE_RADIUS_M = 0.005
PROBE_STANDOFF_M = 0.03
PROBE_OVERTRAVEL_M = 0.02
PROBE_SPEED_M_PER_S = 0.25
PROBE_STIFFNESS_N_PER_M = 3000.0
PROBE_FORCE_N = 12.0
PROBE_HOLD_S = 0.05
PROBE_CONTROL_STEPS = 5
#: Physics timestep of the probe world (s), the room's (``sim/assets/room.xml``).
PROBE_TIMESTEP_S = 0.002
#: Time the caps settle against their stops before the first press (s).
CAP_SETTLE_S = 0.3
_CACHE: dict[str, "PatchTruth"] = {}


@dataclass(frozen=True)
class PatchTruth:
    """Ground truth of every image patch of a panel's parked view.

    Attributes
    ----------
    live : ndarray of bool, shape (R * C,)
        A full-depth press at the patch centre rings (simulated; False outside ``reachable``).
    lookalike : ndarray of bool, shape (R * C,)
        The patch centre is on a look-alike: a dead button, name plate, speaker grille, screw,
        LED or sticker.
    reachable : ndarray of bool, shape (R * C,)
        The patch centre is on the panel and on a push line of the behaviour box (the proposal's S).
    point_m : ndarray of float, shape (R * C, 3)
        World point the patch centre's ray hits (m); NaN where it hits nothing.
    grid_shape : (int, int)
        (R, C).
    """

    live: np.ndarray
    lookalike: np.ndarray
    reachable: np.ndarray
    point_m: np.ndarray
    grid_shape: tuple[int, int]

    def __post_init__(self) -> None:
        for name in ("live", "lookalike", "reachable", "point_m"):
            getattr(self, name).setflags(write=False)


def _probe_world_xml(panel: PanelSpec) -> str:
    """MJCF of the panel alone plus a finger-pad probe on a slide joint along its local x."""
    root = ET.Element("mujoco", model="panel_probe")
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    ET.SubElement(root, "option", timestep=f"{PROBE_TIMESTEP_S:g}", integrator="implicitfast",
                  gravity="0 0 0")
    asset = ET.SubElement(root, "asset")
    worldbody = ET.SubElement(root, "worldbody")
    contact = ET.SubElement(root, "contact")
    body, excludes, materials = panel_elements(panel)
    asset.extend(materials)
    worldbody.append(body)
    contact.extend(excludes)
    probe = ET.SubElement(worldbody, "body", name="probe", pos="0 0 0")
    ET.SubElement(probe, "joint", name="probe", type="slide", axis="1 0 0", range="-1 1",
                  damping="20")
    ET.SubElement(probe, "geom", name="probe", type="sphere", size=f"{PROBE_RADIUS_M:g}", mass="0.05",
                  contype="2", conaffinity="4")
    actuator = ET.SubElement(root, "actuator")
    ET.SubElement(actuator, "position", name="probe", joint="probe", kp=f"{PROBE_STIFFNESS_N_PER_M:g}",
                  forcelimited="true", forcerange=f"{-PROBE_FORCE_N:g} {PROBE_FORCE_N:g}")
    return ET.tostring(root, encoding="unicode")


class _Prober:
    """A compiled probe world for one panel: :meth:`rings` presses one point."""

    def __init__(self, panel: PanelSpec) -> None:
        import mujoco

        self._mujoco = mujoco
        self.panel = panel
        self.model = mujoco.MjModel.from_xml_string(_probe_world_xml(panel))
        self.data = mujoco.MjData(self.model)
        obj = mujoco.mjtObj
        self.probe_body = mujoco.mj_name2id(self.model, obj.mjOBJ_BODY, "probe")
        self.cap_qpos = np.array([self.model.jnt_qposadr[mujoco.mj_name2id(self.model, obj.mjOBJ_JOINT, f"cap_{i}")]
                                  for i in range(len(panel.buttons))], dtype=int)
        self.probe_qpos = self.model.jnt_qposadr[mujoco.mj_name2id(self.model, obj.mjOBJ_JOINT, "probe")]
        self.thresholds_m = np.array([b.threshold_m for b in panel.buttons])
        # Caps at rest against their preloaded stops (as thomas.sim.push finds them), probe away.
        self.model.body_pos[self.probe_body] = (-1.0, 0.0, 0.0)
        mujoco.mj_forward(self.model, self.data)
        mujoco.mj_step(self.model, self.data, nstep=int(round(CAP_SETTLE_S / PROBE_TIMESTEP_S)))
        self.cap_rest = self.data.qpos[self.cap_qpos].copy()
        travel = PROBE_STANDOFF_M + PROBE_OVERTRAVEL_M
        n_press = int(np.ceil(travel / (PROBE_SPEED_M_PER_S * PROBE_TIMESTEP_S * PROBE_CONTROL_STEPS)))
        self.references = np.minimum(travel, np.arange(1, n_press + 1) * travel / n_press)
        self.n_hold_chunks = int(np.ceil(PROBE_HOLD_S / (PROBE_TIMESTEP_S * PROBE_CONTROL_STEPS)))

    def rings(self, point_m: np.ndarray, azimuth_rad: float) -> bool:
        """Whether a full-depth press at world ``point_m`` (3,) along the horizontal push line of
        azimuth ``azimuth_rad`` (rad, from world +x towards +y) passes a cap's threshold."""
        mujoco, model, data = self._mujoco, self.model, self.data
        axis = np.array([np.cos(azimuth_rad), np.sin(azimuth_rad), 0.0])
        model.body_pos[self.probe_body] = np.asarray(point_m, float) - PROBE_STANDOFF_M * axis
        model.body_quat[self.probe_body] = (np.cos(azimuth_rad / 2), 0.0, 0.0, np.sin(azimuth_rad / 2))
        mujoco.mj_resetData(model, data)
        data.qpos[self.cap_qpos] = self.cap_rest
        mujoco.mj_forward(model, data)
        deepest = np.zeros(len(self.cap_qpos))
        targets = np.concatenate([self.references, np.full(self.n_hold_chunks, self.references[-1])])
        for target in targets:
            data.ctrl[0] = target
            mujoco.mj_step(model, data, nstep=PROBE_CONTROL_STEPS)
            np.maximum(deepest, -data.qpos[self.cap_qpos], out=deepest)
        return bool(np.any(deepest >= self.thresholds_m))


def press_rings(panel: PanelSpec, points_m: np.ndarray, azimuths_rad: np.ndarray) -> np.ndarray:
    """Simulate a full-depth probe press at each point (see the module docstring, step 3).

    Parameters
    ----------
    panel : PanelSpec
    points_m : array, shape (n, 3)
        World points on the panel (m).
    azimuths_rad : array, shape (n,)
        Azimuth of each press's horizontal push line (rad).

    Returns
    -------
    ndarray of bool, shape (n,)
        Whether each press rings a buzzer.
    """
    points = np.atleast_2d(np.asarray(points_m, float))
    azimuths = np.broadcast_to(np.asarray(azimuths_rad, float), (len(points),))
    if len(points) == 0 or not panel.buttons:
        return np.zeros(len(points), bool)
    prober = _Prober(panel)
    return np.array([prober.rings(p, a) for p, a in zip(points, azimuths)], dtype=bool)


def _patch_rays(camera) -> np.ndarray:
    """(R * C, 3) unit world directions of the eye's rays through the patch centres."""
    rows, cols = camera.height // PATCH_SIZE_PX, camera.width // PATCH_SIZE_PX
    x = PATCH_SIZE_PX * np.arange(cols) + PATCH_SIZE_PX / 2
    y = PATCH_SIZE_PX * np.arange(rows) + PATCH_SIZE_PX / 2
    xx, yy = np.meshgrid(x, y)
    local = np.stack([(xx.ravel() - camera.width / 2) / camera.focal_px,
                      -(yy.ravel() - camera.height / 2) / camera.focal_px,
                      -np.ones(xx.size)], axis=1)
    rotation = camera.world.data.cam_xmat[camera.camera_id].reshape(3, 3)
    directions = local @ rotation.T
    return directions / np.linalg.norm(directions, axis=1, keepdims=True)


def _reachable_line(controller, points_m: np.ndarray) -> np.ndarray:
    """(n,) bool: the push line through each point is a behaviour inside the box (docstring, 2)."""
    azimuth = np.arctan2(points_m[:, 1], points_m[:, 0])
    shoulder, elbow = controller.geometry.level_ik(np.full(len(points_m), PRE_PRESS_CENTRE_R_M), points_m[:, 2])
    joints = np.stack([azimuth, shoulder, elbow], axis=1) - controller.centre
    behaviour = np.linalg.solve(controller.synergies, joints.T).T
    return np.all(np.isfinite(behaviour) & (np.abs(behaviour) <= 1.0), axis=1)


def clear_truth_cache() -> None:
    """Forget every cached :class:`PatchTruth` (benchmarks time the first call)."""
    _CACHE.clear()


def patch_truth(env) -> PatchTruth:
    """Physics truth of every patch of a doorbell env's panel (module docstring), cached.

    Parameters
    ----------
    env : thomas.envs.doorbell.DoorbellPanelEnv or a Gymnasium wrapper of one
        The arm is parked (as in every observation) before the rays are cast.

    Returns
    -------
    PatchTruth
    """
    import mujoco

    base = env.unwrapped
    key = base.panel.to_json()
    cached = _CACHE.get(key)
    if cached is not None:
        return cached
    world, camera = base.world, base.camera
    base.controller.park()
    rows, cols = camera.height // PATCH_SIZE_PX, camera.width // PATCH_SIZE_PX
    directions = _patch_rays(camera)
    origin = world.data.cam_xpos[camera.camera_id].copy()
    n = len(directions)
    hit_geom = np.full(n, -1, dtype=np.int32)
    distance = np.full(n, -1.0)
    groups = np.array(RAY_GEOM_GROUPS, dtype=np.uint8)  # the eye's line of sight: markers do not block
    mujoco.mj_multiRay(world.model, world.data, origin, np.ascontiguousarray(directions).ravel(), groups, 1, -1,
                       hit_geom, distance, None, n, mujoco.mjMAXVAL)
    hit = hit_geom >= 0
    points = np.full((n, 3), np.nan)
    points[hit] = origin + distance[hit, None] * directions[hit]
    panel_geoms = world.panel_geom_ids
    on_panel = np.isin(hit_geom, panel_geoms)
    reachable = np.zeros(n, bool)
    reachable[on_panel] = _reachable_line(base.controller, points[on_panel])
    lookalike = np.isin(hit_geom, world.lookalike_geom_ids)
    live = np.zeros(n, bool)
    where = np.flatnonzero(reachable)
    live[where] = press_rings(base.panel, points[where], np.arctan2(points[where, 1], points[where, 0]))
    truth = PatchTruth(live=live, lookalike=lookalike & on_panel, reachable=reachable, point_m=points,
                       grid_shape=(rows, cols))
    _CACHE[key] = truth
    return truth
