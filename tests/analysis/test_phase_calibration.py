"""Calibration of the transition test: false positives on smooth curves of every kind and noise."""

import itertools
import zlib

import numpy as np
import pytest

from thomas.analysis.generators import curve_collection
from thomas.analysis.phase import PhaseDetector

NOISES = {
    "gaussian": {"noise": "gaussian", "sd": 0.08},
    "ar1": {"noise": "ar1", "sd": 0.08, "phi": 0.8},
    "binomial": {"noise": "binomial", "trials": 10},
}
MAX_FALSE_POSITIVE_RATE = 0.05


@pytest.mark.parametrize(("kind", "noise"),
                         list(itertools.product(["exponential", "power", "linear"], NOISES)))
def test_false_positive_rate_on_smooth_curves(kind, noise):
    curves, _ = curve_collection(kind, 40, n_steps=200, seed=zlib.crc32(f"{kind}{noise}".encode()),
                                 direction="fall" if noise == "ar1" else "rise", **NOISES[noise])
    results = PhaseDetector().detect(curves)
    assert np.mean([r.transition for r in results]) <= MAX_FALSE_POSITIVE_RATE


@pytest.mark.slow
@pytest.mark.parametrize("n_steps", [150, 600])
@pytest.mark.parametrize("noise", [{"noise": "binomial", "trials": 1},
                                   {"noise": "ar1", "sd": 0.1, "phi": 0.9}])
def test_false_positive_rate_hard_noise_large_sample(n_steps, noise):
    rates = []
    for kind in ("exponential", "power", "linear"):
        curves, _ = curve_collection(kind, 150, n_steps=n_steps, seed=n_steps, **noise)
        rates.append(np.mean([r.transition for r in PhaseDetector().detect(curves)]))
    assert max(rates) <= MAX_FALSE_POSITIVE_RATE


def test_power_on_clear_jumps_under_every_noise():
    for noise, options in NOISES.items():
        curves, _ = curve_collection("logistic_jump", 30, n_steps=200, seed=1, width=2, **options)
        assert np.mean([r.transition for r in PhaseDetector().detect(curves)]) >= 0.95, noise
