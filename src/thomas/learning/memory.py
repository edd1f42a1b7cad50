"""Visuospatial memory: what the robot has *verified* by pressing, per image patch.

The memory is a table of outcome counts ``counts_[p, o]`` -- how many presses landed in patch ``p``
and produced outcome ``o`` (for the doorbell: 0 = silent, 1 = buzzer, as heard by the acoustic
detector). With additive (Lidstone) smoothing ``alpha``,

    Pr(M = o | p) = (counts[p, o] + alpha) / (N_p + K alpha),   N_p = sum_o counts[p, o],

and the memory's uncertainty about a patch is the entropy H(M | p) of that distribution, in bits.
A patch that was never pressed has the uniform distribution (maximal entropy); with
``smoothing=0`` this is a convention (0/0 is defined as uniform), with ``smoothing > 0`` it is
what the formula gives.

Memory is of *places as they looked*: :meth:`VisuospatialMemory.record` may keep the patch's
appearance (a feature vector) at its last press, and :meth:`VisuospatialMemory.changed` says which
remembered patches now look different (:func:`appearance_distance` above a threshold), so that the
robot can stop trusting (:meth:`VisuospatialMemory.forget`) what it verified of a place that is no
longer the same -- a moved or replaced panel -- by its own view, without being told.
"""

from __future__ import annotations

import numpy as np
from scipy.special import entr

__all__ = [
    "VisuospatialMemory",
    "OUTCOME_SILENT",
    "OUTCOME_BUZZER",
    "N_OUTCOMES_DOORBELL",
    "DEFAULT_SMOOTHING",
    "appearance_distance",
]

OUTCOME_SILENT = 0
"""Outcome index of a press that made no buzzer sound."""
OUTCOME_BUZZER = 1
"""Outcome index of a press after which the acoustic detector heard the buzzer."""
N_OUTCOMES_DOORBELL = 2
"""Outcomes of a doorbell press: silent, buzzer."""
DEFAULT_SMOOTHING = 1.0
"""Laplace's rule of succession (add one to every outcome count)."""


def check_smoothing(smoothing: float) -> float:
    """Validate an additive-smoothing pseudo-count.

    Parameters
    ----------
    smoothing : float
        Pseudo-count added to every outcome count; must be finite and >= 0.

    Returns
    -------
    float

    Raises
    ------
    ValueError
        If ``smoothing`` is negative, NaN or infinite (a negative pseudo-count can make
        probabilities negative; it is not a smoothing).
    """
    value = float(smoothing)
    if not np.isfinite(value) or value < 0.0:
        raise ValueError(
            f"smoothing must be a finite pseudo-count >= 0 (0 = maximum likelihood, 1 = Laplace); "
            f"got {smoothing!r}"
        )
    return value


def smoothed_probabilities(counts: np.ndarray, smoothing: float) -> np.ndarray:
    """Additively smoothed outcome distributions, one per row of ``counts``.

    Parameters
    ----------
    counts : array of shape (n, K)
        Non-negative outcome counts.
    smoothing : float
        Pseudo-count ``alpha >= 0`` added to each of the K outcomes.

    Returns
    -------
    ndarray of shape (n, K), float64
        Rows sum to 1. Rows with no counts and ``alpha = 0`` are uniform (convention).
    """
    alpha = check_smoothing(smoothing)
    counts = np.asarray(counts, dtype=np.float64)
    n_outcomes = counts.shape[-1]
    numerator = counts + alpha
    total = numerator.sum(axis=-1, keepdims=True)
    empty = total == 0.0
    with np.errstate(invalid="ignore", divide="ignore"):
        probabilities = np.where(empty, 1.0 / n_outcomes, numerator / np.where(empty, 1.0, total))
    return probabilities


def appearance_distance(current, remembered) -> np.ndarray:
    """How different two appearances of the same patches are: RMS of the log-energy differences.

    Patch features are filter energies (sums of squares, :mod:`thomas.vision.features`) spanning
    orders of magnitude, so they are compared as ``log1p``: a distance of d means the energies
    differ by a factor of about e**d (RMS over the features).

    Parameters
    ----------
    current, remembered : array of shape (n, F)
        Non-negative feature vectors, row i of one against row i of the other.

    Returns
    -------
    ndarray of shape (n,), float64
        0 for identical rows; NaN where ``remembered`` has NaN (nothing remembered).
    """
    current = np.log1p(np.maximum(np.asarray(current, dtype=np.float64), 0.0))
    remembered = np.log1p(np.maximum(np.asarray(remembered, dtype=np.float64), 0.0))
    if current.shape != remembered.shape or current.ndim != 2:
        raise ValueError(f"appearances must be two (n, F) arrays of one shape; got {current.shape} "
                         f"and {remembered.shape}")
    return np.sqrt(np.mean((current - remembered) ** 2, axis=1))


class VisuospatialMemory:
    """Outcome counts per image patch, with additive smoothing.

    Parameters
    ----------
    n_patches : int
        Number of patches of the image grid (R * C; 3072 for 640x480 with 10x10 patches).
    n_outcomes : int, default 2
        Number of distinct outcomes K (silent, buzzer).
    smoothing : float, default 1.0
        Additive pseudo-count alpha >= 0 (1 = Laplace, 0.5 = Jeffreys/Krichevsky-Trofimov,
        0 = maximum likelihood). Negative values are rejected.

    Attributes
    ----------
    counts_ : ndarray of shape (n_patches, n_outcomes), int64
        Number of presses in patch p with outcome o.
    appearance_ : ndarray of shape (n_patches, F) or None
        The appearance (feature vector) of each patch at its last press that gave one, NaN rows
        for the others; None until the first appearance is recorded.
    """

    def __init__(
        self,
        n_patches: int,
        *,
        n_outcomes: int = N_OUTCOMES_DOORBELL,
        smoothing: float = DEFAULT_SMOOTHING,
    ) -> None:
        if int(n_patches) != n_patches or n_patches < 1:
            raise ValueError(f"n_patches must be a positive integer; got {n_patches!r}")
        if int(n_outcomes) != n_outcomes or n_outcomes < 2:
            raise ValueError(f"n_outcomes must be an integer >= 2; got {n_outcomes!r}")
        self.n_patches = int(n_patches)
        self.n_outcomes = int(n_outcomes)
        self.smoothing = check_smoothing(smoothing)
        self.counts_ = np.zeros((self.n_patches, self.n_outcomes), dtype=np.int64)
        self.appearance_: np.ndarray | None = None

    def _patches(self, patches) -> np.ndarray:
        if patches is None:
            return np.arange(self.n_patches)
        index = np.asarray(patches)
        if index.dtype.kind not in "iu":
            raise ValueError(f"patch indices must be integers; got dtype {index.dtype}")
        if index.size and (index.min() < 0 or index.max() >= self.n_patches):
            raise ValueError(
                f"patch indices must lie in [0, {self.n_patches}); got range "
                f"[{index.min()}, {index.max()}]"
            )
        return index

    def record(self, patch: int, outcome: int, appearance=None) -> None:
        """Add one press of ``patch`` with ``outcome``.

        Parameters
        ----------
        patch : int
            Patch index p = r * C + c.
        outcome : int
            Outcome index in [0, n_outcomes).
        appearance : array of shape (F,), optional
            What the patch looked like at this press (kept as its last appearance).
        """
        patch_index = int(self._patches(np.array([patch]))[0])
        if int(outcome) != outcome or not 0 <= outcome < self.n_outcomes:
            raise ValueError(f"outcome must be an integer in [0, {self.n_outcomes}); got {outcome!r}")
        if appearance is not None:
            appearance = np.asarray(appearance, dtype=np.float64).reshape(-1)
            if self.appearance_ is None:
                self.appearance_ = np.full((self.n_patches, appearance.size), np.nan)
            if appearance.size != self.appearance_.shape[1]:
                raise ValueError(f"appearance must have {self.appearance_.shape[1]} features; got "
                                 f"{appearance.size}")
            self.appearance_[patch_index] = appearance
        self.counts_[patch_index, int(outcome)] += 1

    def changed(self, appearance, threshold: float) -> np.ndarray:
        """Remembered patches that now look different: :func:`appearance_distance` > ``threshold``.

        Parameters
        ----------
        appearance : array of shape (n_patches, F)
            What every patch looks like now.
        threshold : float
            Distance (log-energy RMS) above which a patch counts as changed, >= 0.

        Returns
        -------
        ndarray of int, ascending
            Pressed patches with a remembered appearance farther than ``threshold`` from now.
        """
        if not (np.isfinite(threshold) and threshold >= 0):
            raise ValueError(f"threshold must be a finite distance >= 0; got {threshold!r}")
        if self.appearance_ is None:
            return np.zeros(0, dtype=np.int64)
        remembered = np.flatnonzero(np.isfinite(self.appearance_).all(axis=1))
        appearance = np.asarray(appearance, dtype=np.float64)
        if appearance.shape != self.appearance_.shape:
            raise ValueError(f"appearance must have shape {self.appearance_.shape}; got {appearance.shape}")
        distance = appearance_distance(appearance[remembered], self.appearance_[remembered])
        return remembered[distance > threshold]

    def forget(self, patches=None) -> None:
        """Clear the counts and remembered appearance of ``patches`` (all if None): unpressed again."""
        index = self._patches(patches)
        self.counts_[index] = 0
        if self.appearance_ is not None:
            self.appearance_[index] = np.nan

    def counts(self, patches=None) -> np.ndarray:
        """Outcome counts, shape (n, K) for the given patch indices (all patches if None)."""
        return self.counts_[self._patches(patches)]

    def n_presses(self, patches=None) -> np.ndarray:
        """Number of presses N_p per patch, shape (n,)."""
        return self.counts(patches).sum(axis=1)

    def probability(self, patches=None) -> np.ndarray:
        """Pr(M = o | p), shape (n, K), float64 (see module docstring)."""
        return smoothed_probabilities(self.counts(patches), self.smoothing)

    def entropy(self, patches=None, *, base: float = 2.0) -> np.ndarray:
        """H(M | p) of the smoothed outcome distribution, shape (n,), in bits by default.

        Parameters
        ----------
        patches : array of int, optional
            Patch indices (all patches if None).
        base : float, default 2
            Logarithm base (2 = bits, e = nats).
        """
        return entr(self.probability(patches)).sum(axis=1) / np.log(base)

    def pressed(self) -> np.ndarray:
        """Indices of patches pressed at least once, shape (n_pressed,), ascending."""
        return np.flatnonzero(self.counts_.sum(axis=1) > 0)

    def labels(self, *, positive: int = OUTCOME_BUZZER, negative: int = OUTCOME_SILENT):
        """Training labels for the visual model: pressed patches and whether they are functional.

        A pressed patch is labelled 1 iff it produced ``positive`` (buzzer) more often than
        ``negative`` (silent); unpressed patches are not labelled.

        Returns
        -------
        patches : ndarray of shape (n_pressed,), int
        labels : ndarray of shape (n_pressed,), int (0 or 1)
        """
        patches = self.pressed()
        counts = self.counts_[patches]
        return patches, (counts[:, positive] > counts[:, negative]).astype(np.int64)
