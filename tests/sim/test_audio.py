"""Simulated microphone and buzzer detector: synthetic signals with known ground truth."""

import numpy as np
import pytest

from thomas.sim.audio import AUDIO_RATE_HZ, BuzzerDetector, synthesize_push_audio

DT_S = 0.002
N_STEPS = 400  # 0.8 s


def _push(rng, ring_from=None, ring_to=None, buzzer_hz=2500.0, moving=True):
    ringing = np.zeros((N_STEPS, 2), bool)
    if ring_from is not None:
        ringing[ring_from:ring_to, 1] = True
    speed = np.where(moving, 1.5 * np.sin(np.linspace(0, np.pi, N_STEPS)) ** 2, 0.0)
    return synthesize_push_audio(ringing, np.array([1900.0, buzzer_hz]), speed, DT_S, rng)


def test_signal_shape_and_range():
    audio = _push(np.random.default_rng(0), 100, 200)
    assert audio.dtype == np.float32 and audio.shape == (int(N_STEPS * DT_S * AUDIO_RATE_HZ),)
    assert np.abs(audio).max() <= 1.0


def test_detector_finds_the_tone_and_its_timing():
    audio = _push(np.random.default_rng(1), 150, 250, buzzer_hz=3100.0)
    events = BuzzerDetector().events(audio)
    assert len(events) == 1
    assert events[0].onset_s == pytest.approx(0.30, abs=0.04)
    assert events[0].offset_s == pytest.approx(0.50, abs=0.04)
    assert events[0].peak_hz == pytest.approx(3100.0, abs=40.0)


def test_detector_accuracy_over_many_synthetic_pushes():
    """Calibration (false alarms on silent pushes) and power (hits on rung pushes)."""
    rng = np.random.default_rng(2)
    detector = BuzzerDetector()
    false_alarms = sum(detector.detect(_push(rng)) for _ in range(150))
    hits = 0
    for _ in range(150):
        start = int(rng.integers(50, 250))
        hits += detector.detect(_push(rng, start, start + 75, buzzer_hz=rng.uniform(1800, 3600)))
    assert false_alarms / 150 <= 0.03
    assert hits / 150 >= 0.95


def test_tones_outside_the_buzzer_band_are_ignored_and_bad_input_raises():
    rng = np.random.default_rng(3)
    detector = BuzzerDetector()
    t = np.arange(int(N_STEPS * DT_S * AUDIO_RATE_HZ)) / AUDIO_RATE_HZ
    whine = 0.2 * np.sin(2 * np.pi * 700.0 * t)  # a loud pure tone below the buzzer band
    assert not any(detector.detect(_push(rng) + whine) for _ in range(20))
    with pytest.raises(ValueError, match="1-D"):
        detector.detect(np.zeros((10, 2)))
