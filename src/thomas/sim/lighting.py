"""The room's key light, as a panel spec may set it: position, direction, intensity, shadows.

``sim/assets/room.xml`` lights the scene with a headlight (ambient 0.25 + diffuse 0.25) and a
ceiling light (diffuse 0.4).  The colour markers are emissive with colour value 0.5, so their
rendered colour is ``rgb * (1 + light)``; as long as the lights sum to at most 0.9 it never
clips and the tracker's hue rule holds.  A :class:`LightSpec` replaces the ceiling light and
therefore keeps its diffuse level at or below :data:`MAX_KEY_DIFFUSE`.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

__all__ = ["LightSpec", "MAX_KEY_DIFFUSE", "MIN_KEY_DIFFUSE", "apply_light"]

#: Diffuse level range of the key light (its default, the ceiling light's, is the maximum).
MIN_KEY_DIFFUSE, MAX_KEY_DIFFUSE = 0.1, 0.4
#: Name of the light in ``room.xml`` that a LightSpec replaces.
KEY_LIGHT = "ceiling"


@dataclass(frozen=True)
class LightSpec:
    """The key light.

    Attributes
    ----------
    pos_m : (float, float, float)
        World position (m).
    direction : (float, float, float)
        Direction it shines in (world frame, any length > 0).
    diffuse : float
        Diffuse intensity (grey), in [:data:`MIN_KEY_DIFFUSE`, :data:`MAX_KEY_DIFFUSE`].
    castshadow : bool
        Whether it casts shadows (buttons and plates shade the board).
    """

    pos_m: tuple[float, float, float]
    direction: tuple[float, float, float]
    diffuse: float
    castshadow: bool = True

    def problems(self) -> list[str]:
        """What is wrong with the spec, in words (empty when valid)."""
        found = []
        if len(self.pos_m) != 3 or not all(math.isfinite(float(c)) for c in self.pos_m):
            found.append(f"light pos_m must be three finite numbers, got {self.pos_m!r}")
        if len(self.direction) != 3 or not all(math.isfinite(float(c)) for c in self.direction) \
                or math.hypot(*self.direction) == 0:
            found.append(f"light direction must be a non-zero 3-vector, got {self.direction!r}")
        if not MIN_KEY_DIFFUSE <= self.diffuse <= MAX_KEY_DIFFUSE:
            found.append(f"light diffuse must be in [{MIN_KEY_DIFFUSE}, {MAX_KEY_DIFFUSE}] (the emissive "
                         f"markers must not clip), got {self.diffuse}")
        return found


def apply_light(room: ET.Element, light: LightSpec) -> None:
    """Set the key light of a parsed ``room.xml`` to ``light`` (in place)."""
    element = next(e for e in room.iter("light") if e.get("name") == KEY_LIGHT)
    element.set("pos", " ".join(f"{c:.6g}" for c in light.pos_m))
    element.set("dir", " ".join(f"{c:.6g}" for c in light.direction))
    element.set("diffuse", " ".join([f"{light.diffuse:.6g}"] * 3))
    element.set("castshadow", "true" if light.castshadow else "false")
