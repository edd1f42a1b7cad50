r"""Local refinement of the candidate behaviours.

The K candidates of a push are drawn uniformly from the whole action box, so few of them aim at
the centre of any one patch: with K = 200 over a box whose width maps to ~200 pixels, the best
candidate for a given cap is typically a few pixels off its centre. Refinement adds N candidates
around the best-scoring ones, in the spirit of one cross-entropy step (Rubinstein 1999): the
:data:`REFINE_ELITES` candidates with the highest score *by the deciding strategy itself*
(under their landing distributions) are the elites, and each new candidate is one elite (taken in
turn, best first) plus Gaussian noise of standard deviation :data:`REFINE_STD_FRACTION` times the
box's width along each free component, clipped to the box. A mixture around the elites is used
rather than one Gaussian fitted to them, because the elites often aim at different buttons and
their mean would lie between them.

The default is N = :data:`DEFAULT_N_REFINED_CANDIDATES` with landing distributions (chosen on
development seeds; ``n_refined_candidates=0`` turns it off). The decision is then taken over all
K + N candidates, so (for a strategy whose behaviour scores
do not depend on the other candidates, such as exploitation) the chosen behaviour scores at least
as well as without refinement. All draws come from the decision's generator: a fixed seed gives a
fixed run.
"""

from __future__ import annotations

import numpy as np

from thomas.errors import InputError

__all__ = ["refine_behaviours", "elite_positions", "REFINE_ELITES", "REFINE_STD_FRACTION",
           "DEFAULT_N_REFINED_CANDIDATES"]

DEFAULT_N_REFINED_CANDIDATES = 100
"""N by default (with landing distributions). On development seeds and panels 107-116 (docs/buttons.md)
N = 100 against none raised the evaluation pushes landing in the chosen patch at 150 pushes from
82 % to 88 % (paired +6.4 points, Wilcoxon p = 0.016) and exploitation success from 98 % to 100 %,
with the same board AUC."""

REFINE_ELITES = 5
"""How many of the best-scoring candidates the new ones are drawn around."""
REFINE_STD_FRACTION = 0.02
"""Std of the refinement noise as a fraction of the box width per free component. On the doorbell
env one unit of waist moves the press ~100 pixels (measured on a development run, panel 100), so
0.02 x 2 = 0.04 units is ~4 pixels: within a 10-pixel patch."""


def elite_positions(scores, n_elites: int = REFINE_ELITES) -> np.ndarray:
    """Positions of the ``n_elites`` highest scores, best first (stable: equal scores keep order).

    Parameters
    ----------
    scores : ndarray of shape (K,), float
    n_elites : int
        At least 1; fewer are returned when K < n_elites.

    Returns
    -------
    ndarray of shape (min(K, n_elites),), int
    """
    scores = np.asarray(scores, dtype=np.float64)
    if scores.ndim != 1 or scores.size == 0 or np.isnan(scores).any():
        raise InputError("scores must be a non-empty 1-D array without NaN")
    if int(n_elites) != n_elites or n_elites < 1:
        raise InputError(f"n_elites must be a positive integer; got {n_elites!r}")
    return np.argsort(-scores, kind="stable")[: int(n_elites)]


def refine_behaviours(elites, n_new: int, low, high, free, rng: np.random.Generator, *,
                      std_fraction: float = REFINE_STD_FRACTION) -> np.ndarray:
    """N new behaviours around the elites, inside the box [low, high].

    Parameters
    ----------
    elites : ndarray of shape (E, d)
        The elite behaviours, best first (E >= 1).
    n_new : int
        N >= 0; new behaviour i is drawn around elite ``i mod E``.
    low, high : ndarray of shape (d,)
        The action box.
    free : ndarray of shape (d,), bool
        Components that are drawn; the others keep the elite's (fixed) value.
    rng : numpy.random.Generator
    std_fraction : float
        Noise std as a fraction of ``high - low`` (> 0).

    Returns
    -------
    ndarray of shape (N, d), float64
        Every component in [low, high].
    """
    elites = np.atleast_2d(np.asarray(elites, dtype=np.float64))
    low = np.asarray(low, dtype=np.float64)
    high = np.asarray(high, dtype=np.float64)
    free = np.asarray(free, dtype=bool)
    if elites.shape[0] == 0 or elites.shape[1] != low.size or high.shape != low.shape or free.shape != low.shape:
        raise InputError(f"elites must have shape (E >= 1, {low.size}) matching low, high and free")
    if int(n_new) != n_new or n_new < 0:
        raise InputError(f"n_new must be an integer >= 0; got {n_new!r}")
    if not (np.isfinite(std_fraction) and std_fraction > 0):
        raise InputError(f"std_fraction must be > 0; got {std_fraction!r}")
    centres = elites[np.arange(int(n_new)) % elites.shape[0]]
    new = centres.copy()
    noise = rng.standard_normal((int(n_new), int(free.sum())))
    new[:, free] = np.clip(centres[:, free] + std_fraction * (high - low)[free] * noise,
                           low[free], high[free])
    return new
