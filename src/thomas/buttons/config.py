"""Settings of one button-learning run, the constants of the protocol, and the env it runs on."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from thomas.buttons.refinement import DEFAULT_N_REFINED_CANDIDATES
from thomas.errors import InputError
from thomas.exploration import EXPLOITATION_CRITERIA, LANDING_MODES, available_strategies
from thomas.exploration.uncertainty_then_exploit import (
    DEFAULT_SWITCH_PATIENCE,
    DEFAULT_SWITCH_THRESHOLD_BITS,
)
from thomas.learning.memory import DEFAULT_SMOOTHING, check_smoothing
from thomas.params import ListOf, Seed, check

__all__ = [
    "ButtonsConfig",
    "make_doorbell_env",
    "ENV_ID",
    "DEFAULT_CHECKPOINTS",
    "DEFAULT_N_EVAL_PUSHES",
    "DEFAULT_N_CANDIDATES",
    "DEFAULT_NOVEL_PANEL_SEEDS",
    "DEFAULT_PUSH_DEPTH",
    "DEFAULT_STRATEGY",
    "DEFAULT_LANDING",
]

ENV_ID = "thomas/DoorbellPanel-v0"
"""Gymnasium id of the doorbell-panel environment."""
DEFAULT_CHECKPOINTS = (25, 50, 100, 150, 200)
"""Training-push counts at which exploitation is evaluated (the proposal's Fig. 6)."""
DEFAULT_N_EVAL_PUSHES = 25
"""Exploitation pushes per checkpoint (the proposal's Fig. 6)."""
DEFAULT_N_CANDIDATES = 200
"""K, candidate behaviours drawn per push."""
DEFAULT_NOVEL_PANEL_SEEDS = (1001, 1002, 1003, 1004, 1005)
"""Panels never pressed during training, scored for functional-component detection (AUC)."""
DEFAULT_STRATEGY = "uncertainty_reduction"
"""The default training strategy: the best uncertainty-driven one on the development seeds
(docs/buttons.md)."""
DEFAULT_LANDING = "distribution"
"""Decisions use Pr(q | b), not the point prediction: on development seeds and panels 100-105 it
raised exploitation success at 150 pushes from 81 % to 98 % (docs/buttons.md)."""
DEFAULT_PUSH_DEPTH = 1.0
"""Default fixed push depth (normalised; 1 = the deepest, stopped by the guarded move)."""


def make_doorbell_env(panel_seed: int, panel_family: str = "classic", **kwargs):
    """The registered doorbell env (needs the ``sim`` extra: mujoco + gymnasium).

    Parameters
    ----------
    panel_seed : int
        Which panel (``thomas.sim.panel.generate_panel``); other seeds are novel panels.
    panel_family : str
        The panel family (``thomas.sim.panel.available_panel_families()``).
    **kwargs
        Passed to ``gymnasium.make``.
    """
    import gymnasium

    import thomas.envs  # noqa: F401  (registers the ids)

    return gymnasium.make(ENV_ID, panel_seed=panel_seed, panel_family=panel_family, **kwargs)


@dataclass(frozen=True)
class ButtonsConfig:
    """Settings of one button-learning run.

    Parameters
    ----------
    strategy : str
        Exploration strategy name (``thomas.exploration.available_strategies()``).
    n_pushes : int
        Training pushes (>= 1).
    seed : int
        Seed of the run: candidate draws, strategy randomness, SGD shuffling, env noise.
    panel_seed : int
        The training panel.
    n_candidates : int
        K, candidate behaviours per push.
    smoothing : float
        The memory's additive pseudo-count (>= 0).
    checkpoints : tuple of int
        Training-push counts at which to evaluate (those <= ``n_pushes`` are used).
    n_eval_pushes : int
        Exploitation pushes per checkpoint (0 disables the success evaluation).
    novel_panel_seeds : tuple of int
        Panels for the detection AUC (must differ from ``panel_seed``).
    push_depth : float or None
        Fixed value of the behaviour's depth component (in the action box), or None to draw it at
        random with the other components (module docstring).
    landing : {"point", "distribution"}
        How decisions use the forward model: the patch of the predicted mean (the proposal's point
        mapping) or the landing distribution Pr(q | b) (:mod:`thomas.exploration.landing`).
    exploit_criterion : {"seed", "ring"}
        Exploitation criterion (evaluation policy, and after the switch of
        ``uncertainty_then_exploit``): the proposal's score or the expected probability of ringing.
    switch_threshold_bits : float
        ``uncertainty_then_exploit``: switch once the best expected reduction of H(M|V) (bits,
        scaled by |S|) stays below this (>= 0).
    switch_patience : int
        ``uncertainty_then_exploit``: consecutive decisions below the threshold (>= 1).
    panel_family : str
        Family of the training and novel panels (``thomas.sim.panel.available_panel_families()``).
    n_refined_candidates : int or None
        N >= 0 candidates drawn around the best-scoring ones of each landing-aware decision
        (:mod:`thomas.buttons.refinement`; training and evaluation decisions alike); 0 draws none.
        None (default): :data:`~thomas.buttons.refinement.DEFAULT_N_REFINED_CANDIDATES` with
        ``landing="distribution"``, 0 with ``"point"`` (:attr:`refined_candidates` is the value
        used). N > 0 needs ``landing="distribution"``.
    contacts : {"tip", "any"}
        Which parts of the finger the pushes may touch with (:data:`thomas.sim.push.CONTACT_MODES`):
        the level finger's tip, or also its pad, side and knuckle (a tilted approach).
    labels : {"press", "audio-density"}
        Where the visual model's labels come from (:mod:`thomas.buttons.labels`): press outcomes
        (the proposal) or the thresholded density of auditory events along the fingertip's track (the
        prior work).
    """

    strategy: str = DEFAULT_STRATEGY
    n_pushes: int = 200
    seed: int = 0
    panel_seed: int = 0
    n_candidates: int = DEFAULT_N_CANDIDATES
    smoothing: float = DEFAULT_SMOOTHING
    checkpoints: tuple[int, ...] = DEFAULT_CHECKPOINTS
    n_eval_pushes: int = DEFAULT_N_EVAL_PUSHES
    novel_panel_seeds: tuple[int, ...] = DEFAULT_NOVEL_PANEL_SEEDS
    push_depth: float | None = DEFAULT_PUSH_DEPTH
    landing: str = DEFAULT_LANDING
    exploit_criterion: str = "seed"
    switch_threshold_bits: float = DEFAULT_SWITCH_THRESHOLD_BITS
    switch_patience: int = DEFAULT_SWITCH_PATIENCE
    n_refined_candidates: int | None = None
    panel_family: str = "classic"
    contacts: str = "tip"
    labels: str = "press"

    def __post_init__(self) -> None:
        from thomas.buttons.labels import LABEL_SOURCES
        from thomas.sim.panel import panel_family
        from thomas.sim.push import CONTACT_MODES

        panel_family(self.panel_family)
        if self.contacts not in CONTACT_MODES:
            raise InputError(f"unknown contacts mode {self.contacts!r}; valid: {', '.join(CONTACT_MODES)}")
        if self.labels not in LABEL_SOURCES:
            raise InputError(f"unknown label source {self.labels!r}; valid: {', '.join(LABEL_SOURCES)}")
        for name in ("seed", "panel_seed"):  # stored as 64-bit integers (Parquet)
            check(name, getattr(self, name), Seed())
        check("novel_panel_seeds", self.novel_panel_seeds, ListOf(Seed()))
        if self.push_depth is not None and not np.isfinite(self.push_depth):
            raise InputError(f"push_depth must be finite or None; got {self.push_depth!r}")
        if self.strategy not in available_strategies():
            raise InputError(
                f"unknown exploration strategy {self.strategy!r}; valid: "
                f"{', '.join(available_strategies())}"
            )
        for name in ("n_pushes", "n_candidates"):
            value = getattr(self, name)
            if int(value) != value or value < 1:
                raise InputError(f"{name} must be a positive integer; got {value!r}")
        if int(self.n_eval_pushes) != self.n_eval_pushes or self.n_eval_pushes < 0:
            raise InputError(f"n_eval_pushes must be an integer >= 0; got {self.n_eval_pushes!r}")
        check_smoothing(self.smoothing)
        if self.landing not in LANDING_MODES:
            raise InputError(f"unknown landing mode {self.landing!r}; valid: {', '.join(LANDING_MODES)}")
        if self.exploit_criterion not in EXPLOITATION_CRITERIA:
            raise InputError(f"unknown exploitation criterion {self.exploit_criterion!r}; valid: "
                             f"{', '.join(EXPLOITATION_CRITERIA)}")
        if not (np.isfinite(self.switch_threshold_bits) and self.switch_threshold_bits >= 0):
            raise InputError(f"switch_threshold_bits must be >= 0; got {self.switch_threshold_bits!r}")
        if int(self.switch_patience) != self.switch_patience or self.switch_patience < 1:
            raise InputError(f"switch_patience must be a positive integer; got {self.switch_patience!r}")
        refined = self.n_refined_candidates
        if refined is not None and (isinstance(refined, bool) or int(refined) != refined or refined < 0):
            raise InputError(f"n_refined_candidates must be an integer >= 0 or None; got {refined!r}")
        if refined is not None and refined > 0 and self.landing != "distribution":
            raise InputError("n_refined_candidates > 0 needs landing='distribution' (it refines "
                             f"landing-aware decisions); got landing={self.landing!r}")
        if any(int(c) != c or c < 0 for c in self.checkpoints):
            raise InputError(f"checkpoints must be integers >= 0; got {self.checkpoints!r}")
        if self.panel_seed in self.novel_panel_seeds:
            raise InputError(
                f"novel_panel_seeds {self.novel_panel_seeds} must not contain the training panel "
                f"{self.panel_seed}"
            )
        object.__setattr__(self, "checkpoints", tuple(sorted({int(c) for c in self.checkpoints})))
        object.__setattr__(self, "novel_panel_seeds", tuple(int(s) for s in self.novel_panel_seeds))

    @property
    def refined_candidates(self) -> int:
        """N, the refined candidates per landing-aware decision actually used (see the field)."""
        if self.n_refined_candidates is None:
            return DEFAULT_N_REFINED_CANDIDATES if self.landing == "distribution" else 0
        return int(self.n_refined_candidates)

    @property
    def active_checkpoints(self) -> tuple[int, ...]:
        """Checkpoints reached by this run (<= n_pushes)."""
        return tuple(c for c in self.checkpoints if c <= self.n_pushes)
