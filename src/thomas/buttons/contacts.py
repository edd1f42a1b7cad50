"""Presses made with other parts of the finger (seed, Fig. 7): the per-push contact columns and
the press frames a run keeps for the figure.

With ``ButtonsConfig.contacts = "any"`` the finger approaches tilted (:mod:`thomas.sim.push`) and
may ring a button with its pad, side or knuckle while the tracked point -- the fingertip's
marker -- is elsewhere.  Every push row records ``contact_part`` and ``contact_x``,
``contact_y`` (the contact point's image position, beside the tracked ``observed_x``,
``observed_y``); :class:`ContactFrames` keeps crops of the first frames of training presses that
rang with a part other than the tip.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ContactFrames", "contact_columns", "OFF_TIP_PARTS", "N_CONTACT_FRAMES", "CONTACT_CROP_PX"]

OFF_TIP_PARTS = ("pad", "side", "knuckle")
"""Finger parts other than the tip (:data:`thomas.sim.push.CONTACT_PARTS` less tip and none)."""
N_CONTACT_FRAMES = 6
"""Press frames kept per run for Fig. 7."""
CONTACT_CROP_PX = 160
"""Side of the square crop kept of each frame (pixels), centred between the tracked and the
contact point."""


def contact_columns(info: dict) -> dict:
    """The push row's ``contact_part``, ``contact_x``, ``contact_y`` from an env step's ``info``
    (``""`` and NaN where the env does not report contacts; NaN for ``"none"``)."""
    location = info.get("contact_location_px")
    x, y = (np.nan, np.nan) if location is None else (float(location[0]), float(location[1]))
    return {"contact_part": str(info.get("contact_part", "")), "contact_x": x, "contact_y": y}


class ContactFrames:
    """Crops of the first :data:`N_CONTACT_FRAMES` training press frames that rang (physics truth)
    with a part other than the tip and whose fingertip was tracked."""

    def __init__(self) -> None:
        self.frames: list[np.ndarray] = []
        self.origins: list[tuple[int, int]] = []
        self.pushes: list[int] = []

    def add(self, push: int, info: dict) -> None:
        """Keep the press frame of training push ``push`` (1-based) if it qualifies."""
        frame, tracked, contact = info.get("press_frame"), info.get("press_location_px"), \
            info.get("contact_location_px")
        if (len(self.frames) >= N_CONTACT_FRAMES or frame is None or tracked is None or contact is None
                or not info.get("buzzer_true", False) or info.get("contact_part") not in OFF_TIP_PARTS):
            return
        frame = np.asarray(frame, dtype=np.uint8)
        height, width = frame.shape[:2]
        size = min(CONTACT_CROP_PX, height, width)
        centre = (np.asarray(tracked, float) + np.asarray(contact, float)) / 2.0
        x0 = int(np.clip(round(centre[0] - size / 2), 0, width - size))
        y0 = int(np.clip(round(centre[1] - size / 2), 0, height - size))
        self.frames.append(frame[y0:y0 + size, x0:x0 + size].copy())
        self.origins.append((x0, y0))
        self.pushes.append(int(push))

    def arrays(self) -> dict[str, np.ndarray]:
        """``contact_frames`` (n, S, S, 3) uint8, ``contact_frame_origins`` (n, 2) (x, y) of each
        crop's corner in the image, ``contact_frame_pushes`` (n,) their training push numbers
        (the ``training_pushes`` of their rows)."""
        size = CONTACT_CROP_PX
        return {"contact_frames": np.array(self.frames, dtype=np.uint8).reshape(-1, *(
                    self.frames[0].shape if self.frames else (size, size, 3))),
                "contact_frame_origins": np.array(self.origins, dtype=np.int64).reshape(-1, 2),
                "contact_frame_pushes": np.array(self.pushes, dtype=np.int64)}
