"""Vectorised least squares of ``y = a + b g_k(u) + AR(1) noise`` over many shapes and curves.

For a fixed autoregressive coefficient ``phi`` the conditional AR(1) Gaussian likelihood of
``y_t = a + b g_t + e_t``, ``e_t = phi e_{t-1} + sigma eps_t`` (conditioning on the first point) is
that of the ordinary regression of the quasi-differenced series ``y_t - phi y_{t-1}`` on an intercept
and ``g_t - phi g_{t-1}``, ``t = 1 .. n-1``: its maximised value is
``-(m / 2) (log(2 pi RSS / m) + 1)`` with ``m = n - 1``. The quasi-differencing has unit
Jacobian, so likelihoods at different ``phi`` are comparable and ``phi`` is profiled on a grid.

All cross products needed for every ``phi`` come from four matrix products
(``g_t y_t``, ``g_t y_{t-1}``, ``g_{t-1} y_t``, ``g_{t-1} y_{t-1}``), so fitting ``K`` shapes to
``R`` curves costs four ``(K x m) @ (m x R)`` products plus ``O(K R)`` work per ``phi``.
Everything is float64: the quasi-differenced sums are differences of large numbers when
``phi -> 1``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PHI_GRID", "ProjectionFit", "fit_shapes", "simulate_ar1"]

PHI_GRID = np.concatenate([np.linspace(-0.3, 0.9, 13), [0.93, 0.95, 0.97, 0.98, 0.99]])
"""AR(1) coefficients profiled over (0 is white noise; 0.99 is close to a random walk)."""
DEGENERATE_BASIS_TOLERANCE = 1e-10
"""A quasi-differenced basis whose centred sum of squares is below this fraction of its raw sum of
squares is treated as constant (intercept only)."""
RESIDUAL_VARIANCE_FLOOR = 1e-12
"""Smallest residual variance, as a fraction of the data's variance (guards exact fits)."""
CHUNK_ELEMENTS = 4_000_000
"""Shapes x curves processed at once (bounds memory to a few tens of MB per array)."""


@dataclass(frozen=True)
class ProjectionFit:
    """Best fit of each curve over a grid of shapes and AR(1) coefficients.

    Attributes
    ----------
    loglik : ndarray, shape (R,)
        Maximised conditional log-likelihood (nats).
    index : ndarray of int, shape (R,)
        Best shape (row of the basis).
    phi : ndarray, shape (R,)
        Best AR(1) coefficient.
    level, amplitude : ndarray, shape (R,)
        ``a`` and ``b`` of ``y = a + b g``.
    sigma : ndarray, shape (R,)
        Innovation standard deviation (units of ``y``).
    profile : ndarray, shape (K, R) or None
        Log-likelihood of each shape, maximised over ``phi`` (when requested).
    """

    loglik: np.ndarray
    index: np.ndarray
    phi: np.ndarray
    level: np.ndarray
    amplitude: np.ndarray
    sigma: np.ndarray
    profile: np.ndarray | None = None


def fit_shapes(
    basis: np.ndarray,
    curves: np.ndarray,
    *,
    phis: np.ndarray = PHI_GRID,
    keep_profile: bool = False,
) -> ProjectionFit:
    """Fit ``a + b g_k`` with AR(1) noise to each curve, maximising over shapes ``k`` and ``phi``.

    Parameters
    ----------
    basis : ndarray, shape (K, n)
        Shapes ``g_k`` at the n time points.
    curves : ndarray, shape (R, n)
        Observed curves sharing those time points (finite values).
    phis : ndarray, shape (P,)
        AR(1) coefficients to profile over, each in (-1, 1).
    keep_profile : bool
        Also return the per-shape log-likelihood (maximised over ``phi``), shape (K, R).

    Returns
    -------
    ProjectionFit
    """
    basis = np.asarray(basis, dtype=float)
    curves = np.atleast_2d(np.asarray(curves, dtype=float))
    n_shapes, n = basis.shape
    n_curves = curves.shape[0]
    if curves.shape[1] != n:
        raise ValueError(f"basis has {n} points but curves have {curves.shape[1]}")
    if n < 4:
        raise ValueError(f"need at least 4 points per curve, got {n}")
    # Every model has the free level a, so a constant per curve changes nothing but a; fitting the
    # centred curves keeps the cross products free of the cancellation a large offset over a small
    # signal would cause (e.g. values 91 + 1e-3 x curve).
    offset = curves.mean(axis=1)
    curves = curves - offset[:, None]
    chunk = max(1, CHUNK_ELEMENTS // max(n_shapes, 1))
    parts = [
        _fit_chunk(basis, curves[start : start + chunk], np.asarray(phis, float), keep_profile)
        for start in range(0, n_curves, chunk)
    ]
    fields = {}
    for name in ("loglik", "index", "phi", "level", "amplitude", "sigma"):
        fields[name] = np.concatenate([getattr(p, name) for p in parts])
    fields["level"] = fields["level"] + offset
    profile = np.concatenate([p.profile for p in parts], axis=1) if keep_profile else None
    return ProjectionFit(profile=profile, **fields)


def _fit_chunk(basis, curves, phis, keep_profile) -> ProjectionFit:
    m = basis.shape[1] - 1
    g1, g0 = basis[:, 1:], basis[:, :-1]
    y1, y0 = curves[:, 1:], curves[:, :-1]
    # Cross products (K, R) and sums needed for every phi.
    g1y1, g1y0, g0y1, g0y0 = g1 @ y1.T, g1 @ y0.T, g0 @ y1.T, g0 @ y0.T
    sum_g1, sum_g0 = g1.sum(1), g0.sum(1)
    sum_y1, sum_y0 = y1.sum(1), y0.sum(1)
    g11, g10, g00 = (g1 * g1).sum(1), (g1 * g0).sum(1), (g0 * g0).sum(1)
    y11, y10, y00 = (y1 * y1).sum(1), (y1 * y0).sum(1), (y0 * y0).sum(1)
    variance_floor = RESIDUAL_VARIANCE_FLOOR * np.maximum(curves.var(axis=1), 1e-300) * m

    n_curves = curves.shape[0]
    best_loglik = np.full(n_curves, -np.inf)
    best_index = np.zeros(n_curves, dtype=int)
    best_phi = np.zeros(n_curves)
    profile = np.full((basis.shape[0], n_curves), -np.inf) if keep_profile else None
    for phi in phis:
        sg = sum_g1 - phi * sum_g0
        sy = sum_y1 - phi * sum_y0
        sgg = g11 - 2 * phi * g10 + phi**2 * g00
        syy = y11 - 2 * phi * y10 + phi**2 * y00
        sgg_c = sgg - sg**2 / m
        syy_c = syy - sy**2 / m
        sgy_c = (g1y1 - phi * (g1y0 + g0y1) + phi**2 * g0y0) - np.outer(sg, sy) / m
        usable = sgg_c > DEGENERATE_BASIS_TOLERANCE * np.maximum(sgg, 1e-300)
        safe_sgg = np.where(usable, sgg_c, 1.0)
        explained = np.where(usable[:, None], sgy_c**2 / safe_sgg[:, None], 0.0)
        rss = np.maximum(syy_c[None, :] - explained, variance_floor[None, :])
        loglik = -0.5 * m * (np.log(2 * np.pi * rss / m) + 1.0)
        index = np.argmax(loglik, axis=0)
        value = loglik[index, np.arange(n_curves)]
        better = value > best_loglik
        best_loglik = np.where(better, value, best_loglik)
        best_index = np.where(better, index, best_index)
        best_phi = np.where(better, phi, best_phi)
        if keep_profile:
            np.maximum(profile, loglik, out=profile)

    # Coefficients at the optimum, from the same sums.
    columns = np.arange(n_curves)
    k, phi = best_index, best_phi
    sg = sum_g1[k] - phi * sum_g0[k]
    sy = sum_y1 - phi * sum_y0
    sgg = g11[k] - 2 * phi * g10[k] + phi**2 * g00[k]
    sgg_c = sgg - sg**2 / m
    sgy = g1y1[k, columns] - phi * (g1y0[k, columns] + g0y1[k, columns]) + phi**2 * g0y0[k, columns]
    sgy_c = sgy - sg * sy / m
    usable = sgg_c > DEGENERATE_BASIS_TOLERANCE * np.maximum(sgg, 1e-300)
    amplitude = np.where(usable, sgy_c / np.where(usable, sgg_c, 1.0), 0.0)
    intercept = (sy - amplitude * sg) / m
    level = intercept / (1.0 - phi)
    rss_over_m = np.exp(-2.0 * best_loglik / m - 1.0) / (2 * np.pi)
    return ProjectionFit(
        loglik=best_loglik,
        index=best_index,
        phi=best_phi,
        level=level,
        amplitude=amplitude,
        sigma=np.sqrt(rss_over_m),
        profile=profile,
    )


def simulate_ar1(
    n_series: int, n_points: int, *, phi: float, sigma: float, rng: np.random.Generator
) -> np.ndarray:
    """Stationary AR(1) noise ``e_t = phi e_{t-1} + sigma eps_t``.

    Parameters
    ----------
    n_series, n_points : int
    phi : float
        In (-1, 1).
    sigma : float
        Innovation standard deviation.
    rng : numpy.random.Generator

    Returns
    -------
    ndarray, shape (n_series, n_points)
    """
    innovations = rng.standard_normal((n_series, n_points)) * sigma
    noise = np.empty_like(innovations)
    noise[:, 0] = innovations[:, 0] / np.sqrt(max(1.0 - phi**2, 1e-12))
    for t in range(1, n_points):
        noise[:, t] = phi * noise[:, t - 1] + innovations[:, t]
    return noise
