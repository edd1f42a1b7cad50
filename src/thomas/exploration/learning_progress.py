r"""Learning progress, in the spirit of Intelligent Adaptive Curiosity (Oudeyer, Kaplan & Hafner,
IEEE Trans. Evol. Comput. 2007): press where the prediction error has been falling fastest.

The image's patch grid is cut into square regions of ``region_size`` x ``region_size`` patches
(IAC splits its sensorimotor space into regions; here they are fixed). After each training push
the strategy records, for the region of the pressed patch, the visual model's absolute prediction
error :math:`e = |o - \Pr(V = \text{buzzer} \mid p)|` made *before* the push was learned from
(o = 1 if the buzzer was detected). A region's learning progress is the decrease of its mean error
between the older and the newer half of its last 2 tau errors,

.. math::

    LP(R) = \overline{e}_{[n-2\tau,\, n-\tau)} - \overline{e}_{[n-\tau,\, n)},

(with fewer than 2 tau errors the n recorded ones are split in two halves). A region with fewer
than two recorded errors has unknown progress and scores :data:`UNKNOWN_PROGRESS` (above any
LP <= 1), so unvisited regions are tried first. Each decision presses the candidate of the region
with the largest LP -- under a landing distribution, the behaviour with the largest expected LP --
except for a share ``epsilon`` of uniformly random decisions, as IAC keeps. Exact ties are broken
at random with the run's generator.
"""

from __future__ import annotations

from collections import defaultdict, deque

import numpy as np

from thomas.errors import InputError
from thomas.exploration.base import CandidatePatches, ExplorationStrategy, argmax_random_ties, register_strategy

__all__ = ["LearningProgress", "learning_progress", "DEFAULT_N_COLUMNS", "DEFAULT_REGION_SIZE",
           "DEFAULT_WINDOW", "DEFAULT_LP_EPSILON", "UNKNOWN_PROGRESS"]

DEFAULT_N_COLUMNS = 64
"""Patch columns of the image (640 px / 10 px patches): maps a patch index to its grid cell."""
DEFAULT_REGION_SIZE = 4
"""Side of a region in patches (40 x 40 px)."""
DEFAULT_WINDOW = 3
"""tau: errors per half-window."""
DEFAULT_LP_EPSILON = 0.2
"""Share of uniformly random decisions."""
UNKNOWN_PROGRESS = 2.0
"""Score of a region with fewer than two recorded errors (the largest LP is 1)."""


def learning_progress(errors, window: int) -> float:
    """LP of one region's error history (oldest first); :data:`UNKNOWN_PROGRESS` if < 2 errors."""
    errors = np.asarray(errors, dtype=np.float64)[-2 * window:]
    if errors.size < 2:
        return UNKNOWN_PROGRESS
    half = errors.size // 2
    return float(errors[: errors.size - half].mean() - errors[errors.size - half:].mean())


@register_strategy
class LearningProgress(ExplorationStrategy):
    """Press in the region whose prediction error has been falling fastest (module docs).

    Parameters
    ----------
    n_columns : int, default :data:`DEFAULT_N_COLUMNS`
        Patch columns C of the image (patch p is at row p // C, column p % C).
    region_size : int, default :data:`DEFAULT_REGION_SIZE`
    window : int, default :data:`DEFAULT_WINDOW`
    epsilon : float in [0, 1], default :data:`DEFAULT_LP_EPSILON`
    """

    name = "learning_progress"

    def __init__(self, *, n_columns: int = DEFAULT_N_COLUMNS, region_size: int = DEFAULT_REGION_SIZE,
                 window: int = DEFAULT_WINDOW, epsilon: float = DEFAULT_LP_EPSILON) -> None:
        self.n_columns = n_columns
        self.region_size = region_size
        self.window = window
        self.epsilon = epsilon
        self.exploring_ = True
        self.errors_: dict[int, deque] = defaultdict(self._history)

    def _history(self) -> deque:
        return deque(maxlen=2 * int(self.window))

    def _check(self) -> None:
        for name in ("n_columns", "region_size", "window"):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value or value < 1:
                raise InputError(f"{name} must be a positive integer; got {value!r}")
        if not (np.isfinite(self.epsilon) and 0.0 <= self.epsilon <= 1.0):
            raise InputError(f"epsilon must be in [0, 1]; got {self.epsilon!r}")

    def regions(self, patches) -> np.ndarray:
        """Region index of each patch, shape (n,)."""
        patches = np.asarray(patches, dtype=np.int64)
        row, column = patches // self.n_columns, patches % self.n_columns
        regions_per_row = -(-int(self.n_columns) // int(self.region_size))
        return (row // self.region_size) * regions_per_row + column // self.region_size

    def scores(self, candidates: CandidatePatches) -> np.ndarray:
        """LP of each candidate's region, shape (n,)."""
        self._check()
        regions = self.regions(candidates.patches)
        unique, inverse = np.unique(regions, return_inverse=True)
        progress = np.array([learning_progress(self.errors_[r], self.window) if r in self.errors_
                             else UNKNOWN_PROGRESS for r in unique.tolist()])
        return progress[inverse]

    def choose(self, candidates: CandidatePatches, rng: np.random.Generator, landing=None):
        scores = self.scores(candidates) if landing is None else self.behaviour_scores(candidates, landing)
        if rng.random() < self.epsilon:
            choice = int(rng.integers(scores.size))
        else:
            choice = argmax_random_ties(scores, rng)
        return choice, float(scores[choice])

    def update(self, patch: int, predicted_positive: float, outcome_positive: bool) -> None:
        self._check()
        region = int(self.regions([patch])[0])
        self.errors_[region].append(abs(float(outcome_positive) - float(predicted_positive)))

    def __repr__(self) -> str:
        return (f"LearningProgress(n_columns={self.n_columns!r}, region_size={self.region_size!r}, "
                f"window={self.window!r}, epsilon={self.epsilon!r})")
