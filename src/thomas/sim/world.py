"""The simulated world: room, the robot's A251-like arm, a second arm, markers and a panel.

The MJCF is composed from the files in ``assets/`` (``room.xml``, ``arm.xml``) with
:mod:`xml.etree.ElementTree`: the arm is inserted once for the robot (names unchanged) and,
optionally, a second time with every name prefixed ``other_`` for the second agent; static
distractor markers and a generated doorbell panel (:mod:`thomas.sim.panel`) are added to
the world body.  :class:`World` wraps the compiled model with named accessors in the spirit
of dm_control's ``Physics`` (``fingertip_position_m()``, ``cap_displacements_m()``,
``set_configuration(qpos)``); environments use these instead of touching ``data``.
"""

from __future__ import annotations

import copy
import xml.etree.ElementTree as ET
from functools import cached_property
from importlib import resources

import numpy as np

from thomas.sim.markers import (
    OTHER_ARM_MARKERS,
    OTHER_PREFIX,
    STATIC_MARKERS,
    Marker,
    marker_set,
)
from thomas.sim.lighting import apply_light
from thomas.sim.panel import LOOKALIKE_PREFIX, PanelSpec, panel_elements, panel_textures
from thomas.sim.robot_model import MARKER_RADIUS_M, RobotModel

#: The arm's joints, base to tip (also the actuator names).
JOINTS = ("waist", "shoulder", "elbow", "wrist_pitch", "wrist_roll")
#: Where the second arm's base stands (m) and its yaw (rad): front right, facing the robot's view.
OTHER_ARM_POS_M = (0.80, 0.02, 0.0)
OTHER_ARM_YAW_RAD = 3.1416
#: Marker positions (link frame, m) moved on the second arm, which faces the robot: the side
#: of its upper arm that the robot's eye sees is its right side, not its back.
OTHER_ARM_MARKER_POS = {"upper_arm_high": "0 -0.036 0.13"}
#: Radius of a static distractor marker (m).
STATIC_MARKER_RADIUS_M = 0.02
#: Attributes that hold element names and must be prefixed in the second arm's copy.
_NAME_ATTRIBUTES = ("name", "joint", "site", "body1", "body2", "tendon")


def _asset_tree(name: str) -> ET.Element:
    text = resources.files("thomas.sim").joinpath("assets", name).read_text(encoding="utf-8")
    return ET.fromstring(text)


def _prefixed(element: ET.Element, prefix: str) -> ET.Element:
    element = copy.deepcopy(element)
    for node in element.iter():
        for attribute in _NAME_ATTRIBUTES:
            if attribute in node.attrib:
                node.attrib[attribute] = prefix + node.attrib[attribute]
    return element


def _rgba(rgb) -> str:
    return " ".join(f"{c:.6g}" for c in (*rgb, 1.0))


def build_world_xml(
    *, panel: PanelSpec | None = None, second_arm: bool = False, static_markers: bool = False,
    own_arm: bool = True,
) -> str:
    """Compose the MJCF of a world.

    Parameters
    ----------
    panel : PanelSpec, optional
        A doorbell panel to mount in front of the robot (validated here).
    second_arm : bool
        Add the second, independently babbling arm (names prefixed ``other_``).
    static_markers : bool
        Add the static distractor markers.
    own_arm : bool
        Add the robot's own arm (False: the robot is another body, see :mod:`thomas.sim.robot_model`).

    Returns
    -------
    str
        MJCF text for :func:`mujoco.MjModel.from_xml_string`.
    """
    room = _asset_tree("room.xml")
    arm = _asset_tree("arm.xml")
    markers = {m.geom: m for m in marker_set(second_arm=second_arm, static=static_markers)}
    worldbody = room.find("worldbody")
    room.insert(list(room).index(room.find("asset")), arm.find("default"))
    asset = room.find("asset")
    for material in arm.find("asset"):
        asset.append(material)
    actuator = ET.SubElement(room, "actuator")
    contact = ET.SubElement(room, "contact")

    robot_base = arm.find("worldbody/body")
    if own_arm:
        worldbody.append(copy.deepcopy(robot_base))
        for act in arm.find("actuator"):
            actuator.append(copy.deepcopy(act))
    if second_arm:
        mount = ET.SubElement(
            worldbody, "body", name=OTHER_PREFIX + "mount",
            pos=" ".join(map(str, OTHER_ARM_POS_M)), euler=f"0 0 {OTHER_ARM_YAW_RAD}",
        )
        other = _prefixed(robot_base, OTHER_PREFIX)
        keep = {f"{OTHER_PREFIX}marker_{n}" for n in OTHER_ARM_MARKERS}
        for parent in other.iter():
            for child in list(parent):
                name = child.get("name", "")
                if child.tag == "geom" and name.startswith(OTHER_PREFIX + "marker_") and name not in keep:
                    parent.remove(child)
                elif child.tag == "geom" and name.startswith(OTHER_PREFIX + "marker_"):
                    moved = OTHER_ARM_MARKER_POS.get(name[len(OTHER_PREFIX + "marker_"):])
                    if moved is not None:
                        child.set("pos", moved)
        mount.append(other)
        for act in arm.find("actuator"):
            actuator.append(_prefixed(act, OTHER_PREFIX))
    if static_markers:
        for name, pos in STATIC_MARKERS.items():
            ET.SubElement(worldbody, "geom", name=f"marker_{name}", type="sphere",
                          size=str(STATIC_MARKER_RADIUS_M), pos=" ".join(map(str, pos)),
                          contype="0", conaffinity="0", material="marker", group="1")
    if panel is not None:
        body, excludes, materials = panel_elements(panel)
        worldbody.append(body)
        contact.extend(excludes)
        asset.extend(materials)
        if panel.light is not None:
            apply_light(room, panel.light)
    for geom in room.iter("geom"):
        marker = markers.get(geom.get("name", ""))
        if marker is not None:
            geom.set("rgba", _rgba(marker.rgb))
    return ET.tostring(room, encoding="unicode")


class World:
    """A compiled world with named accessors.

    Parameters
    ----------
    panel : PanelSpec, optional
        Doorbell panel to mount (see :func:`build_world_xml`).
    second_arm, static_markers : bool
        Include the second arm / the static distractor markers.
    robot : RobotModel, optional
        Another body in place of the robot's own arm (:func:`thomas.sim.robot_model.load_robot_model`),
        with colour markers placed on its links as seen from ``marker_camera``.
    marker_camera : str
        With ``robot``: the camera its markers are placed for.
    """

    def __init__(
        self, *, panel: PanelSpec | None = None, second_arm: bool = False, static_markers: bool = False,
        robot: RobotModel | None = None, marker_camera: str = "eye_wide",
    ) -> None:
        import mujoco

        self._mujoco = mujoco
        self.panel = panel
        self.robot = robot
        self.robot_joints: tuple[str, ...] = JOINTS if robot is None else robot.world_joints
        self.xml = build_world_xml(panel=panel, second_arm=second_arm, static_markers=static_markers,
                                   own_arm=robot is None)
        if robot is None:
            self.model = mujoco.MjModel.from_xml_string(self.xml)
            robot_markers = None
        else:
            self.model, robot_markers = self._compile_with(robot, marker_camera, second_arm, static_markers)
        if panel is not None:
            self._draw_textures(panel_textures(panel))
        self.data = mujoco.MjData(self.model)
        if robot_markers is None:
            self.markers: tuple[Marker, ...] = marker_set(second_arm=second_arm, static=static_markers)
        else:
            self.markers = marker_set(second_arm=second_arm, static=static_markers, robot_markers=robot_markers)
        self.has_second_arm = second_arm
        mujoco.mj_forward(self.model, self.data)

    def _compile_with(self, robot, camera: str, second_arm: bool, static_markers: bool):
        """Compile the world with ``robot`` attached and colour markers on its links."""
        mujoco = self._mujoco
        spec = mujoco.MjSpec.from_string(self.xml)
        robot.attach(spec)
        model = spec.compile()
        data = mujoco.MjData(model)
        robot = self.robot = robot.framed(model, data, camera)
        joints = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in robot.world_joints]
        data.qpos[model.jnt_qposadr[joints]] = 0.5 * (robot.low + robot.high)
        mujoco.mj_forward(model, data)
        robot.tune_servos(spec, model, data)
        placements = robot.marker_placements(model, data, camera)
        names = tuple(name for name, _, _ in placements)
        colours = {m.geom: m.rgb for m in marker_set(second_arm=second_arm, static=static_markers,
                                                        robot_markers=names)}
        for name, body_id, pos in placements:
            body = spec.body(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body_id))
            body.add_geom(name=f"marker_{name}", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                          size=[MARKER_RADIUS_M, 0, 0], pos=pos, contype=0, conaffinity=0, group=1,
                          mass=0.0, material="marker", rgba=[*colours[f"marker_{name}"], 1.0])
        self.xml = spec.to_xml()
        return spec.compile(), names

    def _draw_textures(self, textures: dict[str, np.ndarray]) -> None:
        """Write texture pixels into the compiled model (before any renderer uploads them)."""
        model = self.model
        for name, image in textures.items():
            index = self._id(self._mujoco.mjtObj.mjOBJ_TEXTURE, name)
            shape = (model.tex_height[index], model.tex_width[index], model.tex_nchannel[index])
            if image.shape != shape:
                raise ValueError(f"texture {name!r} is {image.shape}, the model's is {shape}")
            start = model.tex_adr[index]
            model.tex_data[start:start + image.size] = image.ravel()

    # --- names -> indices ---------------------------------------------------------------------
    def _id(self, kind, name: str) -> int:
        index = self._mujoco.mj_name2id(self.model, kind, name)
        if index < 0:
            raise KeyError(f"no {kind.name} named {name!r} in this world")
        return index

    def _joint_addresses(self, names: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        obj = self._mujoco.mjtObj
        joints = [self._id(obj.mjOBJ_JOINT, j) for j in names]
        qpos = np.array([self.model.jnt_qposadr[j] for j in joints])
        qvel = np.array([self.model.jnt_dofadr[j] for j in joints])
        actuators = np.array([self._id(obj.mjOBJ_ACTUATOR, j) for j in names])
        return qpos, qvel, actuators

    @cached_property
    def robot_addresses(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(qpos addresses, dof addresses, actuator ids) of the robot's joints, robot_joints order."""
        return self._joint_addresses(self.robot_joints)

    @cached_property
    def other_addresses(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The same for the second arm (KeyError if the world has none)."""
        return self._joint_addresses(tuple(OTHER_PREFIX + j for j in JOINTS))

    @cached_property
    def joint_ranges(self) -> np.ndarray:
        """(n_joints, 2) lower/upper limits of the robot's joints (rad)."""
        obj = self._mujoco.mjtObj
        return np.array([self.model.jnt_range[self._id(obj.mjOBJ_JOINT, j)] for j in self.robot_joints])

    @cached_property
    def marker_geom_ids(self) -> np.ndarray:
        """Geom ids of :attr:`markers`, same order."""
        return np.array([self._id(self._mujoco.mjtObj.mjOBJ_GEOM, m.geom) for m in self.markers])

    @cached_property
    def marker_radii_m(self) -> np.ndarray:
        """Sphere radii of the markers (m)."""
        return self.model.geom_size[self.marker_geom_ids, 0].copy()

    @cached_property
    def fingertip_site_id(self) -> int:
        return self._id(self._mujoco.mjtObj.mjOBJ_SITE, "fingertip")

    @cached_property
    def fingertip_marker_index(self) -> int:
        """Index of the robot's fingertip marker in :attr:`markers`."""
        return [m.name for m in self.markers].index("fingertip")

    @cached_property
    def cap_qpos_addresses(self) -> np.ndarray:
        """qpos addresses of the caps' slide joints (empty without a panel)."""
        if self.panel is None:
            return np.zeros(0, dtype=int)
        obj = self._mujoco.mjtObj
        return np.array([self.model.jnt_qposadr[self._id(obj.mjOBJ_JOINT, f"cap_{i}")]
                         for i in range(len(self.panel.buttons))])

    @cached_property
    def cap_geom_ids(self) -> np.ndarray:
        obj = self._mujoco.mjtObj
        n = 0 if self.panel is None else len(self.panel.buttons)
        return np.array([self._id(obj.mjOBJ_GEOM, f"cap_{i}") for i in range(n)], dtype=int)

    @cached_property
    def housing_geom_ids(self) -> np.ndarray:
        obj = self._mujoco.mjtObj
        n = 0 if self.panel is None else len(self.panel.buttons)
        return np.array([self._id(obj.mjOBJ_GEOM, f"housing_{i}") for i in range(n)], dtype=int)

    @cached_property
    def board_geom_id(self) -> int:
        """Geom id of the panel's board (KeyError without a panel)."""
        return self._id(self._mujoco.mjtObj.mjOBJ_GEOM, "panel_board")

    @cached_property
    def panel_geom_ids(self) -> np.ndarray:
        """Geom ids of the panel's front: board, housings, caps and look-alikes (not its stand)."""
        if self.panel is None:
            return np.zeros(0, dtype=int)
        root = self._id(self._mujoco.mjtObj.mjOBJ_BODY, "panel")
        on_panel = self.model.body_rootid[self.model.geom_bodyid] == root
        on_panel[self._id(self._mujoco.mjtObj.mjOBJ_GEOM, "panel_stand")] = False
        return np.flatnonzero(on_panel)

    @cached_property
    def lookalike_geom_ids(self) -> np.ndarray:
        """Geom ids of the panel's look-alikes (dead buttons and decorations; see thomas.sim.panel)."""
        names = [self._mujoco.mj_id2name(self.model, self._mujoco.mjtObj.mjOBJ_GEOM, int(g)) or ""
                 for g in self.panel_geom_ids]
        return np.array([g for g, name in zip(self.panel_geom_ids, names) if name.startswith(LOOKALIKE_PREFIX)],
                        dtype=int)

    @cached_property
    def cap_centre_site_ids(self) -> np.ndarray:
        obj = self._mujoco.mjtObj
        n = 0 if self.panel is None else len(self.panel.buttons)
        return np.array([self._id(obj.mjOBJ_SITE, f"cap_{i}_centre") for i in range(n)], dtype=int)

    # --- state ---------------------------------------------------------------------------------
    @property
    def time_s(self) -> float:
        return float(self.data.time)

    def robot_qpos(self) -> np.ndarray:
        """(n_joints,) robot joint angles (rad)."""
        return self.data.qpos[self.robot_addresses[0]].copy()

    def robot_qvel(self) -> np.ndarray:
        """(n_joints,) robot joint velocities (rad/s)."""
        return self.data.qvel[self.robot_addresses[1]].copy()

    def set_robot_targets(self, q: np.ndarray) -> None:
        """Send (n_joints,) joint targets (rad) to the robot's position servos."""
        self.data.ctrl[self.robot_addresses[2]] = q

    def set_other_targets(self, q: np.ndarray) -> None:
        """Send (5,) joint targets (rad) to the second arm's servos."""
        self.data.ctrl[self.other_addresses[2]] = q

    def place_robot(self, q: np.ndarray) -> None:
        """Put the robot at rest in configuration q (rad) with matching servo targets."""
        qpos, qvel, actuators = self.robot_addresses
        self.data.qpos[qpos] = q
        self.data.qvel[qvel] = 0.0
        self.data.ctrl[actuators] = q
        self._mujoco.mj_forward(self.model, self.data)

    def place_other(self, q: np.ndarray) -> None:
        """Put the second arm at rest in configuration q (rad)."""
        qpos, qvel, actuators = self.other_addresses
        self.data.qpos[qpos] = q
        self.data.qvel[qvel] = 0.0
        self.data.ctrl[actuators] = q
        self._mujoco.mj_forward(self.model, self.data)

    def configuration(self) -> np.ndarray:
        """(nq,) positions of every joint in the world (rad or m; robot, second arm, caps)."""
        return self.data.qpos.copy()

    def set_configuration(self, qpos: np.ndarray) -> None:
        """Put the whole world at rest in configuration ``qpos`` (nq,) (velocities zeroed, servo
        targets unchanged) and recompute positions, e.g. to look again at a recorded moment."""
        self.data.qpos[:] = qpos
        self.data.qvel[:] = 0.0
        self._mujoco.mj_forward(self.model, self.data)

    def set_light_level(self, level: float) -> None:
        """Scale every light of the room, the camera's headlight included, to ``level`` times its
        compiled intensity (0 = dark: only the emissive markers are seen; 1 = as built).

        Parameters
        ----------
        level : float
            In [0, 1].
        """
        level = float(level)
        if not 0.0 <= level <= 1.0:
            raise ValueError(f"light level must be in [0, 1]; got {level!r}")
        model = self.model
        if not hasattr(self, "_compiled_light"):
            self._compiled_light = {name: getattr(model, name).copy() for name in
                                    ("light_ambient", "light_diffuse", "light_specular")}
            head = model.vis.headlight
            self._compiled_headlight = (np.array(head.ambient), np.array(head.diffuse), np.array(head.specular))
        for name, compiled in self._compiled_light.items():
            getattr(model, name)[:] = level * compiled
        head = model.vis.headlight
        head.ambient, head.diffuse, head.specular = (level * c for c in self._compiled_headlight)
        self.light_level = level

    def fingertip_marker_position_m(self) -> np.ndarray:
        """(3,) world position of the centre of the robot's fingertip marker (m)."""
        return self.data.geom_xpos[self.marker_geom_ids[self.fingertip_marker_index]].copy()

    def reset(self) -> None:
        """Reset all state to the model's defaults (arm at q = 0, caps at rest)."""
        self._mujoco.mj_resetData(self.model, self.data)
        self._mujoco.mj_forward(self.model, self.data)

    def step(self, n_steps: int = 1) -> None:
        """Advance the physics by ``n_steps`` timesteps."""
        self._mujoco.mj_step(self.model, self.data, nstep=n_steps)

    @property
    def timestep_s(self) -> float:
        return float(self.model.opt.timestep)

    def marker_positions_m(self) -> np.ndarray:
        """(n_markers, 3) world positions of the markers (m), :attr:`markers` order."""
        return self.data.geom_xpos[self.marker_geom_ids].copy()

    def fingertip_position_m(self) -> np.ndarray:
        """(3,) world position of the fingertip site (front of the finger pad) (m)."""
        return self.data.site_xpos[self.fingertip_site_id].copy()

    def cap_displacements_m(self) -> np.ndarray:
        """(n_buttons,) how far each cap is pressed in from rest (m, >= 0 inward)."""
        return -self.data.qpos[self.cap_qpos_addresses]

    def thresholds_m(self) -> np.ndarray:
        """(n_buttons,) ring thresholds (m)."""
        return np.array([b.threshold_m for b in self.panel.buttons]) if self.panel else np.zeros(0)
