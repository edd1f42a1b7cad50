"""Doorbell panels generated from a seed: housings with smaller spring-loaded caps.

A panel is a flat board facing the robot with 1-7 buttons.  Each button is a rigid
*housing* (part of the board) and a smaller *cap* -- the functional component -- on a
spring-loaded slide joint along the board's normal.  The cap sticks out
:data:`CAP_PROTRUSION_M` beyond its housing; pressed in past ``threshold_m`` it rings the
button's buzzer; it travels at most ``travel_m`` (a stiff joint limit, so it cannot be
pushed through its range) and a preloaded spring returns it.  A finger pressing the housing
rim is stopped by the rigid housing and never rings.

Coordinates: panel-plane ``(u, v)`` in metres from the board centre, ``u`` to the right as
the robot's eye sees it (world -y), ``v`` up (world +z).  The board's front face is the
world plane ``x = PANEL_FRONT_X_M``.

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
from thomas.sim.markers import MAX_SURFACE_SATURATION

#: Button shapes and their MuJoCo geom type.
SHAPES = {"round": "cylinder", "square": "box", "rect": "box"}
MIN_BUTTONS, MAX_BUTTONS = 1, 7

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
#: Name prefix of every geom of a look-alike (dead button or decoration) in the panel's MJCF.
LOOKALIKE_PREFIX = "lookalike_"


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
class PanelSpec:
    """A doorbell panel: board colour and its buttons (see the module docstring)."""

    buttons: tuple[ButtonSpec, ...]
    board_rgb: tuple[float, float, float] = (0.58, 0.56, 0.52)
    seed: int | None = field(default=None, compare=False)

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
        for i, button in enumerate(self.buttons):
            where = f"button {i}"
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
            if abs(u) + hu > PANEL_HALF_WIDTH_M or abs(v) + hv > PANEL_HALF_HEIGHT_M:
                fail(
                    f"{where}: housing at {button.centre_m} m does not fit on the board "
                    f"(half-size {PANEL_HALF_WIDTH_M} x {PANEL_HALF_HEIGHT_M} m)"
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
        for i, a in enumerate(self.buttons):
            for j in range(i):
                b = self.buttons[j]
                gap_u = abs(a.centre_m[0] - b.centre_m[0]) - a.housing_half_m[0] - b.housing_half_m[0]
                gap_v = abs(a.centre_m[1] - b.centre_m[1]) - a.housing_half_m[1] - b.housing_half_m[1]
                if max(gap_u, gap_v) < MIN_HOUSING_GAP_M:
                    fail(f"buttons {j} and {i} overlap (housings closer than {MIN_HOUSING_GAP_M} m)")
        return self

    def to_json(self) -> str:
        """The spec as JSON (round-trips through :meth:`from_json`)."""
        return json.dumps(asdict(self), indent=2)

    @classmethod
    def from_json(cls, text: str, *, path: str | PathLike | None = None) -> "PanelSpec":
        """Parse and validate a JSON panel spec (as written by :meth:`to_json`)."""
        try:
            raw = json.loads(text)
            buttons = tuple(
                ButtonSpec(**{k: tuple(v) if isinstance(v, list) else v for k, v in b.items()})
                for b in raw["buttons"]
            )
            spec = cls(buttons=buttons, board_rgb=tuple(raw.get("board_rgb", cls.board_rgb)),
                       seed=raw.get("seed"))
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


_FAMILIES: dict[str, PanelFamily] = {}


def register_panel_family(family: PanelFamily) -> PanelFamily:
    """Add ``family`` to the registry under ``family.name`` (returned, for chaining)."""
    if not family.name:
        raise ValueError(f"{type(family).__name__} has no name")
    _FAMILIES[family.name] = family
    return family


def _load_builtin_families() -> None:
    """Import the built-in families defined outside this module (they register themselves)."""


def available_panel_families() -> list[str]:
    """Names of the registered panel families, sorted (``["classic", "realistic"]``)."""
    _load_builtin_families()
    return sorted(_FAMILIES)


def panel_family(name: str) -> PanelFamily:
    """The registered family called ``name``; :class:`~thomas.errors.InputError` listing the valid ones."""
    _load_builtin_families()
    if not isinstance(name, str) or name not in _FAMILIES:
        raise InputError(f"unknown panel family {name!r}; valid: {', '.join(sorted(_FAMILIES))}",
                         option="panel_family")
    return _FAMILIES[name]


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
    n_buttons = int(rng.integers(MIN_BUTTONS, MAX_BUTTONS + 1))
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


def panel_elements(spec: PanelSpec) -> tuple[ET.Element, list[ET.Element], list[ET.Element]]:
    """MJCF for a panel: the board body, its ``<exclude>`` elements and materials.

    Returns
    -------
    body : xml.etree.ElementTree.Element
        ``<body name="panel">`` with the board, housings and one child body ``cap_<i>`` per
        button (slide joint ``cap_<i>``, geom ``cap_<i>``, site ``cap_<i>_centre``).
    excludes : list of Element
        ``<exclude body1="panel" body2="cap_<i>">`` for every cap.
    materials : list of Element
        ``<material>`` elements the geoms use.
    """
    spec.validate()
    body = ET.Element("body", name="panel", pos=_fmt(PANEL_FRONT_X_M, 0.0, PANEL_CENTRE_Z_M),
                      xyaxes="0 -1 0 0 0 1")
    materials = [ET.Element("material", name="panel_board", rgba=_fmt(*spec.board_rgb, 1),
                            specular="0.05", shininess="0.1")]
    env_contact = {"contype": "4", "conaffinity": "2"}
    ET.SubElement(body, "geom", name="panel_board", type="box", material="panel_board",
                  size=_fmt(PANEL_HALF_WIDTH_M, PANEL_HALF_HEIGHT_M, PANEL_THICKNESS_M / 2),
                  pos=_fmt(0, 0, -PANEL_THICKNESS_M / 2), **env_contact)
    stand_height = PANEL_CENTRE_Z_M - PANEL_HALF_HEIGHT_M
    ET.SubElement(body, "geom", name="panel_stand", type="box", material="panel_board",
                  size=_fmt(0.03, stand_height / 2, 0.01),
                  pos=_fmt(0, -PANEL_HALF_HEIGHT_M - stand_height / 2, -0.03), **env_contact)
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
    return body, excludes, materials
