r"""Uncertainty reduction: press where the expected H(M | V) after the press is smallest.

For a candidate set S (n = |S| patches) with visual-model predictions v[p, a] = Pr(V = a | p) and
memory distributions m[p, o] = Pr(M = o | p) (additively smoothed counts), the proposal defines

.. math::

    \Pr(V=a) = \frac1n \sum_p v_{pa}, \qquad
    J_{ao} = \Pr(V=a, M=o) = \frac1n \sum_p v_{pa} m_{po}, \qquad
    H(M \mid V) = \sum_{a,o} J_{ao} \log \frac{\Pr(V=a)}{J_{ao}},

and chooses :math:`\arg\min_p E[H(M|V, p)]` with
:math:`E[H(M|V,p)] = \sum_o m_{po}\, H(M|V;\ \text{counts of } p \text{ incremented at } o)`.

**O(n) evaluation.** Pr(V) does not depend on the memory, so H(M|V) = H(V, M) - H(V) changes only
through the joint J. Incrementing patch p's count of outcome o changes only row p of m, by

.. math::

    \Delta m_{po'} = \frac{[o'=o] - m_{po'}}{N_p + 1 + K\alpha}

(exact algebra, no cancellation; N_p = patch p's number of presses, K outcomes, alpha the
pseudo-count), hence J by the rank-one term :math:`\delta_{ao'} = v_{pa} \Delta m_{po'} / n`, and

.. math::

    \Delta H = \sum_{a,o'} f(J_{ao'} + \delta_{ao'}) - f(J_{ao'}), \qquad f(x) = -x \ln x,

which is evaluated as :math:`-J \,\mathrm{log1p}(\delta/J) - \delta \ln(J + \delta)`. That is
O(J K^2) per candidate, O(n) for all of S, instead of recomputing the O(n) sums for each of the
n candidates (O(n^2), :func:`expected_entropy_change_naive`).

**Precision.** With n = 3072 one extra count moves H(M|V) by ~1e-8 bits and the best two
candidates may differ by ~1e-14 bits: differences of two absolute entropies (each ~1 bit, float64
rounding ~1e-16 per operation, accumulated over n terms) cannot resolve that reliably. The
*change* is computed directly, in float64, and its relative error is ~1e-15 of a ~1e-8 quantity.

**Landing-aware.** When behaviour b lands in patch q with probability Pr(q | b)
(:mod:`thomas.exploration.landing`), the proposal's expectation runs over where it lands too:

.. math::

    E[H(M|V, b)] = \sum_q \Pr(q|b) \sum_o m_{qo}\, H(M|V;\ q \text{ incremented at } o)
                   + \Pr(\text{outside}|b)\, H(M|V),

and since the probabilities sum to 1, :math:`E[H(M|V,b)] - H(M|V) = \sum_q \Pr(q|b)\,\Delta_q`
with :math:`\Delta_q` the per-patch change above: one O(|S|) pass for all patches, then one sparse
product over the K behaviours' truncated supports (a landing outside the image changes nothing,
``outside_score = 0``). :func:`expected_entropy_landing_naive` rebuilds the table and H(M|V) for
every (b, q, o) instead.

**Ties.** Among candidates whose expected changes are equal in float64 one is drawn uniformly
with the run's generator (see :mod:`thomas.exploration.base`). Exact ties happen between patches
with identical inputs (e.g. unvisited patches with Pr(V=buzzer|p) equal to float64 precision);
near-ties are resolved by the precise change, down to ~1e-18 bits in the tests.
"""

from __future__ import annotations

import numba
import numpy as np
from scipy.special import entr

from thomas.errors import InputError
from thomas.exploration.base import CandidatePatches, ExplorationStrategy, register_strategy
from thomas.learning.memory import check_smoothing, smoothed_probabilities

__all__ = [
    "UncertaintyReduction",
    "conditional_entropy",
    "expected_entropy_change",
    "expected_entropy_change_naive",
    "expected_entropy_landing_naive",
]

_NAIVE_CHUNK = 128
"""Candidates per block in the naive O(n^2) reference (bounds its memory to ~chunk * n * K)."""


def _as_inputs(visual_proba, counts, smoothing):
    visual = np.asarray(visual_proba, dtype=np.float64)
    counts = np.asarray(counts, dtype=np.float64)
    alpha = check_smoothing(smoothing)
    if visual.ndim != 2 or counts.ndim != 2 or visual.shape[0] != counts.shape[0]:
        raise InputError(
            f"visual_proba (n, J) and counts (n, K) must share n; got {visual.shape} and "
            f"{counts.shape}"
        )
    return visual, counts, alpha


def conditional_entropy(visual_proba, memory_proba, *, base: float = 2.0) -> float:
    """H(M | V) of the proposal's mixture over the candidate set S.

    Parameters
    ----------
    visual_proba : array of shape (n, J)
        Pr(V = a | p) for the n patches of S.
    memory_proba : array of shape (n, K)
        Pr(M = o | p).
    base : float, default 2
        Logarithm base (2 = bits).

    Returns
    -------
    float
        H(M | V) = H(V, M) - H(V), in units of ``log(base)``.
    """
    visual = np.asarray(visual_proba, dtype=np.float64)
    memory = np.asarray(memory_proba, dtype=np.float64)
    n = visual.shape[0]
    joint = visual.T @ memory / n
    marginal = visual.mean(axis=0)
    return float((entr(joint).sum() - entr(marginal).sum()) / np.log(base))


@numba.njit(cache=True)
def _expected_change_kernel(visual, counts, alpha, out):  # pragma: no cover - compiled
    """Fill ``out[p]`` with E[H(M|V,p)] - H(M|V) in nats; see the module docstring."""
    n, n_visual = visual.shape
    n_outcomes = counts.shape[1]
    memory = np.empty((n, n_outcomes))
    step = np.empty(n)
    joint = np.zeros((n_visual, n_outcomes))
    for p in range(n):
        presses = 0.0
        for o in range(n_outcomes):
            presses += counts[p, o]
        denominator = presses + n_outcomes * alpha
        for o in range(n_outcomes):
            if denominator > 0.0:
                memory[p, o] = (counts[p, o] + alpha) / denominator
            else:
                memory[p, o] = 1.0 / n_outcomes
        step[p] = 1.0 / ((presses + 1.0 + n_outcomes * alpha) * n)
        for a in range(n_visual):
            for o in range(n_outcomes):
                joint[a, o] += visual[p, a] * memory[p, o]
    joint /= n
    log_joint = np.log(joint)
    for p in range(n):
        expected = 0.0
        for o in range(n_outcomes):
            change = 0.0
            for a in range(n_visual):
                weight = visual[p, a] * step[p]
                for o2 in range(n_outcomes):
                    direction = 1.0 - memory[p, o2] if o2 == o else -memory[p, o2]
                    delta = weight * direction
                    before = joint[a, o2]
                    after = before + delta
                    if before > 0.0 and after > 0.0:
                        # f(J + d) - f(J) = -(J + d) log1p(d / J) - d log J,  f(x) = -x ln x
                        change -= after * np.log1p(delta / before) + delta * log_joint[a, o2]
                    else:
                        f_after = -after * np.log(after) if after > 0.0 else 0.0
                        f_before = -before * np.log(before) if before > 0.0 else 0.0
                        change += f_after - f_before
            expected += memory[p, o] * change
        out[p] = expected
    return out


def expected_entropy_change(visual_proba, counts, smoothing: float, *, base: float = 2.0):
    """E[H(M|V, p)] - H(M|V) for every candidate p of S, in O(n).

    Parameters
    ----------
    visual_proba : array of shape (n, J)
        Pr(V = a | p), rows summing to 1.
    counts : array of shape (n, K)
        The memory's outcome counts of the candidates.
    smoothing : float
        Additive pseudo-count alpha >= 0.
    base : float, default 2
        Logarithm base (2 = bits).

    Returns
    -------
    ndarray of shape (n,), float64
        Expected change of H(M|V) if patch p is pressed once more, in units of ``log(base)``;
        the strategy picks the minimum. One compiled pass (numba) over S builds m and J, a second
        evaluates the rank-one change of every candidate.
    """
    visual, counts, alpha = _as_inputs(visual_proba, counts, smoothing)
    out = np.empty(counts.shape[0])
    _expected_change_kernel(np.ascontiguousarray(visual), np.ascontiguousarray(counts), alpha, out)
    return out / np.log(base)


def expected_entropy_change_naive(visual_proba, counts, smoothing: float, *, base: float = 2.0):
    """Reference for :func:`expected_entropy_change`: recompute H(M|V) from scratch, O(n^2).

    For every candidate p and outcome o the whole memory table is rebuilt with p's count of o
    incremented and H(M|V) is recomputed over all n patches; the result is
    ``sum_o m[p, o] * H_after(p, o) - H_before``. Float64 throughout; it is what the O(n) method
    must agree with (and what :mod:`benchmarks.exploration` times it against).
    """
    visual, counts, alpha = _as_inputs(visual_proba, counts, smoothing)
    n, n_outcomes = counts.shape
    memory = smoothed_probabilities(counts, alpha)
    before = conditional_entropy(visual, memory, base=base)
    marginal_entropy = entr(visual.mean(axis=0)).sum()
    expected = np.zeros(n)
    for start in range(0, n, _NAIVE_CHUNK):
        rows = np.arange(start, min(start + _NAIVE_CHUNK, n))
        for outcome in range(n_outcomes):
            tables = np.broadcast_to(counts, (rows.size, n, n_outcomes)).copy()
            tables[np.arange(rows.size), rows, outcome] += 1.0
            memories = smoothed_probabilities(tables, alpha)  # (chunk, n, K)
            joints = np.einsum("pa,cpo->cao", visual, memories) / n
            after = (entr(joints).sum(axis=(1, 2)) - marginal_entropy) / np.log(base)
            expected[rows] += memory[rows, outcome] * after
    return expected - before


def expected_entropy_landing_naive(visual_proba, counts, smoothing: float, landing, *,
                                   base: float = 2.0):
    """Reference for landing-aware uncertainty reduction: E[H(M|V, b)] - H(M|V) per behaviour.

    For every behaviour b, every patch q of its landing support and every outcome o, the memory
    table is rebuilt with q's count of o incremented and H(M|V) is recomputed from scratch over S;
    the result is ``sum_q Pr(q|b) sum_o m[q, o] H_after(q, o) + Pr(outside|b) H - H``, with no use
    of the rank-one identity. O(nnz K n); for tests.

    Parameters
    ----------
    visual_proba : array of shape (n, J)
    counts : array of shape (n, K_outcomes)
    smoothing : float
    landing : LandingDistribution
        Over the same n patches (``landing.positions`` index the rows).

    Returns
    -------
    ndarray of shape (n_behaviours,), in units of ``log(base)``
    """
    visual, counts, alpha = _as_inputs(visual_proba, counts, smoothing)
    memory = smoothed_probabilities(counts, alpha)
    before = conditional_entropy(visual, memory, base=base)
    out = np.empty(landing.n_behaviours)
    for k in range(landing.n_behaviours):
        expected = landing.outside[k] * before
        for j in range(landing.indptr[k], landing.indptr[k + 1]):
            q, weight = landing.positions[j], landing.probability[j]
            for outcome in range(counts.shape[1]):
                table = counts.copy()
                table[q, outcome] += 1.0
                after = conditional_entropy(visual, smoothed_probabilities(table, alpha), base=base)
                expected += weight * memory[q, outcome] * after
        out[k] = expected - before
    return out


@register_strategy
class UncertaintyReduction(ExplorationStrategy):
    """argmin_p E[H(M | V, p)] (the proposal's exploration criterion), evaluated in O(|S|).

    Parameters
    ----------
    base : float, default 2
        Logarithm base of the entropies (does not change the choice).
    """

    name = "uncertainty_reduction"

    def __init__(self, *, base: float = 2.0) -> None:
        self.base = base

    def scores(self, candidates: CandidatePatches) -> np.ndarray:
        """Minus the expected change of H(M|V), shape (n,) (higher = larger expected reduction)."""
        return -expected_entropy_change(
            candidates.visual_proba, candidates.counts, candidates.smoothing, base=self.base
        )
