"""Doorbell panel specs: generation from a seed, validation of bad specs, JSON round trip."""

import dataclasses

import pytest

from thomas.errors import InputError
from thomas.sim.panel import (
    CLASSIC_MAX_BUTTONS,
    MIN_RIM_M,
    ButtonSpec,
    PanelSpec,
    generate_panel,
)


def _button(**changes) -> ButtonSpec:
    base = ButtonSpec(shape="round", centre_m=(0.0, 0.0), housing_half_m=(0.02, 0.02), cap_half_m=(0.01, 0.01),
                      housing_rgb=(0.3, 0.3, 0.3), cap_rgb=(0.8, 0.7, 0.6))
    return dataclasses.replace(base, **changes)


@pytest.mark.parametrize("seed", range(12))
def test_generated_panels_are_valid_and_varied(seed):
    panel = generate_panel(seed)
    assert 1 <= len(panel.buttons) <= CLASSIC_MAX_BUTTONS
    panel.validate()
    for button in panel.buttons:
        assert button.housing_half_m[0] - button.cap_half_m[0] >= MIN_RIM_M - 1e-12


def test_same_seed_same_panel_and_different_seeds_differ():
    assert generate_panel(3) == generate_panel(3)
    assert generate_panel(3) != generate_panel(4)
    shapes = {b.shape for s in range(20) for b in generate_panel(s).buttons}
    counts = {len(generate_panel(s).buttons) for s in range(40)}
    assert shapes == {"round", "square", "rect"}
    assert min(counts) <= 2 and max(counts) == CLASSIC_MAX_BUTTONS


def test_json_round_trip():
    panel = generate_panel(5)
    assert PanelSpec.from_json(panel.to_json()) == panel


@pytest.mark.parametrize(
    ("buttons", "message"),
    [
        ((), "1-10 buttons"),
        (tuple(_button(centre_m=(0.036 * (i % 6) - 0.09, 0.036 * (i // 6) - 0.03)) for i in range(11)), "1-10 buttons"),
        ((_button(cap_half_m=(0.018, 0.018)),), "smaller than its housing"),
        ((_button(shape="hexagon"),), "unknown shape"),
        ((_button(cap_rgb=(1.0, 0.0, 0.0)),), "reserved for the colour markers"),
        ((_button(centre_m=(0.2, 0.0)),), "does not fit"),
        ((_button(), _button(centre_m=(0.01, 0.0))), "overlap"),
        ((_button(threshold_m=0.009),), "threshold_m"),
        ((_button(housing_half_m=(0.02, 0.03)),), "round button"),
    ],
)
def test_invalid_specs_raise_clear_errors(buttons, message):
    with pytest.raises(InputError, match=message):
        PanelSpec(buttons=buttons).validate()


def test_bad_json_names_the_file():
    with pytest.raises(InputError, match="panel.json"):
        PanelSpec.from_json('{"buttons": [{"shape": "round"}]}', path="panel.json")
