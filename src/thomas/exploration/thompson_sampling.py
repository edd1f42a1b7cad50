r"""Thompson sampling (Thompson, Biometrika 1933; Chapelle & Li, NeurIPS 2011) with a visual prior.

Each decision draws one ring probability per candidate patch from its Beta posterior
(:mod:`~thomas.exploration.beta_posterior`: the visual model's prediction as the prior mean, the
memory's counts as the data) and presses the patch whose draw is largest -- so each patch is
pressed with the posterior probability that it is the best one. Under a landing distribution
Pr(q | b) the draws are averaged over where each behaviour may land (a landing outside the image
rings with probability 0) and the best behaviour is taken.

:meth:`ThompsonSampling.scores` (used to rank candidates for local refinement, and without a
generator) is the posterior mean; only :meth:`ThompsonSampling.choose` draws.
"""

from __future__ import annotations

import numpy as np

from thomas.exploration.base import CandidatePatches, ExplorationStrategy, argmax_random_ties, register_strategy
from thomas.exploration.beta_posterior import DEFAULT_PRIOR_PRESSES, beta_posterior

__all__ = ["ThompsonSampling"]


@register_strategy
class ThompsonSampling(ExplorationStrategy):
    """Press the argmax of one draw from each candidate's Beta posterior.

    Parameters
    ----------
    prior_presses : float, default :data:`~thomas.exploration.beta_posterior.DEFAULT_PRIOR_PRESSES`
        The visual prior's weight in presses (> 0).
    """

    name = "thompson_sampling"

    def __init__(self, *, prior_presses: float = DEFAULT_PRIOR_PRESSES) -> None:
        self.prior_presses = prior_presses

    def scores(self, candidates: CandidatePatches) -> np.ndarray:
        """Posterior mean ring probability of each candidate, shape (n,)."""
        a, b = beta_posterior(candidates, self.prior_presses)
        return a / (a + b)

    def choose(self, candidates: CandidatePatches, rng: np.random.Generator, landing=None):
        a, b = beta_posterior(candidates, self.prior_presses)
        draws = rng.beta(a, b)
        if landing is not None:
            self.behaviour_scores(candidates, landing)  # validates that S matches
            draws = landing.expect(draws, self.outside_score)
        choice = argmax_random_ties(draws, rng)
        return choice, float(draws[choice])

    def __repr__(self) -> str:
        return f"ThompsonSampling(prior_presses={self.prior_presses!r})"
