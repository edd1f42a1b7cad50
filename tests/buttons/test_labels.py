"""Label sources of the visual model: press outcomes and the prior work's auditory-event density.

The density is checked against a plain formula: a patch's value is period x patch area x the
isotropic normal density (scipy) at its centre, summed over the points, cut at 4 sigma.
"""

import numpy as np
import pytest
from scipy import stats

from thomas.buttons.labels import (
    KERNEL_RADIUS_SIGMAS,
    LABEL_SOURCES,
    AudioDensityLabels,
    EventCloud,
    PressLabels,
    make_label_source,
)
from thomas.errors import InputError
from thomas.learning.memory import OUTCOME_BUZZER, OUTCOME_SILENT, VisuospatialMemory

ROWS, COLS, SIZE = 12, 16, 10


def _oracle(points, sigma, period_s):
    """D(p) over the grid by the formula, every patch centre against every point."""
    rows, cols = np.mgrid[0:ROWS, 0:COLS]
    centres = np.column_stack([(cols.ravel() + 0.5) * SIZE, (rows.ravel() + 0.5) * SIZE])
    density = np.zeros(ROWS * COLS)
    for point in points:
        pdf = stats.multivariate_normal(mean=point, cov=sigma ** 2 * np.eye(2)).pdf(centres)
        inside = np.hypot(*(centres - point).T) <= KERNEL_RADIUS_SIGMAS * sigma
        density += np.where(inside, period_s * SIZE * SIZE * pdf, 0.0)
    return density


@pytest.mark.parametrize("sigma", [4.0, 10.0, 23.0])
def test_density_of_a_known_point_set_matches_the_formula(sigma):
    rng = np.random.default_rng(0)
    points = np.vstack([rng.uniform([0, 0], [COLS * SIZE, ROWS * SIZE], (7, 2)),
                        [[0.0, 0.0], [COLS * SIZE - 0.5, 3.0], [55.0, 65.0]]])  # corners, a patch centre
    labels = AudioDensityLabels(ROWS, COLS, bandwidth_px=sigma, threshold_s=0.01, period_s=0.04)
    labels.update(None, True, points[:4])
    labels.update(None, True, points[4:])
    expected = _oracle(points, sigma, 0.04)
    np.testing.assert_allclose(labels.density_, expected, rtol=1e-12, atol=1e-15)
    assert labels.scores().tolist() == labels.density_.tolist()


def test_a_single_event_at_a_patch_centre_has_the_closed_form_peak_and_reach():
    sigma, period = 10.0, 0.05
    labels = AudioDensityLabels(ROWS, COLS, bandwidth_px=sigma, threshold_s=1e-9, period_s=period)
    labels.update(None, True, [[55.0, 65.0]])  # the centre of patch (6, 5)
    assert labels.density_[6 * COLS + 5] == pytest.approx(period * SIZE ** 2 / (2 * np.pi * sigma ** 2))
    # every patch whose centre is within 4 sigma = 40 px changes: count them by hand
    rows, cols = np.mgrid[0:ROWS, 0:COLS]
    near = np.hypot((cols + 0.5) * SIZE - 55.0, (rows + 0.5) * SIZE - 65.0) <= 40.0
    assert labels.changed_ == int(near.sum()) == int((labels.density_ > 0).sum())


def test_threshold_labels_buzzer_and_pressed_low_density_patches_silent():
    sigma, period = 10.0, 0.1
    peak = period * SIZE ** 2 / (2 * np.pi * sigma ** 2)
    labels = AudioDensityLabels(ROWS, COLS, bandwidth_px=sigma, threshold_s=0.5 * peak, period_s=period)
    labels.update(6 * COLS + 5, True, [[55.0, 65.0]])
    labels.update(0, False, np.zeros((0, 2)))  # a silent press far away: pressed, no density
    patches, y = labels.labels()
    expected_buzzer = np.flatnonzero(_oracle([[55.0, 65.0]], sigma, period) >= 0.5 * peak)
    assert set(patches[y == OUTCOME_BUZZER]) == set(expected_buzzer)
    assert patches[y == OUTCOME_SILENT].tolist() == [0]
    # exp(-d^2 / 200) >= 0.5 for the centre (d = 0) and its 4 neighbours (d = 10), not diagonals (d = 14.1)
    assert len(expected_buzzer) == 5


def test_points_outside_the_image_change_nothing_and_nan_points_are_ignored():
    labels = AudioDensityLabels(ROWS, COLS, bandwidth_px=5.0)
    labels.update(None, True, [[-100.0, -100.0], [np.nan, 3.0], [COLS * SIZE + 50.0, 10.0]])
    assert not labels.density_.any() and labels.changed_ == 0


def test_press_labels_are_the_memorys_majority_labels():
    memory = VisuospatialMemory(ROWS * COLS, n_outcomes=2)
    for patch, outcome in [(3, OUTCOME_BUZZER), (3, OUTCOME_BUZZER), (3, OUTCOME_SILENT), (9, OUTCOME_SILENT),
                           (11, OUTCOME_BUZZER), (11, OUTCOME_SILENT)]:
        memory.record(patch, outcome)
    source = PressLabels()
    source.update(3, True, [[1.0, 2.0]])  # changes nothing: the memory holds the presses
    patches, y = source.labels(memory)
    assert dict(zip(patches.tolist(), y.tolist())) == {3: 1, 9: 0, 11: 0}  # a tie is not buzzer
    np.testing.assert_allclose(source.scores(memory)[[3, 9, 0]], [(2 + 1) / (3 + 2), 1 / 3, 0.5])


def test_event_cloud_keeps_every_point_with_its_push():
    cloud = EventCloud()
    cloud.add(1, {"audio_track_px": np.array([[1.0, 2.0], [3.0, 4.0]])})
    cloud.add(2, {})
    cloud.add(3, {"audio_track_px": np.array([[5.0, 6.0]])})
    arrays = cloud.arrays()
    assert arrays["audio_track_px"].tolist() == [[1, 2], [3, 4], [5, 6]]
    assert arrays["audio_track_push"].tolist() == [1, 1, 3]


def test_registry_and_bad_parameters():
    assert LABEL_SOURCES == ("press", "audio-density")
    assert isinstance(make_label_source("press", ROWS, COLS), PressLabels)
    assert make_label_source("audio-density", ROWS, COLS, bandwidth_px=3.0).bandwidth_px == 3.0
    with pytest.raises(InputError, match="valid: press, audio-density"):
        make_label_source("density", ROWS, COLS)
    for bad in ({"bandwidth_px": 0.0}, {"threshold_s": -1.0}, {"period_s": np.nan}):
        with pytest.raises(InputError, match=next(iter(bad))):
            AudioDensityLabels(ROWS, COLS, **bad)


@pytest.mark.parametrize("arguments, message", [
    (["--labels", "audio"], "--labels: unknown label source 'audio'; valid: press, audio-density"),
    (["--contacts", "side"], "--contacts: unknown contacts mode 'side'; valid: tip, any"),
])
def test_cli_refuses_unknown_label_sources_and_contact_modes(tmp_path, arguments, message):
    from typer.testing import CliRunner

    from thomas.cli import app

    out = tmp_path / "out"
    result = CliRunner().invoke(app, ["buttons", *arguments, "--out", str(out)])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert lines == [f"error: {message}"]
    assert not out.exists()


def test_config_refuses_unknown_label_sources_and_contact_modes():
    from thomas.buttons import ButtonsConfig

    with pytest.raises(InputError, match="valid: press, audio-density"):
        ButtonsConfig(labels="density")
    with pytest.raises(InputError, match="valid: tip, any"):
        ButtonsConfig(contacts="all")
