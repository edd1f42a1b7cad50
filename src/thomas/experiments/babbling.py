"""Record a motor-babbling run in the simulated world: commands, marker tracks, ground truth.

:func:`record_babbling` is the robot's babbling as an agent of ``thomas/MotorBabbling-v0``
(:mod:`thomas.envs.babbling`, the one stepping loop): it draws the robot's schedule and
targets (:mod:`thomas.sim.babbling`), steps the env and logs what it sees.  The world holds
the robot (seven markers: six on its links and one on the fingertip, truth ``"self"``), a
second arm babbling on its own independent schedule (four markers, ``"other"``) and three
static distractor markers (``"static"``), filmed by the camera ``eye_wide`` at ``fps``.  In
every frame the markers are found either by

* ``tracking="image"`` (default): the env's ``"rgb"`` observation, segmented by marker
  colour (:class:`thomas.vision.tracking.ColourMarkerTracker`) -- the real pipeline; or
* ``tracking="projected"``: the env's ``"markers"`` observation -- marker centres projected
  into the image plus Gaussian jitter of
  :data:`~thomas.envs.babbling.PROJECTED_JITTER_PX` pixels; markers behind the camera,
  outside the image or hidden are missing.  No rendering: ~100x faster, for large
  evaluations.

Only the robot's own commands are logged as commands.  Output formats (``commands.csv``:
``t,joint,target``; ``tracks.csv``: ``t,feature,x,y``) are those :mod:`thomas.io.tables` reads.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
import pandas as pd

from thomas.sim.babbling import (
    MAX_GAP_S,
    MIN_GAP_S,
    ROBOT_BABBLE_HIGH,
    ROBOT_BABBLE_LOW,
    Babbler,
)
from thomas.selfdetect.recording import Recording
from thomas.selfdetect.schedule import RenewalLaw, UniformGaps
from thomas.sim.world import JOINTS

#: Tracking modes of :func:`record_babbling` and the env observation each one steps with.
TRACKING_OBS_TYPES = {"image": "rgb", "projected": "markers"}
TRACKING_MODES = tuple(TRACKING_OBS_TYPES)
#: The world's babbling law: command gaps uniform on [MIN_GAP_S, MAX_GAP_S] seconds.
WORLD_LAW = UniformGaps(MIN_GAP_S, MAX_GAP_S)
#: In MCAP recordings, store every n-th camera frame (JPEG).
MCAP_IMAGE_EVERY = 3


@dataclass(kw_only=True)
class BabblingRun(Recording):
    """A babbling recording of the MuJoCo world (a :class:`~thomas.selfdetect.recording.Recording`).

    Attributes
    ----------
    commands : DataFrame
        ``t`` (s), ``joint`` (name), ``target`` (rad): one row per motor command of the robot.
    tracks : DataFrame
        ``t`` (s), ``feature`` (marker name), ``x``, ``y`` (pixels): one row per detection.
    law : RenewalLaw
        The law the robot babbled by (:data:`WORLD_LAW` unless ``record_babbling(law=...)``).
    truth : dict of str to str
        Feature -> ``"self"``, ``"other"`` or ``"static"``.
    fps : float
        Frame rate (Hz).
    duration_s : float
        Length of the recording (s).
    seed : int
        Seed the run was drawn with.
    """

    fps: float
    duration_s: float
    seed: int


def redraw_command_times(duration_s: float, rng: np.random.Generator | int, *, min_gap_s: float = MIN_GAP_S,
                         max_gap_s: float = MAX_GAP_S) -> np.ndarray:
    """A fresh command schedule from the law the robot's babbling schedule is drawn from.

    For the schedule-redraw null of self-detection: ``UniformGaps(min_gap_s, max_gap_s).draw``,
    the law :func:`record_babbling` draws by and stores with its recording.

    Returns
    -------
    ndarray, shape (n_commands,)
        Increasing command times in ``(0, duration_s)`` (s).
    """
    return UniformGaps(min_gap_s, max_gap_s).draw(duration_s, np.random.default_rng(rng))


def record_babbling(duration_s: float = 60.0, fps: float = 30.0, seed: int = 0, *, tracking: str = "image",
                    mcap_path: str | os.PathLike | None = None, progress: bool = False,
                    law: RenewalLaw | None = None,
                    babbling: str = "all", frame_hook=None, robot=None) -> BabblingRun:
    """Record ``duration_s`` seconds of motor babbling by stepping ``thomas/MotorBabbling-v0``.

    The robot babbles as an agent of the env: at frame time ``t`` it issues the commands of
    its schedule due by ``t`` (new targets drawn uniformly from its babbling box for all its
    joints, a random subset or one of them, sent as the env's normalised action); the env moves both arms and
    films.  Commands are logged at the frame time they were sent, one row per joint the command
    set (the joints it left alone keep their targets and get no row).  Frame ``k`` is the observation after ``k`` steps, at
    ``t = k / fps``.

    Parameters
    ----------
    duration_s : float
        Recording length (s).
    fps : float
        Camera frame rate (Hz).
    seed : int
        Seeds the robot's schedule, its targets and the env (second arm, tracking jitter):
        independent streams of one :class:`numpy.random.SeedSequence`.
    tracking : {"image", "projected"}
        How markers are found (see the module docstring).
    mcap_path : path, optional
        Also write the run to this MCAP file (commands, tracks, joint states and, with image
        tracking, every :data:`MCAP_IMAGE_EVERY`-th camera frame).
    progress : bool
        Show a rich progress bar.
    law : RenewalLaw, optional
        The law the robot draws its command times by (stored with the run); default the world's
        :data:`WORLD_LAW`, gaps uniform on [0.8, 2.5] s (a commanded move lasts
        :data:`~thomas.sim.babbling.MOVE_DURATION_S`: with shorter gaps a move is cut short).
    babbling : {"all", "subset", "single", "active"}
        Which joints a command sets (:data:`thomas.sim.babbling.BABBLING_DESIGNS`): all five
        (default, the recordings of earlier versions), each with probability
        :data:`~thomas.sim.babbling.SUBSET_JOINT_PROBABILITY`, or one picked uniformly; ``"active"``:
        one, picked from the robot's evidence so far (:class:`thomas.sim.active_babbling.ActiveBabbler`).
    frame_hook : callable, optional
        With image tracking, called every frame as ``frame_hook(t_s, image, rendered, env)``
        (``env`` unwrapped), e.g. a :class:`thomas.experiments.babbling_video.VideoTruthRecorder`.
    robot : RobotModel, optional
        Babble with another body (:func:`thomas.sim.robot_model.load_robot_model`) in place of the
        robot's arm: its hinge joints, its babbling box, markers placed on its links (truth
        ``"self"``, named after its bodies).

    Returns
    -------
    BabblingRun
    """
    if tracking not in TRACKING_MODES:
        raise ValueError(f"unknown tracking {tracking!r}; valid: {list(TRACKING_MODES)}")
    if not fps > 0 or not duration_s > 0:
        raise ValueError(f"fps and duration_s must be positive, got {fps}, {duration_s}")
    import gymnasium as gym

    import thomas.envs  # noqa: F401  (registers the env ids)
    from thomas.vision.tracking import ColourMarkerTracker

    n_frames = int(np.floor(duration_s * fps)) + 1
    extra = {} if robot is None else {"robot": robot}
    env = gym.make("thomas/MotorBabbling-v0", fps=fps, obs_type=TRACKING_OBS_TYPES[tracking],
                   max_episode_steps=max(1, n_frames - 1), **extra)
    world_env = env.unwrapped
    if robot is None:
        low, high, joints = ROBOT_BABBLE_LOW, ROBOT_BABBLE_HIGH, JOINTS
    else:
        low, high, joints = world_env.world.robot.low, world_env.world.robot.high, robot.joints
    markers = world_env.world.markers
    names = [m.name for m in markers]
    tracker = ColourMarkerTracker([(m.name, m.rgb) for m in markers]) if tracking == "image" else None
    schedule_seq, target_seq, env_seq = np.random.SeedSequence(seed).spawn(3)
    robot_start = 0.5 * (low + high)
    law = WORLD_LAW if law is None else law
    if not isinstance(law, RenewalLaw):
        raise ValueError(f"law must be a RenewalLaw (thomas.selfdetect.schedule), got {law!r}")
    command_times = law.draw(duration_s, np.random.default_rng(schedule_seq))
    if babbling == "active":  # the robot picks each joint from its own evidence (thomas.sim.active_babbling)
        from thomas.sim.active_babbling import ActiveBabbler

        babbler = ActiveBabbler(command_times, low, high, np.random.default_rng(target_seq), robot_start,
                                policy_rng=np.random.default_rng(target_seq.spawn(1)[0]), joints=joints)
    else:
        babbler = Babbler(command_times, low, high, np.random.default_rng(target_seq), robot_start,
                          babbling=babbling, joints=joints)
    action = world_env.action_for_targets(robot_start)

    command_rows: list[tuple[float, str, float]] = []
    track_rows: list[tuple[float, str, float, float]] = []
    recorder = None
    if mcap_path is not None:
        from thomas.io.mcap import McapRecorder

        recorder = McapRecorder(mcap_path).__enter__()
    bar = None
    if progress:
        from rich.progress import Progress

        bar = Progress(transient=True)
        bar.start()
        task = bar.add_task("babbling", total=n_frames)
    detections: list[tuple[str, float, float]] = []
    try:
        obs, info = env.reset(seed=int(env_seq.generate_state(1)[0]))
        for frame in range(n_frames):
            t_frame = frame / fps
            if frame > 0:
                t_sent = (frame - 1) / fps
                sent = babbler.update(t_sent)
                if sent:
                    action = world_env.action_for_targets(babbler.move.goal)
                obs, _, _, _, info = env.step(action)
                if info["command"] is not None:
                    issued = [(t_sent, joint, float(target)) for _, joint, target in sent]
                    command_rows.extend(issued)
                    if recorder is not None:
                        for row in issued:
                            recorder.command(*row)
            if tracker is not None:
                if info["rendered"]:  # a still scene keeps the last frame and its detections
                    detections = [(name, d.x, d.y) for name, d in tracker.track(obs).items()]
                if recorder is not None and frame % MCAP_IMAGE_EVERY == 0:
                    recorder.image(t_frame, obs)
                if frame_hook is not None:
                    frame_hook(t_frame, obs, info["rendered"], world_env)
            else:
                pixels = obs["markers_px"]
                detections = [(names[k], pixels[k, 0], pixels[k, 1]) for k in np.flatnonzero(obs["visible"])]
            babbler.observe(t_frame, {name: (x, y) for name, x, y in detections})
            for name, x, y in detections:
                track_rows.append((t_frame, name, float(x), float(y)))
                if recorder is not None:
                    recorder.track(t_frame, name, x, y)
            if recorder is not None:
                recorder.joint_state(t_frame, joints, info["joint_positions"])
            if bar is not None:
                bar.advance(task)
    except BaseException:
        if recorder is not None:
            recorder.__exit__(RuntimeError, None, None)
        raise
    finally:
        if bar is not None:
            bar.stop()
        env.close()
    if recorder is not None:
        recorder.__exit__(None, None, None)
    commands = pd.DataFrame(command_rows, columns=["t", "joint", "target"])
    tracks = pd.DataFrame(track_rows, columns=["t", "feature", "x", "y"])
    truth = {m.name: m.role for m in markers}
    return BabblingRun(commands, tracks, law, truth=truth, fps=float(fps), duration_s=float(duration_s),
                       seed=int(seed))
