"""Panel families: the registry, classic unchanged, the realistic family's ranges, look-alikes and pose."""

import colorsys
import dataclasses

import numpy as np
import pytest

from thomas.errors import InputError
from thomas.sim.lighting import MAX_KEY_DIFFUSE, LightSpec
from thomas.sim.lookalike import DECORATION_KINDS, Decoration
from thomas.sim.markers import MAX_SURFACE_SATURATION
from thomas.sim.panel import (
    BOARD_TEXTURES,
    BUTTON_REGION_HALF_M,
    CAP_PROTRUSION_M,
    HOUSING_DEPTH_M,
    MAX_BUTTONS,
    PANEL_CENTRE_Z_M,
    PANEL_FRONT_X_M,
    PanelPose,
    PanelSpec,
    available_panel_families,
    generate_panel,
    panel_elements,
)
from thomas.sim.texture import TEXTURES, texture_image

REALISTIC_SEEDS = range(40)


@pytest.fixture(scope="module")
def realistic():
    return [generate_panel(seed, "realistic") for seed in REALISTIC_SEEDS]


def test_registry_names_the_families_and_refuses_unknown_ones():
    assert available_panel_families() == ["classic", "realistic"]
    with pytest.raises(InputError, match="unknown panel family 'fancy'; valid: classic, realistic"):
        generate_panel(0, "fancy")


#: SHA-256 of the world MJCF (``build_world_xml(panel=generate_panel(seed))``) of classic panels as
#: the generator made them before panel families existed: classic must stay the
#: same world, so that runs on it reproduce push for push.
CLASSIC_WORLD_SHA256 = {
    0: "bae2551eb0569fd74bf076ce283848c4fa595da70b174436f0aa82bacb76af53",
    5: "ad75f314bd0c17bff3d3423431d8f7004c4afa57ab914d89c9fb6f6ddfd5db47",
    1001: "67f92c547986a6139e3c8403a036a77d4215b0eb7ffd58fb199a641f1189055e",
}


@pytest.mark.parametrize("seed", sorted(CLASSIC_WORLD_SHA256))
def test_classic_world_is_the_one_from_before_the_families(seed):
    import hashlib

    from thomas.sim.world import build_world_xml

    xml = build_world_xml(panel=generate_panel(seed, "classic"))
    assert hashlib.sha256(xml.encode()).hexdigest() == CLASSIC_WORLD_SHA256[seed]


@pytest.mark.parametrize("seed", [0, 7, 1001])
def test_classic_is_the_default_and_has_nothing_new(seed):
    panel = generate_panel(seed, "classic")
    assert panel == generate_panel(seed)
    assert panel.dead_buttons == () and panel.decorations == () and panel.board_texture is None
    assert panel.pose.is_default and panel.light is None
    body, _, materials = panel_elements(panel)
    assert body.get("xyaxes") == "0 -1 0 0 0 1" and body.get("pos") == "0.46 0 0.33"
    assert not any(node.get("name", "").startswith("lookalike_") for node in body.iter())
    assert not any(element.tag == "texture" for element in materials)


def test_realistic_is_deterministic_and_round_trips(realistic):
    assert generate_panel(3, "realistic") == realistic[3]
    assert generate_panel(3, "realistic").to_json() == realistic[3].to_json()
    assert realistic[3] != realistic[4]
    assert realistic[3] != generate_panel(3, "classic")
    assert PanelSpec.from_json(realistic[3].to_json()) == realistic[3]


def test_realistic_ranges_over_forty_seeds(realistic):
    live = [len(p.buttons) for p in realistic]
    dead = [len(p.dead_buttons) for p in realistic]
    assert min(live) == 1 and max(live) >= 8 and max(live) <= MAX_BUTTONS
    assert min(dead) >= 1 and max(dead) == 4
    assert {d.kind for p in realistic for d in p.decorations} == set(DECORATION_KINDS)
    assert {p.board_texture for p in realistic} == {None, *BOARD_TEXTURES}
    offsets = np.array([p.pose.offset_m for p in realistic])
    assert np.ptp(offsets[:, 1]) > 0.03 and np.ptp(offsets[:, 2]) > 0.025
    assert np.ptp([p.pose.yaw_rad for p in realistic]) > 0.15
    assert np.ptp([p.board_half_m[0] for p in realistic]) > 0.03
    diffuse = [p.light.diffuse for p in realistic]
    assert max(diffuse) <= MAX_KEY_DIFFUSE and np.ptp(diffuse) > 0.1
    # Dead buttons look like live ones: their styles are drawn from the same distribution, and
    # on a shared-style panel they are identical to the live ones.
    shared = [p for p in realistic if len({b.cap_rgb for b in (*p.buttons, *p.dead_buttons)}) == 1]
    assert len(shared) >= 8
    # Caps sometimes take the housing's hue.
    same_hue = [b for p in realistic for b in p.buttons
                if abs(colorsys.rgb_to_hsv(*b.cap_rgb)[0] - colorsys.rgb_to_hsv(*b.housing_rgb)[0]) < 1e-3
                and colorsys.rgb_to_hsv(*b.housing_rgb)[1] > 0.02]
    assert same_hue


def test_realistic_caps_lie_where_the_robot_presses(realistic):
    """Every cap corner, mapped through the pose, is inside the region the pushes land on."""
    for panel in realistic:
        for button in (*panel.buttons, *panel.dead_buttons):
            (u, v), (cu, cv) = button.centre_m, button.cap_half_m
            corners = [[u + su * cu, v + sv * cv, HOUSING_DEPTH_M + CAP_PROTRUSION_M]
                       for su in (-1, 1) for sv in (-1, 1)]
            world = panel.to_world(corners)
            assert np.all(np.abs(world[:, 1]) <= BUTTON_REGION_HALF_M[0] + 1e-9)
            assert np.all(np.abs(world[:, 2] - PANEL_CENTRE_Z_M) <= BUTTON_REGION_HALF_M[1] + 1e-9)


def test_pose_maps_panel_points_to_the_world():
    assert np.allclose(PanelSpec(buttons=()).to_world([[0.01, 0.02, 0.003]]),
                       [[PANEL_FRONT_X_M - 0.003, -0.01, PANEL_CENTRE_Z_M + 0.02]])
    yawed = dataclasses.replace(PanelSpec(buttons=()), pose=PanelPose(offset_m=(0.0, 0.01, 0.0), yaw_rad=np.pi / 2))
    # Turned a quarter about the vertical: u (was world -y) becomes world +x.
    assert np.allclose(yawed.to_world([[0.05, 0.0, 0.0]]), [[PANEL_FRONT_X_M + 0.05, 0.01, PANEL_CENTRE_Z_M]])


@pytest.mark.parametrize("kind", sorted(TEXTURES))
def test_textures_keep_the_base_colours_saturation_and_are_structured(kind):
    rgb = (0.55, 0.42, 0.3)
    image = texture_image(kind, 4, rgb)
    assert image.shape == (256, 256, 3) and image.dtype == np.uint8
    np.testing.assert_array_equal(image, texture_image(kind, 4, rgb))
    pixels = image.reshape(-1, 3).astype(float) / 255
    high, low = pixels.max(axis=1), pixels.min(axis=1)
    saturation = np.where(high > 0, (high - low) / np.maximum(high, 1e-9), 0)
    base = colorsys.rgb_to_hsv(*rgb)[1]
    assert saturation[high > 0.1].max() <= base + 2 / 255 / 0.1  # up to uint8 rounding of dark pixels
    assert base <= MAX_SURFACE_SATURATION
    assert image.std() > 3  # not a flat colour
    assert not np.array_equal(image, texture_image(kind, 5, rgb))


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"decorations": (Decoration("poster", "rect", (0.0, 0.08), (0.01, 0.01), 0.001, (0.5, 0.5, 0.5)),)},
         "unknown kind"),
        ({"decorations": (Decoration("led", "round", (0.0, 0.0), (0.003, 0.003), 0.002, (0.5, 0.5, 0.5)),)},
         "closer than"),
        ({"decorations": (Decoration("led", "round", (0.0, 0.09), (0.003, 0.003), 0.002, (0.9, 0.1, 0.1)),)},
         "reserved for the colour markers"),
        ({"pose": PanelPose(offset_m=(0.0, 0.2, 0.0))}, "pose offset along y"),
        ({"pose": PanelPose(roll_rad=1.0)}, "roll_rad"),
        ({"light": LightSpec((0, 0, 2), (0, 0, -1), 0.8)}, "must not clip"),
        ({"board_texture": "marble"}, "unknown board_texture"),
        ({"board_half_m": (0.3, 0.11)}, "half-width"),
    ],
)
def test_invalid_realistic_specs_raise_clear_errors(changes, message):
    from thomas.sim.panel import ButtonSpec

    button = ButtonSpec(shape="round", centre_m=(0.0, 0.0), housing_half_m=(0.02, 0.02), cap_half_m=(0.01, 0.01),
                        housing_rgb=(0.3, 0.3, 0.3), cap_rgb=(0.8, 0.7, 0.6))
    with pytest.raises(InputError, match=message):
        dataclasses.replace(PanelSpec(buttons=(button,)), **changes).validate()


# --- rendered and pressed (MuJoCo) ----------------------------------------------------------------


def test_realistic_panels_move_in_the_image_and_keep_the_tracker_unaffected():
    pytest.importorskip("mujoco")
    from thomas.buttons.config import make_doorbell_env

    centres = []
    for seed in range(6):
        env = make_doorbell_env(seed, panel_family="realistic")
        image, _ = env.reset(seed=0)
        base = env.unwrapped
        pixels, _ = base.camera.project(base.panel.pose.centre_m()[None, :])
        centres.append(pixels[0])
        # No rendered pixel is as saturated as a marker (the tracker keeps saturation >= 0.8).
        rgb = image.reshape(-1, 3).astype(float)
        high = rgb.max(axis=1)
        saturation = (high - rgb.min(axis=1)) / np.maximum(high, 1)
        assert saturation[high > 40].max() < 0.8
        env.close()
    centres = np.array(centres)
    assert np.ptp(centres[:, 0]) > 20 and np.ptp(centres[:, 1]) > 20  # tens of pixels


def test_live_buttons_ring_under_the_arm_and_dead_ones_never_do():
    pytest.importorskip("mujoco")
    from thomas.buttons.config import make_doorbell_env
    from thomas.buttons.truth import patch_truth, press_rings

    for seed in (1, 3):
        env = make_doorbell_env(seed, panel_family="realistic")
        env.reset(seed=0)
        base = env.unwrapped
        panel = base.panel
        front = HOUSING_DEPTH_M + CAP_PROTRUSION_M
        for buttons, rings in ((panel.buttons, True), (panel.dead_buttons, False)):
            centres = panel.to_world([[*b.centre_m, front] for b in buttons])
            for y, z in centres[:, 1:]:
                _, _, _, _, info = env.step(base.controller.behaviour_for_point(y, z, depth=1.0))
                assert info["buzzer_true"] is rings and info["press_location_px"] is not None
            assert (press_rings(panel, centres, np.arctan2(centres[:, 1], centres[:, 0])) == rings).all()
        truth = patch_truth(env)
        assert truth.live.any() and (truth.lookalike & truth.reachable).any()
        assert not (truth.live & truth.lookalike).any()  # look-alikes are non-functional by construction
        env.close()


# --- command line: thomas panels, --panel-family ---------------------------------------------------


@pytest.mark.parametrize(
    ("text", "seeds"), [("0-3", [0, 1, 2, 3]), ("5", [5]), ("2,9", [2, 9]), ("0-1, 7", [0, 1, 7])])
def test_seed_ranges(text, seeds):
    from thomas.sim.gallery import parse_seed_range

    assert parse_seed_range(text) == seeds


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["panels", "--family", "fancy"], "--family: unknown panel family 'fancy'; valid: classic, realistic"),
        (["panels", "--seeds", "3-1"], "--seeds"),
        (["panels", "--seeds", "a-b"], "--seeds"),
        (["panels", "--seeds", "0-99"], "at most 64 panels"),
        (["panels", "--columns", "0"], "--columns"),
        (["buttons", "--panel-family", "fancy"], "--panel-family: unknown panel family 'fancy'"),
        (["demo", "--panel-family", "fancy"], "--panel-family: unknown panel family 'fancy'"),
    ],
)
def test_bad_family_options_are_exit_2_before_any_work(tmp_path, arguments, message):
    from typer.testing import CliRunner

    from tests.cli_contract import error_line
    from thomas.cli import app
    from thomas.errors import EXIT_BAD_INPUT

    out = tmp_path / ("gallery.png" if arguments[0] == "panels" else "run")
    result = CliRunner().invoke(app, [*arguments, "--out", str(out)])
    assert result.exit_code == EXIT_BAD_INPUT
    assert message in error_line(result)
    assert not out.exists()


def test_panels_command_writes_the_gallery(tmp_path):
    pytest.importorskip("mujoco")
    from PIL import Image
    from typer.testing import CliRunner

    from thomas.cli import app

    out = tmp_path / "gallery.png"
    result = CliRunner().invoke(app, ["panels", "--family", "realistic", "--seeds", "0,1", "--columns", "2",
                                      "--out", str(out)])
    assert result.exit_code == 0, result.output
    width, height = Image.open(out).size
    assert width > height > 100


def test_board_mask_covers_the_look_alikes_and_the_button_mask_only_live_buttons():
    mujoco = pytest.importorskip("mujoco")
    from thomas.buttons.config import make_doorbell_env

    env = make_doorbell_env(3, panel_family="realistic")
    env.reset(seed=0)
    base = env.unwrapped
    ids = base.camera.segmentation()
    wall = mujoco.mj_name2id(base.world.model, mujoco.mjtObj.mjOBJ_GEOM, "back_wall")
    lookalike = np.isin(ids, base.world.lookalike_geom_ids)
    assert lookalike.sum() > 500
    assert base.board_mask()[lookalike].all() and not base.button_mask()[lookalike].any()
    assert not base.board_mask()[np.isin(ids, [-1, wall])].any()
    env.close()
