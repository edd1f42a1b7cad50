"""Colour-marker tracking: synthetic images, and rendered frames against projected truth."""

import colorsys

import numpy as np
import pytest

from thomas.vision.tracking import ColourMarkerTracker


def _disc_image(centres, colours, radius=6.0, shape=(120, 160)):
    image = np.full((*shape, 3), 90, dtype=np.uint8)
    rows, cols = np.mgrid[0:shape[0], 0:shape[1]]
    for (x, y), rgb in zip(centres, colours):
        inside = (cols + 0.5 - x) ** 2 + (rows + 0.5 - y) ** 2 <= radius ** 2
        image[inside] = np.round(np.array(rgb) * 255).astype(np.uint8)
    return image


def test_synthetic_discs_are_found_at_their_centres():
    colours = {f"m{k}": colorsys.hsv_to_rgb(k / 6, 1.0, 0.8) for k in range(6)}
    rng = np.random.default_rng(0)
    # Discs kept apart, at sub-pixel positions.
    centres = [(20 + 25 * k + rng.uniform(0, 1), 20 + 15 * k + rng.uniform(0, 1)) for k in range(6)]
    tracker = ColourMarkerTracker(colours)
    found = tracker.track(_disc_image(centres, list(colours.values())))
    assert set(found) == set(colours)
    for (x, y), name in zip(centres, colours):
        assert abs(found[name].x - x) < 0.2 and abs(found[name].y - y) < 0.2


def test_missing_marker_and_unsaturated_surfaces_are_not_detected():
    tracker = ColourMarkerTracker({"red": (0.5, 0.0, 0.0), "green": (0.0, 0.5, 0.0)})
    image = _disc_image([(40.0, 40.0), (100.0, 60.0)], [(1.0, 0.0, 0.0), (0.7, 0.5, 0.5)])  # 2nd: muted red
    found = tracker.track(image)
    assert set(found) == {"red"}
    assert abs(found["red"].x - 40.0) < 0.2


def test_largest_component_wins_over_stray_pixels():
    tracker = ColourMarkerTracker({"blue": (0.0, 0.0, 0.5)})
    image = _disc_image([(50.0, 50.0)], [(0.0, 0.0, 1.0)])
    image[5:7, 150:152] = (0, 0, 255)  # a stray 4-pixel speck far away
    found = tracker.track(image)
    assert abs(found["blue"].x - 50.0) < 0.2 and abs(found["blue"].y - 50.0) < 0.2


def test_bad_input_raises():
    with pytest.raises(ValueError, match="saturated"):
        ColourMarkerTracker({"grey": (0.5, 0.5, 0.5)})
    with pytest.raises(ValueError, match="told apart"):
        ColourMarkerTracker({"a": (1.0, 0.0, 0.0), "b": (1.0, 0.05, 0.0)})
    with pytest.raises(ValueError, match="RGB"):
        ColourMarkerTracker({"a": (1.0, 0.0, 0.0)}).track(np.zeros((10, 10)))


def test_rendered_markers_within_2px_of_projection():
    pytest.importorskip("mujoco")
    from thomas.sim.babbling import ROBOT_BABBLE_HIGH, ROBOT_BABBLE_LOW
    from thomas.sim.camera import EyeCamera
    from thomas.sim.world import World

    world = World(second_arm=True, static_markers=True)
    camera = EyeCamera(world, "eye_wide")
    tracker = ColourMarkerTracker([(m.name, m.rgb) for m in world.markers])
    rng = np.random.default_rng(7)
    errors, checked = [], 0
    for _ in range(6):
        world.place_robot(rng.uniform(ROBOT_BABBLE_LOW, ROBOT_BABBLE_HIGH))
        world.place_other(rng.uniform(ROBOT_BABBLE_LOW, ROBOT_BABBLE_HIGH))
        found = tracker.track(camera.render())
        segmentation = camera.segmentation()
        positions = world.marker_positions_m()
        pixels, depth = camera.project(positions)
        for k, marker in enumerate(world.markers):
            expected_area = np.pi * (camera.focal_px * world.marker_radii_m[k] / depth[k]) ** 2
            seen = int((segmentation == world.marker_geom_ids[k]).sum())
            if depth[k] <= 0 or seen < 0.9 * expected_area:
                continue  # not (fully) visible: no accuracy claim
            checked += 1
            assert marker.name in found, f"{marker.name} visible ({seen} px) but not tracked"
            errors.append(np.hypot(found[marker.name].x - pixels[k, 0], found[marker.name].y - pixels[k, 1]))
    camera.close()
    assert checked >= 30
    assert max(errors) <= 2.0, f"max tracking error {max(errors):.2f} px"
