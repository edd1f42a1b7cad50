r"""Per-patch Beta posteriors of the ring probability with the visual model as the prior.

The button task is a Bernoulli bandit with a visual prior: patch p rings with an unknown
probability :math:`\theta_p`, and before any press the visual model's
:math:`v_p = \Pr(V = \text{buzzer} \mid p)` is the best guess of it. A Beta prior with mean
:math:`v_p` worth :math:`c` presses, updated by the memory's counts, gives

.. math::

    \theta_p \mid \text{memory} \sim \mathrm{Beta}\big(c\,v_p + N_{\text{buzzer}}(p),\;
    c\,(1 - v_p) + N_{\text{silent}}(p)\big).

:math:`v_p` is clipped to [:data:`PRIOR_MEAN_FLOOR`, 1 - floor] first: a visual model that says
exactly 0 or 1 (a saturated logistic output) would otherwise make a Beta parameter 0, an improper
prior that no press could revise. Used by :mod:`~thomas.exploration.thompson_sampling` and
:mod:`~thomas.exploration.bayes_ucb`.
"""

from __future__ import annotations

import numpy as np

from thomas.errors import InputError
from thomas.exploration.base import CandidatePatches

__all__ = ["beta_posterior", "DEFAULT_PRIOR_PRESSES", "PRIOR_MEAN_FLOOR"]

DEFAULT_PRIOR_PRESSES = 2.0
"""c: how many presses the visual model's prediction is worth as a prior."""
PRIOR_MEAN_FLOOR = 1e-2
"""The prior mean is kept in [floor, 1 - floor] (module docs)."""


def beta_posterior(candidates: CandidatePatches, prior_presses: float) -> tuple[np.ndarray, np.ndarray]:
    """Parameters (a, b) of each candidate's Beta posterior, shape (n,) each (module docs).

    Parameters
    ----------
    candidates : CandidatePatches
    prior_presses : float
        c > 0, the prior's weight in presses.
    """
    if not (np.isfinite(prior_presses) and prior_presses > 0):
        raise InputError(f"prior_presses must be > 0; got {prior_presses!r}")
    positive = candidates.positive
    prior_mean = np.clip(candidates.visual_proba[:, positive], PRIOR_MEAN_FLOOR, 1.0 - PRIOR_MEAN_FLOOR)
    counts = np.asarray(candidates.counts, dtype=np.float64)
    hits = counts[:, positive]
    misses = counts.sum(axis=1) - hits
    return prior_presses * prior_mean + hits, prior_presses * (1.0 - prior_mean) + misses
