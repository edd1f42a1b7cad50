"""Physics of the doorbell: centred presses ring, rim presses do not, springs return caps."""

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from thomas.sim.panel import PANEL_CENTRE_Z_M, generate_panel  # noqa: E402
from thomas.sim.push import PARK_CONFIG_RAD, PushController  # noqa: E402
from thomas.sim.world import World  # noqa: E402

PANEL_SEED = 0


@pytest.fixture(scope="module")
def rig():
    panel = generate_panel(PANEL_SEED)
    world = World(panel=panel)
    return panel, world, PushController(world)


def _world_point(button, du=0.0, dv=0.0):
    """World (y, z) of a panel-plane point offset (du, dv) m from a button centre."""
    u, v = button.centre_m
    return -(u + du), PANEL_CENTRE_Z_M + v + dv


def test_centred_press_rings_its_own_button(rig):
    panel, world, controller = rig
    for index, button in enumerate(panel.buttons):
        trace = controller.push(controller.behaviour_for_point(*_world_point(button), depth=0.5))
        assert trace.buzzer_true, f"centred press on button {index} did not ring"
        assert trace.pressed_button == index
        assert trace.cap_displacement_m[:, index].max() >= button.threshold_m


def test_rim_press_does_not_ring(rig):
    panel, world, controller = rig
    tested = 0
    for index, button in enumerate(panel.buttons):
        hu, hv = button.housing_half_m
        cu, cv = button.cap_half_m
        # Aim at the rim on the side facing the panel centre, 1.5 mm inside the housing edge.
        side = -np.sign(button.centre_m[0]) or 1.0
        offset = side * (hu - 0.0015)
        if hu - 0.0015 - cu < 0.0055:  # rim too narrow for the 5 mm finger pad to miss the cap
            continue
        trace = controller.push(controller.behaviour_for_point(*_world_point(button, du=offset), depth=1.0))
        assert trace.phases["guard_hit"], "the finger should be stopped by the rigid housing"
        assert not trace.ringing[:, index].any(), f"rim press rang button {index}"
        tested += 1
    assert tested >= 2


def test_press_on_blank_board_is_silent(rig):
    panel, world, controller = rig
    grid = [(u, v) for u in np.linspace(-0.08, 0.08, 17) for v in np.linspace(-0.06, 0.06, 13)]

    def clearance(u, v):
        return min(max(abs(u - b.centre_m[0]) - b.housing_half_m[0], abs(v - b.centre_m[1]) - b.housing_half_m[1])
                   for b in panel.buttons)

    u, v = max(grid, key=lambda p: clearance(*p))
    assert clearance(u, v) > 0.01
    trace = controller.push(controller.behaviour_for_point(-u, PANEL_CENTRE_Z_M + v, depth=1.0))
    assert trace.phases["guard_hit"]
    assert not trace.buzzer_true
    assert np.abs(trace.cap_displacement_m).max() < 3e-4  # no cap moved


def test_spring_returns_cap_and_limit_is_stiff(rig):
    panel, world, controller = rig
    button = panel.buttons[0]
    trace = controller.push(controller.behaviour_for_point(*_world_point(button), depth=1.0))
    assert trace.cap_displacement_m[:, 0].max() <= button.travel_m + 0.0005  # stiff limit
    assert abs(trace.cap_displacement_m[-1, 0]) < 2e-4  # released, spring returned it
    # Push the cap to the end of its travel by hand and let go: it returns to rest.
    world.reset()
    controller.park()
    world.data.qpos[world.cap_qpos_addresses[0]] = -button.travel_m
    mujoco.mj_forward(world.model, world.data)
    world.step(int(0.2 / world.timestep_s))
    assert abs(world.cap_displacements_m()[0]) < 2e-4


def test_gravity_compensation_holds_the_arm(rig):
    _, world, controller = rig
    q = np.array([0.3, 0.5, 0.9, -0.6, 0.4])
    world.place_robot(q)
    world.step(int(1.0 / world.timestep_s))
    assert np.abs(world.robot_qpos() - q).max() < 2e-3


def test_park_is_out_of_view_and_caps_at_rest(rig):
    _, world, controller = rig
    controller.park()
    assert np.allclose(world.robot_qpos(), PARK_CONFIG_RAD)
    assert np.all(np.abs(world.cap_displacements_m()) < 2e-4)


def test_push_is_a_pure_function_of_the_behaviour(rig):
    _, world, controller = rig
    rng = np.random.default_rng(9)
    b = rng.uniform(-1, 1, 4)
    first = controller.push(b)
    controller.push(rng.uniform(-1, 1, 4))  # some other history in between
    again = controller.push(b)
    assert np.array_equal(first.cap_displacement_m, again.cap_displacement_m)
    assert np.array_equal(first.deepest_qpos, again.deepest_qpos)


def test_every_generated_cap_lies_inside_the_behaviour_box(rig):
    _, _, controller = rig
    for seed in range(40):
        for button in generate_panel(seed).buttons:
            for du in (-button.cap_half_m[0], 0.0, button.cap_half_m[0]):
                for dv in (-button.cap_half_m[1], 0.0, button.cap_half_m[1]):
                    b = controller.behaviour_for_point(*_world_point(button, du, dv))
                    assert np.all(np.abs(b) <= 1.0)
