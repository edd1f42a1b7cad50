"""The fast 459-dim patch features against the plain reference, the spec's golden values and bad input.

The first test in a fresh environment compiles the numba kernels for float32 and float64 (tens of
seconds on a loaded 2-core machine); they are cached on disk, so later runs start fast.
"""

from __future__ import annotations

import json

import numba
import numpy as np
import pytest
from scipy import ndimage
from tests.vision.test_reference import (
    FILTERS_PATH,
    SPEC_IMAGES,
    assert_matches_spec_tolerance,
    load_golden,
    reference_energy_images,
    reference_patch_features,
    ycbcr,
)

from thomas.vision import features as F
from thomas.vision.features import (
    COARSE_COLUMNS,
    FEATURE_NAMES,
    N_FEATURES,
    NEIGHBOUR_COLUMNS,
    NEIGHBOUR_OFFSETS,
    OWN_COLUMNS,
    PATCH_SIZE_PX,
    energy_images,
    patch_features,
)
from thomas.vision.filters import FILTER_CHANNELS, FILTER_NAMES, FILTERS, N_FILTERS

# Sizes chosen to cover: a single patch (coarse images 3×3 and 1×1), widths that are not a multiple
# of the 80-column block, coarse centres past the coarse image's edge (side 50 at scale 9), and
# more patch rows than threads.
SIZES = [(10, 10), (30, 40), (60, 50), (20, 170), (90, 30)]
FLOAT64_RTOL = 1e-9
"""float64 work differs from the reference only by the order of additions."""


def random_rgb(shape, seed):
    return np.random.default_rng(seed).integers(0, 256, (*shape, 3), dtype=np.uint8)


# ------------------------------------------------------------------------------------------------
# Layout and filters


def test_layout_constants():
    assert N_FEATURES == 459 == len(FEATURE_NAMES)
    assert len(NEIGHBOUR_OFFSETS) == 24 and (0, 0) not in NEIGHBOUR_OFFSETS
    assert NEIGHBOUR_OFFSETS[0] == (-2, -2) and NEIGHBOUR_OFFSETS[-1] == (2, 2)
    assert NEIGHBOUR_OFFSETS == tuple(sorted(NEIGHBOUR_OFFSETS))  # row-major
    assert (OWN_COLUMNS.start, OWN_COLUMNS.stop) == (0, 17)
    assert (NEIGHBOUR_COLUMNS.start, NEIGHBOUR_COLUMNS.stop) == (17, 425)
    assert (COARSE_COLUMNS[3].start, COARSE_COLUMNS[9].start, COARSE_COLUMNS[9].stop) == (425, 442, 459)
    assert FEATURE_NAMES[0] == "own:Y_L3L3" and FEATURE_NAMES[-1] == "scale9:Cr_L3L3"
    assert len(set(FEATURE_NAMES)) == N_FEATURES


def test_filters_match_spec_json():
    if not FILTERS_PATH.exists():
        pytest.skip(f"spec filters not found at {FILTERS_PATH}")
    spec = json.loads(FILTERS_PATH.read_text())["kernels"]
    assert list(FILTERS) == [f"{e['channel']}_{e['name']}" for e in spec]
    for entry, (name, kernel) in zip(spec, FILTERS.items()):
        assert FILTER_CHANNELS[name] == entry["channel"]
        np.testing.assert_array_equal(kernel, np.array(entry["kernel"]))
        assert not kernel.flags.writeable
    assert FILTER_NAMES == tuple(FILTERS) and N_FILTERS == 17


def test_energy_images_equal_squared_correlation_with_the_filter_table():
    # An independent path: the FILTERS table through scipy, against the fused decomposition.
    rgb = random_rgb((23, 37), seed=5)
    planes = ycbcr(rgb)
    expected = np.stack(
        [ndimage.correlate(planes[FILTER_CHANNELS[n]], k, mode="mirror") ** 2 for n, k in FILTERS.items()]
    )
    got = energy_images(rgb, dtype=np.float64)
    np.testing.assert_allclose(got, expected, rtol=FLOAT64_RTOL, atol=1e-9 * expected.max())


@pytest.mark.parametrize("shape", [(1, 1), (2, 3), (7, 5), (13, 170), (40, 30)])
def test_energy_images_match_reference_any_size(shape):
    rgb = random_rgb(shape, seed=sum(shape))
    expected = reference_energy_images(rgb)
    got64 = energy_images(rgb, dtype=np.float64)
    assert got64.shape == (17, *shape) and got64.dtype == np.float64
    np.testing.assert_allclose(got64, expected, rtol=FLOAT64_RTOL, atol=1e-9 * max(expected.max(), 1.0))
    got32 = energy_images(rgb)
    assert got32.dtype == np.float32
    np.testing.assert_allclose(got32, expected, rtol=1e-4, atol=1e-4 * max(expected.max(), 1.0))


def test_energy_images_sum_to_own_features():
    rgb = random_rgb((30, 40), seed=11)
    energy = energy_images(rgb, dtype=np.float64)
    own = energy.reshape(17, 3, PATCH_SIZE_PX, 4, PATCH_SIZE_PX).sum(axis=(2, 4))
    features = patch_features(rgb, dtype=np.float64)
    np.testing.assert_allclose(features[:, OWN_COLUMNS], own.reshape(17, -1).T, rtol=FLOAT64_RTOL)


# ------------------------------------------------------------------------------------------------
# Fast against the reference


@pytest.mark.parametrize("shape", SIZES)
def test_float64_matches_reference(shape):
    rgb = random_rgb(shape, seed=shape[0] * 1000 + shape[1])
    expected = reference_patch_features(rgb)
    got = patch_features(rgb, dtype=np.float64)
    assert got.shape == (expected.shape[0], N_FEATURES) and got.dtype == np.float64
    np.testing.assert_allclose(got, expected, rtol=FLOAT64_RTOL, atol=1e-12 * np.abs(expected).max())


@pytest.mark.parametrize("shape", SIZES)
def test_float32_matches_reference_to_spec_tolerance(shape):
    rgb = random_rgb(shape, seed=shape[0] * 1000 + shape[1] + 1)
    expected = reference_patch_features(rgb)
    got = patch_features(rgb)
    assert got.dtype == np.float32
    assert_matches_spec_tolerance(got, expected)


def test_structured_image_matches_reference():
    # Flat areas, hard edges and saturated colours exercise cancellation in the decomposed masks.
    yy, xx = np.mgrid[0:60, 0:80]
    rgb = np.stack([(xx // 7 % 2) * 255, (yy // 5 % 2) * 255, ((xx + yy) // 11 % 2) * 255], axis=-1)
    rgb = rgb.astype(np.uint8)
    expected = reference_patch_features(rgb)
    np.testing.assert_allclose(
        patch_features(rgb, dtype=np.float64), expected, rtol=FLOAT64_RTOL, atol=1e-12 * np.abs(expected).max()
    )
    assert_matches_spec_tolerance(patch_features(rgb), expected)


def test_neighbour_columns_are_shifted_own_columns():
    rgb = random_rgb((70, 80), seed=3)
    features = patch_features(rgb, dtype=np.float64)
    rows, cols = 7, 8
    own = features[:, OWN_COLUMNS].reshape(rows, cols, N_FILTERS)
    for j, (dr, dc) in enumerate(NEIGHBOUR_OFFSETS):
        part = features[:, N_FILTERS * (1 + j) : N_FILTERS * (2 + j)].reshape(rows, cols, N_FILTERS)
        for r in range(rows):
            for c in range(cols):
                inside = 0 <= r + dr < rows and 0 <= c + dc < cols
                expected = own[r + dr, c + dc] if inside else np.zeros(N_FILTERS)
                np.testing.assert_array_equal(part[r, c], expected)


def test_results_do_not_depend_on_thread_count():
    rgb = random_rgb((80, 120), seed=9)
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = patch_features(rgb)
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        many = patch_features(rgb)
    finally:
        numba.set_num_threads(before)
    np.testing.assert_array_equal(one, many)


# ------------------------------------------------------------------------------------------------
# Golden values (480×640)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("image_name", sorted(SPEC_IMAGES))
def test_golden_values(image_name, dtype):
    golden = load_golden()[image_name]
    rgb = SPEC_IMAGES[image_name]()
    features = patch_features(rgb, dtype=dtype)
    assert features.shape == (48 * 64, N_FEATURES) and features.dtype == np.dtype(dtype)
    assert_matches_spec_tolerance(features[golden["patches"]], np.array(golden["features"]))


def test_spec_tolerance_check_can_fail():
    expected = np.array(load_golden()["random_image"]["features"])
    p = int(np.argmax(expected[:, 0]))  # the column's largest value: only the relative clause applies
    slightly, clearly = expected.copy(), expected.copy()
    slightly[p, 0] *= 1 + 5e-5
    clearly[p, 0] *= 1 + 2e-3
    assert_matches_spec_tolerance(slightly, expected)
    with pytest.raises(AssertionError, match="out of tolerance"):
        assert_matches_spec_tolerance(clearly, expected)


def test_full_frame_matches_reference_at_sampled_patches():
    rgb = random_rgb((480, 640), seed=21)
    expected = reference_patch_features(rgb)
    got = patch_features(rgb)
    rng = np.random.default_rng(0)
    sampled = np.concatenate([[0, 63, 3008, 3071], rng.choice(48 * 64, 60, replace=False)])
    magnitude = np.abs(expected)
    scale = np.maximum(magnitude.max(axis=0), 1e-12 * magnitude.max())  # over the whole frame
    assert_matches_spec_tolerance(got[sampled], expected[sampled], scale=scale)


# ------------------------------------------------------------------------------------------------
# Options and buffers


def test_out_buffer_is_filled_and_returned():
    rgb = random_rgb((40, 60), seed=1)
    fresh = patch_features(rgb)
    out = np.full((24, N_FEATURES), np.nan, np.float32)
    result = patch_features(rgb, out=out)
    assert result is out
    np.testing.assert_array_equal(out, fresh)
    other = random_rgb((40, 60), seed=2)
    patch_features(other, out=out)  # reuse: every value is overwritten
    np.testing.assert_array_equal(out, patch_features(other))


def test_float32_and_float64_agree():
    rgb = random_rgb((50, 70), seed=4)
    f32, f64 = patch_features(rgb), patch_features(rgb, dtype="float64")
    assert_matches_spec_tolerance(f32, f64)


def test_non_contiguous_input_is_accepted():
    rgb = random_rgb((30, 40), seed=6)
    flipped = rgb[::-1, :, ::-1]
    np.testing.assert_array_equal(patch_features(flipped), patch_features(np.ascontiguousarray(flipped)))


@pytest.mark.parametrize(
    "out, match",
    [
        (np.zeros((12, N_FEATURES), np.float32), "shape"),
        (np.zeros((12, N_FEATURES + 1), np.float32), "shape"),
        (np.zeros((24, N_FEATURES), np.float64), "dtype float32"),
        (np.zeros((N_FEATURES, 24), np.float32).T, "C-contiguous"),
        ([[0.0] * N_FEATURES] * 24, "ndarray"),
    ],
)
def test_bad_out_buffer(out, match):
    with pytest.raises(ValueError, match=match):
        patch_features(random_rgb((40, 60), seed=0), out=out)


def test_read_only_out_buffer():
    out = np.zeros((24, N_FEATURES), np.float32)
    out.setflags(write=False)
    with pytest.raises(ValueError, match="writeable"):
        patch_features(random_rgb((40, 60), seed=0), out=out)


@pytest.mark.parametrize("dtype", [np.float16, np.int32, "complex128", "nonsense"])
def test_bad_dtype_lists_valid_ones(dtype):
    with pytest.raises(ValueError, match="float32, float64"):
        patch_features(random_rgb((10, 10), seed=0), dtype=dtype)


# ------------------------------------------------------------------------------------------------
# Bad images


@pytest.mark.parametrize(
    "image, match",
    [
        (np.zeros((20, 20, 3), np.float64), "uint8.*got dtype float64"),
        (np.zeros((20, 20, 3), np.uint16), "uint8.*got dtype uint16"),
        (np.zeros((20, 20), np.uint8), r"\(H, W, 3\).*2 dimensions"),
        (np.zeros((20, 20, 4), np.uint8), r"\(H, W, 3\).*4 channels"),
        (np.zeros((20, 20, 1), np.uint8), r"\(H, W, 3\).*1 channels"),
        (np.zeros((0, 20, 3), np.uint8), "empty"),
        (np.zeros((20, 0, 3), np.uint8), "empty"),
        (np.zeros((25, 20, 3), np.uint8), "multiples of the 10-pixel patch.*H = 25"),
        (np.zeros((20, 31, 3), np.uint8), "multiples of the 10-pixel patch.*W = 31"),
        (np.zeros((5, 5, 3), np.uint8), "multiples"),
    ],
)
def test_bad_image_raises_value_error(image, match):
    with pytest.raises(ValueError, match=match):
        patch_features(image)


@pytest.mark.parametrize(
    "image, match",
    [
        (np.zeros((7, 9, 3), np.float32), "uint8"),
        (np.zeros((0, 9, 3), np.uint8), "empty"),
        (np.zeros((7, 9, 2), np.uint8), "2 channels"),
    ],
)
def test_energy_images_bad_input(image, match):
    with pytest.raises(ValueError, match=match):
        energy_images(image)


def test_kernels_are_cached_on_disk():
    # cache=True must hold for every kernel, or each CI test process recompiles them all.
    kernels = [
        getattr(F, name)
        for name in dir(F)
        if isinstance(getattr(F, name), numba.core.registry.CPUDispatcher)
    ]
    assert len(kernels) >= 8
    for kernel in kernels:
        assert type(kernel._cache).__name__ != "NullCache", kernel
