"""Colour markers: names, roles and the palette that makes them separable by hue.

Every marker has its own hue, spaced evenly around the colour wheel, at full saturation
and value ``MARKER_VALUE``.  Markers are emissive (see ``assets/room.xml``) so the rendered
colour is ``rgb * (1 + light)`` with ``light <= 0.9``: the hue and saturation survive any
pose, shadow or shading, and no non-marker surface of the world is allowed a saturation
above :data:`MAX_SURFACE_SATURATION` (panel specs are validated against it).

Roles (the ground truth of self-detection):

* ``"self"``   -- on the robot's own arm (six link markers and the fingertip),
* ``"other"``  -- on the second, independently babbling arm,
* ``"static"`` -- distractors fixed to the world.
"""

from __future__ import annotations

import colorsys
from dataclasses import dataclass

import numpy as np

#: rgb value (max channel) of a marker's base colour, before lighting; <= 1 / (1 + 0.9).
MARKER_VALUE = 0.5
#: Highest saturation any non-marker surface may have (markers have 1.0).
MAX_SURFACE_SATURATION = 0.6

#: Names of the robot's markers, base to tip (geom ``marker_<name>`` in ``assets/arm.xml``).
ROBOT_MARKERS = (
    "turret",
    "upper_arm_low",
    "upper_arm_high",
    "forearm_near",
    "forearm_far",
    "wrist",
    "fingertip",
)
#: Markers of the arm model that the second arm keeps (the others are removed from it).
OTHER_ARM_MARKERS = ("upper_arm_high", "forearm_far", "wrist", "fingertip")
#: Prefix of every name of the second arm.
OTHER_PREFIX = "other_"
#: Static distractor markers: name -> world position (m).
STATIC_MARKERS = {
    "static_wall_left": (1.185, 0.30, 0.30),
    "static_wall_right": (1.185, -0.40, 0.22),
    "static_floor": (0.40, 0.38, 0.014),
}


@dataclass(frozen=True)
class Marker:
    """One colour marker.

    Attributes
    ----------
    name : str
        Feature name used in tracks (``"fingertip"``, ``"other_wrist"``, ``"static_floor"``).
    role : str
        ``"self"``, ``"other"`` or ``"static"``.
    rgb : tuple of float
        Base colour in [0, 1] (before lighting); its hue identifies the marker.
    geom : str
        Name of the MuJoCo geom that draws it.
    """

    name: str
    role: str
    rgb: tuple[float, float, float]
    geom: str

    @property
    def hue_deg(self) -> float:
        """Hue of the marker colour in degrees [0, 360)."""
        return float(colorsys.rgb_to_hsv(*self.rgb)[0] * 360.0)


def marker_set(*, second_arm: bool, static: bool,
               robot_markers: tuple[str, ...] = ROBOT_MARKERS) -> tuple[Marker, ...]:
    """The markers of a world, each with its own evenly spaced hue.

    Parameters
    ----------
    second_arm, static : bool
        Whether the world contains the second arm / the static distractors.
    robot_markers : tuple of str
        Names of the robot's markers (geoms ``marker_<name>``): those of its own arm, or those
        placed on another body (:mod:`thomas.sim.robot_model`).

    Returns
    -------
    tuple of Marker
        Robot markers first, then the second arm's, then the static ones.  The robot's hues
        do not depend on the flags (a tracker built for one world finds the robot in all).
    """
    entries = [(name, "self", f"marker_{name}") for name in robot_markers]
    entries += [(OTHER_PREFIX + n, "other", f"{OTHER_PREFIX}marker_{n}") for n in OTHER_ARM_MARKERS]
    entries += [(name, "static", f"marker_{name}") for name in STATIC_MARKERS]
    n_hues = len(entries)
    # Interleave hues so that neighbours on the arm are far apart on the colour wheel.
    order = np.argsort([(i * 5) % n_hues for i in range(n_hues)], kind="stable")
    hue_of = {int(k): float(rank) / n_hues for rank, k in enumerate(order)}
    markers = []
    for index, (name, role, geom) in enumerate(entries):
        if role == "other" and not second_arm or role == "static" and not static:
            continue
        rgb = colorsys.hsv_to_rgb(hue_of[index], 1.0, MARKER_VALUE)
        markers.append(Marker(name, role, tuple(float(c) for c in rgb), geom))
    return tuple(markers)
