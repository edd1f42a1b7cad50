"""Exploration strategies: registry, the O(|S|) uncertainty reduction vs naive recomputation."""

from decimal import Decimal, localcontext

import numpy as np
import pytest

from thomas.exploration import (
    CandidatePatches,
    available_strategies,
    make_strategy,
)
from thomas.exploration.uncertainty_reduction import (
    conditional_entropy,
    expected_entropy_change,
    expected_entropy_change_naive,
)
from thomas.learning.memory import smoothed_probabilities

HIGH_PRECISION_DIGITS = 50


def _random_candidates(n, seed, *, max_count=6):
    rng = np.random.default_rng(seed)
    buzzer = rng.random(n)
    visual = np.column_stack([1.0 - buzzer, buzzer])
    counts = rng.integers(0, max_count, (n, 2))
    return visual, counts


def _decimal_expected_after(visual, counts, smoothing, candidates):
    """E[H(M|V,p)] in bits for the given candidates, every entropy recomputed at 50 digits.

    The joint table of each hypothetical memory is rebuilt exactly (Decimal sums over all patches,
    with patch p's row replaced), then H(M|V) = sum J log(P(V)/J) is evaluated from scratch.
    """
    with localcontext() as context:
        context.prec = HIGH_PRECISION_DIGITS
        n, n_outcomes = counts.shape
        alpha = Decimal(repr(float(smoothing)))
        v = [[Decimal(repr(float(x))) for x in row] for row in visual]
        c = [[Decimal(int(x)) for x in row] for row in counts]

        def memory_row(row):
            total = sum(row) + n_outcomes * alpha
            return [(x + alpha) / total for x in row]

        m = [memory_row(row) for row in c]
        marginal = [sum(v[p][a] for p in range(n)) / n for a in range(visual.shape[1])]
        base_joint = [
            [sum(v[p][a] * m[p][o] for p in range(n)) for o in range(n_outcomes)]
            for a in range(visual.shape[1])
        ]
        log2 = Decimal(2).ln()
        result = {}
        for p in candidates:
            expected = Decimal(0)
            for o in range(n_outcomes):
                row = list(c[p])
                row[o] += 1
                new = memory_row(row)
                entropy = Decimal(0)
                for a in range(visual.shape[1]):
                    for o2 in range(n_outcomes):
                        joint = (base_joint[a][o2] - v[p][a] * m[p][o2] + v[p][a] * new[o2]) / n
                        entropy += joint * (marginal[a] / joint).ln()
                expected += m[p][o] * entropy / log2
            result[p] = expected
        return result


def test_registry_names_and_unknown_name_lists_valid_ones():
    names = available_strategies()
    assert {"uncertainty_reduction", "exploitation", "random", "uncertainty_sampling"} <= set(names)
    with pytest.raises(ValueError) as info:
        make_strategy("curiosity")
    for name in names:
        assert name in str(info.value)


@pytest.mark.parametrize("smoothing", [0.0, 0.5, 1.0])
def test_fast_equals_naive_recomputation_small(smoothing):
    visual, counts = _random_candidates(60, seed=1)
    fast = expected_entropy_change(visual, counts, smoothing)
    naive = expected_entropy_change_naive(visual, counts, smoothing)
    np.testing.assert_allclose(fast, naive, rtol=0, atol=1e-13)
    assert np.argmin(fast) == np.argmin(naive)


def test_fast_equals_naive_and_direct_difference_on_a_tiny_set():
    visual, counts = _random_candidates(5, seed=2)
    fast = expected_entropy_change(visual, counts, 1.0)
    before = conditional_entropy(visual, smoothed_probabilities(counts, 1.0))
    memory = smoothed_probabilities(counts, 1.0)
    for p in range(5):
        expected = 0.0
        for o in range(2):
            after = counts.copy()
            after[p, o] += 1
            expected += memory[p, o] * conditional_entropy(visual, smoothed_probabilities(after, 1.0))
        assert fast[p] == pytest.approx(expected - before, abs=1e-14)


def test_fast_matches_high_precision_reference_on_random_set():
    visual, counts = _random_candidates(40, seed=3)
    fast = expected_entropy_change(visual, counts, 1.0)
    reference = _decimal_expected_after(visual, counts, 1.0, range(40))
    before = float(conditional_entropy(visual, smoothed_probabilities(counts, 1.0)))
    ordered = sorted(range(40), key=lambda p: (reference[p], p))
    assert int(np.argmin(fast)) == ordered[0]
    # the *differences* between candidates agree to far below float64 resolution of H itself
    gaps_fast = fast - fast[ordered[0]]
    gaps_reference = np.array([float(reference[p] - reference[ordered[0]]) for p in range(40)])
    np.testing.assert_allclose(gaps_fast, gaps_reference, rtol=1e-9, atol=1e-22)
    assert before > 0


def _near_tie(relative_perturbation):
    """|S| = 3072 with a twin of the best patch whose Pr(V=buzzer) is perturbed slightly."""
    n = 3072
    visual, counts = _random_candidates(n, seed=4)
    best = int(np.argmin(expected_entropy_change(visual, counts, 1.0)))
    twin = (best + 1234) % n
    counts[twin] = counts[best]
    buzzer = visual[best, 1] * (1.0 + relative_perturbation)
    visual[twin] = [1.0 - buzzer, buzzer]
    reference = _decimal_expected_after(visual, counts, 1.0, [best, twin])
    gap = float(reference[twin] - reference[best])
    return visual, counts, best, twin, gap


@pytest.mark.parametrize("relative_perturbation", [1e-4, -1e-4])
def test_near_tie_1e14_bits_same_choice_as_naive_and_reference(relative_perturbation):
    """The DESIGN's case: best and second best ~1e-14 bits apart at |S| = 3072."""
    visual, counts, best, twin, gap = _near_tie(relative_perturbation)
    assert 1e-15 < abs(gap) < 1e-13
    winner = twin if gap < 0 else best
    fast = expected_entropy_change(visual, counts, 1.0)
    naive = expected_entropy_change_naive(visual, counts, 1.0)
    assert int(np.argmin(fast)) == winner
    assert int(np.argmin(naive)) == winner
    assert fast[twin] - fast[best] == pytest.approx(gap, rel=1e-4)


@pytest.mark.parametrize("relative_perturbation", [1e-6, -1e-6, 1e-7, -1e-7])
def test_near_tie_below_naive_resolution_still_matches_high_precision(relative_perturbation):
    """Gaps of 1e-17..1e-18 bits: beyond float64 recomputation of H (~1e-16), not of the change."""
    visual, counts, best, twin, gap = _near_tie(relative_perturbation)
    assert 1e-19 < abs(gap) < 1e-16
    fast = expected_entropy_change(visual, counts, 1.0)
    assert int(np.argmin(fast)) == (twin if gap < 0 else best)
    assert fast[twin] - fast[best] == pytest.approx(gap, rel=1e-2)


def test_exact_tie_broken_at_random_with_the_runs_generator():
    visual, counts = _random_candidates(50, seed=5)
    strategy = make_strategy("uncertainty_reduction")
    best = strategy.select(
        CandidatePatches(np.arange(50) * 3, visual, counts, 1.0), np.random.default_rng(0)
    )
    low = best // 2
    visual[low], counts[low] = visual[best], counts[best]
    candidates = CandidatePatches(np.arange(50) * 3, visual, counts, 1.0)
    scores = strategy.scores(candidates)
    assert scores[low] == scores[best] == scores.max()
    picks = [strategy.select(candidates, np.random.default_rng(seed)) for seed in range(40)]
    assert set(picks) == {low, best}
    assert picks == [strategy.select(candidates, np.random.default_rng(seed)) for seed in range(40)]


def test_uncertainty_reduction_prefers_disagreement_over_verified_patches():
    # patch 0: visual says buzzer, memory verified buzzer 20x; patch 1: visual says buzzer, never
    # pressed; pressing 1 is expected to reduce H(M|V) more than pressing 0 again.
    visual = np.array([[0.1, 0.9], [0.1, 0.9], [0.9, 0.1], [0.9, 0.1]])
    counts = np.array([[0, 20], [0, 0], [20, 0], [15, 0]])
    change = expected_entropy_change(visual, counts, 1.0)
    assert change[1] < change[0]
    assert np.argmin(change) == 1


def test_exploitation_criterion():
    visual = np.array([[0.5, 0.5], [0.2, 0.8], [0.9, 0.1]])
    counts = np.array([[0, 9], [0, 0], [5, 0]])
    candidates = CandidatePatches(np.array([3, 7, 9]), visual, counts, 1.0)
    memory = smoothed_probabilities(counts, 1.0)
    entropy_bits = -(memory * np.log2(memory)).sum(axis=1)
    expected = memory[:, 1] + visual[:, 1] - entropy_bits
    strategy = make_strategy("exploitation")
    np.testing.assert_allclose(strategy.scores(candidates), expected)
    assert strategy.select(candidates, np.random.default_rng(0)) == 0


def test_uncertainty_sampling_picks_most_uncertain_visual_prediction():
    visual = np.array([[0.05, 0.95], [0.45, 0.55], [0.7, 0.3]])
    candidates = CandidatePatches(np.array([0, 1, 2]), visual, np.zeros((3, 2), int), 1.0)
    assert make_strategy("uncertainty_sampling").select(candidates, np.random.default_rng(0)) == 1


def test_random_choice_is_uniform_and_seeded():
    visual, counts = _random_candidates(4, seed=6)
    candidates = CandidatePatches(np.arange(4), visual, counts, 1.0)
    strategy = make_strategy("random")
    picks = [strategy.select(candidates, np.random.default_rng(7)) for _ in range(2)]
    assert picks[0] == picks[1]
    rng = np.random.default_rng(8)
    frequencies = np.bincount([strategy.select(candidates, rng) for _ in range(4000)], minlength=4)
    # chi-square goodness of fit, 3 dof, critical value 16.27 at alpha = 0.001
    chi2 = ((frequencies - 1000.0) ** 2 / 1000.0).sum()
    assert chi2 < 16.27


def test_candidate_patches_validation():
    visual = np.array([[0.5, 0.5], [0.5, 0.5]])
    with pytest.raises(ValueError, match="ascending"):
        CandidatePatches(np.array([3, 3]), visual, np.zeros((2, 2), int), 1.0)
    with pytest.raises(ValueError, match="sum to 1"):
        CandidatePatches(np.array([0, 1]), visual * 2, np.zeros((2, 2), int), 1.0)
    with pytest.raises(ValueError, match="smoothing"):
        CandidatePatches(np.array([0, 1]), visual, np.zeros((2, 2), int), -1.0)


from hypothesis import given, settings
from hypothesis import strategies as st


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(1, 12),
    smoothing=st.sampled_from([0.0, 0.5, 1.0]),
    seed=st.integers(0, 2**32 - 1),
    degenerate=st.booleans(),
)
def test_fast_equals_naive_property(n, smoothing, seed, degenerate):
    """Includes certain visual predictions (0 or 1) and unvisited patches with alpha = 0."""
    rng = np.random.default_rng(seed)
    buzzer = rng.random(n)
    if degenerate:
        buzzer = np.where(rng.random(n) < 0.5, np.round(buzzer), buzzer)
    visual = np.column_stack([1.0 - buzzer, buzzer])
    counts = rng.integers(0, 4, (n, 2)) * (rng.random((n, 1)) < 0.7)
    fast = expected_entropy_change(visual, counts, smoothing)
    naive = expected_entropy_change_naive(visual, counts, smoothing)
    assert np.all(np.isfinite(fast))
    np.testing.assert_allclose(fast, naive, rtol=0, atol=1e-12)


# --- landing-aware decisions (issue 10) -------------------------------------------------------

from scipy.stats import multivariate_normal  # noqa: E402

from thomas.exploration.landing import (  # noqa: E402
    landing_distribution,
    landing_distribution_naive,
)
from thomas.exploration.uncertainty_reduction import expected_entropy_landing_naive  # noqa: E402

IMAGE = (60, 80)  # (H, W): a 6 x 8 grid of 10-px patches


def _random_predictions(k, seed):
    rng = np.random.default_rng(seed)
    mean = rng.uniform([-15.0, -15.0], [IMAGE[1] + 15.0, IMAGE[0] + 15.0], (k, 2))
    std = rng.uniform(0.3, 25.0, (k, 2))
    std[0] = 0.0  # a degenerate prediction
    std[1, 0] = 0.0
    return mean, std


def _rectangle_mass(mean, std, x0, x1, y0, y1):
    """Pr(x0 < X < x1, y0 < Y < y1) by inclusion-exclusion of scipy's bivariate normal CDF."""
    law = multivariate_normal(mean=mean, cov=np.diag(np.square(std)))
    return (law.cdf([x1, y1]) - law.cdf([x0, y1]) - law.cdf([x1, y0]) + law.cdf([x0, y0]))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_landing_compiled_equals_naive_grid(seed):
    mean, std = _random_predictions(40, seed)
    fast = landing_distribution(mean, std, IMAGE)
    naive = landing_distribution_naive(mean, std, IMAGE)
    np.testing.assert_array_equal(fast.patches, naive.patches)
    np.testing.assert_array_equal(fast.indptr, naive.indptr)
    np.testing.assert_array_equal(fast.positions, naive.positions)
    np.testing.assert_allclose(fast.probability, naive.probability, rtol=0, atol=1e-14)
    np.testing.assert_allclose(fast.outside, naive.outside, rtol=0, atol=1e-14)
    total = np.bincount(fast.rows, weights=fast.probability, minlength=40) + fast.outside
    np.testing.assert_allclose(total, 1.0, rtol=0, atol=1e-12)
    assert np.all(np.diff(fast.indptr) <= 25) and np.all(np.diff(fast.indptr) >= 1)


def test_landing_against_bivariate_normal_rectangles():
    """Outside mass and the ratios of kept patches' masses (rescaling keeps ratios) from scipy."""
    mean, std = np.array([[33.0, 27.0]]), np.array([[6.0, 4.0]])
    landing = landing_distribution(mean, std, IMAGE)
    inside = _rectangle_mass(mean[0], std[0], 0, IMAGE[1], 0, IMAGE[0])
    assert landing.outside[0] == pytest.approx(1.0 - inside, abs=1e-6)
    patches = landing.patches[landing.positions]
    exact = np.array([_rectangle_mass(mean[0], std[0], 10 * (p % 8), 10 * (p % 8 + 1),
                                      10 * (p // 8), 10 * (p // 8 + 1)) for p in patches])
    np.testing.assert_allclose(landing.probability / landing.probability[0], exact / exact[0],
                               rtol=1e-5)
    assert landing.mode()[0] == 2 * 8 + 3  # the patch holding the mean
    # a prediction far off the image lands outside with (almost) certainty
    far = landing_distribution(np.array([[-200.0, 30.0]]), np.array([[5.0, 5.0]]), IMAGE)
    assert far.outside[0] == pytest.approx(1.0, abs=1e-12)


def _landing_candidates(k, n_seed):
    mean, std = _random_predictions(k, n_seed)
    std = np.maximum(std, 1.0)
    landing = landing_distribution(mean, std, IMAGE)
    visual, counts = _random_candidates(landing.patches.size, n_seed + 100)
    return landing, CandidatePatches(landing.patches, visual, counts, 0.5)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_landing_uncertainty_reduction_same_values_and_choice_as_naive(seed):
    landing, candidates = _landing_candidates(25, seed)
    strategy = make_strategy("uncertainty_reduction")
    fast = -strategy.behaviour_scores(candidates, landing)
    naive = expected_entropy_landing_naive(candidates.visual_proba, candidates.counts, 0.5, landing)
    np.testing.assert_allclose(fast, naive, rtol=0, atol=1e-12)
    choice, score = strategy.choose(candidates, np.random.default_rng(0), landing)
    assert choice == int(np.argmin(naive))
    assert score == pytest.approx(-naive[choice], abs=1e-12)


def test_landing_exploitation_prefers_the_behaviour_that_lands_on_the_good_patch():
    """Two behaviours whose means lie in the same good patch: the one spread onto bad patches
    (mean on the patch's edge, large std) loses to the one centred on it; a point mapping ties."""
    mean = np.array([[35.0, 25.0], [39.5, 25.0]])
    std = np.array([[1.0, 1.0], [4.0, 1.0]])
    landing = landing_distribution(mean, std, IMAGE)
    patches = landing.patches
    good = 2 * 8 + 3
    counts = np.zeros((patches.size, 2), dtype=int)
    counts[:, 0] = 4  # verified silent everywhere ...
    counts[patches == good] = [0, 4]  # ... except the good patch
    buzzer = np.where(patches == good, 0.9, 0.1)
    candidates = CandidatePatches(patches, np.column_stack([1 - buzzer, buzzer]), counts, 0.5)
    exploit = make_strategy("exploitation")
    patch_scores = exploit.scores(candidates)
    expected = landing.expect(patch_scores, -1.0)
    rows = landing.rows
    by_hand = [sum(landing.probability[rows == k] * patch_scores[landing.positions[rows == k]])
               + landing.outside[k] * -1.0 for k in range(2)]
    np.testing.assert_allclose(expected, by_hand, rtol=0, atol=1e-14)
    assert exploit.choose(candidates, np.random.default_rng(0), landing)[0] == 0
    assert expected[0] > expected[1]


def test_ring_criterion_is_the_visual_prior_posterior_mean():
    visual = np.array([[0.2, 0.8], [0.9, 0.1], [0.5, 0.5]])
    counts = np.array([[0, 0], [1, 3], [4, 0]])
    candidates = CandidatePatches(np.arange(3), visual, counts, 1.0)
    ring = make_strategy("exploitation", criterion="ring").scores(candidates)
    np.testing.assert_allclose(ring, [0.8 / 1.0, (3 + 0.1) / 5.0, (0 + 0.5) / 5.0])
    with pytest.raises(ValueError, match="ring"):
        make_strategy("exploitation", criterion="greedy").scores(candidates)


def test_uncertainty_then_exploit_switches_on_its_own_signal():
    visual, counts = _random_candidates(30, 7)
    candidates = CandidatePatches(np.arange(30), visual, counts, 0.5)
    explore = make_strategy("uncertainty_reduction")
    exploit = make_strategy("exploitation")
    never = make_strategy("uncertainty_then_exploit", threshold_bits=0.0, patience=1)
    signal = 30 * max(explore.scores(candidates).max(), 0.0)
    for _ in range(4):
        choice, _ = never.choose(candidates, np.random.default_rng(0))
        assert choice == int(np.argmax(explore.scores(candidates))) and never.exploring_
    assert never.signal_bits_ == pytest.approx(signal, rel=1e-12)
    soon = make_strategy("uncertainty_then_exploit", threshold_bits=signal * 1.01, patience=3)
    modes = []
    for _ in range(5):
        choice, _ = soon.choose(candidates, np.random.default_rng(0))
        modes.append(soon.exploring_)
        expected = explore if soon.exploring_ else exploit
        assert choice == int(np.argmax(expected.scores(candidates)))
    assert modes == [True, True, False, False, False]
    with pytest.raises(ValueError, match="threshold_bits"):
        make_strategy("uncertainty_then_exploit", threshold_bits=-1.0).choose(candidates, np.random.default_rng(0))
    with pytest.raises(ValueError, match="patience"):
        make_strategy("uncertainty_then_exploit", patience=0).choose(candidates, np.random.default_rng(0))


def test_landing_rejects_bad_input():
    with pytest.raises(ValueError, match="shape"):
        landing_distribution(np.zeros((3, 2)), np.ones((2, 2)), IMAGE)
    with pytest.raises(ValueError, match=">= 0"):
        landing_distribution(np.zeros((1, 2)), -np.ones((1, 2)), IMAGE)
    with pytest.raises(ValueError, match="max_patches"):
        landing_distribution(np.zeros((1, 2)), np.ones((1, 2)), IMAGE, max_patches=0)
