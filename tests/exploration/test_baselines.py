"""Bandit and intrinsic-motivation baselines on problems whose answer is known."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from thomas.exploration import CandidatePatches, available_strategies, landing_distribution, make_strategy
from thomas.exploration.beta_posterior import PRIOR_MEAN_FLOOR, beta_posterior
from thomas.exploration.learning_progress import UNKNOWN_PROGRESS, learning_progress
from thomas.errors import InputError

BASELINES = ("thompson_sampling", "bayes_ucb", "epsilon_greedy", "learning_progress")
MEANS = np.array([0.3, 0.4, 0.5, 0.6, 0.7])
"""Ring probabilities of a 5-armed Bernoulli bandit; arm 4 is best by 0.1."""
HORIZON = 300
N_SEEDS = 20


def _candidates(counts, prior):
    prior = np.broadcast_to(np.asarray(prior, dtype=float), (counts.shape[0],))
    return CandidatePatches(np.arange(counts.shape[0]), np.column_stack([1 - prior, prior]), counts, 1.0)


def _play(name, seed, *, prior=0.5, horizon=HORIZON, **params):
    """Pulls per arm after ``horizon`` decisions on the bandit :data:`MEANS`."""
    rng = np.random.default_rng(seed)
    strategy = make_strategy(name, **params)
    counts = np.zeros((MEANS.size, 2), dtype=np.int64)
    for _ in range(horizon):
        choice, _ = strategy.choose(_candidates(counts, prior), rng)
        rang = bool(rng.random() < MEANS[choice])
        counts[choice, int(rang)] += 1
        strategy.update(choice, 0.5, rang)
    return counts.sum(axis=1)


def test_baselines_are_registered():
    assert set(BASELINES) <= set(available_strategies())


@pytest.mark.parametrize("name", ["thompson_sampling", "bayes_ucb", "epsilon_greedy"])
def test_bandit_regret_is_far_below_random_and_the_best_arm_is_found(name):
    regret = []
    best_found = 0
    for seed in range(N_SEEDS):
        pulls = _play(name, seed)
        regret.append(float(pulls @ (MEANS.max() - MEANS)))
        best_found += int(np.argmax(pulls) == MEANS.argmax())
    random_regret = HORIZON * (MEANS.max() - MEANS.mean())  # uniform choice, exactly
    assert np.mean(regret) < 0.4 * random_regret  # measured 14-19 of 60; greedy exploitation: 23, best arm 11 of 20
    assert best_found >= 14  # of 20


def test_random_regret_matches_its_formula():
    regret = [float(_play("random", seed) @ (MEANS.max() - MEANS)) for seed in range(N_SEEDS)]
    expected = HORIZON * (MEANS.max() - MEANS.mean())
    # sd of one run's regret: HORIZON draws of a variable with values 0, 0.1, ..., 0.4 uniformly
    sd = np.sqrt(HORIZON * np.var(MEANS.max() - MEANS) / N_SEEDS)
    assert abs(np.mean(regret) - expected) < 4 * sd


def test_an_informative_visual_prior_lowers_thompson_regret():
    flat = [float(_play("thompson_sampling", s, horizon=60) @ (MEANS.max() - MEANS)) for s in range(N_SEEDS)]
    told = [float(_play("thompson_sampling", s, horizon=60, prior=MEANS) @ (MEANS.max() - MEANS))
            for s in range(N_SEEDS)]
    assert np.mean(told) < np.mean(flat)


def test_beta_posterior_is_the_visual_prior_updated_by_the_counts():
    counts = np.array([[0, 0], [3, 1], [0, 5]])
    a, b = beta_posterior(_candidates(counts, [0.25, 0.5, 1.0]), 2.0)
    np.testing.assert_allclose(a, [0.5, 2.0, 2.0 * (1 - PRIOR_MEAN_FLOOR) + 5])
    np.testing.assert_allclose(b, [1.5, 4.0, 2.0 * PRIOR_MEAN_FLOOR])
    with pytest.raises(InputError):
        beta_posterior(_candidates(counts, 0.5), 0.0)


def test_bayes_ucb_index_is_the_beta_quantile():
    counts = np.array([[4, 1], [0, 0], [1, 6]])
    strategy = make_strategy("bayes_ucb")
    rng = np.random.default_rng(0)
    for t in (1, 2, 3):
        candidates = _candidates(counts, 0.3)
        a, b = beta_posterior(candidates, 2.0)
        np.testing.assert_allclose(strategy.scores(candidates), stats.beta.ppf(1 - 1 / (t + 1), a, b), rtol=1e-9)
        strategy.choose(candidates, rng)


def test_epsilon_greedy_explores_at_its_rate():
    strategy = make_strategy("epsilon_greedy", epsilon=0.2)
    rng = np.random.default_rng(3)
    counts = np.array([[5, 0], [0, 5], [5, 0], [2, 2]])
    candidates = _candidates(counts, 0.5)
    greedy = make_strategy("exploitation", criterion="ring").scores(candidates).argmax()
    n, explored = 2000, 0
    for _ in range(n):
        choice, _ = strategy.choose(candidates, rng)
        explored += strategy.exploring_
        if not strategy.exploring_:
            assert choice == greedy
    low, high = stats.binomtest(explored, n, 0.2).proportion_ci(0.999)
    assert low <= 0.2 <= high


def test_learning_progress_formula_and_unknown_regions():
    assert learning_progress([0.9, 0.8, 0.7, 0.4, 0.3, 0.2], 3) == pytest.approx(0.5)
    assert learning_progress([0.1, 0.9, 0.9, 0.4, 0.3, 0.2], 2) == pytest.approx((0.9 + 0.4) / 2 - (0.3 + 0.2) / 2)
    assert learning_progress([0.6, 0.3, 0.0], 3) == pytest.approx(0.45)  # older half takes the odd one
    assert learning_progress([0.5, 0.5, 0.5], 3) == pytest.approx(0.0)
    assert learning_progress([0.4], 3) == UNKNOWN_PROGRESS


def test_learning_progress_prefers_the_learnable_region():
    # three regions of a 12-column grid (4x4 regions): patches 0, 4 and 8 lie in regions 0, 1, 2.
    # region 0 is learnable (error halves with each press), region 1 is noise (error 0.5 always),
    # region 2 is already learned (error 0): IAC must spend its pushes in region 0 while it progresses.
    strategy = make_strategy("learning_progress", n_columns=12, epsilon=0.0)
    rng = np.random.default_rng(0)
    candidates = _candidates(np.zeros((3, 2), dtype=np.int64), 0.5)
    candidates = CandidatePatches(np.array([0, 4, 8]), candidates.visual_proba, candidates.counts, 1.0)
    presses = np.zeros(3, dtype=int)
    for _ in range(12):
        choice, _ = strategy.choose(candidates, rng)
        error = [0.9 * 0.6 ** presses[0], 0.5, 0.0][choice]
        presses[choice] += 1
        strategy.update(int(candidates.patches[choice]), 1.0 - error, True)
    assert presses[0] >= 8
    np.testing.assert_array_equal(strategy.regions([0, 3, 4, 47, 48]), [0, 0, 1, 2, 3])


@pytest.mark.parametrize("name", BASELINES)
def test_landing_aware_choice_is_the_behaviour_onto_the_verified_patch(name):
    # two behaviours certain to land on patch 0 (rang 20 of 20) and patch 2 (silent 20 of 20)
    mean = np.array([[5.0, 5.0], [25.0, 5.0]])
    landing = landing_distribution(mean, np.full((2, 2), 0.5), (20, 40))
    counts = np.zeros((landing.patches.size, 2), dtype=np.int64)
    counts[landing.patches == 0] = [0, 20]
    counts[landing.patches == 2] = [20, 0]
    candidates = _candidates(counts, 0.5)
    candidates = CandidatePatches(landing.patches, candidates.visual_proba, counts, 1.0)
    params = {"epsilon": 0.0} if name in ("epsilon_greedy", "learning_progress") else {}
    strategy = make_strategy(name, **params)
    rng = np.random.default_rng(0)
    if name == "learning_progress":
        strategy = make_strategy(name, n_columns=4, region_size=1, epsilon=0.0)
        for error in (0.9, 0.5, 0.1):
            strategy.update(0, 1.0 - error, True)
        for _ in range(3):
            strategy.update(2, 0.5, True)
    choice, _ = strategy.choose(candidates, rng, landing)
    assert choice == 0
