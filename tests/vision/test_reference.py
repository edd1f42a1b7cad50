"""A plain reference for the 459-dim patch feature, and its checks against the spec's golden values.

The reference follows ``tests/data/spec/features.md`` step by step, in float64, with
``scipy.ndimage.correlate`` for the filters and Python loops for the patch bookkeeping. It is slow
(about a second per 640×480 frame) and meant to be read: the fast implementation in
:mod:`thomas.vision.features` is tested against it (``tests/vision/test_features.py``) and the benchmark
(``benchmarks/features.py``) times it as the baseline.

The reference takes its kernels from the spec's ``filters.json`` when the shared spec folder is
present and otherwise from the names and definitions in the spec text (Laws masks as outer products,
Nevatia–Babu masks written out below), so that it does not depend on :mod:`thomas.vision.filters`.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

PATCH = 10
"""Side of a patch, pixels."""
SCALES = (3, 9)
"""Downscaling factors of the two coarse scales."""
WINDOW_BEFORE, WINDOW_AFTER = 5, 4
"""A coarse window covers rows/columns cy - 5 .. cy + 4 around the coarse centre."""
SPEC_DIR = Path(__file__).resolve().parents[1] / "data" / "spec"
"""The project's feature spec (definition, filter masks, golden values), kept with the tests."""
GOLDEN_PATH = SPEC_DIR / "golden_features.json"
FILTERS_PATH = GOLDEN_PATH.with_name("filters.json")
GOLDEN_RTOL = 1e-4
GOLDEN_NEAR_ZERO = 1e-3
"""Spec tolerance: relative 1e-4 per value, or absolute 1e-3 of the column's largest value."""
ROUNDING_NOISE_FLOOR = 1e-12
"""Floor on a column's largest value, relative to the largest value of all columns.

Some columns are exactly zero in exact arithmetic (E3E3 of the axis-aligned pattern image, any
response of a 1×1 coarse image); the golden file then holds rounding noise such as 2.5e-29, and
"1e-3 of the column's largest value" would ask a float32 computation to reproduce that noise. With
the floor those columns must be zero to within 1e-15 of the feature's scale."""

L3 = np.array([1.0, 2.0, 1.0])
E3 = np.array([-1.0, 0.0, 1.0])
S3 = np.array([-1.0, 2.0, -1.0])

NB30 = np.array(
    [
        [-1.0, 0.32, 1.0, 1.0, 1.0],
        [-1.0, -0.78, 0.92, 1.0, 1.0],
        [-1.0, -1.0, 0.0, 1.0, 1.0],
        [-1.0, -1.0, -0.92, 0.78, 1.0],
        [-1.0, -1.0, -1.0, -0.32, 1.0],
    ]
)
NB0 = np.tile([-1.0, -1.0, 0.0, 1.0, 1.0], (5, 1))


def reference_kernels() -> list[tuple[str, str, np.ndarray]]:
    """The 17 (name, channel, kernel) triples of the spec, in order, built from the spec text."""
    laws = [
        (f"{na}{nb}", "Y", np.outer(a, b))
        for na, a in (("L3", L3), ("E3", E3), ("S3", S3))
        for nb, b in (("L3", L3), ("E3", E3), ("S3", S3))
    ]
    nevatia_babu = [
        ("NB0", "Y", NB0),
        ("NB30", "Y", NB30),
        ("NB60", "Y", NB30.T),
        ("NB90", "Y", NB0.T),
        ("NB120", "Y", NB30.T[:, ::-1]),
        ("NB150", "Y", NB30[:, ::-1]),
    ]
    chroma = [("L3L3", "Cb", np.outer(L3, L3)), ("L3L3", "Cr", np.outer(L3, L3))]
    return laws + nevatia_babu + chroma


def ycbcr(rgb: np.ndarray) -> dict[str, np.ndarray]:
    """JPEG full-range YCbCr with centred chroma, float64, of an (H, W, 3) RGB array in 0..255."""
    r, g, b = (rgb[..., i].astype(np.float64) for i in range(3))
    return {
        "Y": 0.299 * r + 0.587 * g + 0.114 * b,
        "Cb": -0.168736 * r - 0.331264 * g + 0.5 * b,
        "Cr": 0.5 * r - 0.418688 * g - 0.081312 * b,
    }


def reference_energy_images(rgb: np.ndarray, kernels=None) -> np.ndarray:
    """Steps 1–3: the 17 squared filter responses, float64, shape (17, H, W)."""
    kernels = reference_kernels() if kernels is None else kernels
    planes = ycbcr(rgb)
    return np.stack(
        [ndimage.correlate(planes[channel], kernel, mode="mirror") ** 2 for _, channel, kernel in kernels]
    )


def block_mean(rgb: np.ndarray, s: int) -> np.ndarray:
    """Downscale by the mean of s×s blocks after cropping to a multiple of s, float64."""
    h, w = rgb.shape[0] // s, rgb.shape[1] // s
    out = np.zeros((h, w, 3))
    for y in range(h):
        for x in range(w):
            out[y, x] = rgb[y * s : (y + 1) * s, x * s : (x + 1) * s].reshape(-1, 3).mean(axis=0)
    return out


def reference_patch_features(rgb: np.ndarray, kernels=None) -> np.ndarray:
    """The 459-dim feature of every 10×10 patch, float64, shape (R·C, 459), by the spec's steps."""
    n_filters = 17
    energy = reference_energy_images(rgb, kernels)
    rows, cols = rgb.shape[0] // PATCH, rgb.shape[1] // PATCH

    own = np.zeros((rows, cols, n_filters))
    for r in range(rows):
        for c in range(cols):
            block = energy[:, r * PATCH : (r + 1) * PATCH, c * PATCH : (c + 1) * PATCH]
            own[r, c] = block.sum(axis=(1, 2))

    coarse = []
    for s in SCALES:
        coarse_energy = reference_energy_images(block_mean(rgb, s), kernels)
        _, height, width = coarse_energy.shape
        sums = np.zeros((rows, cols, n_filters))
        for r in range(rows):
            for c in range(cols):
                cy, cx = (PATCH * r + PATCH // 2) // s, (PATCH * c + PATCH // 2) // s
                y0, y1 = max(cy - WINDOW_BEFORE, 0), min(cy + WINDOW_AFTER + 1, height)
                x0, x1 = max(cx - WINDOW_BEFORE, 0), min(cx + WINDOW_AFTER + 1, width)
                sums[r, c] = coarse_energy[:, y0:y1, x0:x1].sum(axis=(1, 2))
        coarse.append(sums)

    features = np.zeros((rows * cols, 459))
    for r in range(rows):
        for c in range(cols):
            parts = [own[r, c]]
            for dr in range(-2, 3):
                for dc in range(-2, 3):
                    if dr == 0 and dc == 0:
                        continue
                    inside = 0 <= r + dr < rows and 0 <= c + dc < cols
                    parts.append(own[r + dr, c + dc] if inside else np.zeros(n_filters))
            parts += [coarse[0][r, c], coarse[1][r, c]]
            features[r * cols + c] = np.concatenate(parts)
    return features


def random_image() -> np.ndarray:
    """The spec's random 480×640 test image."""
    return np.random.default_rng(0).integers(0, 256, (480, 640, 3), dtype=np.uint8)


def pattern_image() -> np.ndarray:
    """The spec's 480×640 gradient-and-checkerboard test image."""
    yy, xx = np.mgrid[0:480, 0:640]
    channels = (xx * 255 // 639, yy * 255 // 479, ((xx // 40 + yy // 40) % 2) * 200 + 20)
    return np.stack(channels, axis=-1).astype(np.uint8)


SPEC_IMAGES = {"random_image": random_image, "pattern_image": pattern_image}


def load_golden() -> dict:
    """The spec's golden values; skips the calling test where the shared spec is not checked out."""
    if not GOLDEN_PATH.exists():
        pytest.skip(f"spec golden values not found at {GOLDEN_PATH}")
    return json.loads(GOLDEN_PATH.read_text())


def assert_matches_spec_tolerance(actual: np.ndarray, expected: np.ndarray, scale=None) -> None:
    """Relative error <= 1e-4 per value, or absolute <= 1e-3 of the column's largest |value|.

    ``scale`` gives the per-column largest magnitude to use (shape (459,)); by default it is taken
    from ``expected``, floored at ROUNDING_NOISE_FLOOR times the largest magnitude of all.
    """
    actual, expected = np.asarray(actual, np.float64), np.asarray(expected, np.float64)
    assert actual.shape == expected.shape
    if scale is None:
        magnitude = np.abs(expected)
        scale = np.maximum(magnitude.max(axis=0), ROUNDING_NOISE_FLOOR * magnitude.max())
    error = np.abs(actual - expected)
    ok = (error <= GOLDEN_RTOL * np.abs(expected)) | (error <= GOLDEN_NEAR_ZERO * scale)
    if not ok.all():
        p, j = np.argwhere(~ok)[0]
        raise AssertionError(
            f"{(~ok).sum()} values out of tolerance; first at row {p}, column {j}: "
            f"{actual[p, j]!r} vs expected {expected[p, j]!r}"
        )


# ------------------------------------------------------------------------------------------------
# Checks of the reference itself.


def test_reference_kernels_match_spec_filters_json():
    if not FILTERS_PATH.exists():
        pytest.skip(f"spec filters not found at {FILTERS_PATH}")
    spec = json.loads(FILTERS_PATH.read_text())["kernels"]
    ours = reference_kernels()
    assert len(spec) == len(ours) == 17
    for entry, (name, channel, kernel) in zip(spec, ours):
        assert (entry["name"], entry["channel"]) == (name, channel)
        np.testing.assert_array_equal(np.array(entry["kernel"]), kernel)


@pytest.mark.parametrize("image_name", sorted(SPEC_IMAGES))
def test_reference_matches_golden(image_name):
    golden = load_golden()[image_name]
    rgb = SPEC_IMAGES[image_name]()
    features = reference_patch_features(rgb)
    patches = golden["patches"]
    assert_matches_spec_tolerance(features[patches], np.array(golden["features"]))


def test_mirror_border_is_reflect_101():
    # scipy's "mirror" repeats no edge pixel: row -1 is row 1 (OpenCV BORDER_REFLECT_101).
    image = np.arange(20.0).reshape(4, 5)
    kernel = np.zeros((3, 3))
    kernel[0, 1] = 1.0  # picks the pixel one row above
    shifted = ndimage.correlate(image, kernel, mode="mirror")
    np.testing.assert_array_equal(shifted[0], image[1])
    np.testing.assert_array_equal(shifted[1:], image[:-1])
