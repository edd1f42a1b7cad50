"""Exploration strategies: which candidate patch to press next.

Registered names (see :func:`make_strategy`): ``uncertainty_reduction`` (the proposal's
argmin E[H(M|V,p)]), ``exploitation`` (the proposal's criterion), ``random``, ``uncertainty_sampling``
(Lewis & Gale 1994), ``uncertainty_then_exploit`` (uncertainty reduction until its own expected
reduction stays small, then exploitation); bandit and intrinsic-motivation baselines:
``thompson_sampling`` (Thompson 1933) and ``bayes_ucb`` (Kaufmann et al. 2012) on per-patch Beta
posteriors with the visual model's prediction as the prior mean, ``epsilon_greedy`` (Sutton & Barto
2018) and ``learning_progress`` (in the spirit of Oudeyer et al.'s IAC, 2007). Landing-aware decisions: :mod:`thomas.exploration.landing`.
"""

from thomas.exploration.base import (
    STRATEGIES,
    CandidatePatches,
    ExplorationStrategy,
    available_strategies,
    make_strategy,
    register_strategy,
)
from thomas.exploration.bayes_ucb import BayesUCB
from thomas.exploration.epsilon_greedy import EpsilonGreedy
from thomas.exploration.exploitation import EXPLOITATION_CRITERIA, Exploitation
from thomas.exploration.landing import LANDING_MODES, LandingDistribution, landing_distribution
from thomas.exploration.learning_progress import LearningProgress
from thomas.exploration.random_choice import RandomChoice
from thomas.exploration.thompson_sampling import ThompsonSampling
from thomas.exploration.uncertainty_reduction import UncertaintyReduction
from thomas.exploration.uncertainty_sampling import UncertaintySampling
from thomas.exploration.uncertainty_then_exploit import UncertaintyThenExploit

__all__ = [
    "STRATEGIES",
    "CandidatePatches",
    "ExplorationStrategy",
    "available_strategies",
    "make_strategy",
    "register_strategy",
    "BayesUCB",
    "EpsilonGreedy",
    "Exploitation",
    "LearningProgress",
    "RandomChoice",
    "ThompsonSampling",
    "UncertaintyReduction",
    "UncertaintySampling",
    "UncertaintyThenExploit",
    "EXPLOITATION_CRITERIA",
    "LANDING_MODES",
    "LandingDistribution",
    "landing_distribution",
]
