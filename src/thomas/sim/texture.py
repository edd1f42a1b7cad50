"""Procedural surface textures of panels: brushed metal, wood grain, noise, text, grilles.

Each texture is a pure function of a seed and a base colour and returns an ``(height, width, 3)``
uint8 image, row 0 at the top of the surface (MuJoCo maps a 2-D texture once over a box face
with row 0 at the face's +y edge).  Every pixel is the base colour scaled by a brightness (or
mixed towards grey), so no pixel is more saturated than the base colour: textures keep the
rule of :data:`~thomas.sim.markers.MAX_SURFACE_SATURATION` that the colour-marker tracker
relies on.  :class:`thomas.sim.world.World` writes them into the compiled model's texture
buffer, where the renderer picks them up.
"""

from __future__ import annotations

import numpy as np

__all__ = ["TEXTURES", "TEXTURE_SIZE_PX", "texture_image"]

#: Side of every generated texture (pixels).
TEXTURE_SIZE_PX = 256
#: Brightness range of board textures around the base colour (multiplicative).
SHADE_RANGE = (0.6, 1.15)


def _shaded(rgb, shade: np.ndarray) -> np.ndarray:
    """Base colour times a brightness field (H, W): same hue and saturation, clipped to [0, 1]."""
    image = np.asarray(rgb, float)[None, None, :] * shade[..., None]
    return np.round(255 * np.clip(image, 0.0, 1.0)).astype(np.uint8)


def _smooth_noise(rng: np.random.Generator, shape, scale_px: float) -> np.ndarray:
    """Noise in [0, 1] with features of about ``scale_px``: bilinear upsampling of a coarse grid."""
    rows, cols = shape
    coarse = rng.random((int(np.ceil(rows / scale_px)) + 2, int(np.ceil(cols / scale_px)) + 2))
    y = np.arange(rows) / scale_px
    x = np.arange(cols) / scale_px
    y0, x0 = y.astype(int), x.astype(int)
    fy, fx = (y - y0)[:, None], (x - x0)[None, :]
    a = coarse[np.ix_(y0, x0)]
    b = coarse[np.ix_(y0, x0 + 1)]
    c = coarse[np.ix_(y0 + 1, x0)]
    d = coarse[np.ix_(y0 + 1, x0 + 1)]
    return (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy


def brushed_metal(rng: np.random.Generator, rgb, size: int = TEXTURE_SIZE_PX) -> np.ndarray:
    """Fine horizontal streaks: noise stretched along rows, plus a slow sheen."""
    streaks = _smooth_noise(rng, (size, size * 8), 1.5)[:, ::8]
    streaks = np.repeat(rng.random((size, 1)), size, axis=1) * 0.5 + streaks * 0.5
    sheen = np.linspace(0.0, 1.0, size)[None, :] * float(rng.uniform(-0.15, 0.15))
    shade = 0.85 + 0.25 * (streaks - 0.5) + sheen
    return _shaded(rgb, np.clip(shade, *SHADE_RANGE))


def wood_grain(rng: np.random.Generator, rgb, size: int = TEXTURE_SIZE_PX) -> np.ndarray:
    """Growth rings: a sine of the distance to an off-board centre, warped by smooth noise."""
    y, x = np.mgrid[0:size, 0:size].astype(float)
    centre = rng.uniform(-2.0, 3.0, size=2) * size
    warp = _smooth_noise(rng, (size, size), 24.0)
    radius = np.hypot(y - centre[0], (x - centre[1]) * 0.25) + 18.0 * warp
    period = float(rng.uniform(7.0, 14.0))
    rings = 0.5 + 0.5 * np.sin(2 * np.pi * radius / period)
    fibre = _smooth_noise(rng, (size, size), 2.0)
    shade = 0.8 + 0.22 * rings ** 3 - 0.1 * fibre
    return _shaded(rgb, np.clip(shade, *SHADE_RANGE))


def speckle(rng: np.random.Generator, rgb, size: int = TEXTURE_SIZE_PX) -> np.ndarray:
    """Two octaves of noise (a painted or cast surface)."""
    shade = (0.9 + 0.2 * (_smooth_noise(rng, (size, size), 16.0) - 0.5)
             + 0.16 * (rng.random((size, size)) - 0.5))
    return _shaded(rgb, np.clip(shade, *SHADE_RANGE))


def text_lines(rng: np.random.Generator, rgb, size: int = TEXTURE_SIZE_PX) -> np.ndarray:
    """A name plate: 1-3 lines of dark glyph-like strokes on the plate colour."""
    shade = np.ones((size, size))
    n_lines = int(rng.integers(1, 4))
    line_height = size // (n_lines + 1)
    for line in range(n_lines):
        top = int((line + 0.6) * size / (n_lines + 0.2)) - line_height // 2
        x = int(size * 0.08)
        end = int(size * rng.uniform(0.6, 0.92))
        while x < end:
            width = int(rng.integers(line_height // 4, line_height // 2 + 1))
            if rng.random() < 0.15:  # a word gap
                x += width
                continue
            glyph = rng.random((4, 3)) < 0.55
            cells = np.kron(glyph, np.ones((max(1, line_height // 6), max(1, width // 3))))
            h, w = min(cells.shape[0], size - top), min(cells.shape[1], size - x)
            shade[top:top + h, x:x + w] = np.where(cells[:h, :w] > 0, 0.2, shade[top:top + h, x:x + w])
            x += width + max(1, line_height // 10)
    return _shaded(rgb, shade)


def grille(rng: np.random.Generator, rgb, size: int = TEXTURE_SIZE_PX) -> np.ndarray:
    """A speaker grille: a regular grid of dark holes (round or slotted)."""
    y, x = np.mgrid[0:size, 0:size].astype(float)
    pitch = float(rng.uniform(14.0, 24.0))
    if rng.random() < 0.5:
        offset = np.where((y // pitch) % 2 == 1, pitch / 2, 0.0)
        hole = np.hypot((x + offset) % pitch - pitch / 2, y % pitch - pitch / 2) < pitch * 0.3
    else:
        hole = (np.abs(y % pitch - pitch / 2) < pitch * 0.18) & (x > size * 0.06) & (x < size * 0.94)
    return _shaded(rgb, np.where(hole, 0.15, 1.0))


#: Texture kinds by name.
TEXTURES = {"brushed_metal": brushed_metal, "wood_grain": wood_grain, "speckle": speckle,
            "text": text_lines, "grille": grille}


def texture_image(kind: str, seed: int, rgb, size: int = TEXTURE_SIZE_PX) -> np.ndarray:
    """The texture ``kind`` (a key of :data:`TEXTURES`) drawn from ``seed`` on colour ``rgb``.

    Returns
    -------
    ndarray of uint8, shape (size, size, 3)
    """
    if kind not in TEXTURES:
        raise ValueError(f"unknown texture {kind!r}; valid: {', '.join(sorted(TEXTURES))}")
    return TEXTURES[kind](np.random.default_rng(seed), rgb, size)
