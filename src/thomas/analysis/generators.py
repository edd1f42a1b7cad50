"""Synthetic learning curves with ground truth, for calibrating and benchmarking the phase analysis.

Each generator returns ``(values, truth)`` as ruptures' ``datasets`` do: ``values`` has shape
``(n_steps,)`` at steps ``0 .. n_steps - 1`` and ``truth`` is a :class:`CurveTruth` saying whether
the curve has a transition and, if so, where (onset = midpoint of the jump, in steps) and how wide.

Noise models (registry :data:`NOISE_MODELS`): ``"gaussian"`` (iid), ``"ar1"`` (autocorrelated,
stationary AR(1) with marginal standard deviation ``sd``) and ``"binomial"`` (success rate out of
``trials`` Bernoulli trials per step with probability = the clean curve clipped to [0, 1]).

Every function takes ``seed`` (an int, ``None`` or a ``numpy.random.Generator``) and never touches
global random state.

Every parameter is declared once (:data:`CURVE_PARAMETERS`, :data:`NOISE_PARAMETERS`, in the
constraints of :mod:`thomas.params`) and checked by :func:`check_curve` before anything is drawn:
unknown keys are refused, and so is every value whose ground truth would lie about the curve
(an onset outside the run, a run too short to hold a jump, equal levels, binomial levels outside
[0, 1], a noise model that diverges or yields NaN).
"""

from __future__ import annotations

import functools
import inspect
from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd
from scipy.special import expit

from thomas.params import BUDGET, Choice, Integer, Optional, Real, check, refuse, validate

__all__ = [
    "CurveTruth",
    "NOISE_MODELS",
    "add_noise",
    "logistic_jump",
    "exponential_learning",
    "power_learning",
    "linear_learning",
    "cusp_fold",
    "stochastic_fold",
    "CURVE_GENERATORS",
    "CURVE_PARAMETERS",
    "NOISE_PARAMETERS",
    "check_curve",
    "curve_collection",
]

DEFAULT_LOW, DEFAULT_HIGH = 0.1, 0.9
"""Default start and end levels (success-rate like)."""
DEFAULT_NOISE_SD = 0.05
DEFAULT_AR1_PHI = 0.6
DEFAULT_TRIALS = 25
"""Trials per step of binomial noise (the proposal's 25 evaluation pushes per point)."""


@dataclass(frozen=True)
class CurveTruth:
    """Ground truth of a synthetic curve.

    Attributes
    ----------
    kind : str
        Generator name.
    transition : bool
        Whether the curve contains an abrupt jump.
    onset : float or None
        Midpoint of the jump, in steps.
    width : float or None
        Logistic scale of the jump, in steps (10-90 % rise = 4.39 width); 0 for a discontinuity.
    direction : str
        ``"rise"`` or ``"fall"``.
    noise : str
        Noise model name.
    """

    kind: str
    transition: bool
    onset: float | None
    width: float | None
    direction: str
    noise: str

    def as_dict(self) -> dict:
        """Plain ``dict`` (for tables)."""
        return asdict(self)


def _rng(seed) -> np.random.Generator:
    return seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)


def _gaussian(clean, rng, *, sd=DEFAULT_NOISE_SD):
    return clean + rng.normal(0.0, sd, clean.shape)


def _ar1(clean, rng, *, sd=DEFAULT_NOISE_SD, phi=DEFAULT_AR1_PHI):
    innovations = rng.normal(0.0, sd * np.sqrt(1.0 - phi**2), clean.shape)
    noise = np.empty_like(clean)
    noise[0] = rng.normal(0.0, sd)
    for t in range(1, len(clean)):
        noise[t] = phi * noise[t - 1] + innovations[t]
    return clean + noise


def _binomial(clean, rng, *, trials=DEFAULT_TRIALS):
    return rng.binomial(trials, np.clip(clean, 0.0, 1.0)) / trials


NOISE_MODELS = {"gaussian": _gaussian, "ar1": _ar1, "binomial": _binomial, "none": None}
"""Noise models by name: ``fn(clean, rng, **options) -> noisy``; ``"none"`` adds nothing."""
NOISE_PARAMETERS = {
    "gaussian": {"sd": Real(0.0, None)},
    "ar1": {"sd": Real(0.0, None), "phi": Real(-1.0, 1.0, closed="neither")},
    "binomial": {"trials": Integer(1, BUDGET.trials)},
    "none": {},
}
"""Options of each noise model: the standard deviation ``sd`` (same unit as the curve), the AR(1)
coefficient ``phi`` (stationary: ``|phi| < 1``) and the ``trials`` per step."""


def add_noise(clean: np.ndarray, noise: str, rng: np.random.Generator, **options) -> np.ndarray:
    """Add the named noise to a clean curve.

    Parameters
    ----------
    clean : ndarray, shape (n,)
    noise : str
        A key of :data:`NOISE_MODELS`.
    rng : numpy.random.Generator
    **options
        ``sd``, ``phi``, ``trials`` as the model takes them.

    Raises
    ------
    InputError
        For an unknown noise name or option, or an option outside :data:`NOISE_PARAMETERS`.
    """
    noise = check("noise", noise, Choice(NOISE_MODELS))
    options = validate(options, NOISE_PARAMETERS[noise], where=f"noise {noise!r}",
                       complete=False)
    model = NOISE_MODELS[noise]
    return np.asarray(clean, dtype=float).copy() if model is None else model(clean, rng, **options)


def _levels(low, high, direction):
    return (low, high) if direction == "rise" else (high, low)


DIRECTIONS = ("rise", "fall")
MIN_SPLITTING = 0.25
"""Smallest splitting factor ``beta`` of the folds: the jump, ``sqrt(3 beta)`` in state units, is
then over four times the largest state noise (below it a "jump" is a smooth crossing)."""
MAX_SPLITTING = 2.0
"""Largest splitting factor ``beta`` of the folds."""
MAX_RELAXATION = 0.3
"""Largest Euler step of the stochastic fold's gradient dynamics."""
MAX_DYNAMIC_SD = 0.2
"""Largest state noise of the stochastic fold. Inside this box (``beta <= MAX_SPLITTING``, step
``<= MAX_RELAXATION``) the explicit Euler dynamics stay finite (checked by property test in
``tests/contract/test_params.py``); a larger step on a wider fold overshoots and diverges."""
MIN_FOLD_STEPS = 10
"""Shortest stochastic fold (its onset is read off a 5-step moving average)."""
_POSITIVE = Real(0.0, None, closed="neither")
_FOLD_FRACTION = Optional(Real(0.0, 1.0, closed="neither"))
_LEVELS = {"low": Real(), "high": Real(), "direction": Choice(DIRECTIONS),
           "noise": Choice(NOISE_MODELS)}
CURVE_PARAMETERS = {
    "logistic_jump": {"onset": Optional(Real()), "width": _POSITIVE, **_LEVELS},
    "exponential": {"tau": Optional(_POSITIVE), **_LEVELS},
    "power": {"exponent": Optional(_POSITIVE), "offset": _POSITIVE, **_LEVELS},
    "linear": dict(_LEVELS),
    "cusp_fold": {"splitting": Real(MIN_SPLITTING, MAX_SPLITTING),
                  "fold_fraction": _FOLD_FRACTION, **_LEVELS},
    "stochastic_fold": {"splitting": Real(MIN_SPLITTING, MAX_SPLITTING),
                        "fold_fraction": _FOLD_FRACTION,
                        "dynamic_sd": Real(0.0, MAX_DYNAMIC_SD),
                        "relaxation": Real(0.0, MAX_RELAXATION, closed="right"), **_LEVELS},
}
"""Options of each generator (besides ``n_steps`` and ``seed``); the noise model's own options
(:data:`NOISE_PARAMETERS`) are accepted beside them. Bounds that depend on ``n_steps`` (an onset
inside the run, a jump narrower than it) are checked by :func:`check_curve`."""
_MIN_STEPS = {"stochastic_fold": MIN_FOLD_STEPS}


def check_curve(kind: str, n_steps=300, **options) -> dict:
    """Validate a generator's options completely, before anything is drawn.

    Parameters
    ----------
    kind : str
        A key of :data:`CURVE_GENERATORS`.
    n_steps : int
        Curve length, at least 2 (:data:`MIN_FOLD_STEPS` for the stochastic fold), at most
        ``thomas.params.BUDGET.steps``.
    **options
        The generator's options (:data:`CURVE_PARAMETERS`) and its noise model's
        (:data:`NOISE_PARAMETERS`).

    Returns
    -------
    dict
        ``n_steps`` and the options given, converted (integral floats to ``int``).

    Raises
    ------
    InputError
        Naming the first unknown or bad option.
    """
    kind = check("kind", kind, Choice(CURVE_GENERATORS))
    n_steps = check("n_steps", n_steps, Integer(_MIN_STEPS.get(kind, 2), BUDGET.steps))
    declared = CURVE_PARAMETERS[kind]
    defaults = _defaults(kind)
    noise = check("noise", options.get("noise", defaults["noise"]), Choice(NOISE_MODELS))
    accepted = {**declared, **NOISE_PARAMETERS[noise]}
    checked = validate(options, accepted, defaults, where=kind)
    given = {key: checked[key] for key in options}
    if given.get("onset") is not None:  # the truth's onset must be a step of the run
        check("onset", options["onset"], Real(0.0, n_steps - 1.0))
    if "width" in given:  # a jump narrower than the run
        check("width", options["width"], Real(0.0, n_steps - 1.0, closed="right"))
    low, high = checked["low"], checked["high"]
    if low == high:
        raise refuse("high", f"different from low ({low:g}): a curve without a change", high)
    if noise == "binomial":
        for name, level in (("low", low), ("high", high)):
            check(name, level, Real(0.0, 1.0))
    return {"n_steps": n_steps, **given}


def _defaults(kind: str) -> dict:
    """The generator's keyword defaults (and those of every noise model)."""
    function = inspect.unwrap(CURVE_GENERATORS[kind])
    found = {name: p.default for name, p in inspect.signature(function).parameters.items()
             if p.default is not inspect.Parameter.empty}
    for model in NOISE_MODELS.values():
        if model is not None:
            found.update({name: p.default for name, p in inspect.signature(model).parameters.items()
                          if p.default is not inspect.Parameter.empty})
    return found


def _declared(kind: str):
    """Check the generator's options with :func:`check_curve` before it runs."""

    def decorate(function):
        @functools.wraps(function)
        def generate(n_steps=300, *, seed=None, **options):
            checked = check_curve(kind, n_steps, **options)
            return function(checked.pop("n_steps"), seed=seed, **checked)

        return generate

    return decorate


@_declared("logistic_jump")
def logistic_jump(
    n_steps: int = 300,
    *,
    onset: float | None = None,
    width: float = 3.0,
    low: float = DEFAULT_LOW,
    high: float = DEFAULT_HIGH,
    direction: str = "rise",
    noise: str = "gaussian",
    seed=None,
    **noise_options,
) -> tuple[np.ndarray, CurveTruth]:
    """A logistic jump ``start + (end - start) expit((t - onset) / width)`` plus noise.

    Parameters
    ----------
    n_steps : int
        Curve length (steps 0 .. n_steps - 1).
    onset : float, optional
        Midpoint in steps; drawn uniformly from the middle 60 % of the run when omitted.
    width : float
        Logistic scale in steps.
    low, high : float
        Levels before and after a rise (swapped for a fall).
    direction : {"rise", "fall"}
    noise : str
        Noise model (:data:`NOISE_MODELS`).
    seed : int, Generator or None
    **noise_options
        Passed to the noise model (``sd``, ``phi``, ``trials``).

    Returns
    -------
    values : ndarray, shape (n_steps,)
    truth : CurveTruth
    """
    rng = _rng(seed)
    if onset is None:
        onset = float(rng.uniform(0.2, 0.8) * (n_steps - 1))
    start, end = _levels(low, high, direction)
    t = np.arange(n_steps, dtype=float)
    clean = start + (end - start) * expit((t - onset) / width)
    truth = CurveTruth("logistic_jump", True, float(onset), float(width), direction, noise)
    return add_noise(clean, noise, rng, **noise_options), truth


@_declared("exponential")
def exponential_learning(
    n_steps: int = 300,
    *,
    tau: float | None = None,
    low: float = DEFAULT_LOW,
    high: float = DEFAULT_HIGH,
    direction: str = "rise",
    noise: str = "gaussian",
    seed=None,
    **noise_options,
) -> tuple[np.ndarray, CurveTruth]:
    """Smooth exponential approach ``end + (start - end) exp(-t / tau)``.

    ``tau`` (steps) is drawn log-uniformly between 3 % and 100 % of the run when omitted.
    """
    rng = _rng(seed)
    if tau is None:
        tau = float(np.exp(rng.uniform(np.log(0.03), np.log(1.0))) * n_steps)
    start, end = _levels(low, high, direction)
    t = np.arange(n_steps, dtype=float)
    clean = end + (start - end) * np.exp(-t / tau)
    truth = CurveTruth("exponential", False, None, None, direction, noise)
    return add_noise(clean, noise, rng, **noise_options), truth


@_declared("power")
def power_learning(
    n_steps: int = 300,
    *,
    exponent: float | None = None,
    offset: float = 1.0,
    low: float = DEFAULT_LOW,
    high: float = DEFAULT_HIGH,
    direction: str = "rise",
    noise: str = "gaussian",
    seed=None,
    **noise_options,
) -> tuple[np.ndarray, CurveTruth]:
    """Power law of practice: the distance to the end level falls as ``((t + offset) / offset)^-k``.

    ``exponent`` is drawn uniformly from [0.3, 1.5] when omitted; ``offset`` in steps.
    """
    rng = _rng(seed)
    if exponent is None:
        exponent = float(rng.uniform(0.3, 1.5))
    start, end = _levels(low, high, direction)
    t = np.arange(n_steps, dtype=float)
    clean = end + (start - end) * ((t + offset) / offset) ** (-exponent)
    truth = CurveTruth("power", False, None, None, direction, noise)
    return add_noise(clean, noise, rng, **noise_options), truth


@_declared("linear")
def linear_learning(
    n_steps: int = 300,
    *,
    low: float = DEFAULT_LOW,
    high: float = DEFAULT_HIGH,
    direction: str = "rise",
    noise: str = "gaussian",
    seed=None,
    **noise_options,
) -> tuple[np.ndarray, CurveTruth]:
    """Constant-rate learning from the start level to the end level."""
    rng = _rng(seed)
    start, end = _levels(low, high, direction)
    clean = np.linspace(start, end, n_steps)
    truth = CurveTruth("linear", False, None, None, direction, noise)
    return add_noise(clean, noise, rng, **noise_options), truth


@_declared("cusp_fold")
def cusp_fold(
    n_steps: int = 300,
    *,
    splitting: float = 1.0,
    fold_fraction: float | None = None,
    low: float = DEFAULT_LOW,
    high: float = DEFAULT_HIGH,
    direction: str = "rise",
    noise: str = "gaussian",
    seed=None,
    **noise_options,
) -> tuple[np.ndarray, CurveTruth]:
    """Quasi-static path through the cusp catastrophe ``V(x) = x^4/4 - beta x^2/2 - alpha x``.

    The normal factor ``alpha`` rises linearly with time while the splitting factor
    ``beta = splitting > 0`` is fixed; the state stays on the lower sheet (the stable root
    continued from the previous step) until ``alpha`` passes the fold ``2 (beta/3)^{3/2}``, then
    jumps to the upper sheet: a discontinuous transition (width 0) preceded by the accelerating
    approach to the fold. The state is mapped linearly to ``[low, high]`` (or reversed for a fall).

    Parameters
    ----------
    splitting : float
        ``beta``; larger gives a bigger jump relative to the smooth parts.
    fold_fraction : float, optional
        Where in the run the fold is crossed (drawn from [0.25, 0.75] when omitted).
    """
    rng = _rng(seed)
    if fold_fraction is None:
        fold_fraction = float(rng.uniform(0.25, 0.75))
    fold = 2.0 * (splitting / 3.0) ** 1.5
    # alpha runs from -2 fold to +2 fold, crossing +fold at fold_fraction of the run.
    span = 2.0 * fold
    t = np.arange(n_steps, dtype=float)
    alpha = fold + span * (t / (n_steps - 1) - fold_fraction) * 2.0
    state = np.empty(n_steps)
    current = -np.sqrt(splitting) - 1.0  # on the lower sheet
    for i, a in enumerate(alpha):
        roots = np.roots([1.0, 0.0, -splitting, -a])
        real = roots[np.abs(roots.imag) < 1e-9].real
        stable = real[3 * real**2 - splitting > 0]
        current = stable[np.argmin(np.abs(stable - current))]
        state[i] = current
    jump_index = int(np.argmax(np.abs(np.diff(state)))) + 1
    start, end = _levels(low, high, direction)
    scaled = (state - state.min()) / (state.max() - state.min())
    clean = start + (end - start) * scaled
    truth = CurveTruth("cusp_fold", True, jump_index - 0.5, 0.0, direction, noise)
    return add_noise(clean, noise, rng, **noise_options), truth


@_declared("stochastic_fold")
def stochastic_fold(
    n_steps: int = 300,
    *,
    splitting: float = 1.0,
    fold_fraction: float | None = None,
    dynamic_sd: float = 0.05,
    relaxation: float = 0.2,
    low: float = DEFAULT_LOW,
    high: float = DEFAULT_HIGH,
    direction: str = "rise",
    noise: str = "none",
    seed=None,
    **noise_options,
) -> tuple[np.ndarray, CurveTruth]:
    """A noisy system driven through the fold of the cusp: critical slowing down, then a jump.

    ``x_{t+1} = x_t - relaxation (x_t^3 - beta x_t - alpha_t) + dynamic_sd eps_t`` with ``alpha``
    rising linearly as in :func:`cusp_fold`. Far from the fold the state relaxes quickly; as
    ``alpha`` approaches it the restoring force vanishes, so the fluctuations' variance and lag-1
    autocorrelation rise before the jump (the signal :mod:`thomas.analysis.early_warning` tests).
    The truth onset is the step of the largest rise of the state smoothed over 5 steps; the truth
    says there is no transition when the smoothed state has not reached the upper sheet by the
    end of the run (a short run, a fold crossed late).

    Parameters
    ----------
    dynamic_sd : float
        Standard deviation of the state noise per step.
    relaxation : float
        Euler step of the gradient dynamics (must be small enough to be stable, < ~0.3).
    """
    rng = _rng(seed)
    if fold_fraction is None:
        fold_fraction = float(rng.uniform(0.4, 0.75))
    fold = 2.0 * (splitting / 3.0) ** 1.5
    t = np.arange(n_steps, dtype=float)
    alpha = fold + 2.0 * fold * (t / (n_steps - 1) - fold_fraction) * 2.0
    state = np.empty(n_steps)
    current = -np.sqrt(splitting)
    shocks = rng.normal(0.0, dynamic_sd, n_steps)
    for i in range(n_steps):
        current = current - relaxation * (current**3 - splitting * current - alpha[i]) + shocks[i]
        state[i] = current
    smooth = np.convolve(state, np.ones(5) / 5, mode="same")
    jump_index = int(np.argmax(np.diff(smooth[2:-2]))) + 2
    # A jump happened only if the state reached the upper sheet (above the fold's middle branch)
    # by the end: a short run, or a fold crossed late, may end still on its way.
    jumped = bool(smooth[-3] > np.sqrt(splitting / 3.0))
    start, end = _levels(low, high, direction)
    upper = np.sqrt(splitting) + 1.0
    lower = -upper
    clean = start + (end - start) * (state - lower) / (upper - lower)
    truth = CurveTruth("stochastic_fold", jumped, jump_index + 0.5 if jumped else None, None,
                       direction, noise)
    return add_noise(clean, noise, rng, **noise_options), truth


CURVE_GENERATORS = {
    "logistic_jump": logistic_jump,
    "exponential": exponential_learning,
    "power": power_learning,
    "linear": linear_learning,
    "cusp_fold": cusp_fold,
    "stochastic_fold": stochastic_fold,
}
"""Generators by name (each ``fn(n_steps, *, direction, noise, seed, ...) -> (values, truth)``)."""


def curve_collection(
    kind: str,
    n_runs: int,
    *,
    n_steps: int = 300,
    seed=None,
    **options,
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Many runs of one generator, as a long table plus their truths.

    Parameters
    ----------
    kind : str
        A key of :data:`CURVE_GENERATORS`.
    n_runs, n_steps : int
    seed : int, Generator or None
        One generator is spawned per run from it, so run ``i`` is reproducible on its own.
    **options
        Passed to the generator.

    Returns
    -------
    curves : DataFrame
        Columns ``run`` (str), ``step`` (int), ``value`` (float).
    truths : DataFrame
        One row per run: ``run`` and the :class:`CurveTruth` fields.
    """
    check_curve(kind, n_steps, **options)
    generator = CURVE_GENERATORS[kind]
    children = np.random.SeedSequence(seed if not isinstance(seed, np.random.Generator)
                                      else seed.integers(2**63)).spawn(n_runs)
    frames, truths = [], []
    for i, child in enumerate(children):
        values, truth = generator(n_steps, seed=np.random.default_rng(child), **options)
        name = f"{kind}-{i}"
        frames.append(pd.DataFrame({"run": name, "step": np.arange(n_steps), "value": values}))
        truths.append({"run": name, **truth.as_dict()})
    return pd.concat(frames, ignore_index=True), pd.DataFrame(truths)
