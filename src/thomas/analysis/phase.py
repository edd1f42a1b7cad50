"""Phase transitions in learning curves: an abrupt jump that smooth learning does not explain.

A change point alone is not a transition -- change-point search flags essentially every smooth
exponential learning curve, because its mean changes. The detector therefore compares *models*:

1. A **logistic jump** ``y = a + b / (1 + exp(-(t - onset) / width))`` with its onset inside the
   run, against the **smooth alternatives** -- exponential approach, power law of practice (with
   offset) and linear learning (:mod:`thomas.analysis.curve_models`). Every model is fitted by
   maximum likelihood with AR(1) Gaussian noise (autocorrelated residuals are the rule in learning
   curves and would otherwise inflate the evidence for any extra structure), by global variable
   projection over a grid of shapes and AR coefficients (:mod:`thomas.analysis.ar1_projection`),
   vectorised over runs. For success-rate data the Gaussian likelihood is a quasi-likelihood; its
   calibration on binomial noise is checked by simulation (``tests/analysis/test_phase_calibration.py``,
   ``benchmarks/phase.py``).
2. The evidence is ``delta_bic = BIC(best smooth) - BIC(logistic)``. A run has a **transition** when
   (a) ``delta_bic > bic_margin`` -- a margin chosen by simulation so that smooth curves of every
   kind, with white, AR(1) and binomial noise and 150-600 steps, are flagged at most ~5 % of the
   time -- or, with ``n_bootstrap > 0``, the parametric-bootstrap p-value of ``delta_bic`` under
   the best smooth model (with its AR(1) noise) is ``<= alpha``; (b) the jump is **abrupt**: its
   logistic scale is at most ``max_width_fraction`` of the run (10-90 % rise within
   ``4.39 * max_width_fraction`` of it); (c) it is **interior**: ``onset +/- 2 width`` lies inside
   the run, so an initial transient is not called a transition.
3. The **onset** is the logistic midpoint (steps), refined on a fine local grid; its confidence
   interval is the profile-likelihood interval (``2 * drop <= chi2_1(confidence)``), with the
   width and AR coefficient profiled out, the threshold widened by a sandwich factor when the noise
   near the jump is larger than elsewhere (binomial noise), and never narrower than the sampling
   interval that holds the onset.

Results per run are :class:`RunPhase` records; :func:`detect_transitions` analyses a long table
(``run, step, value``) and :func:`phase_report` builds the JSON document of ``thomas phase detect``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
import pandas as pd
from scipy.special import expit
from scipy.stats import chi2
from sklearn.base import BaseEstimator

from thomas.analysis.ar1_projection import fit_shapes, simulate_ar1
from thomas.analysis.curve_models import (
    SMOOTH_FAMILIES,
    LogisticFamily,
    make_family,
)
from thomas.analysis.curves import (
    DEFAULT_METRIC,
    MAX_MAGNITUDE,
    RUN_COLUMN,
    STEP_COLUMN,
    validate_curves,
)
from thomas.errors import InputError
from thomas.params import Integer, Real, Seed, check

__all__ = [
    "DEFAULT_BIC_MARGIN",
    "DEFAULT_MAX_WIDTH_FRACTION",
    "MAX_BOOTSTRAP",
    "MAX_LOGISTIC_GRID",
    "MIN_POINTS",
    "RunPhase",
    "PhaseDetector",
    "detect_transitions",
    "phase_report",
    "results_frame",
]

DEFAULT_BIC_MARGIN = 7.0
"""BIC advantage of the logistic jump over the best smooth model required for a transition.
Calibrated by simulation (``benchmarks/phase.py --calibrate``): smooth curves of every kind and
noise give false positives at or below ~5 %, most well below."""
DEFAULT_MAX_WIDTH_FRACTION = 0.08
"""Largest logistic scale of an abrupt jump, as a fraction of the run's length."""
INTERIOR_WIDTHS = 1.5
"""``onset +/- INTERIOR_WIDTHS * width`` must lie in the run (82 % of the jump observed)."""
MIN_POINTS = 20
"""Shortest curve analysed; shorter runs are reported without a decision."""
FINE_ONSETS = 41
FINE_WIDTHS = 11
FINE_ONSET_SPAN = 2.0
"""Half-width of the fine onset grid, in coarse grid spacings."""
SANDWICH_WINDOW = 9
"""Samples averaged for the local noise variance of the onset interval's sandwich correction."""
NOISE_PARAMETERS = 2
"""AR(1) coefficient and innovation variance, counted in every model's BIC."""
MAX_BOOTSTRAP = 10_000
"""Most bootstrap replicates (each is a full refit of every model)."""
MAX_LOGISTIC_GRID = 100_000
"""Most coarse logistic shapes (``n_onsets * n_widths``), each a basis row of every fit."""
CONSTANT_TOLERANCE = 1e-12
"""A run whose range is below this fraction of its largest magnitude is constant (float rounding
of one level): reported without a decision."""
MIN_RANGE = 1e-300
"""Smallest range of a varying run's values and of a run's steps: below it floats are subnormal
and lose precision, so such input is refused."""


@dataclass
class RunPhase:
    """Phase analysis of one run.

    Attributes
    ----------
    run : str
    transition : bool
        Significant, abrupt and interior jump (see module docstring).
    onset : float or None
        Logistic midpoint in steps (None without a transition).
    ci : list of float or None
        ``[low, high]`` profile-likelihood confidence interval of the onset, steps.
    width : float or None
        Logistic scale in steps (10-90 % rise = 4.39 width).
    p_smooth : float or None
        Parametric-bootstrap p-value of ``delta_bic`` under the best smooth model (None when
        ``n_bootstrap == 0``).
    best_smooth_model : str
        The smooth alternative with the lowest BIC.
    delta_bic : float
        ``BIC(best smooth) - BIC(logistic)``; positive favours the jump.
    significant, abrupt, interior : bool
        The three conditions of a transition.
    direction : str
        ``"rise"`` or ``"fall"`` of the fitted logistic.
    level_before, level_after : float
        Fitted levels either side of the jump.
    logistic_onset, logistic_width : float
        The fitted logistic parameters (steps), reported even without a transition.
    phi : float
        AR(1) coefficient of the logistic fit's noise.
    n_points : int
    bic : dict
        BIC of every model.
    note : str
        Why no decision was made, if so.
    """

    run: str
    transition: bool
    onset: float | None
    ci: list[float] | None
    width: float | None
    p_smooth: float | None
    best_smooth_model: str | None
    delta_bic: float | None
    significant: bool = False
    abrupt: bool = False
    interior: bool = False
    direction: str | None = None
    level_before: float | None = None
    level_after: float | None = None
    logistic_onset: float | None = None
    logistic_width: float | None = None
    phi: float | None = None
    n_points: int = 0
    bic: dict = field(default_factory=dict)
    note: str = ""

    def as_dict(self) -> dict:
        """JSON-ready ``dict``: every float at full precision (``json.dumps`` writes the shortest
        text that reads back as the same float), non-finite ones as ``None``."""
        return _plain(asdict(self))


def _plain(value):
    """``value`` with numpy scalars as Python ones and non-finite floats as ``None``."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, float | np.floating):
        return float(value) if np.isfinite(value) else None
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    return value


def format_step(value: float | None, span: float) -> str:
    """A step (onset, interval end) with the digits that resolve 1/10,000 of ``span``.

    On steps in epoch seconds (``1.7e9``, span 300) ``.4g`` prints every onset as ``1.7e+09``;
    here the significant digits grow with ``|value| / span``.
    """
    if value is None:
        return "-"
    resolution = abs(span) * 1e-4
    if resolution == 0 or value == 0:
        return f"{value:.4g}"
    digits = int(np.ceil(np.log10(abs(value) / resolution))) + 1
    return f"{value:.{min(max(digits, 4), 17)}g}"


class PhaseDetector(BaseEstimator):
    """Detect abrupt transitions in learning curves against smooth learning.

    Follows the scikit-learn protocol: the constructor stores its arguments unchanged,
    :meth:`fit` validates them (an :class:`thomas.errors.InputError` names the bad one) and
    stores the results in ``results_``; ``sklearn.base.clone``, ``get_params``/``set_params`` and
    pickling work, and fitting twice on the same data with an integer ``seed`` gives the same
    results.

    Parameters
    ----------
    smooth_models : sequence of str
        Smooth alternatives (keys of :data:`thomas.analysis.curve_models.SMOOTH_FAMILIES`).
    bic_margin : float
        Required ``delta_bic`` when ``n_bootstrap == 0`` (finite).
    max_width_fraction : float
        Largest logistic scale counted as abrupt, as a fraction of the run length, in (0, 1].
    n_bootstrap : int
        Parametric-bootstrap replicates for ``p_smooth`` (0: decide by ``bic_margin``), at most
        :data:`MAX_BOOTSTRAP`.
    alpha : float
        Level of the bootstrap test, in (0, 1).
    confidence : float
        Coverage of the onset interval, in (0, 1).
    n_onsets, n_widths : int
        Coarse logistic grid (each >= 2, product at most :data:`MAX_LOGISTIC_GRID`).
    seed : int, Generator or None
        For the bootstrap.

    Attributes
    ----------
    results_ : list of RunPhase
        One per run of the table given to :meth:`fit`, in order of first appearance.
    """

    def __init__(
        self,
        *,
        smooth_models=tuple(SMOOTH_FAMILIES),
        bic_margin: float = DEFAULT_BIC_MARGIN,
        max_width_fraction: float = DEFAULT_MAX_WIDTH_FRACTION,
        n_bootstrap: int = 0,
        alpha: float = 0.05,
        confidence: float = 0.95,
        n_onsets: int = 120,
        n_widths: int = 12,
        seed=None,
    ):
        self.smooth_models = smooth_models
        self.bic_margin = bic_margin
        self.max_width_fraction = max_width_fraction
        self.n_bootstrap = n_bootstrap
        self.alpha = alpha
        self.confidence = confidence
        self.n_onsets = n_onsets
        self.n_widths = n_widths
        self.seed = seed

    _parameter_constraints = {
        "bic_margin": Real(),
        "max_width_fraction": Real(0.0, 1.0, closed="right"),
        "n_bootstrap": Integer(0, MAX_BOOTSTRAP, strict=True),
        "alpha": Real(0.0, 1.0, closed="neither"),
        "confidence": Real(0.0, 1.0, closed="neither"),
        "n_onsets": Integer(2, MAX_LOGISTIC_GRID, strict=True),
        "n_widths": Integer(2, MAX_LOGISTIC_GRID, strict=True),
    }
    """Declared constraints of the numeric parameters (:mod:`thomas.params`)."""

    # -- public API ------------------------------------------------------------------------------

    def fit(self, curves: pd.DataFrame, y=None, *, metric: str = DEFAULT_METRIC) -> "PhaseDetector":
        """Validate the parameters and analyse every run of a long table into ``results_``.

        Parameters
        ----------
        curves : DataFrame
            Columns ``run``, ``step`` and ``metric`` (validated as by
            :func:`thomas.analysis.curves.validate_curves`).
        y : None
            Ignored (scikit-learn convention).
        metric : str

        Returns
        -------
        self
        """
        self.results_ = self.detect(curves, metric=metric)
        return self

    def validate_params(self) -> None:
        """Check every parameter; raise :class:`thomas.errors.InputError` naming the first bad one."""
        models = self.smooth_models
        if isinstance(models, str) or not hasattr(models, "__iter__"):
            raise InputError(f"must be a sequence of model names such as ('linear',), got {models!r}",
                             option="smooth_models")
        models = list(models)
        unknown = [m for m in models if m not in SMOOTH_FAMILIES]
        if not models or unknown or len(set(models)) != len(models):
            raise InputError(f"must be distinct names among {', '.join(SMOOTH_FAMILIES)}, "
                             f"got {models!r}", option="smooth_models")
        for name, constraint in self._parameter_constraints.items():
            check(name, getattr(self, name), constraint)
        if self.n_onsets * self.n_widths > MAX_LOGISTIC_GRID:
            raise InputError(f"n_onsets * n_widths = {self.n_onsets * self.n_widths} exceeds "
                             f"{MAX_LOGISTIC_GRID}", option="n_onsets")
        seed = self.seed
        if not (seed is None or isinstance(seed, np.random.Generator)):
            check("seed", seed, Seed())

    def detect(
        self, curves: pd.DataFrame, *, metric: str = DEFAULT_METRIC, validated: bool = False
    ) -> list[RunPhase]:
        """Analyse every run of a long table (as :meth:`fit`, returning the results).

        Parameters
        ----------
        curves : DataFrame
            Columns ``run``, ``step`` and ``metric``.
        metric : str
        validated : bool
            Skip validation (the table came from :func:`thomas.analysis.curves.read_curves`).

        Returns
        -------
        list of RunPhase
            In order of first appearance of each run.
        """
        self.validate_params()
        if not validated:
            curves = validate_curves(curves, metric=metric)
        order = list(dict.fromkeys(curves[RUN_COLUMN].astype(str).str.strip()))
        rng = np.random.default_rng(self.seed)
        groups: dict[bytes, list[tuple[str, np.ndarray]]] = {}
        steps_of: dict[bytes, np.ndarray] = {}
        for run, frame in curves.groupby(RUN_COLUMN, sort=False):
            frame = frame.sort_values(STEP_COLUMN)
            steps = frame[STEP_COLUMN].to_numpy(float)
            key = steps.tobytes()
            steps_of[key] = steps
            groups.setdefault(key, []).append((str(run), frame[metric].to_numpy(float)))
        results: dict[str, RunPhase] = {}
        for key, members in groups.items():
            names = [name for name, _ in members]
            values = np.vstack([v for _, v in members])
            for result in self._detect_group(steps_of[key], values, names, rng):
                results[result.run] = result
        return [results[str(run)] for run in order]

    def detect_curve(self, steps, values, *, run: str = "") -> RunPhase:
        """Analyse one curve.

        Parameters
        ----------
        steps : array_like, shape (n,)
            Strictly increasing time points.
        values : array_like, shape (n,)
        run : str
            Name reported in the result.

        Raises
        ------
        InputError
            Bad parameters, arrays of different shapes, non-finite values, steps not increasing.
        """
        self.validate_params()
        try:
            steps = np.asarray(steps, dtype=float)
            values = np.asarray(values, dtype=float)
        except (TypeError, ValueError) as error:
            raise InputError(f"steps and values must be numeric arrays ({error})") from None
        if steps.shape != values.shape or steps.ndim != 1:
            raise InputError("steps and values must be 1-D arrays of equal length")
        if not np.all(np.isfinite(values)) or not np.all(np.isfinite(steps)):
            raise InputError("steps and values must be finite")
        if np.abs(values).max(initial=0.0) > MAX_MAGNITUDE or \
                np.abs(steps).max(initial=0.0) > MAX_MAGNITUDE:
            raise InputError(f"steps and values must be at most {MAX_MAGNITUDE:g} in magnitude")
        if np.any(np.diff(steps) <= 0):
            raise InputError("steps must be strictly increasing")
        return self._detect_group(steps, values[None, :], [run], np.random.default_rng(self.seed))[0]

    # -- internals -------------------------------------------------------------------------------

    def _detect_group(self, steps, values, names, rng) -> list[RunPhase]:
        n = len(steps)
        if n < MIN_POINTS:
            return [
                RunPhase(run=name, transition=False, onset=None, ci=None, width=None,
                         p_smooth=None, best_smooth_model=None, delta_bic=None, n_points=n,
                         note=f"fewer than {MIN_POINTS} points")
                for name in names
            ]
        span = steps[-1] - steps[0]
        if span < MIN_RANGE:
            raise InputError(f"steps of run {names[0]!r} span {span!r}; at least {MIN_RANGE:g} "
                             "(finer steps are subnormal floats)", column=STEP_COLUMN)
        value_range = np.ptp(values, axis=1)
        tiny = (value_range > 0) & (value_range < MIN_RANGE)
        if tiny.any():
            raise InputError(f"values of run {names[int(np.argmax(tiny))]!r} range over "
                             f"{value_range[tiny][0]!r}; a varying run needs at least "
                             f"{MIN_RANGE:g} (smaller values are subnormal floats)")
        constant = value_range <= CONSTANT_TOLERANCE * np.abs(values).max(axis=1)
        if constant.any():  # no jump to find, and a zero-noise fit has no likelihood to compare
            varying = self._detect_group(steps, values[~constant],
                                         [n for n, c in zip(names, constant) if not c], rng
                                         ) if not constant.all() else []
            found = iter(varying)
            return [
                RunPhase(run=name, transition=False, onset=None, ci=None, width=None,
                         p_smooth=None, best_smooth_model=None, delta_bic=None, n_points=n,
                         note="constant series") if c else next(found)
                for name, c in zip(names, constant)
            ]
        # Standardised values: every fit is affine-equivariant, so the analysis runs on
        # z = (y - centre) / scale (range [-1/2, 1/2]) at any magnitude and maps the levels and
        # BICs back; nothing squares a 1e200 value or loses a 1e-15 jump.
        centre = values.min(axis=1) + value_range / 2
        scale = value_range
        values = (values - centre[:, None]) / scale[:, None]
        u = (steps - steps[0]) / span
        m = n - 1
        smooth = [make_family(name) for name in tuple(self.smooth_models)]
        logistic = LogisticFamily(n_onsets=self.n_onsets, n_widths=self.n_widths)
        smooth_grids = [family.grid(u) for family in smooth]
        logistic_grid = logistic.grid(u)
        smooth_fits = [fit_shapes(grid.basis, values) for grid in smooth_grids]
        logistic_fit = fit_shapes(logistic_grid.basis, values, keep_profile=True)

        def bic(loglik, family):  # of z; that of y is 2 m log(scale) more for every model
            return -2.0 * loglik + (family.n_params + NOISE_PARAMETERS) * np.log(m)

        smooth_bic = np.vstack([bic(fit.loglik, fam) for fit, fam in zip(smooth_fits, smooth)])
        logistic_bic = bic(logistic_fit.loglik, logistic)
        best_smooth = np.argmin(smooth_bic, axis=0)
        delta = smooth_bic[best_smooth, np.arange(len(names))] - logistic_bic

        p_values = [None] * len(names)
        if self.n_bootstrap > 0:
            p_values = self._bootstrap(u, values, smooth, smooth_grids, smooth_fits, best_smooth,
                                       logistic, logistic_grid, delta, rng)

        n_onsets_grid = len(np.unique(logistic_grid.params[:, 0]))
        coarse_onsets = logistic_grid.params[:, 0].reshape(n_onsets_grid, -1)[:, 0]
        coarse_widths = logistic_grid.params[:, 1].reshape(n_onsets_grid, -1)[0]
        coarse_profile = logistic_fit.profile.reshape(n_onsets_grid, -1, len(names)).max(axis=1)
        threshold = 0.5 * chi2.ppf(self.confidence, 1)

        def to_steps(position: float) -> float:
            return float(steps[0] + position * span)

        results = []
        for r, name in enumerate(names):
            k = logistic_fit.index[r]
            onset0, width0 = logistic_grid.params[k]
            refined = self._refine(u, values[r], logistic, onset0, width0, coarse_onsets,
                                   coarse_widths)
            onset, width, phi, level, amplitude, fine_onsets, fine_profile = refined
            best_loglik = max(fine_profile.max(), coarse_profile[:, r].max())
            inflation = _sandwich_inflation(u, values[r], onset, width, phi, level, amplitude)
            ci = _profile_interval(
                np.concatenate([coarse_onsets, fine_onsets]),
                np.concatenate([coarse_profile[:, r], fine_profile]),
                best_loglik - threshold * inflation,
            )
            ci = _cover_sampling_interval(u, onset, ci)
            significant = (
                bool(p_values[r] <= self.alpha) if p_values[r] is not None
                else bool(delta[r] > self.bic_margin)
            )
            abrupt = bool(width <= self.max_width_fraction)
            interior = bool(onset - INTERIOR_WIDTHS * width >= 0.0
                            and onset + INTERIOR_WIDTHS * width <= 1.0)
            transition = significant and abrupt and interior
            shift = 2.0 * m * np.log(scale[r])  # -2 loglik(y) = -2 loglik(z) + 2 m log(scale)
            bics = {fam.name: float(smooth_bic[i, r] + shift) for i, fam in enumerate(smooth)}
            bics["logistic"] = float(logistic_bic[r] + shift)
            results.append(
                RunPhase(
                    run=name,
                    transition=transition,
                    onset=to_steps(onset) if transition else None,
                    ci=[to_steps(ci[0]), to_steps(ci[1])] if transition else None,
                    width=float(width * span) if transition else None,
                    p_smooth=p_values[r],
                    best_smooth_model=smooth[best_smooth[r]].name,
                    delta_bic=float(delta[r]),
                    significant=significant,
                    abrupt=abrupt,
                    interior=interior,
                    direction="rise" if amplitude >= 0 else "fall",
                    level_before=float(centre[r] + scale[r] * level),
                    level_after=float(centre[r] + scale[r] * (level + amplitude)),
                    logistic_onset=to_steps(onset),
                    logistic_width=float(width * span),
                    phi=float(phi),
                    n_points=n,
                    bic=bics,
                )
            )
        return results

    def _refine(self, u, curve, logistic, onset0, width0, coarse_onsets, coarse_widths):
        """Fine grid around the coarse optimum: (onset, width, phi, level, amplitude, profile)."""
        low, high = logistic.onset_range(u)
        onset_step = coarse_onsets[1] - coarse_onsets[0] if len(coarse_onsets) > 1 else 1.0
        onsets = np.linspace(max(low, onset0 - FINE_ONSET_SPAN * onset_step),
                             min(high, onset0 + FINE_ONSET_SPAN * onset_step), FINE_ONSETS)
        ratio = coarse_widths[1] / coarse_widths[0] if len(coarse_widths) > 1 else 2.0
        w_low, w_high = logistic.width_range(u)
        widths = np.geomspace(max(w_low, width0 / ratio), min(w_high, width0 * ratio), FINE_WIDTHS)
        c, w = np.meshgrid(onsets, widths, indexing="ij")
        grid = logistic.grid(u, np.column_stack([c.ravel(), w.ravel()]))
        fit = fit_shapes(grid.basis, curve[None, :], keep_profile=True)
        onset, width = grid.params[fit.index[0]]
        profile = fit.profile[:, 0].reshape(FINE_ONSETS, FINE_WIDTHS).max(axis=1)
        return (onset, width, fit.phi[0], fit.level[0], fit.amplitude[0], onsets, profile)

    def _bootstrap(self, u, values, smooth, smooth_grids, smooth_fits, best_smooth, logistic,
                   logistic_grid, delta, rng):
        """Parametric-bootstrap p-values of delta_bic under each run's best smooth model."""
        m = len(u) - 1
        p_values = []
        for r in range(values.shape[0]):
            i = best_smooth[r]
            fit = smooth_fits[i]
            mean = fit.level[r] + fit.amplitude[r] * smooth_grids[i].basis[fit.index[r]]
            phi = float(np.clip(fit.phi[r], -0.99, 0.99))
            replicates = mean[None, :] + simulate_ar1(
                self.n_bootstrap, len(u), phi=phi, sigma=float(fit.sigma[r]), rng=rng
            )
            smooth_bic = np.vstack([
                -2.0 * fit_shapes(grid.basis, replicates).loglik
                + (fam.n_params + NOISE_PARAMETERS) * np.log(m)
                for grid, fam in zip(smooth_grids, smooth)
            ])
            logistic_bic = (-2.0 * fit_shapes(logistic_grid.basis, replicates).loglik
                            + (logistic.n_params + NOISE_PARAMETERS) * np.log(m))
            null = smooth_bic.min(axis=0) - logistic_bic
            p_values.append(float((1 + np.sum(null >= delta[r])) / (self.n_bootstrap + 1)))
        return p_values


def _sandwich_inflation(u, curve, onset, width, phi, level, amplitude) -> float:
    """Factor (>= 1) by which heteroscedastic noise near the jump widens the onset interval.

    The onset's score is ``sum_t eps_t d_t`` with ``d_t`` the (quasi-differenced) derivative of the
    mean with respect to the onset, concentrated where the curve jumps. If the noise variance
    there exceeds the pooled variance (binomial noise peaks at p = 1/2), the likelihood interval is
    too narrow by the sandwich ratio ``sum v_t d_t^2 / (sigma^2 sum d_t^2)``, with ``v_t`` the
    local mean of squared whitened residuals (window of ``SANDWICH_WINDOW`` samples or the jump's
    width, whichever is larger). The profile threshold is multiplied by this ratio (never reduced).
    """
    g = expit((u - onset) / width)
    mean = level + amplitude * g
    derivative = -amplitude * g * (1.0 - g) / width
    residual = curve - mean
    whitened = residual[1:] - phi * residual[:-1]
    whitened_derivative = derivative[1:] - phi * derivative[:-1]
    pooled = np.mean(whitened**2)
    weight = whitened_derivative**2
    if pooled <= 0 or weight.sum() <= 0:
        return 1.0
    spacing = float(np.median(np.diff(u)))
    window = int(min(max(SANDWICH_WINDOW, 2 * round(width / spacing) + 1), len(whitened)))
    local = np.convolve(whitened**2, np.ones(window) / window, mode="same")
    return float(max(1.0, np.sum(local * weight) / (pooled * weight.sum())))


def _cover_sampling_interval(u, onset, interval) -> tuple[float, float]:
    """Widen an onset interval to the sampling interval holding the onset (a step between two
    samples can sit anywhere between them)."""
    right = int(np.clip(np.searchsorted(u, onset), 1, len(u) - 1))
    return min(interval[0], float(u[right - 1])), max(interval[1], float(u[right]))


def _profile_interval(onsets, profile, level) -> tuple[float, float]:
    """Smallest interval holding every onset whose profile log-likelihood is >= level."""
    order = np.argsort(onsets, kind="stable")
    onsets, profile = onsets[order], profile[order]
    inside = np.flatnonzero(profile >= level)
    first, last = inside[0], inside[-1]

    def crossing(i_out, i_in):
        p_out, p_in = profile[i_out], profile[i_in]
        if not np.isfinite(p_out) or p_in == p_out:
            return onsets[i_out]
        frac = (p_in - level) / (p_in - p_out)
        return onsets[i_in] + frac * (onsets[i_out] - onsets[i_in])

    low = crossing(first - 1, first) if first > 0 else onsets[first]
    high = crossing(last + 1, last) if last < len(onsets) - 1 else onsets[last]
    return float(low), float(high)


def detect_transitions(
    curves: pd.DataFrame, *, metric: str = DEFAULT_METRIC, **options
) -> list[RunPhase]:
    """Analyse every run of a curves table with a :class:`PhaseDetector` built from ``options``."""
    return PhaseDetector(**options).detect(curves, metric=metric)


def results_frame(results: list[RunPhase]) -> pd.DataFrame:
    """One row per run; ``ci`` split into ``ci_low``/``ci_high``; BICs as ``bic_<model>``."""
    rows = []
    for result in results:
        row = asdict(result)
        ci = row.pop("ci")
        row["ci_low"], row["ci_high"] = (ci if ci is not None else (None, None))
        for name, value in row.pop("bic").items():
            row[f"bic_{name}"] = value
        rows.append(row)
    return pd.DataFrame(rows)


def phase_report(results: list[RunPhase], *, metric: str = DEFAULT_METRIC, **extra) -> dict:
    """The JSON document of ``thomas phase detect``: ``{"metric", "runs": [...], "summary"}``."""
    onsets = [r.onset for r in results if r.transition]
    summary = {
        "n_runs": len(results),
        "n_transitions": len(onsets),
        "onset_median": float(np.median(onsets)) if onsets else None,
        "onset_iqr": (
            [float(np.percentile(onsets, 25)), float(np.percentile(onsets, 75))] if onsets else None
        ),
    }
    return _plain({"metric": metric, "runs": [r.as_dict() for r in results],
                   "summary": summary, **extra})
