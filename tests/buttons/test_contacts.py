"""Which part of the finger touched: known configurations, and the contacts of a real run.

A level finger pressing a cap's centre along its own axis touches with its tip; a finger pitched
steeply down whose tip is aimed below a cap's housing reaches the cap with its shaft first (the
cap stands 16 mm proud of the board, the tilted shaft is only a few mm behind the tip at the cap's
height), so the side must be reported; a press on the bare board touches no cap.
"""

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from thomas.buttons.contacts import ContactFrames, contact_columns  # noqa: E402
from thomas.sim.panel import PANEL_CENTRE_Z_M, generate_panel  # noqa: E402
from thomas.sim.push import (  # noqa: E402
    APPROACH_PITCH_HALF_RANGE_RAD,
    CONTACT_PARTS,
    PushController,
)
from thomas.sim.world import World  # noqa: E402

PANEL_SEED = 0
#: The fingertip is aimed this far (m) below a housing's lower edge for the side approach.
BELOW_HOUSING_M = 0.008
#: Reach component of the side approach: pitch 0.8 x 1.35 rad = 62 degrees. Steeper, the hand's
#: 26 mm flange leads the shaft and a tall cap is touched by the knuckle instead.
STEEP_REACH = 0.8


@pytest.fixture(scope="module")
def rig():
    panel = generate_panel(PANEL_SEED)
    world = World(panel=panel)
    return panel, world, PushController(world), PushController(world, contacts="any")


def _world_point(button, dv=0.0):
    u, v = button.centre_m
    return -u, PANEL_CENTRE_Z_M + v + dv


def test_a_straight_press_at_a_cap_centre_is_made_with_the_tip(rig):
    panel, world, tip_only, _ = rig
    for index, button in enumerate(panel.buttons):
        trace = tip_only.push(tip_only.behaviour_for_point(*_world_point(button), depth=1.0))
        assert trace.buzzer_true and trace.contact_part == "tip", (index, trace.contact_part)
        # the contact is on the front of the 5 mm pad: about a pad radius ahead of the marker centre
        offset = trace.contact_point_m - trace.fingertip_marker_m[trace.deepest_step]
        assert 0.003 < offset[0] < 0.0065 and np.hypot(offset[1], offset[2]) < 0.002


def test_a_steep_approach_below_a_cap_presses_it_with_the_side(rig):
    panel, world, _, any_part = rig
    tested = 0
    for index, button in enumerate(panel.buttons):
        try:
            b = any_part.behaviour_for_point(*_world_point(button, -(button.housing_half_m[1] + BELOW_HOUSING_M)),
                                             depth=1.0)
        except ValueError:  # a low button: the point below it is outside the behaviour box
            continue
        tested += 1
        b[2] = STEEP_REACH  # the finger pitched down by 62 degrees
        assert any_part.approach_pitch_rad(b) == pytest.approx(STEEP_REACH * APPROACH_PITCH_HALF_RANGE_RAD)
        trace = any_part.push(b)
        assert trace.contact_part == "side", (index, trace.contact_part)
        assert trace.pressed_button in (-1, index)
        tip = trace.fingertip_marker_m[trace.deepest_step]
        cap_z = _world_point(button)[1]
        # the contact is above the tip, on the cap's face
        assert trace.contact_point_m[2] - tip[2] > 0.01
        assert abs(trace.contact_point_m[2] - cap_z) <= button.cap_half_m[1] + 1e-3
    assert tested >= 2


def test_a_press_on_the_bare_board_touches_no_cap(rig):
    panel, world, tip_only, _ = rig
    grid = [(u, v) for u in np.linspace(-0.08, 0.08, 17) for v in np.linspace(-0.06, 0.06, 13)]

    def clearance(u, v):
        return min(max(abs(u - b.centre_m[0]) - b.housing_half_m[0], abs(v - b.centre_m[1]) - b.housing_half_m[1])
                   for b in panel.buttons)

    u, v = max(grid, key=lambda p: clearance(*p))
    trace = tip_only.push(tip_only.behaviour_for_point(-u, PANEL_CENTRE_Z_M + v, depth=1.0))
    assert not trace.buzzer_true and trace.contact_part == "none"
    assert np.isnan(trace.contact_point_m).all()


def test_tip_mode_is_the_level_push_and_bad_modes_are_refused(rig):
    _, world, tip_only, any_part = rig
    b = np.array([0.2, -0.3, 0.0, 1.0])  # reach 0: no pitch in either mode
    np.testing.assert_array_equal(tip_only.pre_press_config(b), any_part.pre_press_config(b))
    first, second = tip_only.push(b), any_part.push(b)
    # the same push (the two controllers found their caps' rest a hair apart: 1e-14 m)
    np.testing.assert_allclose(first.cap_displacement_m, second.cap_displacement_m, atol=1e-12)
    b[2] = 0.5
    pitched = any_part.pre_press_config(b)
    level = tip_only.pre_press_config(b)
    assert pitched[3] - level[3] != 0.0
    assert set(CONTACT_PARTS) == {"tip", "pad", "side", "knuckle", "none"}
    with pytest.raises(ValueError, match="valid: tip, any"):
        PushController(world, contacts="side")


def test_pitched_pre_press_pose_keeps_the_fingertip_point(rig):
    """The tilt turns the finger about its tip: the forward kinematics of the pitched pose puts
    the fingertip site where the level pose does."""
    _, world, tip_only, any_part = rig
    for reach in (-0.9, -0.4, 0.6, 1.0):
        b = np.array([0.1, 0.2, reach, 1.0])
        tips = []
        for controller in (tip_only, any_part):
            controller.park()
            world.place_robot(controller.pre_press_config(b))
            tips.append(world.fingertip_position_m())
        np.testing.assert_allclose(tips[1], tips[0], atol=1e-9)


def test_contact_columns_and_frames_from_step_infos():
    frame = np.zeros((480, 640, 3), np.uint8)
    info = {"contact_part": "side", "contact_location_px": (300.0, 200.0), "press_location_px": (310.0, 240.0),
            "buzzer_true": True, "press_frame": frame}
    assert contact_columns(info) == {"contact_part": "side", "contact_x": 300.0, "contact_y": 200.0}
    assert contact_columns({})["contact_part"] == "" and np.isnan(contact_columns({})["contact_x"])
    frames = ContactFrames()
    frames.add(4, info)
    frames.add(5, {**info, "contact_part": "tip"})  # the tip: not kept
    frames.add(6, {**info, "buzzer_true": False})  # silent: not kept
    arrays = frames.arrays()
    assert arrays["contact_frame_pushes"].tolist() == [4]
    assert arrays["contact_frames"].shape == (1, 160, 160, 3)
    assert arrays["contact_frame_origins"].tolist() == [[225, 140]]  # centred on (305, 220)
