"""Benchmark: uncertainty reduction's O(|S|) expected-entropy change vs the naive O(|S|^2) recomputation.

Prints the time per decision of :func:`expected_entropy_change` (compiled rank-one update) and of
:func:`expected_entropy_change_naive` (rebuild the memory table and H(M|V) for every candidate and
outcome) at several |S|, their ratio, the largest absolute difference of the two (bits) and whether
they choose the same patch. Target: <= 1 ms at |S| = 3072 (the whole 64 x 48 patch grid).

Second part: one *landing-aware* decision at K = 200 candidate behaviours and
|S| = 3072 -- Pr(q | b) for the K behaviours (:func:`landing_distribution`, predictive std 2-12 px
per axis), the per-patch changes over S, and the expectation under Pr(q | b) -- against the naive
reference :func:`expected_entropy_landing_naive` (table and H(M|V) rebuilt for every (b, q, o);
timed on a few behaviours and scaled to K). Target: <= 5 ms per decision.

Third part: one landing-aware decision of *every* registered strategy at K = 200 behaviours as
:class:`thomas.buttons.ButtonLearner` makes it -- S = the patches that carry landing mass of the K
behaviours (means anywhere in the image, so |S| is as large as it gets at K = 200), Pr(q | b)
included -- against the same decision of ``random`` (which scores nothing) as the plain baseline.
Target: <= 5 ms per decision each.

Run: ``.venv/bin/python benchmarks/exploration.py [--repeat R]``. Timings are wall-clock minima over
repeats and are noisy on a shared machine; rerun on an idle one for figures to quote.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from thomas.exploration import CandidatePatches, LandingDistribution, landing_distribution, make_strategy
from thomas.exploration.uncertainty_reduction import (
    expected_entropy_change,
    expected_entropy_change_naive,
    expected_entropy_landing_naive,
)

SIZES = (64, 256, 1024, 3072)
"""Candidate-set sizes |S|; 3072 = 48 x 64 patches of a 640 x 480 image."""
TARGET_MS = 1.0
"""Acceptance target per decision at |S| = 3072."""
SMOOTHING = 1.0
MAX_COUNT = 6
N_BEHAVIOURS = 200
"""K of the landing-aware benchmark."""
LANDING_TARGET_MS = 5.0
IMAGE_SHAPE = (480, 640)
NAIVE_LANDING_BEHAVIOURS = 3
"""Behaviours the naive landing reference is timed on (its cost is linear in K)."""


def _landing_decision(mean, std, visual, counts, strategy, rng):
    """One landing-aware decision over S = the whole grid (|S| = 3072)."""
    landing = landing_distribution(mean, std, IMAGE_SHAPE)
    whole = LandingDistribution(landing.indptr, landing.patches[landing.positions], landing.probability,
                                landing.outside, np.arange(visual.shape[0]))
    candidates = CandidatePatches(whole.patches, visual, counts, SMOOTHING)
    return strategy.choose(candidates, rng, whole), whole, candidates


def landing_benchmark(rng, repeat: int) -> None:
    size = SIZES[-1]
    buzzer = rng.random(size)
    visual = np.column_stack([1.0 - buzzer, buzzer])
    counts = rng.integers(0, MAX_COUNT, (size, 2))
    mean = rng.uniform((0, 0), (IMAGE_SHAPE[1], IMAGE_SHAPE[0]), (N_BEHAVIOURS, 2))
    std = rng.uniform(2.0, 12.0, (N_BEHAVIOURS, 2))
    strategy = make_strategy("uncertainty_reduction")
    (choice, _), whole, candidates = _landing_decision(mean, std, visual, counts, strategy, rng)
    fast_s = _best_time_s(lambda: _landing_decision(mean, std, visual, counts, strategy, rng), repeat, 20)
    landing_s = _best_time_s(lambda: landing_distribution(mean, std, IMAGE_SHAPE), repeat, 20)
    fast = -strategy.behaviour_scores(candidates, whole)
    few = LandingDistribution(whole.indptr[: NAIVE_LANDING_BEHAVIOURS + 1],
                              whole.positions[: whole.indptr[NAIVE_LANDING_BEHAVIOURS]],
                              whole.probability[: whole.indptr[NAIVE_LANDING_BEHAVIOURS]],
                              whole.outside[:NAIVE_LANDING_BEHAVIOURS], whole.patches)
    start = time.perf_counter()
    naive = expected_entropy_landing_naive(visual, counts, SMOOTHING, few)
    naive_s = (time.perf_counter() - start) / NAIVE_LANDING_BEHAVIOURS * N_BEHAVIOURS
    print(f"landing-aware decision, K = {N_BEHAVIOURS}, |S| = {size}: {fast_s * 1e3:.2f} ms "
          f"(of which Pr(q|b): {landing_s * 1e3:.2f} ms; {whole.positions.size} (b, q) pairs); naive "
          f"{naive_s:.1f} s (from {NAIVE_LANDING_BEHAVIOURS} behaviours), ratio {naive_s / fast_s:.0f}; "
          f"max |diff| on those {np.abs(fast[:NAIVE_LANDING_BEHAVIOURS] - naive).max():.1e} bits")
    verdict = "meets" if fast_s * 1e3 <= LANDING_TARGET_MS else "misses"
    print(f"landing-aware: {fast_s * 1e3:.2f} ms per decision ({verdict} the {LANDING_TARGET_MS} ms target)")


def _learner_decision(mean, std, buzzer, counts, strategy, rng):
    """One landing-aware decision with S = the patches carrying landing mass (as the learner)."""
    landing = landing_distribution(mean, std, IMAGE_SHAPE)
    patch_buzzer = buzzer[landing.patches]
    candidates = CandidatePatches(landing.patches, np.column_stack([1.0 - patch_buzzer, patch_buzzer]),
                                  counts[landing.patches], SMOOTHING)
    if not strategy.ranks_candidates:
        return strategy.choose(candidates, rng)
    return strategy.choose(candidates, rng, landing)


def strategies_benchmark(rng, repeat: int) -> None:
    """Every registered strategy: one landing-aware decision at K = 200 (module docs)."""
    from thomas.exploration import available_strategies

    size = SIZES[-1]
    buzzer = rng.random(size)
    counts = rng.integers(0, MAX_COUNT, (size, 2))
    mean = rng.uniform((0, 0), (IMAGE_SHAPE[1], IMAGE_SHAPE[0]), (N_BEHAVIOURS, 2))
    std = rng.uniform(2.0, 12.0, (N_BEHAVIOURS, 2))
    n_patches = landing_distribution(mean, std, IMAGE_SHAPE).patches.size
    times = {}
    for name in available_strategies():
        strategy = make_strategy(name)
        for patch in rng.integers(0, size, 200):  # a history, for the strategies that keep one
            strategy.update(int(patch), float(buzzer[patch]), bool(rng.random() < 0.2))
        _learner_decision(mean, std, buzzer, counts, strategy, rng)
        times[name] = _best_time_s(lambda: _learner_decision(mean, std, buzzer, counts, strategy, rng), repeat, 20)
    print(f"every strategy, landing-aware decision at K = {N_BEHAVIOURS}, |S| = {n_patches} "
          "(ms; ratio to random):")
    for name, seconds in times.items():
        verdict = "meets" if seconds * 1e3 <= LANDING_TARGET_MS else "misses"
        print(f"  {name:<26} {seconds * 1e3:7.2f} ms  x{seconds / times['random']:5.1f}  ({verdict} {LANDING_TARGET_MS} ms)")


def _best_time_s(function, repeat: int, number: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(number):
            function()
        best = min(best, (time.perf_counter() - start) / number)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="timing repeats (minimum is kept)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    expected_entropy_change(np.full((2, 2), 0.5), np.zeros((2, 2)), SMOOTHING)  # compile once
    print(f"{'|S|':>6} {'fast_ms':>9} {'naive_ms':>10} {'ratio':>8} {'max_abs_diff_bits':>18} same")
    for size in SIZES:
        buzzer = rng.random(size)
        visual = np.column_stack([1.0 - buzzer, buzzer])
        counts = rng.integers(0, MAX_COUNT, (size, 2))
        fast = expected_entropy_change(visual, counts, SMOOTHING)
        naive = expected_entropy_change_naive(visual, counts, SMOOTHING)
        fast_s = _best_time_s(
            lambda: expected_entropy_change(visual, counts, SMOOTHING), args.repeat, 200
        )
        naive_s = _best_time_s(
            lambda: expected_entropy_change_naive(visual, counts, SMOOTHING),
            max(1, args.repeat // 2) if size >= 1024 else args.repeat,
            1,
        )
        same = int(np.argmin(fast)) == int(np.argmin(naive))
        print(
            f"{size:>6} {fast_s * 1e3:>9.3f} {naive_s * 1e3:>10.1f} {naive_s / fast_s:>8.0f} "
            f"{np.abs(fast - naive).max():>18.2e} {same}"
        )
    verdict = "meets" if fast_s * 1e3 <= TARGET_MS else "misses"
    print(f"|S| = {SIZES[-1]}: {fast_s * 1e3:.3f} ms per decision ({verdict} the {TARGET_MS} ms target)")
    landing_benchmark(rng, args.repeat)
    strategies_benchmark(rng, args.repeat)


if __name__ == "__main__":
    main()
