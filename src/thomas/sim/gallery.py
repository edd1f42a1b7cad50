"""A gallery of panels: what the robot's eye sees of a family's panels, seed by seed.

:func:`render_panels` renders the parked view of each panel (the observation of the doorbell
env), :func:`plot_panel_grid` lays them out with each seed's counts, and
:func:`thomas.io.atomic.save_figure` writes the figure.  ``thomas panels`` runs the three.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from thomas.errors import InputError
from thomas.sim.panel import PanelSpec

__all__ = ["RenderedPanel", "render_panels", "plot_panel_grid", "parse_seed_range", "MAX_GALLERY_PANELS"]

#: Most panels in one gallery.
MAX_GALLERY_PANELS = 64


@dataclass(frozen=True)
class RenderedPanel:
    """One panel and the (480, 640, 3) uint8 image of it the robot's eye sees (arm parked)."""

    seed: int
    panel: PanelSpec
    image: np.ndarray


def parse_seed_range(text: str, *, option: str = "--seeds") -> list[int]:
    """Seeds from ``"0-11"`` (inclusive), ``"3,5,8"`` or a mix (``"0-3,10"``).

    Raises
    ------
    InputError
        Naming ``option``, for anything else, a negative seed, or more than
        :data:`MAX_GALLERY_PANELS` seeds.
    """
    seeds: list[int] = []
    for part in str(text).split(","):
        part = part.strip()
        low, dash, high = part.partition("-")
        try:
            first = int(low)
            last = int(high) if dash else first
        except ValueError:
            raise InputError(f"{part!r} is not a seed or a range like 0-11", option=option) from None
        if first < 0 or last < first:
            raise InputError(f"{part!r}: seeds are integers >= 0, ranges go up (0-11)", option=option)
        seeds.extend(range(first, last + 1))
        if len(seeds) > MAX_GALLERY_PANELS:
            raise InputError(f"at most {MAX_GALLERY_PANELS} panels per gallery", option=option)
    return seeds


def render_panels(seeds, family: str = "classic") -> list[RenderedPanel]:
    """Render the parked view of the panel of every seed of ``family`` (needs MuJoCo): the
    observation of ``thomas/DoorbellPanel-v0`` for that panel."""
    from thomas.sim.camera import EyeCamera
    from thomas.sim.panel import generate_panel
    from thomas.sim.push import PushController
    from thomas.sim.world import World

    rendered = []
    for seed in seeds:
        panel = generate_panel(int(seed), family)
        world = World(panel=panel)
        camera = EyeCamera(world)
        PushController(world).park()
        rendered.append(RenderedPanel(int(seed), panel, camera.render().copy()))
        camera.close()
    return rendered


def _caption(item: RenderedPanel) -> str:
    panel = item.panel
    parts = [f"seed {item.seed}: {len(panel.buttons)} live"]
    if panel.dead_buttons:
        parts.append(f"{len(panel.dead_buttons)} dead")
    if panel.decorations:
        parts.append(f"{len(panel.decorations)} decorations")
    return ", ".join(parts)


def plot_panel_grid(panels: list[RenderedPanel], *, title: str, columns: int = 4):
    """A matplotlib figure with the panels in rows of ``columns``, each captioned with its counts."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = max(1, int(np.ceil(len(panels) / columns)))
    figure, axes = plt.subplots(rows, columns, figsize=(3.2 * columns, 2.55 * rows + 0.4), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for ax, item in zip(axes.ravel(), panels):
        ax.imshow(item.image)
        ax.set_title(_caption(item), fontsize=8)
    figure.suptitle(title, fontsize=11)
    figure.tight_layout()
    return figure
