"""World changes during a button-learning run: another panel, a moved panel, lights, a lost model.

A change is written ``PUSH:WHAT`` (``thomas buttons --change``, repeatable) and happens after
``PUSH`` training pushes, before the next one:

``panel=SEED``
    Another panel of the run's family is mounted.
``move=DX,DY``
    The panel is shifted in the image by about (DX, DY) pixels (x right, y down), through its pose
    (:class:`thomas.sim.panel.PanelPose`); shifts add up.
``lights=off|on|LEVEL``
    Every light of the room, the camera's headlight included, at LEVEL in [0, 1] of its built
    intensity (off = 0: the camera sees a black image, only the emissive fingertip marker shows).
``forget=visual|memory|forward``
    That model of the robot is reset to its untrained state.

The robot is never told of a change: it sees the new frame (:meth:`ButtonLearner.observe`) and
hears the outcomes. :class:`Scene` is the world as it stands; :func:`build_env` makes the env.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from thomas.errors import InputError

__all__ = ["WorldChange", "Scene", "parse_change", "build_env", "apply_change", "check_changes", "CHANGE_KINDS"]

CHANGE_KINDS = ("panel", "move", "lights", "forget")
"""What a change may be (module docstring)."""
_FORGETTABLE = ("visual", "memory", "forward")
_JACOBIAN_STEP_M = 0.01


@dataclass(frozen=True)
class WorldChange:
    """One change: after ``push`` training pushes, ``kind`` with ``value`` (module docstring).

    Attributes
    ----------
    push : int
        Training pushes before the change (>= 0).
    kind : str
        One of :data:`CHANGE_KINDS`.
    value : int, (float, float), float or str
        Panel seed; (dx, dy) pixels; light level in [0, 1]; the model to forget.
    text : str
        The change as written (``PUSH:WHAT``).
    """

    push: int
    kind: str
    value: object
    text: str

    @property
    def what(self) -> str:
        """The ``WHAT`` part of the spec."""
        return self.text.split(":", 1)[1]


def parse_change(text: str, *, option: str = "--change") -> WorldChange:
    """Parse ``PUSH:WHAT`` (module docstring); bad specs raise InputError naming ``option``."""
    def fail(why: str):
        raise InputError(f"{option} {text!r}: {why} (expected PUSH:panel=SEED, PUSH:move=DX,DY, "
                         f"PUSH:lights=off|on|LEVEL or PUSH:forget=visual|memory|forward)")

    text = str(text).strip()
    push_text, sep, what = text.partition(":")
    if not sep:
        fail("no ':' between the push and the change")
    try:
        push = int(push_text)
    except ValueError:
        fail(f"the push {push_text!r} is not an integer")
    if push < 0:
        fail(f"the push must be >= 0, got {push}")
    kind, sep, value_text = what.partition("=")
    if not sep or kind not in CHANGE_KINDS:
        fail(f"unknown change {what!r}")
    value: object
    if kind == "panel":
        try:
            value = int(value_text)
        except ValueError:
            fail(f"panel seed {value_text!r} is not an integer")
        if not 0 <= value < 2**63:
            fail(f"panel seed must be in [0, 2**63), got {value}")
    elif kind == "move":
        parts = value_text.split(",")
        try:
            dx, dy = (float(p) for p in parts)
        except ValueError:
            fail(f"move needs two numbers DX,DY in pixels, got {value_text!r}")
        if not (math.isfinite(dx) and math.isfinite(dy)):
            fail("move DX,DY must be finite")
        value = (dx, dy)
    elif kind == "lights":
        if value_text in ("off", "on"):
            value = 0.0 if value_text == "off" else 1.0
        else:
            try:
                value = float(value_text)
            except ValueError:
                fail(f"lights must be off, on or a level in [0, 1], got {value_text!r}")
            if not 0.0 <= value <= 1.0:
                fail(f"light level must be in [0, 1], got {value}")
    else:
        if value_text not in _FORGETTABLE:
            fail(f"forget must name visual, memory or forward, got {value_text!r}")
        value = value_text
    return WorldChange(push, kind, value, f"{push}:{what}")


@dataclass(frozen=True)
class Scene:
    """The world as it stands: which panel, shifted by how many pixels, under which light.

    Attributes
    ----------
    panel_seed : int
    family : str
    shift_px : (float, float)
        Total shift of the panel in the image (x right, y down), pixels.
    light_level : float
        In [0, 1] (1 = as built).
    """

    panel_seed: int
    family: str = "classic"
    shift_px: tuple[float, float] = (0.0, 0.0)
    light_level: float = 1.0


def apply_change(scene: Scene, change: WorldChange) -> Scene:
    """The scene after ``change`` (``forget`` changes the robot, not the scene)."""
    if change.kind == "panel":
        return dataclasses.replace(scene, panel_seed=int(change.value), shift_px=(0.0, 0.0))
    if change.kind == "move":
        dx, dy = change.value
        return dataclasses.replace(scene, shift_px=(scene.shift_px[0] + dx, scene.shift_px[1] + dy))
    if change.kind == "lights":
        return dataclasses.replace(scene, light_level=float(change.value))
    return scene


def moved_pose(spec, camera, shift_px):
    """The pose that shifts ``spec``'s board centre by ``shift_px`` (x, y pixels) in ``camera``'s
    image, moving it in the board's plane directions world y and z (one Newton step on the
    projection, which is nearly linear over a few centimetres)."""
    from thomas.sim.panel import PanelPose

    pose = spec.pose
    centre = pose.centre_m()
    points = np.vstack([centre, centre + [0.0, _JACOBIAN_STEP_M, 0.0], centre + [0.0, 0.0, _JACOBIAN_STEP_M]])
    pixels, _ = camera.project(points)
    jacobian = np.column_stack([pixels[1] - pixels[0], pixels[2] - pixels[0]]) / _JACOBIAN_STEP_M
    dy_m, dz_m = np.linalg.solve(jacobian, np.asarray(shift_px, dtype=np.float64))
    offset = np.asarray(pose.offset_m, dtype=np.float64) + [0.0, dy_m, dz_m]
    return PanelPose(offset_m=tuple(float(v) for v in offset), yaw_rad=pose.yaw_rad, roll_rad=pose.roll_rad)


def check_changes(changes, scene: Scene, camera, *, option: str = "--change") -> None:
    """Check, before any push, that every moved panel of ``changes`` stays within its pose limits
    (``camera``: the eye camera of the run's first world)."""
    from thomas.sim.panel import generate_panel

    for change in changes:
        scene = apply_change(scene, change)
        if change.kind == "move" or (change.kind == "panel" and scene.shift_px != (0.0, 0.0)):
            spec = generate_panel(scene.panel_seed, scene.family)
            try:
                dataclasses.replace(spec, pose=moved_pose(spec, camera, scene.shift_px)).validate()
            except ValueError as error:
                raise InputError(f"{option} {change.text}: a shift of {scene.shift_px} px moves the panel "
                                 f"too far: {error}") from None


def build_env(scene: Scene, *, seed: int | None = None, option: str = "--change", contacts: str = "tip"):
    """A doorbell env of ``scene``, reset with ``seed``; returns (env, observation).

    ``contacts`` is the run's finger-contact mode (:data:`thomas.sim.push.CONTACT_MODES`), kept
    through every change of the world.

    Raises
    ------
    InputError
        A shift that takes the panel beyond its pose limits
        (:data:`thomas.sim.panel.MAX_POSE_OFFSET_M`).
    """
    from thomas.buttons.config import make_doorbell_env
    from thomas.sim.panel import generate_panel

    env = make_doorbell_env(scene.panel_seed, scene.family, contacts=contacts)
    if scene.shift_px != (0.0, 0.0):
        spec = env.unwrapped.panel
        pose = moved_pose(spec, env.unwrapped.camera, scene.shift_px)
        env.close()
        try:
            moved = dataclasses.replace(generate_panel(scene.panel_seed, scene.family), pose=pose).validate()
        except ValueError as error:
            raise InputError(f"{option}: a shift of {scene.shift_px} px moves the panel too far: {error}") from None
        env = make_doorbell_env(scene.panel_seed, scene.family, panel=moved, contacts=contacts)
    if scene.light_level != 1.0:
        env.unwrapped.set_light_level(scene.light_level)
    observation, _ = env.reset(seed=seed)
    return env, np.asarray(observation, dtype=np.uint8).copy()
