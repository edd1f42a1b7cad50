"""Physics truth of panel patches against plane geometry, the arm's own pushes, and its cache."""

import numpy as np
import pytest

pytest.importorskip("mujoco")

from thomas.buttons.config import make_doorbell_env  # noqa: E402
from thomas.buttons.truth import PROBE_RADIUS_M, patch_truth, press_rings  # noqa: E402
from thomas.sim.push import WAIST_HALF_RANGE_RAD  # noqa: E402
from thomas.sim.panel import (  # noqa: E402
    CAP_PROTRUSION_M,
    HOUSING_DEPTH_M,
    PANEL_CENTRE_Z_M,
    PANEL_FRONT_X_M,
)

#: The oracle's margins at cap edges (m).  A patch is decided *live* when its ray meets the plane
#: of the caps' fronts more than INSIDE_MARGIN_M inside a cap (the eye then sees the cap's front,
#: and the press lands on it).  It is decided *silent* when the ray stays more than
#: OUTSIDE_MARGIN_M away from every cap all the way from that plane down to the board: the
#: pad's radius, plus the sideways drift of the horizontal push line (at most the waist's 0.19 rad
#: from the board normal) over the 16 mm a cap stands out of the board.  In between, the press
#: grazes a cap's edge or side, and rings or not depending on how deep the pad gets.
INSIDE_MARGIN_M = 0.001
OUTSIDE_MARGIN_M = PROBE_RADIUS_M + (HOUSING_DEPTH_M + CAP_PROTRUSION_M) * np.tan(WAIST_HALF_RANGE_RAD) + 0.001
#: Depths (m, out of the board's front) at which the ray is checked against the caps.
RAY_DEPTHS_M = np.linspace(0.0, HOUSING_DEPTH_M + CAP_PROTRUSION_M, 9)


def _cap_signed_distance(panel, u, v):
    """(n,) signed in-plane distance (m) of panel points (u, v) to the nearest cap edge: < 0
    inside a cap.  Plane geometry from the spec only."""
    best = np.full(len(u), np.inf)
    for button in panel.buttons:
        du, dv = u - button.centre_m[0], v - button.centre_m[1]
        cu, cv = button.cap_half_m
        if button.shape == "round":
            distance = np.hypot(du, dv) - cu
        else:
            outside = np.hypot(np.maximum(np.abs(du) - cu, 0), np.maximum(np.abs(dv) - cv, 0))
            inside = np.minimum(cu - np.abs(du), cv - np.abs(dv))
            distance = np.where(outside > 0, outside, -inside)
        best = np.minimum(best, distance)
    return best


def _ray_uv(env, rows, cols):
    """(n_depths, n, 2): where each patch centre's camera ray crosses the planes RAY_DEPTHS_M out
    of the board's front, in panel (u, v) (m)."""
    camera = env.unwrapped.camera
    env.unwrapped.controller.park()
    x = 10 * cols + 5.0
    y = 10 * rows + 5.0
    local = np.stack([(x - camera.width / 2) / camera.focal_px, -(y - camera.height / 2) / camera.focal_px,
                      -np.ones_like(x)], axis=1)
    rotation = camera.world.data.cam_xmat[camera.camera_id].reshape(3, 3)
    direction = local @ rotation.T
    origin = camera.world.data.cam_xpos[camera.camera_id]
    uv = []
    for depth in RAY_DEPTHS_M:
        t = (PANEL_FRONT_X_M - depth - origin[0]) / direction[:, 0]
        point = origin + t[:, None] * direction
        uv.append(np.stack([-point[:, 1], point[:, 2] - PANEL_CENTRE_Z_M], axis=1))
    return np.array(uv)


def _oracle(env, truth):
    """Reachable patch indices, and which of them plane geometry decides live / silent."""
    rows, cols = truth.grid_shape
    index = np.flatnonzero(truth.reachable)
    uv = _ray_uv(env, index // cols, index % cols)
    panel = env.unwrapped.panel
    distances = np.array([_cap_signed_distance(panel, plane[:, 0], plane[:, 1]) for plane in uv])
    decided_live = distances[-1] < -INSIDE_MARGIN_M  # the caps' front plane
    decided_silent = distances.min(axis=0) > OUTSIDE_MARGIN_M
    return index, decided_live, decided_silent


@pytest.mark.parametrize("panel_seed", [0, 3, 1001])
def test_live_patches_are_the_patches_inside_a_cap_up_to_the_edge_margin(panel_seed):
    env = make_doorbell_env(panel_seed)
    env.reset(seed=0)
    truth = patch_truth(env)
    rows, cols = truth.grid_shape
    assert (rows, cols) == (48, 64) and truth.live.shape == (rows * cols,)
    index, decided_live, decided_silent = _oracle(env, truth)
    assert truth.live[index][decided_live].all()
    assert not truth.live[index][decided_silent].any()
    # The margins leave most reachable patches decided, and every cap has decided live patches.
    assert (decided_live | decided_silent).mean() > 0.5
    assert decided_live.sum() >= len(env.unwrapped.panel.buttons)
    assert not truth.live[~truth.reachable].any()
    assert not truth.lookalike.any()  # classic panels have no look-alikes
    env.close()


def test_reachable_patches_are_on_the_panel_inside_the_behaviour_box():
    env = make_doorbell_env(0)
    env.reset(seed=0)
    truth = patch_truth(env)
    points = truth.point_m[truth.reachable]
    # On the board's front (or on a button standing out of it), never on walls or floor.
    assert np.all(points[:, 0] <= PANEL_FRONT_X_M + 1e-6)
    assert np.all(points[:, 0] >= PANEL_FRONT_X_M - HOUSING_DEPTH_M - CAP_PROTRUSION_M - 1e-4)  # caps rest a hair out
    # The behaviour box spans waist +-0.19 rad and about +-7 cm of height (thomas.sim.push).
    azimuth = np.arctan2(points[:, 1], points[:, 0])
    assert np.abs(azimuth).max() <= 0.19 + 1e-9 and np.abs(azimuth).max() > 0.17
    assert np.abs(points[:, 2] - PANEL_CENTRE_Z_M).max() < 0.075
    # About the 0.18 x 0.14 m region, at ~12 px per cm: a few hundred patches of 3072.
    assert 200 < truth.reachable.sum() < 400
    env.close()


def test_the_arm_rings_where_the_probe_rings_and_not_elsewhere():
    env = make_doorbell_env(0)
    env.reset(seed=0)
    base = env.unwrapped
    truth = patch_truth(env)
    index, decided_live, decided_silent = _oracle(env, truth)
    rng = np.random.default_rng(5)
    deep_live = rng.choice(index[decided_live], 4, replace=False)
    far_dead = rng.choice(index[decided_silent], 4, replace=False)
    for patch in [*deep_live, *far_dead]:
        y, z = truth.point_m[patch, 1], truth.point_m[patch, 2]
        behaviour = base.controller.behaviour_for_point(y, z, depth=1.0)
        _, _, _, _, info = env.step(behaviour)
        assert info["buzzer_true"] == truth.live[patch], patch
    env.close()


def test_press_rings_at_cap_centres_only_and_truth_is_cached():
    env = make_doorbell_env(1001)
    env.reset(seed=0)
    panel = env.unwrapped.panel
    world = env.unwrapped.world
    caps = world.data.site_xpos[world.cap_centre_site_ids]
    board = np.array([[PANEL_FRONT_X_M, -0.14, PANEL_CENTRE_Z_M + 0.10]])
    rings = press_rings(panel, np.vstack([caps, board]), np.zeros(len(caps) + 1))
    assert rings[:-1].all() and not rings[-1]
    first = patch_truth(env)
    assert patch_truth(make_doorbell_env(1001)) is first
    with pytest.raises(ValueError):
        first.live[0] = True
    env.close()
