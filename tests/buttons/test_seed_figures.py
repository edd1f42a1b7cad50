"""Figs. 7 and 8a of the proposal: what they draw, checked on small known inputs."""

import numpy as np
import pandas as pd

from thomas.buttons.figures import FIGURE_FILES, plot_audio_density, plot_contacts
from thomas.buttons.labels import AudioDensityLabels

IMAGE = np.full((120, 160, 3), 90, np.uint8)


def _pushes():
    return pd.DataFrame({
        "phase": ["train"] * 5 + ["eval"],
        "training_pushes": [1, 2, 3, 4, 5, 5],
        "buzzer_true": [True, True, True, False, True, True],
        "observed_x": [20.0, 40.0, 60.0, 80.0, np.nan, 10.0],
        "observed_y": [30.0, 30.0, 30.0, 30.0, 30.0, 10.0],
        "contact_part": ["tip", "side", "side", "pad", "knuckle", "pad"],
        "contact_x": [21.0, 40.0, 60.0, 80.0, 50.0, 12.0],
        "contact_y": [30.0, 50.0, 10.0, 30.0, 30.0, 10.0],
    })


def test_fig7_draws_one_segment_per_ringing_training_press_with_its_part():
    frames = np.zeros((2, 40, 40, 3), np.uint8)
    figure = plot_contacts(IMAGE, _pushes(), frames, np.array([[20, 10], [40, 20]]), np.array([2, 3]))
    overview = figure.axes[0]
    # pushes 1-3 rang in training and were tracked (4 was silent, 5 untracked, the last is evaluation)
    assert len(overview.lines) == 3
    labels = [text.get_text() for text in overview.get_legend().get_texts()]
    assert labels == ["tip (1)", "side (2)", "tracked fingertip"]
    titles = [ax.get_title() for ax in figure.axes[1:]]
    assert titles == ["push 2: side, 20 px", "push 3: side, 20 px"]
    assert FIGURE_FILES["contacts"] == "fig7_contacts.png"


def test_fig8a_thresholds_the_density_of_the_event_cloud():
    # ten points at the centre of patch (4, 7): D = 10 / 30 s x 100 / (2 pi 100) = 0.053 s there, and
    # D >= 0.02 s where exp(-d^2 / 200) >= 0.377, d <= 13.96 px: the patch and its four neighbours
    points = np.tile([[75.0, 45.0]], (10, 1))
    figure = plot_audio_density(IMAGE, points, AudioDensityLabels(12, 16, bandwidth_px=10.0, threshold_s=0.02))
    title = figure.axes[1].get_title()
    assert "(5 patches labelled buzzer)" in title
    assert "10 points" in figure.axes[0].get_legend().get_texts()[0].get_text()
    assert FIGURE_FILES["audio"] == "fig8a_audio.png"
