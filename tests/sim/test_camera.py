"""Eye camera: projection conventions and the diagnostics of a failed render context."""

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from thomas.sim import camera as camera_module  # noqa: E402
from thomas.sim.camera import EyeCamera, RenderContextError, make_renderer  # noqa: E402
from thomas.sim.world import World  # noqa: E402


def test_projection_of_points_on_the_optical_axis_and_behind():
    world = World()
    camera = EyeCamera(world, "eye")
    position = world.data.cam_xpos[camera.camera_id]
    forward = -world.data.cam_xmat[camera.camera_id].reshape(3, 3)[:, 2]
    right = world.data.cam_xmat[camera.camera_id].reshape(3, 3)[:, 0]
    pixels, depth = camera.project(np.array([position + forward, position + forward + 0.1 * right,
                                             position - forward]))
    assert np.allclose(pixels[0], [320.0, 240.0])
    assert pixels[1, 0] == pytest.approx(320.0 + 0.1 * camera.focal_px)
    assert depth[2] < 0 and np.isnan(pixels[2]).all()


def test_render_shape_and_row_order():
    """Row 0 is the top: the fingertip marker is found where the projection puts it."""
    from thomas.vision.tracking import ColourMarkerTracker

    world = World()
    camera = EyeCamera(world, "eye")
    world.place_robot(np.array([0.1, 0.3, 0.6, -0.9, 0.0]))
    image = camera.render()
    assert image.shape == (480, 640, 3) and image.dtype == np.uint8
    marker = world.markers[world.fingertip_marker_index]
    found = ColourMarkerTracker({marker.name: marker.rgb}).track(image)[marker.name]
    expected, _ = camera.project(world.marker_positions_m()[world.fingertip_marker_index])
    assert np.hypot(found.x - expected[0, 0], found.y - expected[0, 1]) < 3.0


def test_failed_context_names_the_backends(monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("no display")

    monkeypatch.setattr(mujoco, "Renderer", broken)
    monkeypatch.setattr(camera_module, "_probe_backend", lambda backend: f"{backend}-probed")
    monkeypatch.setenv("MUJOCO_GL", "glfw")
    with pytest.raises(RenderContextError, match="could not create an OpenGL context") as excinfo:
        make_renderer(World().model)
    message = str(excinfo.value)
    assert "MUJOCO_GL=glfw" in message and "no display" in message
    assert "MUJOCO_GL=egl: egl-probed" in message and "MUJOCO_GL=osmesa: osmesa-probed" in message


def test_unknown_camera():
    with pytest.raises(KeyError, match="nope"):
        EyeCamera(World(), "nope")
