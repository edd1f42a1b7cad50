"""Things on a panel that look structured but never ring: name plates, grilles, screws, LEDs, stickers.

A :class:`Decoration` is a rigid geom standing a little out of the board (part of the board's
body, contype 4 / conaffinity 2 like every environment geom).  Together with *dead buttons*
(:attr:`thomas.sim.panel.PanelSpec.dead_buttons`: housing and cap styled like a live button, the
cap rigid, no buzzer) they are a panel's *look-alikes*: every geom of one is named with
:data:`LOOKALIKE_PREFIX`, which is how :class:`thomas.sim.world.World` and
:func:`thomas.buttons.truth.patch_truth` tell them apart.

Kinds (:data:`DECORATION_KINDS`):

``plate``    a name plate: a thin rectangle with text-like strokes (texture ``"text"``);
``grille``   a speaker grille: round or rectangular, a grid of dark holes (texture ``"grille"``);
``screw``    a small round metal head with a dark slot;
``led``      a small round indicator, a little glossy;
``sticker``  a flat round or rectangular patch, often in a cap's colour.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

__all__ = ["Decoration", "DECORATION_KINDS", "LOOKALIKE_PREFIX", "MAX_DECORATION_HEIGHT_M"]

#: Name prefix of every geom of a look-alike in the panel's MJCF.
LOOKALIKE_PREFIX = "lookalike_"
#: Decoration kinds, and the texture each is drawn with (None: plain material).
DECORATION_KINDS = {"plate": "text", "grille": "grille", "screw": None, "led": None, "sticker": None}
#: Decoration shapes and their MuJoCo geom type.
DECORATION_SHAPES = {"round": "cylinder", "rect": "box"}
#: Highest a decoration may stand out of the board (m): below a housing's 10 mm.
MAX_DECORATION_HEIGHT_M = 0.006
#: A screw's slot: width as a fraction of the head's radius, and its height above the head (m).
SCREW_SLOT_WIDTH_FRACTION = 0.25
SCREW_SLOT_HEIGHT_M = 0.0003


@dataclass(frozen=True)
class Decoration:
    """One decoration (see the module docstring).

    Attributes
    ----------
    kind : str
        A key of :data:`DECORATION_KINDS`.
    shape : str
        ``"round"`` (cylinder; both half-extents equal the radius) or ``"rect"`` (box).
    centre_m : (float, float)
        Panel-plane position (u, v) (m).
    half_m : (float, float)
        Half-extents (u, v) (m).
    height_m : float
        How far it stands out of the board (m), in (0, :data:`MAX_DECORATION_HEIGHT_M`].
    rgb : (float, float, float)
        Colour, saturation at most :data:`~thomas.sim.markers.MAX_SURFACE_SATURATION`.
    texture_seed : int
        Seed of its texture (plates and grilles).
    """

    kind: str
    shape: str
    centre_m: tuple[float, float]
    half_m: tuple[float, float]
    height_m: float
    rgb: tuple[float, float, float]
    texture_seed: int = 0

    def problems(self) -> list[str]:
        """What is wrong with the geometry, in words (empty when valid; colours are checked by
        the panel)."""
        found = []
        if self.kind not in DECORATION_KINDS:
            found.append(f"unknown kind {self.kind!r}; valid kinds: {sorted(DECORATION_KINDS)}")
        if self.shape not in DECORATION_SHAPES:
            found.append(f"unknown shape {self.shape!r}; valid shapes: {sorted(DECORATION_SHAPES)}")
        for name in ("centre_m", "half_m"):
            value = getattr(self, name)
            if len(value) != 2 or not all(math.isfinite(float(c)) for c in value):
                found.append(f"{name} must be two finite numbers, got {value!r}")
                return found
        if min(self.half_m) <= 0:
            found.append(f"half_m must be positive, got {self.half_m}")
        if self.shape == "round" and self.half_m[0] != self.half_m[1]:
            found.append("a round decoration needs equal half-extents (a radius)")
        if not 0 < self.height_m <= MAX_DECORATION_HEIGHT_M:
            found.append(f"height_m must be in (0, {MAX_DECORATION_HEIGHT_M}] m, got {self.height_m}")
        return found

    @property
    def texture(self) -> str | None:
        """Texture kind of :mod:`thomas.sim.texture`, or None."""
        return DECORATION_KINDS.get(self.kind)

    def elements(self, index: int, fmt) -> tuple[list[ET.Element], list[ET.Element], dict[str, tuple]]:
        """MJCF geoms (in the board's frame), materials and textures of this decoration.

        Parameters
        ----------
        index : int
            Its index on the panel (names are ``lookalike_<kind>_<index>...``).
        fmt : callable
            Number formatter of the panel's MJCF.

        Returns
        -------
        geoms : list of Element
        materials : list of Element
            ``<material>`` and ``<texture>`` asset elements.
        textures : dict
            texture name -> (kind, seed, rgb) to draw into the compiled model.
        """
        name = f"{LOOKALIKE_PREFIX}{self.kind}_{index}"
        gtype = DECORATION_SHAPES[self.shape]
        u, v = self.centre_m
        hu, hv = self.half_m
        size = fmt(hu, self.height_m / 2) if gtype == "cylinder" else fmt(hu, hv, self.height_m / 2)
        contact = {"contype": "4", "conaffinity": "2"}
        shiny = {"led": ("0.6", "0.8"), "screw": ("0.4", "0.6")}.get(self.kind, ("0.05", "0.1"))
        material = ET.Element("material", name=name, rgba=fmt(*self.rgb, 1), specular=shiny[0], shininess=shiny[1])
        assets, textures = [material], {}
        if self.texture is not None:
            texture = f"{name}_texture"
            material.set("rgba", "1 1 1 1")
            material.set("texture", texture)
            assets.insert(0, ET.Element("texture", name=texture, type="2d", builtin="flat", width="256",
                                        height="256", rgb1=fmt(*self.rgb)))
            textures[texture] = (self.texture, self.texture_seed, self.rgb)
        geoms = [ET.Element("geom", name=name, type=gtype, size=size, material=name,
                            pos=fmt(u, v, self.height_m / 2), **contact)]
        if self.kind == "screw":
            slot_material = f"{name}_slot"
            assets.append(ET.Element("material", name=slot_material, rgba=fmt(*(0.35 * c for c in self.rgb), 1),
                                     specular="0", shininess="0"))
            width = SCREW_SLOT_WIDTH_FRACTION * hu
            along_u = self.texture_seed % 2 == 0
            half = (0.9 * hu, width / 2) if along_u else (width / 2, 0.9 * hu)
            geoms.append(ET.Element("geom", name=f"{name}_slot", type="box", material=slot_material,
                                    size=fmt(*half, SCREW_SLOT_HEIGHT_M), pos=fmt(u, v, self.height_m), **contact))
        return geoms, assets, textures
