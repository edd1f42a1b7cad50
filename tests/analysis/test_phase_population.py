"""Across runs: bimodality (dip test, jitter, BH), onset distribution, catastrophe flags."""

import numpy as np
import pandas as pd
import pytest

from thomas.analysis.bimodality import bimodality_by_step, jitter, lattice_spacing
from thomas.analysis.catastrophe import (
    GILMORE_FLAGS,
    catastrophe_flags,
    onset_distribution,
    success_trials,
)
from thomas.analysis.generators import curve_collection
from thomas.analysis.phase import PhaseDetector


def _table(values_by_run, step=0):
    return pd.DataFrame({"run": [str(i) for i in range(len(values_by_run))],
                         "step": step, "value": values_by_run})


def test_dip_test_calibrated_on_unimodal_and_powerful_on_bimodal():
    rng = np.random.default_rng(0)
    unimodal = pd.concat([_table(rng.normal(size=60), step) for step in range(20)])
    table = bimodality_by_step(unimodal, n_steps=20, seed=0)
    assert table["bimodal"].sum() <= 1
    bimodal = _table(np.concatenate([rng.normal(0, 0.1, 30), rng.normal(1, 0.1, 30)]))
    assert bimodality_by_step(bimodal, seed=0)["bimodal"].all()


def test_discrete_rates_are_jittered_within_the_lattice():
    values = np.random.default_rng(1).binomial(10, 0.5, 200) / 10
    assert lattice_spacing(values) == pytest.approx(0.1)
    jittered = jitter(values, np.random.default_rng(2))
    assert np.all(np.abs(jittered - values) <= 0.05) and len(np.unique(jittered)) == 200
    assert lattice_spacing(np.random.default_rng(3).normal(size=50)) is None
    assert success_trials(values) == 10
    rng = np.random.default_rng(4)
    unimodal = pd.concat([_table(rng.binomial(10, 0.5, 60) / 10, s) for s in range(10)])
    table = bimodality_by_step(unimodal, seed=0)
    assert table["jittered"].all() and not table["bimodal"].any()


def test_two_level_samples_keep_their_two_clusters():
    """0/1 values: a 50/50 split is bimodal, a 95/5 split and a binomial comb are not."""
    rng = np.random.default_rng(5)
    halves = pd.concat([_table(rng.permutation(np.repeat([0.0, 1.0], 50)), s) for s in range(5)])
    table = bimodality_by_step(halves, seed=0)
    assert table["jittered"].all() and table["bimodal"].all()
    rare = pd.concat([_table(rng.permutation(np.repeat([0.0, 1.0], [95, 5])), s) for s in range(10)])
    assert not bimodality_by_step(rare, seed=0)["bimodal"].any()
    jittered = jitter(np.repeat([0.0, 1.0], 50), np.random.default_rng(6))
    assert np.all(np.abs(jittered - np.repeat([0.0, 1.0], 50)) <= 0.05 + 1e-12)
    # a known lattice (success out of 10 pushes): 0/1 rates are its two ends, jittered by +-0.05
    known = jitter(np.repeat([0.0, 1.0], 50), np.random.default_rng(7), spacing=0.1)
    assert np.all(np.abs(known - np.repeat([0.0, 1.0], 50)) <= 0.05 + 1e-12)
    assert bimodality_by_step(halves, spacing=0.1, seed=0)["bimodal"].all()
    comb = pd.concat([_table(rng.binomial(10, 0.5, 100) / 10, s) for s in range(5)])
    assert not bimodality_by_step(comb, spacing=0.1, seed=0)["bimodal"].any()
    with pytest.raises(ValueError, match="spacing must be finite and > 0"):
        jitter(np.zeros(3), rng, spacing=0.0)


def test_flags_on_fold_runs_and_on_smooth_runs():
    folds, _ = curve_collection("stochastic_fold", 16, n_steps=250, seed=2)
    results = PhaseDetector().detect(folds)
    flags = {f.flag: f for f in catastrophe_flags(folds, results, seed=0)}
    assert tuple(flags) == GILMORE_FLAGS
    assert flags["sudden jumps"].evidence and flags["critical slowing down"].evidence
    assert not flags["hysteresis"].tested and "not testable" in flags["hysteresis"].note
    assert flags["divergence"].evidence is None

    smooth, _ = curve_collection("exponential", 16, n_steps=250, seed=3, noise="binomial")
    results = PhaseDetector().detect(smooth)
    flags = {f.flag: f for f in catastrophe_flags(smooth, results, seed=0)}
    assert not flags["sudden jumps"].evidence
    assert not flags["anomalous variance"].tested


def test_onset_distribution_summary():
    curves, truth = curve_collection("logistic_jump", 20, n_steps=200, seed=5, width=2,
                                     onset=100.0)
    summary = onset_distribution(PhaseDetector().detect(curves), seed=0)
    assert summary["n_transitions"] == 20
    assert summary["median_ci"][0] <= 100 <= summary["median_ci"][1] + 1
    assert abs(summary["median"] - 100) < 2
