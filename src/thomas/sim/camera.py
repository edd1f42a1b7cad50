"""The robot's fixed eye camera: rendering (lazily, cached) and pinhole projection.

Rendering uses :class:`mujoco.Renderer` on the backend chosen by ``MUJOCO_GL`` (``egl`` for
headless machines).  If no OpenGL context can be made, :class:`RenderContextError` says which
backend was tried and which others were probed in a subprocess (a backend cannot be
switched inside a process once OpenGL is loaded).

:meth:`EyeCamera.project` maps world points to pixel coordinates with the same convention
as the tracker: ``x`` to the right, ``y`` down, in pixels, the centre of pixel (row r,
column c) at ``(c + 0.5, r + 0.5)``.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np

#: Image size of the eye camera (pixels).
IMAGE_WIDTH, IMAGE_HEIGHT = 640, 480
#: Name of the camera in ``assets/room.xml``.
EYE_CAMERA = "eye"
#: Time between two frames of the eye camera (s): 30 Hz.
FRAME_PERIOD_S = 1.0 / 30.0
#: Line-of-sight test of :meth:`EyeCamera.markers_in_sight`: ray offsets (in marker radii, image
#: right/up), how many rays must be clear, and the slack on the hit distance (m).
RAY_OFFSETS = ((0.0, 0.0), (0.7, 0.0), (-0.7, 0.0), (0.0, 0.7), (0.0, -0.7))
MIN_CLEAR_RAYS = 2
RAY_TOLERANCE_M = 0.002
#: Per geom group, whether the line-of-sight rays can hit it (1) or pass through (0): markers
#: (group 1) and groups 4-5 do not block.
RAY_GEOM_GROUPS = (1, 0, 1, 1, 0, 0)
#: Backends probed when making a context fails.
GL_BACKENDS = ("egl", "osmesa", "glfw")
_PROBE_TIMEOUT_S = 30


class RenderContextError(RuntimeError):
    """No OpenGL context could be created for rendering."""


def _probe_backend(backend: str) -> str:
    code = "import mujoco; c = mujoco.GLContext(16, 16); c.make_current(); c.free()"
    env = dict(os.environ, MUJOCO_GL=backend)
    if backend == "osmesa":
        env["PYOPENGL_PLATFORM"] = "osmesa"
    elif backend == "egl":
        env["PYOPENGL_PLATFORM"] = "egl"
    try:
        result = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                                text=True, timeout=_PROBE_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        return "timed out"
    if result.returncode == 0:
        return "works"
    lines = (result.stderr or result.stdout).strip().splitlines()
    return f"fails ({lines[-1] if lines else 'exit code ' + str(result.returncode)})"


def make_renderer(model, height: int = IMAGE_HEIGHT, width: int = IMAGE_WIDTH):
    """Create a :class:`mujoco.Renderer`, or raise :class:`RenderContextError` with diagnostics.

    Parameters
    ----------
    model : mujoco.MjModel
        The model to render.
    height, width : int
        Image size (pixels); the model's offscreen buffer must be at least this big.

    Raises
    ------
    RenderContextError
        Naming the ``MUJOCO_GL`` value that was tried, its error, and for every other backend
        in :data:`GL_BACKENDS` whether it works (so the message says what to set).
    """
    import mujoco

    try:
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as error:  # noqa: BLE001 - every failure of context creation is reported
        tried = os.environ.get("MUJOCO_GL", "") or "(unset: mujoco's default, glfw)"
        probes = [f"MUJOCO_GL={b}: {_probe_backend(b)}" for b in GL_BACKENDS if b != tried]
        raise RenderContextError(
            f"could not create an OpenGL context to render with MUJOCO_GL={tried}: "
            f"{type(error).__name__}: {error}. Probed other backends in a subprocess: "
            + "; ".join(probes)
            + ". Set MUJOCO_GL to one that works (egl for headless GPUs/Mesa, osmesa for pure "
            "software) before importing mujoco."
        ) from error


class EyeCamera:
    """Renderer and projection for the robot's fixed eye camera.

    Parameters
    ----------
    world : thomas.sim.world.World
        The world to look at.
    camera : str
        Camera name in the model.
    """

    def __init__(self, world, camera: str = EYE_CAMERA) -> None:
        import mujoco

        self._mujoco = mujoco
        self.world = world
        self.camera = camera
        self.camera_id = mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if self.camera_id < 0:
            raise KeyError(f"no camera named {camera!r}")
        self.width, self.height = IMAGE_WIDTH, IMAGE_HEIGHT
        self._renderer = None
        self._segmenter = None
        self.n_renders = 0

    @property
    def renderer(self):
        if self._renderer is None:
            self._renderer = make_renderer(self.world.model, self.height, self.width)
        return self._renderer

    def render(self) -> np.ndarray:
        """Render the current state: (480, 640, 3) uint8 RGB, row 0 at the top."""
        renderer = self.renderer
        renderer.update_scene(self.world.data, camera=self.camera)
        self.n_renders += 1
        return renderer.render()

    def segmentation(self) -> np.ndarray:
        """(480, 640) int geom id seen at each pixel (-1 for background)."""
        if self._segmenter is None:
            self._segmenter = make_renderer(self.world.model, self.height, self.width)
            self._segmenter.enable_segmentation_rendering()
        self._segmenter.update_scene(self.world.data, camera=self.camera)
        ids = self._segmenter.render()
        geom_type = int(self._mujoco.mjtObj.mjOBJ_GEOM)
        return np.where(ids[..., 1] == geom_type, ids[..., 0], -1)

    @property
    def focal_px(self) -> float:
        """Focal length (pixels) from the camera's vertical field of view."""
        fovy = np.deg2rad(self.world.model.cam_fovy[self.camera_id])
        return 0.5 * self.height / np.tan(0.5 * fovy)

    def project(self, points_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Project world points into the image.

        Parameters
        ----------
        points_m : array, shape (n, 3)
            World coordinates (m).

        Returns
        -------
        pixels : ndarray, shape (n, 2)
            (x, y) pixel coordinates (x right, y down); NaN behind the camera.
        depth_m : ndarray, shape (n,)
            Distance along the viewing axis (m); <= 0 behind the camera.
        """
        points = np.atleast_2d(np.asarray(points_m, dtype=float))
        position = self.world.data.cam_xpos[self.camera_id]
        rotation = self.world.data.cam_xmat[self.camera_id].reshape(3, 3)
        local = (points - position) @ rotation  # camera frame: x right, y up, looking along -z
        depth = -local[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            x = 0.5 * self.width + self.focal_px * local[:, 0] / depth
            y = 0.5 * self.height - self.focal_px * local[:, 1] / depth
        pixels = np.stack([x, y], axis=1)
        pixels[depth <= 0] = np.nan
        return pixels, depth

    def in_image(self, pixels: np.ndarray) -> np.ndarray:
        """(n,) bool: which (x, y) pixel positions of shape (n, 2) fall inside the image (NaN: no)."""
        x, y = pixels[:, 0], pixels[:, 1]
        with np.errstate(invalid="ignore"):
            return (x >= 0) & (x < self.width) & (y >= 0) & (y < self.height)

    def markers_in_sight(self, positions_m: np.ndarray, radii_m: np.ndarray) -> np.ndarray:
        """Whether enough of each marker sphere is in the camera's line of sight.

        Casts :data:`RAY_OFFSETS` rays per marker (through its centre and four points on a
        ring of 0.7 radii around it, in the image plane) in one :func:`mujoco.mj_multiRay`
        call; markers themselves do not block.  A marker counts as in sight when at least
        :data:`MIN_CLEAR_RAYS` of its rays reach its depth unobstructed.

        Parameters
        ----------
        positions_m : array, shape (n, 3)
            Marker centres (m, world frame).
        radii_m : array, shape (n,)
            Marker radii (m).

        Returns
        -------
        ndarray of bool, shape (n,)
        """
        mujoco = self._mujoco
        positions = np.atleast_2d(np.asarray(positions_m, dtype=float))
        radii = np.asarray(radii_m, dtype=float)
        origin = self.world.data.cam_xpos[self.camera_id].copy()
        rotation = self.world.data.cam_xmat[self.camera_id].reshape(3, 3)
        offsets = np.asarray(RAY_OFFSETS, dtype=float)
        shifts = offsets[:, :1] * rotation[:, 0] + offsets[:, 1:] * rotation[:, 1]  # (n_rays, 3)
        targets = positions[:, None, :] + radii[:, None, None] * shifts[None, :, :]  # (n, n_rays, 3)
        directions = (targets - origin).reshape(-1, 3)
        distances = np.linalg.norm(directions, axis=1)
        units = np.ascontiguousarray(directions / distances[:, None])
        n_rays = len(units)
        hit_geom = np.zeros(n_rays, dtype=np.int32)
        hit_distance = np.zeros(n_rays)
        groups = np.array(RAY_GEOM_GROUPS, dtype=np.uint8)
        mujoco.mj_multiRay(self.world.model, self.world.data, origin, units.ravel(), groups, 1, -1, hit_geom,
                           hit_distance, None, n_rays, mujoco.mjMAXVAL)
        clear = (hit_geom < 0) | (hit_distance > distances - np.repeat(radii, len(offsets)) - RAY_TOLERANCE_M)
        return clear.reshape(len(positions), len(offsets)).sum(axis=1) >= MIN_CLEAR_RAYS

    def close(self) -> None:
        for renderer in (self._renderer, self._segmenter):
            if renderer is not None:
                renderer.close()
        self._renderer = self._segmenter = None
