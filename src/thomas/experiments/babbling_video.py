"""Film a babbling run: the camera's video and, from segmentation rendering, which pixels are whose arm.

:class:`VideoTruthRecorder` is handed to :func:`thomas.experiments.babbling.record_babbling` as its
``frame_hook``: every frame it appends the camera image to ``video.mp4`` (H.264 through the
``video`` extra, imageio-ffmpeg) and, for frames rendered anew, renders MuJoCo's segmentation of
the same camera (:meth:`thomas.sim.camera.EyeCamera.segmentation`) and counts, per pixel, the
frames in which it shows the robot's arm and the other arm.  ``truth.npz`` holds

* ``self_share``, ``other_share``: float64 arrays of shape (H, W), the fraction of frames in
  which each pixel shows a moving link of the robot's arm / of the other arm (every body below
  the arm's first joint, markers included; the fixed base plates are neither);
* ``fps`` and ``n_frames``.

Frames kept by the env's stillness rule (nothing moved) reuse the last segmentation, as they
reuse the last image.  Memory is two (H, W) counters, whatever the length of the run.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from thomas.io.atomic import atomic_path
from thomas.sim.markers import OTHER_PREFIX
from thomas.sim.world import JOINTS

#: File names written beside ``commands.csv``.
VIDEO_FILE = "video.mp4"
TRUTH_FILE = "truth.npz"
#: x264 constant rate factor of the recorded video (lower = better; 23 is ffmpeg's default).
VIDEO_CRF = 20
#: Pixel codes of :func:`geom_owner`.
NOBODY, OURS, OTHERS = 0, 1, 2


def geom_owner(model, first_joint: str = JOINTS[0]) -> np.ndarray:
    """Which arm each geom belongs to: :data:`OURS`, :data:`OTHERS` or :data:`NOBODY`.

    A geom belongs to an arm when its body is the body of the arm's first joint
    (``first_joint`` for ours, ``other_`` + ``JOINTS[0]`` for the other arm) or below it in the
    kinematic tree.

    Parameters
    ----------
    model : mujoco.MjModel
    first_joint : str
        Our arm's first joint (another body's: :attr:`thomas.sim.world.World.robot_joints`).

    Returns
    -------
    ndarray of int8, shape (ngeom,)
    """
    import mujoco

    roots = {}
    for code, name in ((OURS, first_joint), (OTHERS, OTHER_PREFIX + JOINTS[0])):
        joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if joint >= 0:
            roots[int(model.jnt_bodyid[joint])] = code
    body_owner = np.full(model.nbody, NOBODY, dtype=np.int8)
    for body in range(model.nbody):  # parents come before children in MuJoCo's body order
        parent = int(model.body_parentid[body])
        body_owner[body] = roots.get(body, body_owner[parent] if body > 0 else NOBODY)
    return body_owner[model.geom_bodyid]


class VideoTruthRecorder:
    """Write ``video.mp4`` and ``truth.npz`` of a babbling run, one frame at a time.

    Parameters
    ----------
    folder : path
        Output folder (exists).
    fps : float
        Frame rate of the run (Hz); the video's frame ``k`` is at ``k / fps`` s, the time base of
        the run's ``commands.csv``.

    Notes
    -----
    Use as a context manager; the files appear (atomically) only when the run completes.
    """

    def __init__(self, folder: str | os.PathLike, fps: float) -> None:
        self.folder = Path(folder)
        self.fps = float(fps)
        self._writer = None
        self._video_context = None
        self._owner = None
        self._labels = None
        self._self_count = self._other_count = None
        self.n_frames = 0

    def __enter__(self) -> "VideoTruthRecorder":
        return self

    def __call__(self, t_s: float, image: np.ndarray, rendered: bool, babbling) -> None:
        """Record one frame: ``image`` (H, W, 3) uint8 from ``babbling`` (the unwrapped env)."""
        if self._writer is None:
            self._open(image, babbling)
        self._writer.send(np.ascontiguousarray(image))
        if rendered or self._labels is None:
            ids = babbling.camera.segmentation()
            self._labels = np.where(ids >= 0, self._owner[np.maximum(ids, 0)], NOBODY)
        self._self_count += self._labels == OURS
        self._other_count += self._labels == OTHERS
        self.n_frames += 1

    def _open(self, image: np.ndarray, babbling) -> None:
        import imageio_ffmpeg

        height, width = image.shape[:2]
        self._video_context = atomic_path(self.folder / VIDEO_FILE, keep_suffix=True)
        video_path = self._video_context.__enter__()
        self._writer = imageio_ffmpeg.write_frames(
            str(video_path), (width, height), fps=self.fps, codec="libx264", quality=None,
            macro_block_size=1, output_params=["-crf", str(VIDEO_CRF), "-preset", "veryfast"],
            ffmpeg_log_level="error")
        self._writer.send(None)
        self._owner = geom_owner(babbling.world.model, babbling.world.robot_joints[0])
        self._self_count = np.zeros((height, width), dtype=np.int64)
        self._other_count = np.zeros((height, width), dtype=np.int64)

    def __exit__(self, kind, value, traceback) -> None:
        if self._writer is None:
            return
        try:
            self._writer.close()
        finally:
            self._video_context.__exit__(kind, value, traceback)
        if kind is None:
            n = max(self.n_frames, 1)
            with atomic_path(self.folder / TRUTH_FILE, keep_suffix=True) as path:
                np.savez_compressed(path, self_share=self._self_count / n, other_share=self._other_count / n,
                                    fps=self.fps, n_frames=self.n_frames)
