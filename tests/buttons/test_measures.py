"""Detection, calibration, information and learning-curve measures against independent oracles."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.stats import entropy
from sklearn.metrics import average_precision_score, brier_score_loss, log_loss

from thomas.buttons.measures import (
    area_under_curve,
    average_precision,
    brier_score,
    entropy_parts,
    log_loss_bits,
    precision_at_k,
    pushes_to_threshold,
    surprise_bits,
)
from thomas.errors import InputError


@pytest.mark.parametrize("seed", range(6))
def test_average_precision_matches_sklearn_with_ties(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 300))
    labels = rng.random(n) < rng.uniform(0.02, 0.5)
    labels[0] = True
    # coarse scores: many exact ties, as a saturated visual model gives
    scores = np.round(rng.random(n) + 0.5 * labels, int(rng.integers(0, 3)))
    assert average_precision(scores, labels) == pytest.approx(average_precision_score(labels, scores), abs=1e-12)


def test_average_precision_perfect_random_and_empty():
    labels = np.array([1, 0, 1, 0, 0, 0], dtype=bool)
    assert average_precision([0.9, 0.1, 0.8, 0.2, 0.3, 0.0], labels) == 1.0
    # every score tied: AP is the share of positives
    assert average_precision(np.full(6, 0.4), labels) == pytest.approx(2 / 6)
    assert math.isnan(average_precision([0.2, 0.3], [False, False]))


def test_precision_at_k_is_the_expectation_over_tie_orders():
    scores = np.array([0.9, 0.5, 0.5, 0.5, 0.1, 0.5])
    labels = np.array([0, 1, 0, 1, 1, 0], dtype=bool)
    k = 3  # number of positives
    tied = np.flatnonzero(scores == 0.5)
    values = []
    for order in itertools.permutations(tied):
        ranking = [0, *order, 4]
        values.append(labels[ranking[:k]].mean())
    assert precision_at_k(scores, labels) == pytest.approx(np.mean(values))
    assert precision_at_k(scores, labels, k=1) == 0.0
    with pytest.raises(InputError):
        precision_at_k(scores, labels, k=7)


@pytest.mark.parametrize("seed", range(4))
def test_log_loss_and_brier_match_sklearn(seed):
    rng = np.random.default_rng(seed)
    scores = rng.uniform(0.01, 0.99, 200)
    labels = rng.random(200) < scores
    assert log_loss_bits(scores, labels) == pytest.approx(log_loss(labels, scores) / math.log(2), rel=1e-12)
    assert brier_score(scores, labels) == pytest.approx(brier_score_loss(labels, scores), rel=1e-12)


def test_surprise_is_minus_log2_of_the_outcome_probability():
    np.testing.assert_allclose(surprise_bits([0.25, 0.25, 0.5], [True, False, True]),
                               [2.0, -math.log2(0.75), 1.0])
    assert surprise_bits(1.0, False)[0] == pytest.approx(-math.log2(1.0 - (1.0 - 1e-15)))  # clipped, finite


@pytest.mark.parametrize("seed", range(5))
def test_entropy_parts_against_the_joint_table(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 40))
    visual = rng.dirichlet([1, 1], n)
    memory = rng.dirichlet([0.5, 0.5], n)
    joint = np.zeros((2, 2))
    for p in range(n):
        joint += np.outer(visual[p], memory[p]) / n
    p_v, p_m = joint.sum(axis=1), joint.sum(axis=0)
    mutual = sum(joint[a, o] * math.log2(joint[a, o] / (p_v[a] * p_m[o])) for a in range(2) for o in range(2))
    parts = entropy_parts(visual, memory)
    assert parts["h_m_bits"] == pytest.approx(entropy(p_m, base=2), abs=1e-12)
    assert parts["h_m_given_v_bits"] == pytest.approx(
        sum(p_v[a] * entropy(joint[a] / p_v[a], base=2) for a in range(2)), abs=1e-12)
    assert parts["i_m_v_bits"] == pytest.approx(mutual, abs=1e-12)


def test_entropy_parts_unpressed_patches_have_no_information():
    visual = np.column_stack([np.linspace(0.1, 0.9, 5), 1 - np.linspace(0.1, 0.9, 5)])
    parts = entropy_parts(visual, np.full((5, 2), 0.5))
    assert parts["h_m_bits"] == pytest.approx(1.0)
    assert parts["h_m_given_v_bits"] == pytest.approx(1.0)
    assert parts["i_m_v_bits"] == pytest.approx(0.0, abs=1e-12)


def test_area_under_curve_by_hand_and_threshold_censoring():
    pushes = [0, 10, 25, 50, 100, 150]
    success = [0.0, 0.2, 0.5, 0.9, 0.8, 1.0]
    by_hand = (15 * (0.2 + 0.5) + 25 * (0.5 + 0.9) + 50 * (0.9 + 0.8) + 50 * (0.8 + 1.0)) / 2 / 140
    assert area_under_curve(pushes, success, start=10, stop=150) == pytest.approx(by_hand)
    assert area_under_curve(pushes, np.full(6, 0.7), start=10, stop=150) == pytest.approx(0.7)
    assert pushes_to_threshold(pushes, success, 0.9) == 50
    assert pushes_to_threshold(pushes, success, 0.95) == 150
    assert pushes_to_threshold(pushes, success, 1.01) is None
    with pytest.raises(InputError):
        area_under_curve(pushes, success, start=5, stop=150)
    with pytest.raises(InputError):
        pushes_to_threshold([10, 5], [0, 1], 0.5)
