"""Bimodality across runs at fixed steps: Hartigan's dip test, jittered, BH-corrected.

At a step where some runs have made the jump and others have not, the distribution of the metric
across runs is bimodal -- the *modality* flag of catastrophe theory. Hartigan & Hartigan's (1985)
dip test (package ``diptest``) tests unimodality; it assumes a continuous distribution, so values
on a lattice (success rates k/N, 0/1 outcomes) are **jittered** uniformly first (with a seeded
generator). With three or more levels observed the jitter spreads each level over half the lattice
spacing either side, which turns the lattice distribution into a piecewise-flat density with the
same modes (jitter much narrower than that turns a unimodal binomial comb into many modes: the dip
test then calls 92-100 % of Binomial(10, 1/2) samples of 100 bimodal). With only **two** levels
observed that spreading makes the two levels one flat block, so a 50/50 split of 0/1 values --
the clearest bimodality there is -- looks uniform; two levels are therefore jittered by only
:data:`TWO_LEVEL_JITTER_FRACTION` of their distance (two tight clusters: bimodal when both are
well populated). A caller that knows the metric's lattice (e.g. ``1/N`` for a success rate out of
``N`` pushes) can give it as ``spacing``. The p-values of the steps tested are corrected for
multiplicity by Benjamini-Hochberg.

Reference: Hartigan, J. A., & Hartigan, P. M. (1985). The dip test of unimodality. *Annals of
Statistics*, 13(1), 70-84.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from thomas.analysis.curves import DEFAULT_METRIC, RUN_COLUMN, STEP_COLUMN
from thomas.information.significance import benjamini_hochberg

__all__ = ["DEFAULT_TESTED_STEPS", "TWO_LEVEL_JITTER_FRACTION", "lattice_spacing", "jitter",
           "bimodality_by_step"]

DEFAULT_TESTED_STEPS = 10
"""Steps tested when none are given (evenly spaced over the common steps)."""
LATTICE_MAX_LEVELS = 0.5
"""Values are treated as discrete when they take at most this fraction of distinct levels."""
MIN_RUNS = 4
"""Runs needed at a step (the dip test is undefined below)."""
TWO_LEVEL_JITTER_FRACTION = 0.05
"""Half-width of the jitter of a two-level sample, as a fraction of the distance between the levels.
Small enough that the levels stay two clusters; with 100 values the dip test then calls a 50/50
split bimodal and a 95/5 split at about its nominal level."""


def lattice_spacing(values: np.ndarray) -> float | None:
    """Spacing of a lattice the values lie on, or None for continuous-looking values."""
    levels = np.unique(values)
    if len(levels) < 2 or len(levels) > LATTICE_MAX_LEVELS * len(values):
        return None
    return float(np.min(np.diff(levels)))


def jitter(values: np.ndarray, rng: np.random.Generator, *, spacing: float | None = None) -> np.ndarray:
    """Uniform jitter of lattice values (module docstring); unchanged if not on a lattice.

    Parameters
    ----------
    values : ndarray, shape (n,)
    rng : numpy.random.Generator
    spacing : float, optional
        The metric's lattice spacing when known; default inferred (:func:`lattice_spacing`).

    Returns
    -------
    ndarray, shape (n,)
        ``values`` plus uniform noise of half-width ``spacing / 2`` (three or more observed levels,
        or a given ``spacing``) or ``TWO_LEVEL_JITTER_FRACTION * spacing`` (two levels, inferred).
    """
    values = np.asarray(values, dtype=float)
    if spacing is None:
        spacing = lattice_spacing(values)
        if spacing is None:
            return values
        if len(np.unique(values)) == 2:
            half_width = TWO_LEVEL_JITTER_FRACTION * spacing
            return values + rng.uniform(-half_width, half_width, values.shape)
    elif not (np.isfinite(spacing) and spacing > 0):
        raise ValueError(f"spacing must be finite and > 0; got {spacing!r}")
    return values + rng.uniform(-spacing / 2, spacing / 2, values.shape)


def bimodality_by_step(
    curves: pd.DataFrame,
    *,
    metric: str = DEFAULT_METRIC,
    steps=None,
    n_steps: int = DEFAULT_TESTED_STEPS,
    alpha: float = 0.05,
    spacing: float | None = None,
    seed=None,
) -> pd.DataFrame:
    """Dip test of the metric across runs at fixed steps.

    Parameters
    ----------
    curves : DataFrame
        ``run, step, metric`` table.
    metric : str
    steps : sequence of float, optional
        Steps to test; default ``n_steps`` evenly spaced among the steps every run has.
    n_steps : int
    alpha : float
        FDR level.
    spacing : float, optional
        The metric's lattice spacing when known (see :func:`jitter`).
    seed : int, Generator or None
        For the jitter.

    Returns
    -------
    DataFrame
        One row per tested step: ``step, n_runs, jittered, dip, p_value, q_value, bimodal``.
    """
    import diptest

    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    wide = curves.pivot_table(index=STEP_COLUMN, columns=RUN_COLUMN, values=metric,
                              aggfunc="first")
    if steps is None:
        common = wide.dropna().index.to_numpy()
        if len(common) == 0:
            raise ValueError("the runs share no step; give steps explicitly")
        picks = np.unique(np.linspace(0, len(common) - 1, min(n_steps, len(common))).round())
        steps = common[picks.astype(int)]
    rows = []
    for step in steps:
        if step not in wide.index:
            raise ValueError(f"no run has step {step}")
        values = wide.loc[step].dropna().to_numpy(float)
        if len(values) < MIN_RUNS:
            rows.append({"step": step, "n_runs": len(values), "jittered": False,
                         "dip": np.nan, "p_value": np.nan})
            continue
        on_lattice = spacing is not None or lattice_spacing(values) is not None
        sample = jitter(values, rng, spacing=spacing)
        dip, p_value = diptest.diptest(sample)
        rows.append({"step": step, "n_runs": len(values), "jittered": on_lattice,
                     "dip": float(dip), "p_value": float(p_value)})
    table = pd.DataFrame(rows)
    tested = table["p_value"].notna().to_numpy()
    table["q_value"] = np.nan
    table["bimodal"] = False
    if tested.any():
        reject, q = benjamini_hochberg(table.loc[tested, "p_value"].to_numpy(), alpha)
        table.loc[tested, "q_value"] = q
        table.loc[tested, "bimodal"] = reject
    return table
