r"""Where a behaviour lands: the forward model's predictive Gaussian integrated over the patch grid.

The forward model predicts the press location of behaviour b as a mean :math:`(\mu_x, \mu_y)` and
a predictive standard deviation :math:`(\sigma_x, \sigma_y)` per output (pixels). Taking the two
outputs as independent Gaussians, the probability of landing in patch q = (r, c) of the
:math:`R \times C` grid of :math:`s \times s` pixel patches is

.. math::

    \Pr(q \mid b) = \big[\Phi(\tfrac{s(c+1) - \mu_x}{\sigma_x}) - \Phi(\tfrac{sc - \mu_x}{\sigma_x})\big]
                    \big[\Phi(\tfrac{s(r+1) - \mu_y}{\sigma_y}) - \Phi(\tfrac{sr - \mu_y}{\sigma_y})\big],

and :math:`1 - \sum_q \Pr(q \mid b)` is the mass outside the image (a press there is not seen).

**Truncation.** Only the few patches that carry the mass are kept: along each axis the cells are
taken in decreasing probability until :data:`AXIS_MASS` of that axis' in-image mass is covered;
the products of the kept cells are then taken in decreasing probability until
:data:`PATCH_MASS` of their total is covered, at most ``max_patches`` of them, and rescaled so
that they carry the whole in-image mass (the outside mass is exact). At least one patch is always
kept. A zero std (a degenerate prediction) puts all the mass on the patch of the mean.

:func:`landing_distribution` is one compiled (numba) pass over the candidates;
:func:`landing_distribution_naive` evaluates the whole grid with :func:`scipy.special.ndtr` and
applies the same rule in plain NumPy -- the reference it is tested against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from scipy.special import ndtr

from thomas.errors import InputError

__all__ = [
    "LandingDistribution",
    "landing_distribution",
    "landing_distribution_naive",
    "LANDING_MODES",
    "DEFAULT_MAX_PATCHES",
    "AXIS_MASS",
    "PATCH_MASS",
]

LANDING_MODES = ("point", "distribution")
"""``point``: the proposal's mapping (the patch of the predicted mean); ``distribution``: Pr(q | b)."""
DEFAULT_MAX_PATCHES = 25
"""Most patches kept per behaviour (5 x 5: a std of about half a patch is covered to ~99 %)."""
AXIS_MASS = 0.999
"""Fraction of each axis' in-image mass covered by the kept cells along that axis."""
PATCH_MASS = 0.99
"""Fraction of the kept cells' product mass covered by the kept patches."""


@dataclass(frozen=True)
class LandingDistribution:
    """Sparse Pr(q | b) for K behaviours over the candidate patches S.

    Attributes
    ----------
    indptr : ndarray of shape (K + 1,), int64
        Behaviour k's patches are ``positions[indptr[k]:indptr[k + 1]]``.
    positions : ndarray of shape (nnz,), int64
        Positions in ``patches`` (the candidate set S, ascending).
    probability : ndarray of shape (nnz,), float64
        Pr(q | b) of those patches (in decreasing order per behaviour).
    outside : ndarray of shape (K,), float64
        Pr(landing outside the image | b).
    patches : ndarray of shape (n,), int64
        S: the distinct patch indices p = r * C + c carrying any kept mass, ascending.
    """

    indptr: np.ndarray
    positions: np.ndarray
    probability: np.ndarray
    outside: np.ndarray
    patches: np.ndarray

    @property
    def n_behaviours(self) -> int:
        return int(self.outside.size)

    @property
    def rows(self) -> np.ndarray:
        """Behaviour index of every stored entry, shape (nnz,)."""
        return np.repeat(np.arange(self.n_behaviours), np.diff(self.indptr))

    def expect(self, patch_values, outside_value: float) -> np.ndarray:
        """E[value(q) | b] for every behaviour, shape (K,).

        Parameters
        ----------
        patch_values : array of shape (n,)
            A value per patch of S.
        outside_value : float
            The value of a landing outside the image.
        """
        values = np.asarray(patch_values, dtype=np.float64)
        inside = np.bincount(self.rows, weights=self.probability * values[self.positions],
                             minlength=self.n_behaviours)
        return inside + self.outside * float(outside_value)

    def mode(self) -> np.ndarray:
        """The most probable patch (index p, not position) of every behaviour, shape (K,)."""
        return self.patches[self.positions[self.indptr[:-1]]]

    def concatenate(self, other: "LandingDistribution") -> "LandingDistribution":
        """The K + K' behaviours of ``self`` then ``other`` over the union of their patches.

        Each behaviour's distribution does not depend on the others, so this equals
        :func:`landing_distribution` of the stacked inputs (tested) without recomputing ``self``.
        """
        flat = np.concatenate([self.patches[self.positions], other.patches[other.positions]])
        patches = np.union1d(self.patches, other.patches).astype(np.int64)
        indptr = np.concatenate([self.indptr, other.indptr[1:] + self.indptr[-1]]).astype(np.int64)
        return LandingDistribution(indptr, np.searchsorted(patches, flat).astype(np.int64),
                                   np.concatenate([self.probability, other.probability]),
                                   np.concatenate([self.outside, other.outside]), patches)


def _validate(mean_px, std_px, image_shape, patch_size_px, max_patches):
    mean = np.ascontiguousarray(mean_px, dtype=np.float64)
    std = np.ascontiguousarray(std_px, dtype=np.float64)
    if mean.ndim != 2 or mean.shape[1] != 2 or std.shape != mean.shape:
        raise InputError(f"mean_px and std_px must both have shape (K, 2); got {mean.shape} and {std.shape}")
    if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(std))) or np.any(std < 0):
        raise InputError("mean_px must be finite and std_px finite and >= 0")
    if int(max_patches) != max_patches or max_patches < 1:
        raise InputError(f"max_patches must be a positive integer; got {max_patches!r}")
    height, width = int(image_shape[0]), int(image_shape[1])
    return mean, std, height // patch_size_px, width // patch_size_px, int(max_patches)


@numba.njit(cache=True)
def _axis_cells(mu, sigma, n_cells, size, axis_mass):  # pragma: no cover - compiled
    """Kept cells of one axis (decreasing probability), their probabilities, the in-grid mass."""
    probability = np.zeros(n_cells)
    if sigma == 0.0:
        cell = int(math.floor(mu / size))
        if 0 <= cell < n_cells:
            probability[cell] = 1.0
    else:
        previous = 0.5 * math.erfc(-(0.0 - mu) / (sigma * math.sqrt(2.0)))
        for c in range(n_cells):
            upper = 0.5 * math.erfc(-((c + 1) * size - mu) / (sigma * math.sqrt(2.0)))
            probability[c] = max(upper - previous, 0.0)
            previous = upper
    total = probability.sum()
    order = np.argsort(-probability, kind="mergesort")
    count, covered = 0, 0.0
    while count < n_cells and (count == 0 or covered < axis_mass * total):
        if probability[order[count]] <= 0.0 and count > 0:
            break
        covered += probability[order[count]]
        count += 1
    return order[:count], probability[order[:count]], total


@numba.njit(cache=True)
def _landing_kernel(mean, std, rows, cols, size, max_patches, axis_mass, patch_mass,
                    out_patch, out_probability, out_count, out_outside):  # pragma: no cover
    for k in range(mean.shape[0]):
        cx, px, total_x = _axis_cells(mean[k, 0], std[k, 0], cols, size, axis_mass)
        cy, py, total_y = _axis_cells(mean[k, 1], std[k, 1], rows, size, axis_mass)
        inside = total_x * total_y
        out_outside[k] = 1.0 - inside
        n = cx.size * cy.size
        product = np.empty(n)
        patch = np.empty(n, dtype=np.int64)
        i = 0
        for a in range(cy.size):
            for b in range(cx.size):
                product[i] = py[a] * px[b]
                patch[i] = cy[a] * cols + cx[b]
                i += 1
        order = np.argsort(-product, kind="mergesort")
        total = product.sum()
        count, covered = 0, 0.0
        while count < n and count < max_patches and (count == 0 or covered < patch_mass * total):
            if product[order[count]] <= 0.0 and count > 0:
                break
            covered += product[order[count]]
            count += 1
        scale = inside / covered if covered > 0.0 else 0.0
        for j in range(count):
            out_patch[k, j] = patch[order[j]]
            out_probability[k, j] = product[order[j]] * scale
        out_count[k] = count


def _assemble(out_patch, out_probability, out_count, outside) -> LandingDistribution:
    keep = np.arange(out_patch.shape[1])[None, :] < out_count[:, None]
    flat_patch = out_patch[keep]
    patches, positions = np.unique(flat_patch, return_inverse=True)
    indptr = np.concatenate([[0], np.cumsum(out_count)]).astype(np.int64)
    return LandingDistribution(indptr, positions.astype(np.int64), out_probability[keep].copy(),
                               np.clip(outside, 0.0, 1.0), patches.astype(np.int64))


def landing_distribution(mean_px, std_px, image_shape, *, patch_size_px: int = 10,
                         max_patches: int = DEFAULT_MAX_PATCHES) -> LandingDistribution:
    """Pr(q | b) for K behaviours, truncated to the patches with the mass (module docstring).

    Parameters
    ----------
    mean_px : array of shape (K, 2)
        Predicted press location (x, y) in pixels.
    std_px : array of shape (K, 2)
        Predictive standard deviation of x and y, pixels (>= 0).
    image_shape : (int, int)
        (H, W) of the image, pixels; the grid is (H // s) x (W // s).
    patch_size_px : int, default 10
        s, the patch side in pixels.
    max_patches : int, default :data:`DEFAULT_MAX_PATCHES`
        Most patches kept per behaviour.

    Returns
    -------
    LandingDistribution
    """
    mean, std, rows, cols, max_patches = _validate(mean_px, std_px, image_shape, patch_size_px,
                                                    max_patches)
    k = mean.shape[0]
    out_patch = np.zeros((k, max_patches), dtype=np.int64)
    out_probability = np.zeros((k, max_patches))
    out_count = np.zeros(k, dtype=np.int64)
    outside = np.zeros(k)
    _landing_kernel(mean, std, rows, cols, float(patch_size_px), max_patches, AXIS_MASS, PATCH_MASS,
                    out_patch, out_probability, out_count, outside)
    return _assemble(out_patch, out_probability, out_count, outside)


def _truncate_naive(probability, mass):
    order = np.argsort(-probability, kind="stable")
    cumulative = np.cumsum(probability[order])
    # smallest count whose cover reaches the mass: the first index where the cover before it does
    before = np.r_[0.0, cumulative[:-1]]
    keep = (np.arange(order.size) == 0) | ((before < mass * probability.sum()) & (probability[order] > 0))
    return order[keep]


def landing_distribution_naive(mean_px, std_px, image_shape, *, patch_size_px: int = 10,
                               max_patches: int = DEFAULT_MAX_PATCHES) -> LandingDistribution:
    """Reference for :func:`landing_distribution`: the whole grid with ``scipy.special.ndtr``."""
    mean, std, rows, cols, max_patches = _validate(mean_px, std_px, image_shape, patch_size_px,
                                                    max_patches)
    s = float(patch_size_px)
    per_patch, probabilities, outside = [], [], []
    for (mx, my), (sx, sy) in zip(mean, std):
        axes = []
        for mu, sigma, n in ((mx, sx, cols), (my, sy, rows)):
            if sigma == 0:
                cell = np.zeros(n)
                index = int(np.floor(mu / s))
                if 0 <= index < n:
                    cell[index] = 1.0
            else:
                cell = np.maximum(np.diff(ndtr((np.arange(n + 1) * s - mu) / sigma)), 0.0)
            kept = _truncate_naive(cell, AXIS_MASS)
            axes.append((kept, cell))
        (kx, px), (ky, py) = axes
        inside = px.sum() * py.sum()
        grid = np.outer(py[ky], px[kx]).reshape(-1)
        patch = (ky[:, None] * cols + kx[None, :]).reshape(-1)
        kept = _truncate_naive(grid, PATCH_MASS)[:max_patches]
        covered = grid[kept].sum()
        per_patch.append(patch[kept])
        probabilities.append(grid[kept] * (inside / covered if covered > 0 else 0.0))
        outside.append(1.0 - inside)
    k = mean.shape[0]
    out_patch = np.zeros((k, max_patches), dtype=np.int64)
    out_probability = np.zeros((k, max_patches))
    out_count = np.array([p.size for p in per_patch], dtype=np.int64)
    for i, (p, q) in enumerate(zip(per_patch, probabilities)):
        out_patch[i, : p.size], out_probability[i, : p.size] = p, q
    return _assemble(out_patch, out_probability, out_count, np.array(outside))
