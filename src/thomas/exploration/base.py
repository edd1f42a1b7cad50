"""The exploration-strategy interface and its registry.

A strategy sees the candidate patches S of one decision -- the patches the forward model predicts
the K candidate behaviours will press -- together with what the visual model predicts about each
(Pr(V = o | p)) and what the memory has verified (outcome counts), and picks one of them.

Strategies are looked up by name: ``make_strategy("uncertainty_reduction")``. Every strategy
breaks ties the same way: among candidates whose scores are *equal in float64*, one is drawn
uniformly with the run's generator (so a fixed seed gives a fixed choice). Lowest-index
tie-breaking was tried first and rejected: early in a run many unvisited candidates tie exactly
(for example when the visual model predicts Pr(V=buzzer|p) = 0 to float64 precision everywhere),
and "lowest patch index" then means "always the top rows of the image" -- a systematic bias of
where the robot explores, not a neutral rule.

**Landing-aware decisions.** With a :class:`~thomas.exploration.landing.LandingDistribution`
Pr(q | b) over S for each of K candidate behaviours, a ranking strategy scores *behaviours* by the
expected patch score, sum_q Pr(q|b) score(q) + Pr(outside|b) outside_score
(:meth:`ExplorationStrategy.behaviour_scores`), instead of scoring the
patch of each behaviour's predicted mean (``landing=None``, the proposal's point mapping).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from thomas.errors import InputError
from thomas.registry import Registry
from thomas.learning.memory import OUTCOME_BUZZER, check_smoothing, smoothed_probabilities

__all__ = [
    "CandidatePatches",
    "ExplorationStrategy",
    "argmax_random_ties",
    "register_strategy",
    "make_strategy",
    "available_strategies",
    "STRATEGIES",
]


@dataclass(frozen=True)
class CandidatePatches:
    """One decision's candidate set S.

    Parameters
    ----------
    patches : ndarray of shape (n,), int
        Distinct patch indices p = r * C + c, strictly ascending.
    visual_proba : ndarray of shape (n, J), float64
        Pr(V = a | p) from the visual model; rows sum to 1 (J = 2: silent, buzzer).
    counts : ndarray of shape (n, K), int
        The memory's outcome counts of each candidate patch (K = 2: silent, buzzer).
    smoothing : float
        The memory's additive pseudo-count alpha >= 0.
    positive : int, default OUTCOME_BUZZER
        Column of the outcome sought (the buzzer) in both ``visual_proba`` and ``counts``.
    """

    patches: np.ndarray
    visual_proba: np.ndarray
    counts: np.ndarray
    smoothing: float
    positive: int = OUTCOME_BUZZER

    def __post_init__(self) -> None:
        patches = np.asarray(self.patches)
        visual = np.asarray(self.visual_proba, dtype=np.float64)
        counts = np.asarray(self.counts)
        if patches.ndim != 1 or patches.size == 0 or patches.dtype.kind not in "iu":
            raise InputError(f"patches must be a non-empty 1-D integer array; got {patches!r}")
        if patches.size > 1 and np.any(np.diff(patches) <= 0):
            raise InputError("patches must be distinct and strictly ascending")
        if visual.ndim != 2 or visual.shape[0] != patches.size or visual.shape[1] < 2:
            raise InputError(
                f"visual_proba must have shape ({patches.size}, J >= 2); got {visual.shape}"
            )
        if not np.all(np.isfinite(visual)) or np.any(visual < 0.0):
            raise InputError("visual_proba must be finite and non-negative")
        if not np.allclose(visual.sum(axis=1), 1.0, rtol=0.0, atol=1e-9):
            raise InputError("each row of visual_proba must sum to 1")
        if counts.ndim != 2 or counts.shape[0] != patches.size or counts.shape[1] < 2:
            raise InputError(f"counts must have shape ({patches.size}, K >= 2); got {counts.shape}")
        if np.any(counts < 0):
            raise InputError("counts must be non-negative")
        object.__setattr__(self, "patches", patches)
        object.__setattr__(self, "visual_proba", visual)
        object.__setattr__(self, "counts", counts)
        object.__setattr__(self, "smoothing", check_smoothing(self.smoothing))

    @property
    def memory_proba(self) -> np.ndarray:
        """Pr(M = o | p), shape (n, K), float64, with the memory's smoothing."""
        return smoothed_probabilities(self.counts, self.smoothing)

    def __len__(self) -> int:
        return int(self.patches.size)


class ExplorationStrategy(ABC):
    """Pick one candidate patch.

    Subclasses set ``name`` and implement :meth:`scores` (higher is better); strategies that do not
    rank candidates (random choice) override :meth:`select` instead.
    """

    name: ClassVar[str]
    ranks_candidates: ClassVar[bool] = True
    """False for strategies that choose without scores (random choice)."""
    outside_score: ClassVar[float] = 0.0
    """Score of a landing outside the image (no patch pressed), for landing-aware decisions."""

    def scores(self, candidates: CandidatePatches) -> np.ndarray:
        """Preference of each candidate, shape (n,), float64; the maximiser is chosen."""
        raise NotImplementedError(f"{type(self).__name__} does not rank candidates")

    def select(self, candidates: CandidatePatches, rng: np.random.Generator) -> int:
        """Position in ``candidates.patches`` of the chosen patch.

        Parameters
        ----------
        candidates : CandidatePatches
        rng : numpy.random.Generator
            Used only by randomised strategies.

        Returns
        -------
        int
            A maximiser of :meth:`scores`; among several equal in float64, one drawn uniformly
            from ``rng`` (no draw is made when the maximiser is unique).
        """
        return argmax_random_ties(self.scores(candidates), rng)

    def behaviour_scores(self, candidates: CandidatePatches, landing) -> np.ndarray:
        """Expected score of each behaviour under its landing distribution, shape (K,).

        Parameters
        ----------
        candidates : CandidatePatches
            S, with ``candidates.patches`` equal to ``landing.patches``.
        landing : LandingDistribution
            Pr(q | b) over S for K behaviours.
        """
        if not np.array_equal(candidates.patches, landing.patches):
            raise InputError("candidates.patches must be the landing distribution's patches")
        return landing.expect(self.scores(candidates), self.outside_score)

    def choose(self, candidates: CandidatePatches, rng: np.random.Generator, landing=None):
        """One decision: (position, score).

        Parameters
        ----------
        candidates : CandidatePatches
        rng : numpy.random.Generator
        landing : LandingDistribution, optional
            If given, the position is a behaviour's (in ``range(landing.n_behaviours)``) maximising
            :meth:`behaviour_scores`; otherwise a patch's position in S (:meth:`select`).

        Returns
        -------
        (int, float)
            The chosen position and its score (NaN for strategies that do not rank).
        """
        scores = self.scores(candidates) if landing is None else self.behaviour_scores(candidates, landing)
        choice = argmax_random_ties(scores, rng)
        return choice, float(scores[choice])

    def update(self, patch: int, predicted_positive: float, outcome_positive: bool) -> None:
        """Learn from one training push (stateful strategies); the default learns nothing.

        Parameters
        ----------
        patch : int
            The patch the press was observed in.
        predicted_positive : float
            Pr(V = buzzer | patch) of the visual model *before* the push was learned from.
        outcome_positive : bool
            Whether the buzzer was detected.
        """

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


def argmax_random_ties(scores: np.ndarray, rng: np.random.Generator) -> int:
    """Index of the maximum of ``scores``; exact float64 ties broken uniformly with ``rng``.

    Parameters
    ----------
    scores : ndarray of shape (n,), float
        NaN is not allowed.
    rng : numpy.random.Generator
        Drawn from only if the maximum is attained more than once.
    """
    scores = np.asarray(scores, dtype=np.float64)
    if np.isnan(scores).any():
        raise InputError("strategy scores contain NaN")
    best = np.flatnonzero(scores == scores.max())
    if best.size == 1:
        return int(best[0])
    return int(best[rng.integers(best.size)])


STRATEGIES: Registry[type[ExplorationStrategy]] = Registry("exploration strategy")
"""Registered strategies by name."""


def register_strategy(cls: type[ExplorationStrategy]) -> type[ExplorationStrategy]:
    """Class decorator: add ``cls`` to :data:`STRATEGIES` under ``cls.name``."""
    if cls.name not in STRATEGIES or STRATEGIES[cls.name] is not cls:
        STRATEGIES.register(cls.name, cls)  # another class under a taken name: ValueError
    return cls


def available_strategies() -> list[str]:
    """Registered strategy names, sorted."""
    return sorted(STRATEGIES)


def make_strategy(name: str, **params) -> ExplorationStrategy:
    """Instantiate a registered strategy by name.

    Raises
    ------
    thomas.errors.InputError
        If ``name`` is not registered; the message lists the valid names.
    """
    return STRATEGIES.get(name)(**params)
