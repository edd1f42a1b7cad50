"""The ``realistic`` panel family: look-alikes, textured boards, a varying pose and light.

Drawn from the panel seed alone (:func:`thomas.sim.panel.generate_panel` with
``family="realistic"``), in this order:

* **pose and size**: the board is scaled by 0.85-1.2 (both half-extents), shifted by up to
  :data:`OFFSET_RANGE_M` (about +-30 px sideways and +-24 px up and down in the eye's image,
  -5..+10 mm in depth), turned by up to :data:`YAW_RANGE_RAD` about the vertical and
  :data:`ROLL_RANGE_RAD` about its normal;
* **board**: plain, brushed metal, wood grain or speckle (one in four each), in a muted colour;
* **button style**: with probability :data:`SHARED_STYLE_PROBABILITY` every button of the panel
  (live and dead) shares one shape, housing colour and cap colour; otherwise each button draws
  its own.  A cap colour contrasts with its housing (half the styles), takes the housing's hue
  at another brightness (a quarter) or differs only a little in brightness (a quarter);
* **1-10 live buttons**, then **1-4 dead buttons** of the same styles, all placed so that the
  whole cap lies where the robot's pushes land (:data:`~thomas.sim.panel.BUTTON_REGION_HALF_M`
  around the default board centre, in the world), without overlap; crowded panels get smaller
  buttons (:data:`CROWDING_SHRINK_M`).  Over panel seeds 0-199 the live counts 1-10 are about
  equally common, except 10 (5 of 200: a full board takes fewer);
* **decorations** (:mod:`thomas.sim.lookalike`): a name plate (half the panels), a speaker
  grille (40 %), 0, 2 or 4 corner screws, 0-3 LEDs and 0-3 stickers in cap-like colours, each
  placed with a gap to the buttons; about half of them inside the region the robot can press;
* **key light** (:mod:`thomas.sim.lighting`): diffuse level 0.2-0.4, from 20-75 deg above the
  horizontal and -60..60 deg around the panel's normal, casting shadows.

Every colour keeps the saturation rule of the colour markers.  Fewer buttons or decorations
than drawn are placed when the board is crowded (at least one live button always is).
"""

from __future__ import annotations

import colorsys

import numpy as np

from thomas.sim.lighting import LightSpec
from thomas.sim.lookalike import Decoration
from thomas.sim.markers import MAX_SURFACE_SATURATION
from thomas.sim.panel import (
    BOARD_TEXTURES,
    BUTTON_REGION_HALF_M,
    BUZZER_RANGE_HZ,
    CAP_PROTRUSION_M,
    HOUSING_DEPTH_M,
    MAX_BUTTONS,
    MIN_BUTTONS,
    MIN_HOUSING_GAP_M,
    MIN_RIM_M,
    PANEL_CENTRE_Z_M,
    PANEL_HALF_HEIGHT_M,
    PANEL_HALF_WIDTH_M,
    ButtonSpec,
    PanelFamily,
    PanelPose,
    PanelSpec,
    register_panel_family,
)

__all__ = ["RealisticPanels"]

#: Board scale range (both half-extents).
SCALE_RANGE = (0.85, 1.2)
#: Pose ranges: |offset| per world axis (x: [-5, 10] mm), yaw and roll (rad).
OFFSET_RANGE_M = ((-0.005, 0.010), (-0.025, 0.025), (-0.02, 0.02))
YAW_RANGE_RAD = 0.12
ROLL_RANGE_RAD = 0.07
#: Buttons: housing half-size range (m; smaller than classic so that 10 fit), cap ratio range,
#: dead buttons per panel.
HOUSING_HALF_RANGE_M = (0.013, 0.024)
#: Crowded panels get smaller buttons: the largest housing half-size shrinks by CROWDING_SHRINK_M
#: per button (live and dead) beyond CROWDING_FROM.
CROWDING_SHRINK_M, CROWDING_FROM = 0.001, 5
CAP_RATIO_RANGE = (0.5, 0.75)
MIN_DEAD_BUTTONS, MAX_DEAD_BUTTONS = 1, 4
SHARED_STYLE_PROBABILITY = 0.5
#: Cap colour styles and their probabilities.
CAP_STYLES = {"contrast": 0.5, "same_hue": 0.25, "low_contrast": 0.25}
#: Decorations: probabilities of a plate and a grille, max LEDs and stickers, share placed inside
#: the pressable region.
PLATE_PROBABILITY, GRILLE_PROBABILITY = 0.5, 0.4
MAX_LEDS, MAX_STICKERS = 3, 3
INSIDE_REGION_PROBABILITY = 0.5
#: Key light: diffuse range, elevation and azimuth ranges (deg), distance from the panel (m).
LIGHT_DIFFUSE_RANGE = (0.2, 0.4)
LIGHT_ELEVATION_DEG = (20.0, 75.0)
LIGHT_AZIMUTH_DEG = 60.0
LIGHT_DISTANCE_M = 1.2
_PLACEMENT_TRIES = 600
#: Slack kept below the minimum rim, so that round-off never fails validation (m).
_ROUNDING_M = 1e-6


def _hsv(h: float, s: float, v: float) -> tuple[float, float, float]:
    return tuple(round(float(c), 4) for c in colorsys.hsv_to_rgb(h % 1.0, min(s, MAX_SURFACE_SATURATION), v))


class _Layout:
    """Placement on the board: free space, and the region whose world image the robot can press."""

    def __init__(self, half_m, pose: PanelPose) -> None:
        self.half = np.asarray(half_m, float)
        self.pose = pose
        self.rotation = pose.rotation()
        self.centre = pose.centre_m()
        self.taken: list[tuple[np.ndarray, np.ndarray, float]] = []  # (centre, half, gap)

    def in_region(self, centres, half) -> np.ndarray:
        """(n,) bool: every corner of the boxes at centres (n, 2) +- half, from the board's front to
        a cap's front, maps into the pressable world region."""
        centres = np.atleast_2d(centres)
        corners = np.array([[sx * half[0], sy * half[1], w] for sx in (-1, 1) for sy in (-1, 1)
                            for w in (0.0, HOUSING_DEPTH_M + CAP_PROTRUSION_M)])
        points = np.concatenate([centres, np.zeros((len(centres), 1))], axis=1)
        world = self.centre + (points[:, None, :] + corners[None]) @ self.rotation.T  # (n, 8, 3)
        return (np.all(np.abs(world[..., 1]) <= BUTTON_REGION_HALF_M[0], axis=1)
                & np.all(np.abs(world[..., 2] - PANEL_CENTRE_Z_M) <= BUTTON_REGION_HALF_M[1], axis=1))

    def fits(self, centres, half, gap: float) -> np.ndarray:
        """(n,) bool: boxes at centres (n, 2) +- half lie on the board, ``gap`` clear of everything taken."""
        centres = np.atleast_2d(centres)
        ok = np.all(np.abs(centres) + half <= self.half, axis=1)
        for other, other_half, other_gap in self.taken:
            separation = np.abs(centres - other) - half - other_half
            ok &= separation.max(axis=1) >= max(gap, other_gap)
        return ok

    def take(self, centre, half, gap: float) -> None:
        self.taken.append((np.asarray(centre, float), np.asarray(half, float), gap))

    def place(self, rng, half, gap: float, *, region_half=None):
        """A free centre (u, v) for a box of half-extents ``half``, or None: the first of
        :data:`_PLACEMENT_TRIES` uniform draws that fits (with ``region_half``: whose box of those
        half-extents also lies in the pressable region)."""
        half = np.asarray(half, float)
        centres = rng.uniform(-self.half + half, self.half - half, size=(_PLACEMENT_TRIES, 2))
        ok = self.fits(centres, half, gap)
        if region_half is not None:
            ok &= self.in_region(centres, np.asarray(region_half, float))
        if not ok.any():
            return None
        centre = centres[int(np.argmax(ok))]
        self.take(centre, half, gap)
        return float(centre[0]), float(centre[1])


def _button_style(rng: np.random.Generator) -> dict:
    shape = str(rng.choice(["round", "square", "rect"]))
    housing = _hsv(float(rng.random()), float(rng.uniform(0.0, 0.3)), float(rng.uniform(0.15, 0.9)))
    h, s, v = colorsys.rgb_to_hsv(*housing)
    style = str(rng.choice(list(CAP_STYLES), p=list(CAP_STYLES.values())))
    if style == "contrast":
        value = float(rng.uniform(0.1, 0.35)) if v > 0.55 else float(rng.uniform(0.65, 0.95))
        cap = _hsv(float(rng.random()), float(rng.uniform(0.2, MAX_SURFACE_SATURATION - 0.05)), value)
    elif style == "same_hue":
        shift = float(rng.uniform(0.15, 0.3)) * (1 if v < 0.6 else -1)
        cap = _hsv(h, min(s + float(rng.uniform(0.0, 0.2)), MAX_SURFACE_SATURATION - 0.05), v + shift)
    else:
        shift = float(rng.uniform(0.04, 0.1)) * (1 if v < 0.6 else -1)
        cap = _hsv(float(rng.random()), float(rng.uniform(0.0, 0.2)), v + shift)
    return {"shape": shape, "housing_rgb": housing, "cap_rgb": cap}


def _button(rng, style: dict, layout: _Layout, largest_half_m: float) -> ButtonSpec | None:
    shape = style["shape"]
    half = float(rng.uniform(HOUSING_HALF_RANGE_M[0], largest_half_m))
    if shape in ("round", "square"):
        housing = (half, half)
    else:
        aspect = float(rng.uniform(0.6, 0.85))
        housing = (half, max(half * aspect, MIN_RIM_M + 0.005))
        housing = housing if rng.random() < 0.5 else housing[::-1]
    ratio = float(rng.uniform(*CAP_RATIO_RANGE))
    cap = tuple(min(h * ratio, h - MIN_RIM_M - _ROUNDING_M) for h in housing)
    if shape == "round":
        cap = (min(cap), min(cap))
    buzzer_hz = float(rng.uniform(*BUZZER_RANGE_HZ))
    # The cap must lie in the pressable region; the housing must fit with its gap.
    centre = layout.place(rng, housing, MIN_HOUSING_GAP_M, region_half=cap)
    if centre is None:
        return None
    return ButtonSpec(shape=shape, centre_m=centre, housing_half_m=housing, cap_half_m=cap,
                      housing_rgb=style["housing_rgb"], cap_rgb=style["cap_rgb"], buzzer_hz=buzzer_hz)


def _board(rng: np.random.Generator) -> tuple[str | None, tuple[float, float, float]]:
    texture = [None, *BOARD_TEXTURES][int(rng.integers(0, len(BOARD_TEXTURES) + 1))]
    if texture == "brushed_metal":
        rgb = _hsv(float(rng.random()), float(rng.uniform(0.0, 0.08)), float(rng.uniform(0.55, 0.85)))
    elif texture == "wood_grain":
        rgb = _hsv(float(rng.uniform(0.05, 0.11)), float(rng.uniform(0.35, 0.55)), float(rng.uniform(0.35, 0.7)))
    else:
        rgb = _hsv(float(rng.random()), float(rng.uniform(0.0, 0.3)), float(rng.uniform(0.3, 0.8)))
    return texture, rgb


def _decorations(rng: np.random.Generator, layout: _Layout, cap_colours: list) -> list[Decoration]:
    gap = MIN_HOUSING_GAP_M
    wanted = []  # (kind, shape, half, height, rgb, pressable)
    if rng.random() < PLATE_PROBABILITY:
        light = rng.random() < 0.5
        rgb = _hsv(float(rng.random()), float(rng.uniform(0.0, 0.15)),
                   float(rng.uniform(0.75, 0.95) if light else rng.uniform(0.15, 0.3)))
        half = (float(rng.uniform(0.02, 0.038)), float(rng.uniform(0.007, 0.014)))
        wanted.append(("plate", "rect", half, float(rng.uniform(0.001, 0.002)), rgb))
    if rng.random() < GRILLE_PROBABILITY:
        rgb = _hsv(float(rng.random()), float(rng.uniform(0.0, 0.1)), float(rng.uniform(0.25, 0.7)))
        radius = float(rng.uniform(0.014, 0.024))
        if rng.random() < 0.5:
            wanted.append(("grille", "round", (radius, radius), 0.001, rgb))
        else:
            wanted.append(("grille", "rect", (radius * 1.3, radius * 0.8), 0.001, rgb))
    for _ in range(int(rng.integers(0, MAX_LEDS + 1))):
        rgb = _hsv(float(rng.random()), float(rng.uniform(0.3, MAX_SURFACE_SATURATION - 0.02)),
                   float(rng.uniform(0.55, 0.9)))
        radius = float(rng.uniform(0.002, 0.0035))
        wanted.append(("led", "round", (radius, radius), 0.0025, rgb))
    for _ in range(int(rng.integers(0, MAX_STICKERS + 1))):
        rgb = (cap_colours[int(rng.integers(len(cap_colours)))] if cap_colours and rng.random() < 0.7
               else _hsv(float(rng.random()), float(rng.uniform(0.2, 0.55)), float(rng.uniform(0.3, 0.9))))
        size = float(rng.uniform(0.006, 0.014))
        shape = "round" if rng.random() < 0.5 else "rect"
        half = (size, size) if shape == "round" else (size, size * float(rng.uniform(0.6, 1.0)))
        wanted.append(("sticker", shape, half, 0.0005, rgb))
    decorations = []
    for kind, shape, half, height, rgb in wanted:
        pressable = bool(rng.random() < INSIDE_REGION_PROBABILITY)
        centre = layout.place(rng, half, gap, region_half=half if pressable else None)
        if centre is not None:
            decorations.append(Decoration(kind=kind, shape=shape, centre_m=centre, half_m=tuple(half),
                                          height_m=height, rgb=rgb, texture_seed=int(rng.integers(2**31))))
    n_screws = int(rng.choice([0, 2, 4]))
    screw_rgb = _hsv(float(rng.random()), float(rng.uniform(0.0, 0.1)), float(rng.uniform(0.45, 0.8)))
    radius = float(rng.uniform(0.0025, 0.004))
    inset = 0.012
    corners = [(-1, 1), (1, -1), (1, 1), (-1, -1)][:n_screws]
    for su, sv in corners:
        centre = np.array([su * (layout.half[0] - inset), sv * (layout.half[1] - inset)])
        if layout.fits(centre, np.array([radius, radius]), gap)[0]:
            layout.take(centre, (radius, radius), gap)
            decorations.append(Decoration(kind="screw", shape="round", centre_m=(float(centre[0]), float(centre[1])),
                                          half_m=(radius, radius), height_m=0.002, rgb=screw_rgb,
                                          texture_seed=int(rng.integers(2**31))))
    return decorations


def _light(rng: np.random.Generator, pose: PanelPose) -> LightSpec:
    elevation = np.deg2rad(rng.uniform(*LIGHT_ELEVATION_DEG))
    azimuth = np.deg2rad(rng.uniform(-LIGHT_AZIMUTH_DEG, LIGHT_AZIMUTH_DEG))
    # From in front of the panel (the robot's side, world -x), above it.
    towards = np.array([-np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth), np.sin(elevation)])
    target = pose.centre_m()
    position = target + LIGHT_DISTANCE_M * towards
    return LightSpec(pos_m=tuple(round(float(c), 4) for c in position),
                     direction=tuple(round(float(c), 4) for c in -towards),
                     diffuse=round(float(rng.uniform(*LIGHT_DIFFUSE_RANGE)), 4))


class RealisticPanels(PanelFamily):
    """Look-alikes, textured boards, varying pose and light (module docstring)."""

    name = "realistic"

    def generate(self, seed: int | np.random.Generator) -> PanelSpec:
        rng = np.random.default_rng(seed)
        scale = float(rng.uniform(*SCALE_RANGE))
        half = (round(PANEL_HALF_WIDTH_M * scale, 5), round(PANEL_HALF_HEIGHT_M * scale, 5))
        pose = PanelPose(offset_m=tuple(round(float(rng.uniform(*r)), 5) for r in OFFSET_RANGE_M),
                         yaw_rad=round(float(rng.uniform(-YAW_RANGE_RAD, YAW_RANGE_RAD)), 5),
                         roll_rad=round(float(rng.uniform(-ROLL_RANGE_RAD, ROLL_RANGE_RAD)), 5))
        texture, board_rgb = _board(rng)
        texture_seed = int(rng.integers(2**31))
        layout = _Layout(half, pose)
        shared = rng.random() < SHARED_STYLE_PROBABILITY
        style = _button_style(rng)
        n_live = int(rng.integers(MIN_BUTTONS, MAX_BUTTONS + 1))
        n_dead = int(rng.integers(MIN_DEAD_BUTTONS, MAX_DEAD_BUTTONS + 1))
        live, dead = [], []
        # One live and one dead button first (the board is empty enough for both), then the rest.
        order = [live, dead] + [live] * (n_live - 1) + [dead] * (n_dead - 1)
        largest = max(HOUSING_HALF_RANGE_M[0] + 0.002,
                      HOUSING_HALF_RANGE_M[1] - CROWDING_SHRINK_M * max(0, len(order) - CROWDING_FROM))
        for target in order:
            button = _button(rng, style if shared else _button_style(rng), layout, largest)
            if button is not None:
                target.append(button)
        decorations = _decorations(rng, layout, [b.cap_rgb for b in (*live, *dead)])
        return PanelSpec(
            buttons=tuple(live), board_rgb=board_rgb, seed=seed if isinstance(seed, int) else None,
            dead_buttons=tuple(dead), decorations=tuple(decorations), board_texture=texture,
            texture_seed=texture_seed, board_half_m=half, pose=pose, light=_light(rng, pose),
            family=self.name,
        ).validate()


register_panel_family(RealisticPanels())
