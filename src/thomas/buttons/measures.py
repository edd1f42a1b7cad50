"""Measures of what a button learner knows, as pure functions of arrays.

Every detection measure is taken over the patches the robot can reach (the proposal's S, the
``reachable`` patches of :class:`thomas.buttons.truth.PatchTruth`), never over the walls and
floor around the panel, where no push lands and whatever the visual model says is not learned.

Detection (``scores`` = Pr(V = buzzer | p), ``labels`` = whether a full-depth press at the
patch's centre rings):

* :func:`average_precision` -- AP = sum_n (R_n - R_{n-1}) P_n over the distinct score thresholds
  in decreasing order (the step-wise area under the precision-recall curve, as
  ``sklearn.metrics.average_precision_score``); a random ranking scores the share of positives;
* :func:`precision_at_k` -- the share of live patches among the k best scored (k = number of
  live patches by default; ties at the cut counted in expectation over their order);
* :func:`log_loss_bits` and :func:`brier_score` -- calibration as well as ranking.

Internal (no ground truth): :func:`surprise_bits` of each push before it is learned from, and
:func:`entropy_parts` -- H(M), H(M | V) and I(M; V) of the proposal's mixture over a patch set.

Learning curves: :func:`area_under_curve` (normalised by the push range, so in the curve's own
units) and :func:`pushes_to_threshold` (None = censored: the run never got there).
"""

from __future__ import annotations

import numpy as np
from scipy.special import entr

from thomas.errors import InputError

__all__ = [
    "average_precision",
    "precision_at_k",
    "log_loss_bits",
    "brier_score",
    "surprise_bits",
    "entropy_parts",
    "area_under_curve",
    "pushes_to_threshold",
    "PROBABILITY_FLOOR",
]

PROBABILITY_FLOOR = 1e-15
"""Probabilities are clipped to [floor, 1 - floor] before a logarithm (a model that says 0 for
what happened is charged ~50 bits, not infinity)."""


def _scores_labels(scores, labels):
    scores = np.asarray(scores, dtype=np.float64).reshape(-1)
    labels = np.asarray(labels, dtype=bool).reshape(-1)
    if scores.shape != labels.shape:
        raise InputError(f"scores ({scores.size}) and labels ({labels.size}) must have the same length")
    if not np.all(np.isfinite(scores)):
        raise InputError("scores must be finite")
    return scores, labels


def average_precision(scores, labels) -> float:
    """Average precision of ``scores`` against ``labels``; NaN without a positive.

    Parameters
    ----------
    scores : array of shape (n,)
        Higher = more likely positive.
    labels : array of shape (n,), bool

    Returns
    -------
    float
        sum over distinct thresholds t (decreasing) of (R(t) - R(t_prev)) * P(t), in [0, 1].
    """
    scores, labels = _scores_labels(scores, labels)
    n_positive = int(labels.sum())
    if n_positive == 0:
        return float("nan")
    order = np.argsort(-scores, kind="stable")
    sorted_scores, sorted_labels = scores[order], labels[order]
    last_of_tie = np.r_[sorted_scores[1:] != sorted_scores[:-1], True]
    true_positives = np.cumsum(sorted_labels)[last_of_tie]
    predicted = (np.arange(scores.size) + 1)[last_of_tie]
    recall_steps = np.diff(np.r_[0, true_positives]) / n_positive
    return float(np.sum(recall_steps * true_positives / predicted))


def precision_at_k(scores, labels, k: int | None = None) -> float:
    """Share of positives among the ``k`` best-scored items; NaN without a positive.

    Parameters
    ----------
    scores : array of shape (n,)
    labels : array of shape (n,), bool
    k : int, optional
        Default: the number of positives (then precision = recall at the cut).

    Returns
    -------
    float
        Items tied with the k-th score share the remaining places in proportion: the expected
        precision over a uniformly random order of the ties.
    """
    scores, labels = _scores_labels(scores, labels)
    n_positive = int(labels.sum())
    if n_positive == 0:
        return float("nan")
    k = n_positive if k is None else int(k)
    if not 1 <= k <= scores.size:
        raise InputError(f"k must be in [1, {scores.size}]; got {k}")
    cut = np.sort(scores)[::-1][k - 1]
    above, tied = scores > cut, scores == cut
    places = k - int(above.sum())
    hits = labels[above].sum() + places * labels[tied].mean()
    return float(hits / k)


def log_loss_bits(scores, labels) -> float:
    """Mean -log2 Pr(label | p) of probabilistic ``scores``, bits per item.

    Parameters
    ----------
    scores : array of shape (n,)
        Pr(positive), clipped to [:data:`PROBABILITY_FLOOR`, 1 - floor].
    labels : array of shape (n,), bool
    """
    scores, labels = _scores_labels(scores, labels)
    if scores.size == 0:
        return float("nan")
    p = np.clip(scores, PROBABILITY_FLOOR, 1.0 - PROBABILITY_FLOOR)
    return float(-np.mean(np.where(labels, np.log2(p), np.log2(1.0 - p))))


def brier_score(scores, labels) -> float:
    """Mean squared error of Pr(positive) against the 0/1 label, in [0, 1]."""
    scores, labels = _scores_labels(scores, labels)
    if scores.size == 0:
        return float("nan")
    return float(np.mean((scores - labels) ** 2))


def surprise_bits(p_positive, outcome_positive) -> np.ndarray:
    """-log2 Pr(V = o | p) of outcomes o under the prediction made before seeing them.

    Parameters
    ----------
    p_positive : float or array of shape (n,)
        Pr(V = buzzer | p) predicted for the pressed patch before the push.
    outcome_positive : bool or array of shape (n,)
        Whether the buzzer was detected.

    Returns
    -------
    ndarray of shape (n,), bits (probabilities clipped as in :func:`log_loss_bits`)
    """
    p = np.clip(np.asarray(p_positive, dtype=np.float64), PROBABILITY_FLOOR, 1.0 - PROBABILITY_FLOOR)
    outcome = np.asarray(outcome_positive, dtype=bool)
    return np.atleast_1d(-np.where(outcome, np.log2(p), np.log2(1.0 - p)))


def entropy_parts(visual_proba, memory_proba) -> dict[str, float]:
    """H(M), H(M | V) and I(M; V) in bits of the proposal's mixture over a patch set.

    With n patches, v[p, a] = Pr(V = a | p) and m[p, o] = Pr(M = o | p), the joint is
    J[a, o] = (1/n) sum_p v[p, a] m[p, o]; H(M) is the entropy of its column sums, H(M|V) =
    H(V, M) - H(V), and I(M; V) = H(M) - H(M|V) >= 0.

    Parameters
    ----------
    visual_proba : array of shape (n, J)
    memory_proba : array of shape (n, K)

    Returns
    -------
    dict with keys ``h_m_bits``, ``h_m_given_v_bits``, ``i_m_v_bits`` (NaN for an empty set)
    """
    visual = np.asarray(visual_proba, dtype=np.float64)
    memory = np.asarray(memory_proba, dtype=np.float64)
    if visual.ndim != 2 or memory.ndim != 2 or visual.shape[0] != memory.shape[0]:
        raise InputError(f"visual_proba (n, J) and memory_proba (n, K) must share n; got "
                         f"{visual.shape} and {memory.shape}")
    if visual.shape[0] == 0:
        return {"h_m_bits": float("nan"), "h_m_given_v_bits": float("nan"), "i_m_v_bits": float("nan")}
    joint = visual.T @ memory / visual.shape[0]
    ln2 = np.log(2.0)
    h_m = entr(joint.sum(axis=0)).sum() / ln2
    h_m_given_v = (entr(joint).sum() - entr(joint.sum(axis=1)).sum()) / ln2
    return {"h_m_bits": float(h_m), "h_m_given_v_bits": float(h_m_given_v),
            "i_m_v_bits": float(max(h_m - h_m_given_v, 0.0))}


def _curve(pushes, values):
    pushes = np.asarray(pushes, dtype=np.float64).reshape(-1)
    values = np.asarray(values, dtype=np.float64).reshape(-1)
    if pushes.shape != values.shape or pushes.size == 0:
        raise InputError(f"pushes ({pushes.size}) and values ({values.size}) must be non-empty and "
                         "of the same length")
    if np.any(np.diff(pushes) <= 0):
        raise InputError("pushes must be strictly increasing")
    return pushes, values


def area_under_curve(pushes, values, *, start: float, stop: float) -> float:
    """Trapezoidal area under a learning curve between two checkpoints, divided by their span.

    Parameters
    ----------
    pushes : array of shape (n,)
        Checkpoints (training pushes), strictly increasing; must contain ``start`` and ``stop``.
    values : array of shape (n,)
        The measure at each checkpoint (NaN anywhere in the range gives NaN).
    start, stop : float
        The range, e.g. 10 and 150 pushes.

    Returns
    -------
    float
        The curve's mean level over [start, stop], in the measure's units.
    """
    pushes, values = _curve(pushes, values)
    if start not in pushes or stop not in pushes or stop <= start:
        raise InputError(f"checkpoints {pushes.tolist()} must contain start {start} < stop {stop}")
    inside = (pushes >= start) & (pushes <= stop)
    x, y = pushes[inside], values[inside]
    return float(np.sum(np.diff(x) * (y[1:] + y[:-1]) / 2.0) / (stop - start))


def pushes_to_threshold(pushes, values, threshold: float) -> float | None:
    """The first checkpoint at which ``values >= threshold``; None if never (censored)."""
    pushes, values = _curve(pushes, values)
    reached = np.flatnonzero(values >= threshold)
    return float(pushes[reached[0]]) if reached.size else None
