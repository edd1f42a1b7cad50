"""The landing distribution and the ring criterion against hand sums and scipy's normal CDF."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import norm

from thomas.exploration.base import CandidatePatches
from thomas.exploration.exploitation import Exploitation
from thomas.exploration.landing import landing_distribution


def _axis_cells(mu, sigma, n_cells, size):
    """Per-cell probabilities of one axis from scipy's CDF, shape (n_cells,)."""
    edges = np.arange(n_cells + 1) * size
    return np.diff(norm.cdf(edges, loc=mu, scale=sigma))


def test_expectation_adds_the_outside_value_times_the_outside_mass():
    # a press predicted on the left edge: half of the x mass falls outside the image
    mean, std, shape = np.array([[0.0, 50.0]]), np.array([[6.0, 4.0]]), (100, 120)
    distribution = landing_distribution(mean, std, shape, patch_size_px=10)
    inside = (norm.cdf(120, 0.0, 6.0) - norm.cdf(0, 0.0, 6.0)) * (norm.cdf(100, 50.0, 4.0) - norm.cdf(0, 50.0, 4.0))
    assert distribution.outside[0] == pytest.approx(1.0 - inside, abs=1e-12)
    ones = np.ones(distribution.patches.size)
    # kept patches carry the whole in-image mass: E = inside * 1 + (1 - inside) * (-1)
    assert distribution.expect(ones, -1.0)[0] == pytest.approx(2.0 * inside - 1.0, abs=1e-12)
    assert distribution.expect(ones, 0.0)[0] == pytest.approx(inside, abs=1e-12)


def test_kept_patches_are_the_fewest_covering_patch_mass_of_the_product():
    mean, std, shape, size = np.array([[55.0, 47.0]]), np.array([[12.0, 9.0]]), (100, 120), 10
    px, py = _axis_cells(55.0, 12.0, 12, size), _axis_cells(47.0, 9.0, 10, size)

    # the documented rule (landing.py): AXIS_MASS = 0.999 per axis, then PATCH_MASS = 0.99 of the product
    def kept_axis(p):  # decreasing probability until 0.999 of the axis' mass is covered
        order = np.argsort(-p, kind="stable")
        count = int(np.searchsorted(np.cumsum(p[order]), 0.999 * p.sum()) + 1)
        return order[:count]

    cx, cy = kept_axis(px), kept_axis(py)
    product = np.sort((py[cy][:, None] * px[cx][None, :]).ravel())[::-1]
    cumulative = np.cumsum(product)
    expected = int(np.flatnonzero(cumulative >= 0.99 * product.sum())[0]) + 1
    assert expected < product.size  # the rule truncates here
    distribution = landing_distribution(mean, std, shape, patch_size_px=size, max_patches=1000)
    kept = distribution.probability[distribution.indptr[0]:distribution.indptr[1]]
    assert kept.size == expected
    assert np.all(kept > 0)
    # rescaled to the in-image mass, in decreasing order
    np.testing.assert_allclose(kept, product[:expected] * px.sum() * py.sum() / cumulative[expected - 1], rtol=1e-9)


def test_ring_score_is_the_buzzer_rate_with_the_visual_prior_worth_one_press():
    visual = np.array([[0.8, 0.2], [0.5, 0.5], [0.1, 0.9]])
    counts = np.array([[3, 1], [0, 0], [2, 5]])  # (silent, buzzer) presses per patch
    candidates = CandidatePatches(np.array([2, 5, 9]), visual, counts, 1.0)
    scores = Exploitation(criterion="ring").scores(candidates)
    np.testing.assert_allclose(scores, [(1 + 0.2) / 5, 0.5 / 1, (5 + 0.9) / 8], rtol=1e-14)


@pytest.mark.parametrize("mean", [[np.nan, 5.0], [5.0, np.inf]])
def test_a_non_finite_mean_with_a_finite_std_is_refused(mean):
    with pytest.raises(ValueError, match="mean_px must be finite"):
        landing_distribution(np.array([mean]), np.array([[1.0, 1.0]]), (100, 120))


def test_concatenation_equals_the_distribution_of_the_stacked_behaviours():
    rng = np.random.default_rng(4)
    shape = (120, 160)
    first_mean = rng.uniform([0, 0], [160, 120], (30, 2))
    second_mean = np.vstack([first_mean[:3] + 0.5, rng.uniform([0, 0], [160, 120], (7, 2))])
    first_std, second_std = rng.uniform(0.5, 15, (30, 2)), rng.uniform(0.5, 15, (10, 2))
    joined = landing_distribution(first_mean, first_std, shape).concatenate(
        landing_distribution(second_mean, second_std, shape))
    stacked = landing_distribution(np.vstack([first_mean, second_mean]), np.vstack([first_std, second_std]), shape)
    for name in ("indptr", "positions", "probability", "outside", "patches"):
        np.testing.assert_array_equal(getattr(joined, name), getattr(stacked, name), err_msg=name)
