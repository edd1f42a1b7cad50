r"""Bayes-UCB (Kaufmann, Cappé & Garivier, AISTATS 2012) on Beta posteriors with a visual prior.

The optimistic index of patch p at decision t (1, 2, ...) is the upper quantile of its Beta
posterior (:mod:`~thomas.exploration.beta_posterior`),

.. math::

    q_p(t) = Q\big(1 - 1/(t + 1);\ \mathrm{Beta}(a_p, b_p)\big),

the paper's variant with c = 0 (which it recommends in practice), with t + 1 in place of t so that
the first decision uses the median rather than the 0 quantile. The candidate with the
largest index is pressed; under a landing distribution the index is averaged over where each
behaviour may land (outside the image: 0). The strategy counts its own decisions
(``n_decisions_``; one instance per run); :meth:`BayesUCB.scores` uses the index of the next
decision without counting it.
"""

from __future__ import annotations

import numpy as np
from scipy.special import betaincinv

from thomas.exploration.base import CandidatePatches, ExplorationStrategy, argmax_random_ties, register_strategy
from thomas.exploration.beta_posterior import DEFAULT_PRIOR_PRESSES, beta_posterior

__all__ = ["BayesUCB"]


@register_strategy
class BayesUCB(ExplorationStrategy):
    """Press the argmax of the posterior's 1 - 1/t quantile.

    Parameters
    ----------
    prior_presses : float, default :data:`~thomas.exploration.beta_posterior.DEFAULT_PRIOR_PRESSES`
        The visual prior's weight in presses (> 0).
    """

    name = "bayes_ucb"

    def __init__(self, *, prior_presses: float = DEFAULT_PRIOR_PRESSES) -> None:
        self.prior_presses = prior_presses
        self.n_decisions_ = 0

    def scores(self, candidates: CandidatePatches) -> np.ndarray:
        """The index of each candidate at the next decision t = ``n_decisions_`` + 1, shape (n,)."""
        a, b = beta_posterior(candidates, self.prior_presses)
        t = self.n_decisions_ + 1
        return betaincinv(a, b, 1.0 - 1.0 / (t + 1.0))

    def choose(self, candidates: CandidatePatches, rng: np.random.Generator, landing=None):
        scores = self.scores(candidates) if landing is None else self.behaviour_scores(candidates, landing)
        self.n_decisions_ += 1
        choice = argmax_random_ties(scores, rng)
        return choice, float(scores[choice])

    def __repr__(self) -> str:
        return f"BayesUCB(prior_presses={self.prior_presses!r})"
