"""Doorbell panels generated from a seed: housings with smaller spring-loaded caps.

A panel is a flat board facing the robot with 1-10 live buttons (1-7 in the ``classic``
family), and possibly look-alikes that never ring (:mod:`thomas.sim.lookalike`: dead buttons,
name plates, grilles, screws, LEDs, stickers), a textured board (:mod:`thomas.sim.texture`), a
pose (:class:`PanelPose`) and a key light (:mod:`thomas.sim.lighting`).  Panels come in
families (:class:`PanelFamily`, :func:`generate_panel`); every family is a deterministic
function of the panel seed.  Each button is a rigid
*housing* (part of the board) and a smaller *cap* -- the functional component -- on a
spring-loaded slide joint along the board's normal.  The cap sticks out
:data:`CAP_PROTRUSION_M` beyond its housing; pressed in past ``threshold_m`` it rings the
button's buzzer; it travels at most ``travel_m`` (a stiff joint limit, so it cannot be
pushed through its range) and a preloaded spring returns it.  A finger pressing the housing
rim is stopped by the rigid housing and never rings.

Coordinates: panel-plane ``(u, v)`` in metres from the board centre, ``u`` to the right as
the robot's eye sees it (world -y), ``v`` up (world +z), for a panel in its default pose,
whose board's front face is the world plane ``x = PANEL_FRONT_X_M``;
:meth:`PanelSpec.to_world` maps panel points through the pose.

Contacts: caps, housings and board are all "environment" geoms (contype 4, conaffinity 2),
which never collide with each other; the arm (contype 2, conaffinity 4) touches all of
them.  An explicit ``<exclude>`` between the board body and every cap body documents and
enforces the same for any geom added later.
"""

from __future__ import annotations

import colorsys
import json
import math
import xml.etree.ElementTree as ET
from abc import ABC, abstractmethod
from dataclasses import asdict, dataclass, field
from os import PathLike

import numpy as np

from thomas.errors import InputError
from thomas.registry import Registry
from thomas.sim.lighting import LightSpec
from thomas.sim.lookalike import LOOKALIKE_PREFIX, Decoration
from thomas.sim.markers import MAX_SURFACE_SATURATION
from thomas.sim.texture import TEXTURE_SIZE_PX, texture_image

#: Button shapes and their MuJoCo geom type.
SHAPES = {"round": "cylinder", "square": "box", "rect": "box"}
#: Live buttons a panel may have; the classic family draws 1-CLASSIC_MAX_BUTTONS.
MIN_BUTTONS, MAX_BUTTONS = 1, 10
CLASSIC_MAX_BUTTONS = 7
#: Board textures a spec may name (:mod:`thomas.sim.texture`).
BOARD_TEXTURES = ("brushed_metal", "wood_grain", "speckle")
#: Limits of a panel's pose: |offset| per world axis (m), |yaw| and |roll| (rad). y and z allow a
#: shift of about 90 px in the image (:mod:`thomas.buttons.changes`, ``move=DX,DY``).
MAX_POSE_OFFSET_M = (0.02, 0.08, 0.08)
MAX_POSE_ANGLE_RAD = 0.25
#: Limits of the board's half-extents (m).
BOARD_HALF_RANGE_M = ((0.10, 0.20), (0.075, 0.15))
#: Axes of the board in its default pose: columns u (world -y), v (world +z), normal (world -x).
_BOARD_AXES = np.array([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])

#: World x of the board's front face (m); the robot stands at the origin facing +x.
PANEL_FRONT_X_M = 0.46
#: World height of the board's centre (m).
PANEL_CENTRE_Z_M = 0.33
#: Board half-width (u) and half-height (v) (m) and thickness.
PANEL_HALF_WIDTH_M, PANEL_HALF_HEIGHT_M, PANEL_THICKNESS_M = 0.15, 0.11, 0.02
#: Region of the board (u, v half-extents, m) in which generated buttons are placed: the
#: region in front of which the robot's push behaviours land (see thomas.sim.push).
BUTTON_REGION_HALF_M = (0.085, 0.065)
#: How far a housing stands out of the board, and a cap beyond its housing (m).
HOUSING_DEPTH_M = 0.010
CAP_PROTRUSION_M = 0.006
#: Default cap travel (stiff limit) and ring threshold, measured inward from rest (m).
CAP_TRAVEL_M = 0.008
PRESS_THRESHOLD_M = 0.004
#: Cap spring: stiffness (N/m), preload displacement beyond the rest stop (m), damping (N s/m).
CAP_STIFFNESS_N_PER_M = 300.0
CAP_PRELOAD_M = 0.004
CAP_DAMPING_N_S_PER_M = 1.5
CAP_MASS_KG = 0.005
#: Stiff joint limit: solref (time constant s, damping ratio) and solimp.
CAP_LIMIT_SOLREF = "0.004 1"
CAP_LIMIT_SOLIMP = "0.98 0.995 0.0005"
#: The narrowest rim a housing may have around its cap (m), and gap between housings (m).
MIN_RIM_M = 0.007
MIN_HOUSING_GAP_M = 0.008
#: Size ranges used by the generator (m).
HOUSING_HALF_RANGE_M = (0.016, 0.028)
CAP_RATIO_RANGE = (0.5, 0.75)
BUZZER_RANGE_HZ = (1800.0, 3600.0)
_PLACEMENT_TRIES = 400


@dataclass(frozen=True)
class ButtonSpec:
    """One doorbell button.

    Attributes
    ----------
    shape : str
        ``"round"`` (cylinders), ``"square"`` or ``"rect"`` (boxes).
    centre_m : (float, float)
        Panel-plane position (u, v) of the button centre (m).
    housing_half_m : (float, float)
        Housing half-extents (u, v) (m); for ``"round"`` both equal the radius.
    cap_half_m : (float, float)
        Cap half-extents (m), smaller than the housing by at least :data:`MIN_RIM_M`.
    housing_rgb, cap_rgb : (float, float, float)
        Colours in [0, 1], saturation at most :data:`~thomas.sim.markers.MAX_SURFACE_SATURATION`.
    buzzer_hz : float
        Fundamental frequency of this button's buzzer (Hz).
    travel_m, threshold_m : float
        Cap travel and ring threshold, inward from rest (m); ``0 < threshold < travel``.
    """

    shape: str
    centre_m: tuple[float, float]
    housing_half_m: tuple[float, float]
    cap_half_m: tuple[float, float]
    housing_rgb: tuple[float, float, float]
    cap_rgb: tuple[float, float, float]
    buzzer_hz: float = 2400.0
    travel_m: float = CAP_TRAVEL_M
    threshold_m: float = PRESS_THRESHOLD_M


@dataclass(frozen=True)
class PanelPose:
    """Where the board stands, relative to its default pose (front face on x = PANEL_FRONT_X_M,
    centred at y = 0, z = PANEL_CENTRE_Z_M, facing the robot).

    Attributes
    ----------
    offset_m : (float, float, float)
        World shift (x, y, z) of the board's front centre (m).
    yaw_rad : float
        Turn about the world's vertical (rad).
    roll_rad : float
        Turn about the board's normal (rad).
    """

    offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw_rad: float = 0.0
    roll_rad: float = 0.0

    @property
    def is_default(self) -> bool:
        return tuple(self.offset_m) == (0.0, 0.0, 0.0) and self.yaw_rad == 0.0 and self.roll_rad == 0.0

    def centre_m(self) -> np.ndarray:
        """(3,) world position of the board's front centre (m)."""
        return np.array([PANEL_FRONT_X_M, 0.0, PANEL_CENTRE_Z_M]) + np.asarray(self.offset_m, float)

    def rotation(self) -> np.ndarray:
        """(3, 3) world directions of the board's u, v and normal (towards the robot) axes, as columns."""
        cy, sy = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        cr, sr = math.cos(self.roll_rad), math.sin(self.roll_rad)
        yaw = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
        roll = np.array([[cr, -sr, 0.0], [sr, cr, 0.0], [0.0, 0.0, 1.0]])
        return yaw @ _BOARD_AXES @ roll


@dataclass(frozen=True)
class PanelSpec:
    """A doorbell panel (see the module docstring).

    Attributes
    ----------
    buttons : tuple of ButtonSpec
        The live buttons (index i: cap ``cap_i``, the ``pressed_button`` of a push).
    board_rgb : (float, float, float)
        Board colour (the base colour of its texture, if any).
    seed : int or None
        The panel seed it was drawn from (not compared).
    dead_buttons : tuple of ButtonSpec
        Look-alike buttons: the same geometry and styles, the cap rigid, no buzzer.
    decorations : tuple of Decoration
        Name plates, grilles, screws, LEDs, stickers (:mod:`thomas.sim.lookalike`).
    board_texture : str or None
        One of :data:`BOARD_TEXTURES`, drawn from ``texture_seed`` on ``board_rgb``; None: plain.
    texture_seed : int
        Seed of the board texture.
    board_half_m : (float, float)
        Board half-width and half-height (m).
    pose : PanelPose
        Where the board stands.
    light : LightSpec or None
        The key light while this panel is mounted; None keeps ``room.xml``'s ceiling light.
    family : str
        Name of the family that drew it (not compared).
    """

    buttons: tuple[ButtonSpec, ...]
    board_rgb: tuple[float, float, float] = (0.58, 0.56, 0.52)
    seed: int | None = field(default=None, compare=False)
    dead_buttons: tuple[ButtonSpec, ...] = ()
    decorations: tuple[Decoration, ...] = ()
    board_texture: str | None = None
    texture_seed: int = 0
    board_half_m: tuple[float, float] = (PANEL_HALF_WIDTH_M, PANEL_HALF_HEIGHT_M)
    pose: PanelPose = PanelPose()
    light: LightSpec | None = None
    family: str = field(default="classic", compare=False)

    def to_world(self, uvw_m) -> np.ndarray:
        """World points (n, 3) (m) of panel points (u, v, w) of shape (n, 3) (w: out of the board's
        front, towards the robot)."""
        points = np.atleast_2d(np.asarray(uvw_m, float))
        return self.pose.centre_m() + points @ self.pose.rotation().T

    def validate(self, *, path: str | PathLike | None = None) -> "PanelSpec":
        """Check the spec; raise :class:`~thomas.errors.InputError` naming the bad field.

        Returns
        -------
        PanelSpec
            ``self``, for chaining.
        """
        def fail(message: str) -> None:
            raise InputError(f"invalid panel spec: {message}", path=path)

        if not isinstance(self.buttons, tuple | list):
            fail("'buttons' must be a sequence of ButtonSpec")
        if not MIN_BUTTONS <= len(self.buttons) <= MAX_BUTTONS:
            fail(f"a panel has {MIN_BUTTONS}-{MAX_BUTTONS} buttons, got {len(self.buttons)}")
        _check_colour(self.board_rgb, "board_rgb", fail)
        half_width, half_height = self._check_board(fail)
        for i, button in enumerate((*self.buttons, *self.dead_buttons)):
            where = f"button {i}" if i < len(self.buttons) else f"dead button {i - len(self.buttons)}"
            if not isinstance(button, ButtonSpec):
                fail(f"{where} is {type(button).__name__}, expected ButtonSpec")
            if button.shape not in SHAPES:
                fail(f"{where}: unknown shape {button.shape!r}; valid shapes: {sorted(SHAPES)}")
            for name in ("centre_m", "housing_half_m", "cap_half_m"):
                value = getattr(button, name)
                if len(value) != 2 or not all(math.isfinite(float(c)) for c in value):
                    fail(f"{where}: {name} must be two finite numbers, got {value!r}")
            hu, hv = button.housing_half_m
            cu, cv = button.cap_half_m
            if min(cu, cv) <= 0:
                fail(f"{where}: cap_half_m must be positive, got {button.cap_half_m}")
            if button.shape == "round" and (hu != hv or cu != cv):
                fail(f"{where}: a round button needs equal half-extents (a radius)")
            if hu - cu < MIN_RIM_M or hv - cv < MIN_RIM_M:
                fail(
                    f"{where}: the cap {button.cap_half_m} m must be smaller than its housing "
                    f"{button.housing_half_m} m by at least {MIN_RIM_M} m on each side"
                )
            u, v = button.centre_m
            if abs(u) + hu > half_width or abs(v) + hv > half_height:
                fail(
                    f"{where}: housing at {button.centre_m} m does not fit on the board "
                    f"(half-size {half_width} x {half_height} m)"
                )
            if not 0 < button.threshold_m < button.travel_m < HOUSING_DEPTH_M + CAP_PROTRUSION_M:
                fail(
                    f"{where}: need 0 < threshold_m ({button.threshold_m}) < travel_m "
                    f"({button.travel_m}) < {HOUSING_DEPTH_M + CAP_PROTRUSION_M} m"
                )
            if not 20.0 <= button.buzzer_hz <= 7000.0:
                fail(f"{where}: buzzer_hz must be in [20, 7000] Hz, got {button.buzzer_hz}")
            _check_colour(button.housing_rgb, f"{where}: housing_rgb", fail)
            _check_colour(button.cap_rgb, f"{where}: cap_rgb", fail)
        every = (*self.buttons, *self.dead_buttons)
        for i, a in enumerate(every):
            for j in range(i):
                b = every[j]
                gap_u = abs(a.centre_m[0] - b.centre_m[0]) - a.housing_half_m[0] - b.housing_half_m[0]
                gap_v = abs(a.centre_m[1] - b.centre_m[1]) - a.housing_half_m[1] - b.housing_half_m[1]
                if max(gap_u, gap_v) < MIN_HOUSING_GAP_M:
                    fail(f"buttons {j} and {i} overlap (housings closer than {MIN_HOUSING_GAP_M} m; "
                         "live buttons first, then dead ones)")
        self._check_decorations(every, half_width, half_height, fail)
        return self

    def _check_board(self, fail) -> tuple[float, float]:
        half_width, half_height = (float(c) for c in self.board_half_m)
        for (low, high), value, name in zip(BOARD_HALF_RANGE_M, (half_width, half_height), ("width", "height")):
            if not low <= value <= high:
                fail(f"board half-{name} must be in [{low}, {high}] m, got {value}")
        if self.board_texture is not None and self.board_texture not in BOARD_TEXTURES:
            fail(f"unknown board_texture {self.board_texture!r}; valid: {', '.join(BOARD_TEXTURES)} or None")
        pose = self.pose
        if not isinstance(pose, PanelPose):
            fail(f"pose is {type(pose).__name__}, expected PanelPose")
        for axis, value, limit in zip("xyz", pose.offset_m, MAX_POSE_OFFSET_M):
            if not abs(float(value)) <= limit:
                fail(f"pose offset along {axis} must be within +-{limit} m, got {value}")
        for name in ("yaw_rad", "roll_rad"):
            if not abs(float(getattr(pose, name))) <= MAX_POSE_ANGLE_RAD:
                fail(f"pose {name} must be within +-{MAX_POSE_ANGLE_RAD} rad, got {getattr(pose, name)}")
        if self.light is not None:
            if not isinstance(self.light, LightSpec):
                fail(f"light is {type(self.light).__name__}, expected LightSpec or None")
            for problem in self.light.problems():
                fail(problem)
        return half_width, half_height

    def _check_decorations(self, buttons, half_width: float, half_height: float, fail) -> None:
        for i, decoration in enumerate(self.decorations):
            where = f"decoration {i}"
            if not isinstance(decoration, Decoration):
                fail(f"{where} is {type(decoration).__name__}, expected Decoration")
            for problem in decoration.problems():
                fail(f"{where}: {problem}")
            _check_colour(decoration.rgb, f"{where}: rgb", fail)
            (u, v), (hu, hv) = decoration.centre_m, decoration.half_m
            if abs(u) + hu > half_width or abs(v) + hv > half_height:
                fail(f"{where}: at {decoration.centre_m} m it does not fit on the board")
            for j, button in enumerate(buttons):
                gap_u = abs(u - button.centre_m[0]) - hu - button.housing_half_m[0]
                gap_v = abs(v - button.centre_m[1]) - hv - button.housing_half_m[1]
                if max(gap_u, gap_v) < MIN_HOUSING_GAP_M:
                    fail(f"{where} is closer than {MIN_HOUSING_GAP_M} m to button {j}")
            for j in range(i):
                other = self.decorations[j]
                gap_u = abs(u - other.centre_m[0]) - hu - other.half_m[0]
                gap_v = abs(v - other.centre_m[1]) - hv - other.half_m[1]
                if max(gap_u, gap_v) < 0:
                    fail(f"decorations {j} and {i} overlap")

    def to_json(self) -> str:
        """The spec as JSON (round-trips through :meth:`from_json`)."""
        return json.dumps(asdict(self), indent=2)

    @classmethod
    def from_json(cls, text: str, *, path: str | PathLike | None = None) -> "PanelSpec":
        """Parse and validate a JSON panel spec (as written by :meth:`to_json`)."""
        def record(kind, fields):
            return kind(**{k: tuple(v) if isinstance(v, list) else v for k, v in fields.items()})

        try:
            raw = json.loads(text)
            optional = {}
            for name in ("board_texture", "texture_seed", "family"):
                if name in raw:
                    optional[name] = raw[name]
            if "board_half_m" in raw:
                optional["board_half_m"] = tuple(raw["board_half_m"])
            if "pose" in raw:
                optional["pose"] = record(PanelPose, raw["pose"])
            if raw.get("light") is not None:
                optional["light"] = record(LightSpec, raw["light"])
            spec = cls(buttons=tuple(record(ButtonSpec, b) for b in raw["buttons"]),
                       board_rgb=tuple(raw.get("board_rgb", cls.board_rgb)), seed=raw.get("seed"),
                       dead_buttons=tuple(record(ButtonSpec, b) for b in raw.get("dead_buttons", ())),
                       decorations=tuple(record(Decoration, d) for d in raw.get("decorations", ())),
                       **optional)
        except (KeyError, TypeError, json.JSONDecodeError) as error:
            raise InputError(f"invalid panel spec: {error}", path=path) from None
        return spec.validate(path=path)


def _check_colour(rgb, name: str, fail) -> None:
    if len(rgb) != 3 or not all(0.0 <= float(c) <= 1.0 for c in rgb):
        fail(f"{name} must be three numbers in [0, 1], got {rgb!r}")
    saturation = colorsys.rgb_to_hsv(*rgb)[1]
    if saturation > MAX_SURFACE_SATURATION:
        fail(
            f"{name} {tuple(rgb)} has saturation {saturation:.2f} > {MAX_SURFACE_SATURATION}, "
            "reserved for the colour markers the tracker follows"
        )


class PanelFamily(ABC):
    """A kind of doorbell panel: a deterministic map from a panel seed to a :class:`PanelSpec`.

    Subclasses set :attr:`name` and implement :meth:`generate`; :func:`register_panel_family`
    makes them available to :func:`generate_panel` by name.
    """

    #: Registry name (``--panel-family NAME``).
    name: str = ""

    @abstractmethod
    def generate(self, seed: int | np.random.Generator) -> PanelSpec:
        """Draw the panel of ``seed`` (the same seed gives the same, validated panel)."""


_FAMILIES: Registry[PanelFamily] = Registry("panel family")


def register_panel_family(family: PanelFamily) -> PanelFamily:
    """Add ``family`` to the registry under ``family.name`` (returned, for chaining)."""
    if not family.name:
        raise ValueError(f"{type(family).__name__} has no name")
    return _FAMILIES.register(family.name, family, replace=True)


def _load_builtin_families() -> None:
    """Import the built-in families defined outside this module (they register themselves)."""
    if "realistic" not in _FAMILIES:
        import thomas.sim.realistic_panel  # noqa: F401


def available_panel_families() -> list[str]:
    """Names of the registered panel families, sorted (``["classic", "realistic"]``)."""
    _load_builtin_families()
    return sorted(_FAMILIES)


def panel_family(name: str) -> PanelFamily:
    """The registered family called ``name``; :class:`~thomas.errors.InputError` listing the valid ones."""
    _load_builtin_families()
    return _FAMILIES.get(name, option="panel_family")


def generate_panel(seed: int | np.random.Generator, family: str = "classic") -> PanelSpec:
    """Draw a random doorbell panel of a family.

    Parameters
    ----------
    seed : int or numpy.random.Generator
        The panel seed; the same seed (and family) gives the same panel.
    family : str
        A registered panel family (:func:`available_panel_families`): ``"classic"`` (plain
        boards, :class:`ClassicPanels`) or ``"realistic"`` (look-alikes, textures, pose and
        lighting, :mod:`thomas.sim.realistic_panel`).

    Returns
    -------
    PanelSpec
        Validated.

    Raises
    ------
    InputError
        For an unknown family (naming the valid ones).
    """
    return panel_family(family).generate(seed)


class ClassicPanels(PanelFamily):
    """Plain muted boards with 1-7 buttons inside :data:`BUTTON_REGION_HALF_M`, always at the
    same place in the image, under the room's fixed light; no look-alikes."""

    name = "classic"

    def generate(self, seed: int | np.random.Generator) -> PanelSpec:
        return _generate_classic(seed)


def _generate_classic(seed: int | np.random.Generator) -> PanelSpec:
    rng = np.random.default_rng(seed)
    n_buttons = int(rng.integers(MIN_BUTTONS, CLASSIC_MAX_BUTTONS + 1))
    board_rgb = _muted_colour(rng, saturation=(0.0, 0.15), value=(0.45, 0.7))
    buttons: list[ButtonSpec] = []
    for _ in range(_PLACEMENT_TRIES):
        if len(buttons) == n_buttons:
            break
        shape = str(rng.choice(list(SHAPES)))
        half = float(rng.uniform(*HOUSING_HALF_RANGE_M))
        if shape == "round" or shape == "square":
            housing = (half, half)
        else:
            aspect = float(rng.uniform(0.55, 0.8))
            housing = (half, half * aspect) if rng.random() < 0.5 else (half * aspect, half)
        ratio = float(rng.uniform(*CAP_RATIO_RANGE))
        cap = tuple(min(h * ratio, h - MIN_RIM_M) for h in housing)
        if shape == "round":
            cap = (min(cap), min(cap))
        region_u = BUTTON_REGION_HALF_M[0] - housing[0] * 0.5
        region_v = BUTTON_REGION_HALF_M[1] - housing[1] * 0.5
        centre = (float(rng.uniform(-region_u, region_u)), float(rng.uniform(-region_v, region_v)))
        housing_rgb = _muted_colour(rng, saturation=(0.0, 0.3), value=(0.15, 0.9))
        cap_rgb = _contrasting_colour(rng, housing_rgb)
        candidate = ButtonSpec(
            shape=shape,
            centre_m=centre,
            housing_half_m=housing,
            cap_half_m=cap,
            housing_rgb=housing_rgb,
            cap_rgb=cap_rgb,
            buzzer_hz=float(rng.uniform(*BUZZER_RANGE_HZ)),
        )
        try:
            PanelSpec(tuple(buttons) + (candidate,), board_rgb).validate()
        except InputError:
            continue
        buttons.append(candidate)
    return PanelSpec(tuple(buttons), board_rgb, seed=seed if isinstance(seed, int) else None).validate()


register_panel_family(ClassicPanels())


def _muted_colour(rng: np.random.Generator, *, saturation, value) -> tuple[float, float, float]:
    rgb = colorsys.hsv_to_rgb(float(rng.random()), float(rng.uniform(*saturation)), float(rng.uniform(*value)))
    return tuple(round(float(c), 4) for c in rgb)


def _contrasting_colour(rng: np.random.Generator, other: tuple[float, float, float]) -> tuple[float, float, float]:
    other_value = colorsys.rgb_to_hsv(*other)[2]
    value = float(rng.uniform(0.1, 0.35)) if other_value > 0.55 else float(rng.uniform(0.65, 0.95))
    saturation = float(rng.uniform(0.2, MAX_SURFACE_SATURATION - 0.05))
    rgb = colorsys.hsv_to_rgb(float(rng.random()), saturation, value)
    return tuple(round(float(c), 4) for c in rgb)


def _fmt(*values: float) -> str:
    return " ".join(f"{v:.6g}" for v in values)


#: Name of the board's texture in the panel's MJCF.
BOARD_TEXTURE_NAME = "panel_board_texture"


def panel_elements(spec: PanelSpec) -> tuple[ET.Element, list[ET.Element], list[ET.Element]]:
    """MJCF for a panel: the board body, its ``<exclude>`` elements and assets.

    Returns
    -------
    body : xml.etree.ElementTree.Element
        ``<body name="panel">`` with the board, housings and one child body ``cap_<i>`` per
        live button (slide joint ``cap_<i>``, geom ``cap_<i>``, site ``cap_<i>_centre``), and the
        look-alikes' geoms (named ``lookalike_...``; dead buttons' caps are rigid geoms of the board).
    excludes : list of Element
        ``<exclude body1="panel" body2="cap_<i>">`` for every cap.
    materials : list of Element
        ``<material>`` and ``<texture>`` elements the geoms use; textures are placeholders of the
        right size, whose pixels :func:`panel_textures` draws.
    """
    spec.validate()
    half_width, half_height = spec.board_half_m
    pose = spec.pose
    if pose.is_default:
        body = ET.Element("body", name="panel", pos=_fmt(PANEL_FRONT_X_M, 0.0, PANEL_CENTRE_Z_M),
                          xyaxes="0 -1 0 0 0 1")
    else:
        rotation = pose.rotation()
        body = ET.Element("body", name="panel", pos=_fmt(*pose.centre_m()),
                          xyaxes=_fmt(*rotation[:, 0], *rotation[:, 1]))
    board_material = ET.Element("material", name="panel_board", rgba=_fmt(*spec.board_rgb, 1),
                                specular="0.05", shininess="0.1")
    materials = [board_material]
    if spec.board_texture is not None:
        board_material.set("rgba", "1 1 1 1")
        board_material.set("texture", BOARD_TEXTURE_NAME)
        materials.insert(0, ET.Element("texture", name=BOARD_TEXTURE_NAME, type="2d", builtin="flat",
                                       width=str(TEXTURE_SIZE_PX), height=str(TEXTURE_SIZE_PX),
                                       rgb1=_fmt(*spec.board_rgb)))
    env_contact = {"contype": "4", "conaffinity": "2"}
    ET.SubElement(body, "geom", name="panel_board", type="box", material="panel_board",
                  size=_fmt(half_width, half_height, PANEL_THICKNESS_M / 2),
                  pos=_fmt(0, 0, -PANEL_THICKNESS_M / 2), **env_contact)
    stand_height = PANEL_CENTRE_Z_M + float(pose.offset_m[2]) - half_height
    ET.SubElement(body, "geom", name="panel_stand", type="box", material="panel_board",
                  size=_fmt(0.03, stand_height / 2, 0.01),
                  pos=_fmt(0, -half_height - stand_height / 2, -0.03), **env_contact)
    excludes = []
    for i, button in enumerate(spec.buttons):
        gtype = SHAPES[button.shape]
        u, v = button.centre_m
        hu, hv = button.housing_half_m
        cu, cv = button.cap_half_m
        materials.append(ET.Element("material", name=f"housing_{i}", rgba=_fmt(*button.housing_rgb, 1),
                                    specular="0.1", shininess="0.2"))
        materials.append(ET.Element("material", name=f"cap_{i}", rgba=_fmt(*button.cap_rgb, 1),
                                    specular="0.1", shininess="0.3"))
        size = (_fmt(hu, HOUSING_DEPTH_M / 2) if gtype == "cylinder"
                else _fmt(hu, hv, HOUSING_DEPTH_M / 2))
        ET.SubElement(body, "geom", name=f"housing_{i}", type=gtype, size=size, material=f"housing_{i}",
                      pos=_fmt(u, v, HOUSING_DEPTH_M / 2), **env_contact)
        cap_length = CAP_PROTRUSION_M + button.travel_m + 0.002
        cap_body = ET.SubElement(body, "body", name=f"cap_{i}", pos=_fmt(u, v, 0))
        ET.SubElement(cap_body, "joint", name=f"cap_{i}", type="slide", axis="0 0 1",
                      range=_fmt(-button.travel_m, 0.0), limited="true",
                      stiffness=_fmt(CAP_STIFFNESS_N_PER_M), springref=_fmt(CAP_PRELOAD_M),
                      damping=_fmt(CAP_DAMPING_N_S_PER_M), armature="0.001",
                      solreflimit=CAP_LIMIT_SOLREF, solimplimit=CAP_LIMIT_SOLIMP)
        cap_size = (_fmt(cu, cap_length / 2) if gtype == "cylinder" else _fmt(cu, cv, cap_length / 2))
        front = HOUSING_DEPTH_M + CAP_PROTRUSION_M
        ET.SubElement(cap_body, "geom", name=f"cap_{i}", type=gtype, size=cap_size, material=f"cap_{i}",
                      pos=_fmt(0, 0, front - cap_length / 2), mass=_fmt(CAP_MASS_KG), **env_contact)
        ET.SubElement(cap_body, "site", name=f"cap_{i}_centre", pos=_fmt(0, 0, front), size="0.002", group="4")
        excludes.append(ET.Element("exclude", body1="panel", body2=f"cap_{i}"))
    for i, button in enumerate(spec.dead_buttons):
        gtype = SHAPES[button.shape]
        u, v = button.centre_m
        hu, hv = button.housing_half_m
        cu, cv = button.cap_half_m
        name = f"{LOOKALIKE_PREFIX}dead_{i}"
        materials.append(ET.Element("material", name=f"{name}_housing", rgba=_fmt(*button.housing_rgb, 1),
                                    specular="0.1", shininess="0.2"))
        materials.append(ET.Element("material", name=f"{name}_cap", rgba=_fmt(*button.cap_rgb, 1),
                                    specular="0.1", shininess="0.3"))
        size = (_fmt(hu, HOUSING_DEPTH_M / 2) if gtype == "cylinder" else _fmt(hu, hv, HOUSING_DEPTH_M / 2))
        ET.SubElement(body, "geom", name=f"{name}_housing", type=gtype, size=size, material=f"{name}_housing",
                      pos=_fmt(u, v, HOUSING_DEPTH_M / 2), **env_contact)
        cap_size = (_fmt(cu, CAP_PROTRUSION_M / 2) if gtype == "cylinder" else _fmt(cu, cv, CAP_PROTRUSION_M / 2))
        ET.SubElement(body, "geom", name=f"{name}_cap", type=gtype, size=cap_size, material=f"{name}_cap",
                      pos=_fmt(u, v, HOUSING_DEPTH_M + CAP_PROTRUSION_M / 2), **env_contact)
    for i, decoration in enumerate(spec.decorations):
        geoms, assets, _ = decoration.elements(i, _fmt)
        body.extend(geoms)
        materials.extend(assets)
    return body, excludes, materials


def panel_textures(spec: PanelSpec) -> dict[str, np.ndarray]:
    """Texture name -> (TEXTURE_SIZE_PX, TEXTURE_SIZE_PX, 3) uint8 pixels of a panel's textures
    (the board's and its decorations'), to write into the model compiled from :func:`panel_elements`."""
    textures = {}
    if spec.board_texture is not None:
        textures[BOARD_TEXTURE_NAME] = texture_image(spec.board_texture, spec.texture_seed, spec.board_rgb)
    for i, decoration in enumerate(spec.decorations):
        for name, (kind, seed, rgb) in decoration.elements(i, _fmt)[2].items():
            textures[name] = texture_image(kind, seed, rgb)
    return textures
