"""Epsilon-greedy exploitation (Sutton & Barto, *Reinforcement Learning*, 2nd ed. 2018, sec. 2.2).

With probability ``epsilon`` the decision is uniformly random -- over the distinct candidate
patches of S, or under a landing distribution over the K candidate behaviours -- otherwise it is
:class:`~thomas.exploration.exploitation.Exploitation`'s (criterion ``criterion``; default
``"ring"``, the expected probability of ringing with the visual model as a prior). One uniform
draw from the run's generator decides which, every decision. ``exploring_`` tells whether the
last decision was the random one.
"""

from __future__ import annotations

import numpy as np

from thomas.errors import InputError
from thomas.exploration.base import CandidatePatches, ExplorationStrategy, register_strategy
from thomas.exploration.exploitation import Exploitation

__all__ = ["EpsilonGreedy", "DEFAULT_EPSILON"]

DEFAULT_EPSILON = 0.1
"""Share of uniformly random decisions."""


@register_strategy
class EpsilonGreedy(ExplorationStrategy):
    """Random with probability epsilon, else exploitation.

    Parameters
    ----------
    epsilon : float in [0, 1], default :data:`DEFAULT_EPSILON`
    criterion : {"seed", "ring"}, default "ring"
        The exploitation criterion of the greedy decisions.
    """

    name = "epsilon_greedy"

    def __init__(self, *, epsilon: float = DEFAULT_EPSILON, criterion: str = "ring") -> None:
        self.epsilon = epsilon
        self.criterion = criterion
        self.exploring_ = False

    def _greedy(self) -> Exploitation:
        if not (np.isfinite(self.epsilon) and 0.0 <= self.epsilon <= 1.0):
            raise InputError(f"epsilon must be in [0, 1]; got {self.epsilon!r}")
        return Exploitation(criterion=self.criterion)

    @property
    def outside_score(self) -> float:  # type: ignore[override]
        return self._greedy().outside_score

    def scores(self, candidates: CandidatePatches) -> np.ndarray:
        """The greedy scores (exploitation's)."""
        return self._greedy().scores(candidates)

    def choose(self, candidates: CandidatePatches, rng: np.random.Generator, landing=None):
        greedy = self._greedy()
        self.exploring_ = bool(rng.random() < self.epsilon)
        if not self.exploring_:
            return greedy.choose(candidates, rng, landing)
        scores = greedy.scores(candidates) if landing is None else greedy.behaviour_scores(candidates, landing)
        choice = int(rng.integers(scores.size))
        return choice, float(scores[choice])

    def __repr__(self) -> str:
        return f"EpsilonGreedy(epsilon={self.epsilon!r}, criterion={self.criterion!r})"
