"""``thomas/DoorbellPanel-v0``: push a doorbell panel and listen for the buzzer.

Observation: the (480, 640, 3) uint8 image of the robot's eye camera with the arm parked out
of view -- the view on which the learner computes patch features.  Nothing in the scene
changes between pushes (every push ends with the arm parked and the caps back at rest), so
the image is rendered once per panel and cached; each call returns a fresh copy of it.

Action: a behaviour vector ``b = (waist, lift, reach, depth)`` in ``[-1, 1]^4``
(:mod:`thomas.sim.push`): a normalised pre-press joint configuration in front of the panel
and a push depth.  The learner gets no kinematic model.  An action outside the space raises
ValueError.

Each ``step`` is one push (about 0.5-0.7 s of simulated time).  ``info``:

``press_location_px``
    (x, y) of the fingertip marker tracked in the image rendered at the moment of deepest
    press, or None where it is not visible.
``press_location_true_px``
    Projection of the fingertip marker's centre at that moment (ground truth).
``audio``, ``audio_rate_hz``
    The microphone signal of the push (1-D float32) and its sample rate (Hz).
``buzzer_detected``
    The acoustic detector's verdict on ``audio`` (the robot's outcome; also the reward).
``buzzer_true``, ``pressed_button``, ``cap_max_displacement_m``
    Physics ground truth for evaluation only (index of the button that rang, or -1).
``audio_events``
    The detector's events: list of (onset_s, offset_s, peak_hz).
``audio_track_px``
    (n, 2) image positions of the fingertip during the detected events, one every
    :data:`TRACK_PERIOD_S` of each event: the projection of its marker, shifted by the tracker's
    error at the deepest press so that the track passes through ``press_location_px`` (empty
    when nothing was heard or the fingertip was not seen).  The prior work's labels are built
    from it (:mod:`thomas.buttons.labels`).
``contact_part``, ``contact_location_px``
    Which part of the finger touched the cap pressed deepest (``"tip"``, ``"pad"``, ``"side"``,
    ``"knuckle"`` or ``"none"``; :mod:`thomas.sim.push`) and the projection of that contact
    point into the image (None for ``"none"``), beside the tracked ``press_location_px``.
``press_frame``
    The (480, 640, 3) uint8 image rendered at the moment of deepest press (the frame the
    fingertip was tracked in).

With ``mcap_path`` the env records every push to MCAP (:mod:`thomas.io.mcap`) on a time
line of consecutive pushes: the pre-press joint targets on ``/thomas/commands``, the joint
state and the tracked fingertip at the deepest press, the press frame, and an
``/thomas/audio_events`` message per push (detected events, the verdict and the ground
truth).  The file is complete once the env is closed.

Ground-truth masks for evaluation: :meth:`DoorbellPanelEnv.functional_mask` (pixels of live caps
visible in the observation), :meth:`DoorbellPanelEnv.button_mask` (live caps and housings) and
:meth:`DoorbellPanelEnv.board_mask` (the panel's front: board, housings, caps, look-alikes).  The physics truth
of every patch (does a press there ring, is it a look-alike, is it reachable) is
:func:`thomas.buttons.truth.patch_truth`.
The episode never terminates; pass ``max_episode_steps`` to ``gymnasium.make`` to truncate.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from thomas.sim.audio import AUDIO_RATE_HZ, BuzzerDetector, synthesize_push_audio
from thomas.sim.camera import FRAME_PERIOD_S, IMAGE_HEIGHT, IMAGE_WIDTH, EyeCamera
from thomas.sim.panel import PanelSpec, generate_panel
from thomas.sim.push import BEHAVIOUR_DIM, BEHAVIOUR_NAMES, PushController
from thomas.sim.world import World
from thomas.vision.tracking import ColourMarkerTracker

#: Tolerance on the action bounds (float32 round-off of a value on the boundary).
ACTION_TOLERANCE = 1e-6
#: Sampling period (s) of the fingertip's track during an auditory event: a camera frame.
TRACK_PERIOD_S = FRAME_PERIOD_S


class DoorbellPanelEnv(gym.Env):
    """Push behaviours against a doorbell panel (see the module docstring).

    Parameters
    ----------
    panel_seed : int
        Seed of the generated panel (:func:`thomas.sim.panel.generate_panel`); a different
        seed gives a *novel* panel.  Ignored when ``panel`` is given.
    panel_family : str
        Which panel family the seed is drawn from
        (:func:`thomas.sim.panel.available_panel_families`; ``"classic"`` by default).
    panel : PanelSpec, optional
        An explicit panel (validated).
    render_mode : {"rgb_array", None}
        ``render()`` returns the last frame rendered: the press frame after a step, the
        parked view after reset.
    detector : BuzzerDetector, optional
        The acoustic event detector (default parameters otherwise).
    mcap_path : path, optional
        Record the pushes to this MCAP file (written on :meth:`close`).
    contacts : {"tip", "any"}
        Which parts of the finger the pushes may touch with (:data:`thomas.sim.push.CONTACT_MODES`):
        the level finger's tip (default) or, with a tilted approach, its pad, side or knuckle too.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(self, panel_seed: int = 0, panel: PanelSpec | None = None, render_mode: str | None = None,
                 detector: BuzzerDetector | None = None, mcap_path=None, panel_family: str = "classic",
                 contacts: str = "tip") -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array' (headless), got {render_mode!r}")
        self.render_mode = render_mode
        self.panel_family = panel_family
        self.panel = (panel.validate() if panel is not None else generate_panel(int(panel_seed), panel_family))
        self.world = World(panel=self.panel)
        self.camera = EyeCamera(self.world, "eye")
        self.controller = PushController(self.world, contacts=contacts)
        self.detector = detector or BuzzerDetector()
        fingertip = self.world.markers[self.world.fingertip_marker_index]
        self.tracker = ColourMarkerTracker({fingertip.name: fingertip.rgb})
        self.buzzer_hz = np.array([b.buzzer_hz for b in self.panel.buttons])
        self.observation_space = spaces.Box(0, 255, (IMAGE_HEIGHT, IMAGE_WIDTH, 3), np.uint8)
        self.action_space = spaces.Box(-1.0, 1.0, (BEHAVIOUR_DIM,), np.float32)
        self._parked_image: np.ndarray | None = None
        self._last_frame: np.ndarray | None = None
        self._masks: dict[str, np.ndarray] = {}
        self._recorder = None
        if mcap_path is not None:
            from thomas.io.mcap import McapRecorder

            self._recorder = McapRecorder(mcap_path).__enter__()
        self._clock_s = 0.0

    # --- observation ---------------------------------------------------------------------------
    def _parked_view(self) -> np.ndarray:
        if self._parked_image is None:
            self.controller.park()
            image = self.camera.render()
            image.setflags(write=False)
            self._parked_image = image
        return self._parked_image

    def functional_mask(self) -> np.ndarray:
        """(480, 640) bool: pixels of pressable caps visible in the observation."""
        return self._mask("functional")

    def button_mask(self) -> np.ndarray:
        """(480, 640) bool: pixels of caps or housings visible in the observation."""
        return self._mask("button")

    def board_mask(self) -> np.ndarray:
        """(480, 640) bool: pixels of the panel's front -- board, housings, caps, look-alikes -- visible in
        the observation."""
        return self._mask("board")

    def _mask(self, kind: str) -> np.ndarray:
        if not self._masks:
            self.controller.park()
            ids = self.camera.segmentation()
            caps = np.isin(ids, self.world.cap_geom_ids)
            buttons = caps | np.isin(ids, self.world.housing_geom_ids)
            board = np.isin(ids, self.world.panel_geom_ids)  # board, buttons and look-alikes
            self._masks = {"functional": caps, "button": buttons, "board": board}
            for mask in self._masks.values():
                mask.setflags(write=False)
        return self._masks[kind]

    def set_light_level(self, level: float) -> None:
        """Dim the room to ``level`` (0 = dark, 1 = as built; :meth:`World.set_light_level`); the
        next observation is rendered under it. The emissive fingertip marker stays visible, and the
        truth masks and physics are unchanged."""
        self.world.set_light_level(level)
        self._parked_image = None
        self._last_frame = None

    # --- gymnasium API -------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.controller.park()
        self._last_frame = self._parked_view()
        return self._parked_image.copy(), {"panel_buttons": len(self.panel.buttons)}

    def validate_behaviour(self, action) -> np.ndarray:
        """Return ``action`` as a float64 (4,) array or raise ValueError saying what is wrong."""
        b = np.asarray(action, dtype=float)
        if b.shape != (BEHAVIOUR_DIM,):
            raise ValueError(f"behaviour vector must have shape ({BEHAVIOUR_DIM},), got {b.shape}")
        if not np.all(np.isfinite(b)):
            raise ValueError(f"behaviour vector must be finite, got {b}")
        outside = np.flatnonzero(np.abs(b) > 1.0 + ACTION_TOLERANCE)
        if outside.size:
            k = int(outside[0])
            raise ValueError(
                f"behaviour vector outside the action space [-1, 1]^{BEHAVIOUR_DIM}: component {k} "
                f"= {b[k]:.6g} (components: {', '.join(BEHAVIOUR_NAMES)})"
            )
        return np.clip(b, -1.0, 1.0)

    def step(self, action):
        b = self.validate_behaviour(action)
        self._parked_view()
        trace = self.controller.push(b)
        # Render the moment of deepest press, track the fingertip, then park again.
        self.world.set_configuration(trace.deepest_qpos)
        frame = self.camera.render()
        true_px, _ = self.camera.project(self.world.fingertip_marker_position_m()[None, :])
        found = self.tracker.track(frame).get("fingertip")
        contact_px = None
        if trace.contact_part != "none":
            pixel, _ = self.camera.project(trace.contact_point_m[None, :])
            contact_px = (float(pixel[0, 0]), float(pixel[0, 1]))
        self.controller.park()
        self._last_frame = frame
        audio = synthesize_push_audio(trace.ringing, self.buzzer_hz, trace.joint_speed_rad_s,
                                      trace.dt_s, self.np_random)
        events = self.detector.events(audio)
        detected = bool(events)
        info = {
            "press_location_px": None if found is None else (found.x, found.y),
            "press_location_true_px": (float(true_px[0, 0]), float(true_px[0, 1])),
            "fingertip_m": trace.deepest_fingertip_m,
            "audio": audio,
            "audio_rate_hz": AUDIO_RATE_HZ,
            "audio_events": [(e.onset_s, e.offset_s, e.peak_hz) for e in events],
            "buzzer_detected": detected,
            "buzzer_true": trace.buzzer_true,
            "pressed_button": trace.pressed_button,
            "cap_max_displacement_m": trace.cap_displacement_m.max(axis=0) if trace.cap_displacement_m.size
            else np.zeros(0),
            "push_duration_s": trace.duration_s,
            "audio_track_px": self._event_track(trace, events, found, true_px[0]),
            "contact_part": trace.contact_part,
            "contact_location_px": contact_px,
            "press_frame": frame,
        }
        if self._recorder is not None:
            self._record(trace, b, frame, found, events, info)
        self._clock_s += trace.duration_s
        return self._parked_image.copy(), float(detected), False, False, info

    def _event_track(self, trace, events, found, true_px) -> np.ndarray:
        """(n, 2) image positions of the fingertip during the detected events (``info``)."""
        if found is None or not events:
            return np.zeros((0, 2))
        every = max(1, int(round(TRACK_PERIOD_S / trace.dt_s)))
        steps = np.concatenate([np.arange(int(np.ceil(max(e.onset_s, 0.0) / trace.dt_s)),
                                          int(np.floor(e.offset_s / trace.dt_s)) + 1, every) for e in events])
        steps = steps[steps < len(trace.fingertip_marker_m)]
        pixels, _ = self.camera.project(trace.fingertip_marker_m[steps])
        return pixels + (np.array([found.x, found.y]) - true_px)

    def _record(self, trace, behaviour, frame, found, events, info) -> None:
        from thomas.sim.world import JOINTS

        recorder, start = self._recorder, self._clock_s
        for joint, target in zip(JOINTS, self.controller.pre_press_config(behaviour)):
            recorder.command(start, joint, float(target))
        deepest_t = start + trace.deepest_step * trace.dt_s
        robot_qpos = trace.deepest_qpos[self.world.robot_addresses[0]]
        recorder.joint_state(deepest_t, JOINTS, robot_qpos)
        if found is not None:
            recorder.track(deepest_t, "fingertip", found.x, found.y)
        recorder.image(deepest_t, frame)
        recorder.audio_event(
            start + trace.duration_s,
            push_start_s=start,
            events=[{"onset_s": start + e.onset_s, "offset_s": start + e.offset_s, "peak_hz": e.peak_hz}
                    for e in events],
            detected=bool(info["buzzer_detected"]),
            buzzer_true=bool(info["buzzer_true"]),
            pressed_button=int(info["pressed_button"]),
        )

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return self._parked_view() if self._last_frame is None else self._last_frame

    def close(self) -> None:
        if self._recorder is not None:
            self._recorder.__exit__(None, None, None)
            self._recorder = None
        self.camera.close()
