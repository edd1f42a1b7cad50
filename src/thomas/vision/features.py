"""The 459-dim patch feature of Saxena et al. (2008), as the proposal's doorbell-button model sees it.

Every non-overlapping 10×10-pixel patch of an RGB image is described by the energies (sums of
squared responses) of the 17 filters of :mod:`thomas.vision.filters`, over the patch itself, over
its 24 neighbours in the 5×5 patch window, and over 10×10-pixel windows of the image downscaled by 3
and by 9. The exact definition is ``tests/data/spec/features.md``; ``docs/features.md`` explains the
fast implementation and its measured speed.

Feature layout (column ranges of the (R·C, 459) output; patch index ``p = r * C + c``)::

    [0, 17)      own patch, the 17 energies in filter order
    [17, 425)    24 neighbours (dr, dc) in row-major order over -2..2 × -2..2 minus the centre,
                 17 each; a neighbour outside the grid gives zeros
    [425, 442)   scale 3
    [442, 459)   scale 9

Units: the image is read as 0..255 per channel; an energy is a sum of squared filter responses,
in (intensity units)², not normalised by the number of pixels.

Implementation: numba kernels, compiled once per working dtype and cached on disk
(``cache=True``). The full-resolution pass is fused: for each band of 10 image rows it converts the
14 rows it needs (2 rows of filter support above and below) to YCbCr, evaluates all 17 responses per
pixel from shared horizontal differences and sums (the Laws masks are separable, the Nevatia–Babu
masks are antisymmetric), and adds their squares into per-column sums, so that no full-size filtered
image is stored. A second parallel region computes the coarse scales and writes the neighbour
columns. Work runs on ``numba.get_num_threads()`` threads (``numba.set_num_threads``).

The kernels release the GIL, so a camera or simulation loop in another Python thread keeps running.
Calls from several Python threads at once are safe with numba's ``omp`` or ``tbb`` threading layer
(scratch arrays are per thread), not with ``workqueue``.
"""

from __future__ import annotations

import threading

import numba
import numpy as np
from numba import njit, prange

from thomas.errors import InputError
from thomas.vision.filters import FILTER_NAMES, N_FILTERS

__all__ = [
    "N_FEATURES",
    "N_FILTERS",
    "PATCH_SIZE_PX",
    "COARSE_SCALES",
    "NEIGHBOUR_OFFSETS",
    "FEATURE_NAMES",
    "OWN_COLUMNS",
    "NEIGHBOUR_COLUMNS",
    "COARSE_COLUMNS",
    "DTYPES",
    "patch_grid_shape",
    "patch_features",
    "energy_images",
]

PATCH_SIZE_PX = 10
"""Side of a patch, pixels."""
NEIGHBOURHOOD_PATCHES = 5
"""Side of the window of patches around a patch whose energies the feature includes."""
COARSE_SCALES = (3, 9)
"""Downscaling factors (block means) of the two coarse scales."""
COARSE_WINDOW_BEFORE_PX = 5
COARSE_WINDOW_AFTER_PX = 4
"""A coarse window covers coarse pixels centre - 5 .. centre + 4 in each direction, clipped."""
FILTER_SUPPORT_PX = 2
"""Half-width of the largest (5×5) filter: rows/columns of border each filtered pixel reads."""

_HALF = NEIGHBOURHOOD_PATCHES // 2
NEIGHBOUR_OFFSETS: tuple[tuple[int, int], ...] = tuple(
    (dr, dc)
    for dr in range(-_HALF, _HALF + 1)
    for dc in range(-_HALF, _HALF + 1)
    if (dr, dc) != (0, 0)
)
"""The 24 (row, column) patch offsets of the neighbours, in feature order."""

N_FEATURES = N_FILTERS * (1 + len(NEIGHBOUR_OFFSETS) + len(COARSE_SCALES))
"""Length of a patch feature: 17 × (1 own + 24 neighbours + 2 scales) = 459."""

OWN_COLUMNS = slice(0, N_FILTERS)
NEIGHBOUR_COLUMNS = slice(N_FILTERS, N_FILTERS * (1 + len(NEIGHBOUR_OFFSETS)))
COARSE_COLUMNS = {
    s: slice(NEIGHBOUR_COLUMNS.stop + i * N_FILTERS, NEIGHBOUR_COLUMNS.stop + (i + 1) * N_FILTERS)
    for i, s in enumerate(COARSE_SCALES)
}
"""Column ranges of the feature's parts (see the module docstring)."""

FEATURE_NAMES: tuple[str, ...] = (
    tuple(f"own:{f}" for f in FILTER_NAMES)
    + tuple(f"nb({dr:+d},{dc:+d}):{f}" for dr, dc in NEIGHBOUR_OFFSETS for f in FILTER_NAMES)
    + tuple(f"scale{s}:{f}" for s in COARSE_SCALES for f in FILTER_NAMES)
)
"""A name for each of the 459 columns, e.g. ``"own:Y_L3L3"``, ``"nb(-2,-2):Y_NB30"``, ``"scale9:Cr_L3L3"``."""

DTYPES = (np.dtype(np.float32), np.dtype(np.float64))
"""Supported output (and working) precisions."""


# Weights the kernels need, passed as an array of the working dtype so that float32 work stays
# float32 (a float64 literal would promote it). Colour: JPEG full range with centred chroma.
# Filters: a 5-tap row kernel [a, b, c, d, e] acts on the pixel's row as
#     ((a + e) / 2) s2 + ((e - a) / 2) d2 + ((b + d) / 2) s1 + ((d - b) / 2) d1 + c y0
# with s_k = y(+k) + y(-k), d_k = y(+k) - y(-k); the Nevatia–Babu weights below are those halves.
_WEIGHTS = {
    "y_r": 0.299, "y_g": 0.587, "y_b": 0.114,
    "cb_r": -0.168736, "cb_g": -0.331264, "cb_b": 0.5,
    "cr_r": 0.5, "cr_g": -0.418688, "cr_b": -0.081312,
    "w066": 0.66,  # (1 + 0.32) / 2
    "w034": 0.34,  # (1 - 0.32) / 2
    "w011": 0.11,  # (1 - 0.78) / 2
    "w089": 0.89,  # (1 + 0.78) / 2
    "w092": 0.92,
}  # fmt: skip
_N_COLOUR_WEIGHTS = 9
"""The kernels read coef[0:9] as the colour matrix and coef[9:14] as w066, w034, w011, w089, w092."""


def _weights_array(dt: np.dtype, block_area: int = 1) -> np.ndarray:
    """The weights as an array of ``dt``; for a coarse scale the kernels read s×s block sums, and
    dividing the colour weights by the block area s² turns those into block means."""
    weights = np.array(list(_WEIGHTS.values()))
    weights[:_N_COLOUR_WEIGHTS] /= block_area
    return weights.astype(dt)


_COEFFICIENTS = {dt: _weights_array(dt) for dt in DTYPES}
_BLOCK_MEAN_COEFFICIENTS = {(s, dt): _weights_array(dt, s * s) for s in COARSE_SCALES for dt in DTYPES}
assert COARSE_SCALES == (3, 9), "the kernels below are written for the two scales 3 and 9"
_SCALE3_COLUMN, _SCALE9_COLUMN = COARSE_COLUMNS[3].start, COARSE_COLUMNS[9].start


# ------------------------------------------------------------------------------------------------
# numba kernels.
#
# The image is processed in blocks of BLOCK_PX columns. A block's YCbCr, with FILTER_SUPPORT_PX
# rows and columns of reflect-101 border, is written into a flat ``band`` array (row i, channel ch,
# column t at i * _ROW + ch * _STRIDE + t; column t is image column x0 - 2 + t), and the squared
# responses are added into a flat ``energy`` array (filter k, column x at k * BLOCK_PX + x). With
# just these two arrays in the inner loop, at offsets that are compile-time constants from the
# start of a view, LLVM rules out aliasing with one runtime check and vectorises the loop; with the
# 11 input rows and 17 output rows as separate arrays it gives up and runs scalar (about 2.5×
# slower), and with run-time row offsets it vectorises poorly (about 3× slower).

BLOCK_PX = 80
"""Columns per vectorised block; a multiple of the patch size, so a block holds whole patches."""
_STRIDE = BLOCK_PX + 2 * FILTER_SUPPORT_PX
_ROW = 3 * _STRIDE
_ENERGY_SIZE = N_FILTERS * BLOCK_PX
_ROW_CHUNK = 8
"""Coarse (or energy-image) rows converted to YCbCr per band, where whole energy rows are needed."""


@njit(cache=True, inline="always")
def _reflect_101(i, n):
    """Map any integer i into 0..n-1 with reflect-101 borders (…, 2, 1, | 0, 1, …, n-1, | n-2, …)."""
    if n == 1:
        return 0
    period = 2 * n - 2
    i = i % period
    if i >= n:
        i = period - i
    return i


@njit(cache=True, inline="always")
def _store_ycbcr(dst, t, row, x, coef):
    """dst[t], dst[_STRIDE + t], dst[2 * _STRIDE + t] = Y, Cb, Cr of pixel x of a flat RGB row."""
    r, g, b = row[3 * x], row[3 * x + 1], row[3 * x + 2]
    dst[t] = coef[0] * r + coef[1] * g + coef[2] * b
    dst[_STRIDE + t] = coef[3] * r + coef[4] * g + coef[5] * b
    dst[2 * _STRIDE + t] = coef[6] * r + coef[7] * g + coef[8] * b


@njit(cache=True)
def _convert_segment(rgb_values, dst, coef):
    """YCbCr of the pixels of a flat RGB segment into dst (Y at 0, Cb at _STRIDE, Cr at 2 _STRIDE).

    Indices are offsets from the starts of views, so numba's negative-index handling drops out and
    LLVM vectorises the loop (with run-time offsets into whole arrays it stays scalar).
    """
    for t in range(rgb_values.shape[0] // 3):
        _store_ycbcr(dst, t, rgb_values, t, coef)


@njit(cache=True)
def _fill_band(flat, first_row, band_rows, x0, n, band, coef):
    """Write YCbCr of image rows first_row - 2 …, columns x0 - 2 … x0 + n + 1 into ``band``.

    ``flat`` is the image as (H, 3 W), uint8 or float; ``coef[:9]`` converts its values to Y, Cb,
    Cr. Rows and columns outside the image are reflected (reflect-101); columns past n + 4 are zeroed.
    """
    height, width = flat.shape[0], flat.shape[1] // 3
    pad = FILTER_SUPPORT_PX
    span = n + 2 * pad
    t_lo = max(0, pad - x0)  # first t whose column x0 - pad + t is >= 0
    t_hi = min(span, width - x0 + pad)  # columns of t < t_hi are < width
    for i in range(band_rows):
        row = flat[_reflect_101(first_row - pad + i, height)]
        dst = band[i * _ROW : (i + 1) * _ROW]
        _convert_segment(row[3 * (x0 - pad + t_lo) : 3 * (x0 - pad + t_hi)], dst[t_lo:], coef)
        for t in range(t_lo):
            _store_ycbcr(dst, t, row, _reflect_101(x0 - pad + t, width), coef)
        for t in range(t_hi, span):
            _store_ycbcr(dst, t, row, _reflect_101(x0 - pad + t, width), coef)
        for ch in range(3):
            dst[ch * _STRIDE + span : (ch + 1) * _STRIDE] = 0.0


@njit(cache=True, inline="always")
def _row_terms(band, i):
    """Sums and differences of the 5 values band[i .. i+4] about the centre band[i + 2]."""
    a, b, c, d, e = band[i], band[i + 1], band[i + 2], band[i + 3], band[i + 4]
    return d + b, d - b, e + a, e - a, c


@njit(cache=True, inline="always")
def _level_row(band, i):
    """Horizontal L3 response [1, 2, 1] centred on band[i + 2]."""
    c = band[i + 2]
    return band[i + 1] + c + c + band[i + 3]


@njit(cache=True, fastmath={"contract"})
def _add_block_energies(band, energy, coef):
    """energy[k * BLOCK_PX + x] += (filter k's response at block column x) ** 2.

    ``band`` starts 2 rows above the row of pixels (a view into the band at row ``row - 2``).

    The 17 responses per pixel from each row's sums s1, s2 and differences d1, d2 about the centre:
    the Laws masks are outer products (vertical L3/E3/S3 of horizontal L3/E3/S3); each
    Nevatia–Babu mask is antisymmetric under a half turn, and the 30°/150° (60°/120°) masks share
    their row kernels up to reversal, which flips the sign of a row kernel's antisymmetric part.
    See docs/features.md for the derivation.
    """
    w066, w034, w011, w089, w092 = coef[9], coef[10], coef[11], coef[12], coef[13]
    ym2, ym1, y00, yp1, yp2 = 0, _ROW, 2 * _ROW, 3 * _ROW, 4 * _ROW
    cb, cr = ym1 + _STRIDE, ym1 + 2 * _STRIDE  # Cb and Cr from row -1
    for x in range(BLOCK_PX):
        # Rows -2, +2: NB0 row (n0), box sum (NB60/90/120), NB30/150 row-0 halves (sym p0, anti q0).
        s1, d1, s2, d2, c = _row_terms(band, ym2 + x)
        n0_m2, box_m2, p0_m2, q0_m2 = d1 + d2, s2 + s1 + c, w066 * s1 + c, d2 + w034 * d1
        s1, d1, s2, d2, c = _row_terms(band, yp2 + x)
        n0_p2, box_p2, p0_p2, q0_p2 = d1 + d2, s2 + s1 + c, w066 * s1 + c, d2 + w034 * d1
        # Rows -1, +1: also the Laws rows, NB30/150 row-1 halves (p1, q1), NB60/120 row-1 halves (u, v).
        s1, d1, s2, d2, c = _row_terms(band, ym1 + x)
        n0_m1, box_m1 = d1 + d2, s2 + s1 + c
        p1_m1, q1_m1 = w011 * s1 + w092 * c, d2 + w089 * d1
        u_m1, v_m1 = -(w034 * s2 + w089 * s1 + c), -(w066 * d2 + w011 * d1)
        hl_m1, he_m1, hs_m1 = s1 + c + c, d1, c + c - s1
        s1, d1, s2, d2, c = _row_terms(band, yp1 + x)
        n0_p1, box_p1 = d1 + d2, s2 + s1 + c
        p1_p1, q1_p1 = w011 * s1 + w092 * c, d2 + w089 * d1
        u_p1, v_p1 = -(w034 * s2 + w089 * s1 + c), -(w066 * d2 + w011 * d1)
        hl_p1, he_p1, hs_p1 = s1 + c + c, d1, c + c - s1
        # Row 0: NB0 row, NB60 row 2 = [1, .92, 0, -.92, -1] (t), Laws row.
        s1, d1, s2, d2, c = _row_terms(band, y00 + x)
        n0_00, t_00 = d1 + d2, -(d2 + w092 * d1)
        hl_00, he_00, hs_00 = s1 + c + c, d1, c + c - s1

        laws_ll = hl_m1 + hl_00 + hl_00 + hl_p1
        laws_le = he_m1 + he_00 + he_00 + he_p1
        laws_ls = hs_m1 + hs_00 + hs_00 + hs_p1
        laws_el = hl_p1 - hl_m1
        laws_ee = he_p1 - he_m1
        laws_es = hs_p1 - hs_m1
        laws_sl = hl_00 + hl_00 - hl_m1 - hl_p1
        laws_se = he_00 + he_00 - he_m1 - he_p1
        laws_ss = hs_00 + hs_00 - hs_m1 - hs_p1
        nb0 = n0_m2 + n0_m1 + n0_00 + n0_p1 + n0_p2
        nb30 = (p0_m2 + q0_m2) + (p1_m1 + q1_m1) + n0_00 - (p1_p1 - q1_p1) - (p0_p2 - q0_p2)
        nb60 = (box_p2 - box_m2) + (u_m1 + v_m1) + t_00 - (u_p1 - v_p1)
        nb90 = (box_p1 + box_p2) - (box_m1 + box_m2)
        nb120 = (box_p2 - box_m2) + (u_m1 - v_m1) - t_00 - (u_p1 + v_p1)
        nb150 = (p0_m2 - q0_m2) + (p1_m1 - q1_m1) - n0_00 - (p1_p1 + q1_p1) - (p0_p2 + q0_p2)
        cb_00 = _level_row(band, cb + _ROW + x)
        cb_l3l3 = _level_row(band, cb + x) + cb_00 + cb_00 + _level_row(band, cb + 2 * _ROW + x)
        cr_00 = _level_row(band, cr + _ROW + x)
        cr_l3l3 = _level_row(band, cr + x) + cr_00 + cr_00 + _level_row(band, cr + 2 * _ROW + x)

        energy[0 * BLOCK_PX + x] += laws_ll * laws_ll
        energy[1 * BLOCK_PX + x] += laws_le * laws_le
        energy[2 * BLOCK_PX + x] += laws_ls * laws_ls
        energy[3 * BLOCK_PX + x] += laws_el * laws_el
        energy[4 * BLOCK_PX + x] += laws_ee * laws_ee
        energy[5 * BLOCK_PX + x] += laws_es * laws_es
        energy[6 * BLOCK_PX + x] += laws_sl * laws_sl
        energy[7 * BLOCK_PX + x] += laws_se * laws_se
        energy[8 * BLOCK_PX + x] += laws_ss * laws_ss
        energy[9 * BLOCK_PX + x] += nb0 * nb0
        energy[10 * BLOCK_PX + x] += nb30 * nb30
        energy[11 * BLOCK_PX + x] += nb60 * nb60
        energy[12 * BLOCK_PX + x] += nb90 * nb90
        energy[13 * BLOCK_PX + x] += nb120 * nb120
        energy[14 * BLOCK_PX + x] += nb150 * nb150
        energy[15 * BLOCK_PX + x] += cb_l3l3 * cb_l3l3
        energy[16 * BLOCK_PX + x] += cr_l3l3 * cr_l3l3


@njit(cache=True)
def _block_sum_row(flat, scale, y, row_sums, dest):
    """dest[x, ch] = sum of the image over the scale×scale block (y, x), channel ch; exact integers.

    ``flat`` is the image as (H, 3 W); ``row_sums`` is scratch of at least 3 * scale * w values.
    """
    n = 3 * scale * dest.shape[0]
    sums = row_sums[:n]
    first = flat[scale * y]
    for t in range(n):
        sums[t] = first[t]
    for d in range(1, scale):
        row = flat[scale * y + d]
        for t in range(n):
            sums[t] += row[t]
    for x in range(dest.shape[0]):
        block = sums[3 * scale * x : 3 * scale * (x + 1)]
        for ch in range(3):
            total = block[ch]
            for b in range(1, scale):
                total += block[3 * b + ch]
            dest[x, ch] = total


@njit(cache=True)
def _band_block_sums(flat, r, sums, scale, row_sums):
    """The coarse block-sum rows y with 10 r <= scale * y < 10 (r + 1): those band r computes."""
    y_first = (PATCH_SIZE_PX * r + scale - 1) // scale
    y_stop = min((PATCH_SIZE_PX * (r + 1) + scale - 1) // scale, sums.shape[0])
    for y in range(y_first, y_stop):
        _block_sum_row(flat, scale, y, row_sums, sums[y])


@njit(cache=True, parallel=True, nogil=True)
def _own_patch_sums(rgb, own, sums3, sums9, coef):
    """own[r, c, k] = energy of filter k summed over patch (r, c); also the coarse block sums.

    Fused: each task takes one band of 10 image rows, converts the 14 rows it needs to YCbCr block
    by block, and adds the squared responses of its 10 rows into per-block column sums, which it
    then sums per patch. It also computes the rows of ``sums3`` (H//3, W//3, 3) and ``sums9``
    (H//9, W//9, 3), the 3×3 and 9×9 block sums of the RGB image, whose first image row lies in
    its band, so that one parallel region does all full-resolution work.
    """
    width = rgb.shape[1]
    flat = rgb.reshape(rgb.shape[0], 3 * width)
    band_rows = PATCH_SIZE_PX + 2 * FILTER_SUPPORT_PX
    for r in prange(own.shape[0]):
        band = np.empty(band_rows * _ROW, own.dtype)
        energy = np.empty(_ENERGY_SIZE, own.dtype)
        for x0 in range(0, width, BLOCK_PX):
            n = min(BLOCK_PX, width - x0)
            _fill_band(flat, r * PATCH_SIZE_PX, band_rows, x0, n, band, coef)
            energy[:] = 0.0
            for i in range(PATCH_SIZE_PX):
                _add_block_energies(band[i * _ROW :], energy, coef)
            for q in range(0, n, PATCH_SIZE_PX):
                c = (x0 + q) // PATCH_SIZE_PX
                for k in range(N_FILTERS):
                    first = k * BLOCK_PX + q
                    total = energy[first]
                    for x in range(first + 1, first + PATCH_SIZE_PX):
                        total += energy[x]
                    own[r, c, k] = total
        row_sums = np.empty(3 * width, own.dtype)
        _band_block_sums(flat, r, sums3, 3, row_sums)
        _band_block_sums(flat, r, sums9, 9, row_sums)


@njit(cache=True)
def _chunk_energies(flat, first_row, n_out, acc, band, energy, coef):
    """acc[g, k, x] = squared response of filter k at pixel (first_row + g, x), for g < n_out.

    ``flat`` is the image as (H, 3 W).
    """
    width = flat.shape[1] // 3
    band_rows = n_out + 2 * FILTER_SUPPORT_PX
    for x0 in range(0, width, BLOCK_PX):
        n = min(BLOCK_PX, width - x0)
        _fill_band(flat, first_row, band_rows, x0, n, band, coef)
        for g in range(n_out):
            energy[:] = 0.0
            _add_block_energies(band[g * _ROW :], energy, coef)
            for k in range(N_FILTERS):
                acc[g, k, x0 : x0 + n] = energy[k * BLOCK_PX : k * BLOCK_PX + n]


@njit(cache=True, nogil=True)
def _energy_image_rows(image, out, coef):
    """out[k, y, x] = squared response of filter k at pixel (y, x) of ``image`` (H, W, 3).

    Sequential: it serves figures, and a parallel kernel would double its compile time.
    """
    height, width = image.shape[0], image.shape[1]
    flat = image.reshape(height, 3 * width)
    acc = np.empty((_ROW_CHUNK, N_FILTERS, width), out.dtype)
    band = np.empty((_ROW_CHUNK + 2 * FILTER_SUPPORT_PX) * _ROW, out.dtype)
    energy = np.empty(_ENERGY_SIZE, out.dtype)
    for first in range(0, height, _ROW_CHUNK):
        n_out = min(_ROW_CHUNK, height - first)
        _chunk_energies(flat, first, n_out, acc, band, energy, coef)
        for g in range(n_out):
            for k in range(N_FILTERS):
                out[k, first + g, :] = acc[g, k, :]


@njit(cache=True)
def _assemble_rows(own, out, r_first, r_stop):
    """out[p, :425] for the patches of rows r_first .. r_stop - 1: own energies, then the 24
    neighbours' (zeros off the grid)."""
    n_rows, n_cols = own.shape[0], own.shape[1]
    half = NEIGHBOURHOOD_PATCHES // 2
    for r in range(r_first, r_stop):
        for c in range(n_cols):
            p = r * n_cols + c
            for k in range(N_FILTERS):
                out[p, k] = own[r, c, k]
            column = N_FILTERS
            for dr in range(-half, half + 1):
                for dc in range(-half, half + 1):
                    if dr == 0 and dc == 0:
                        continue
                    rr, cc = r + dr, c + dc
                    if 0 <= rr < n_rows and 0 <= cc < n_cols:
                        for k in range(N_FILTERS):
                            out[p, column + k] = own[rr, cc, k]
                    else:
                        for k in range(N_FILTERS):
                            out[p, column + k] = 0.0
                    column += N_FILTERS


@njit(cache=True)
def _add_block_rows(dest, first, row_stride, energy, n):
    """dest[first + k * row_stride + x] += energy[k * BLOCK_PX + x] for k < 17, x < n."""
    for k in range(N_FILTERS):
        target = dest[first + k * row_stride : first + k * row_stride + n]
        source = energy[k * BLOCK_PX : k * BLOCK_PX + n]
        for x in range(n):
            target[x] += source[x]


@njit(cache=True, inline="always")
def _coarse_centre(index, scale):
    """Coarse pixel at the centre of patch row (or column) ``index`` at downscaling ``scale``."""
    return (PATCH_SIZE_PX * index + PATCH_SIZE_PX // 2) // scale


@njit(cache=True)
def _coarse_window_sums(sums, scale, r_first, r_stop, n_cols, columns, out, first_column, coef):
    """For patch rows r_first .. r_stop - 1, the coarse energies summed over each patch's window.

    ``sums`` is the block-sum image (h, w, 3) and ``coef[:9]`` includes the 1 / scale**2 that
    turns block sums into block means. Patch (r, c) has coarse centre ((10 r + 5) // s,
    (10 c + 5) // s); its window covers coarse rows and columns centre - 5 .. centre + 4, clipped
    to the image. ``columns`` is workspace of R * 17 * w values of the working dtype (reused:
    freshly mapped memory costs a page fault per 4 KiB). Writes out[p, first_column : + 17].

    Walks down the coarse rows the windows cover, adding each energy row into the column sums of
    every window that contains it (vertical pass, vectorised along x); then sums each window's
    columns from float64 prefix sums (horizontal pass).
    """
    height, width = sums.shape[0], sums.shape[1]
    flat = sums.reshape(height, 3 * width)
    y_first = max(_coarse_centre(r_first, scale) - COARSE_WINDOW_BEFORE_PX, 0)
    y_stop = min(_coarse_centre(r_stop - 1, scale) + COARSE_WINDOW_AFTER_PX + 1, height)
    # columns[r * per_row + k * width + x]: the column sums of patch row r's window.
    per_row = N_FILTERS * width
    columns[r_first * per_row : r_stop * per_row] = 0.0
    band = np.empty((_ROW_CHUNK + 2 * FILTER_SUPPORT_PX) * _ROW, out.dtype)
    energy = np.empty(_ENERGY_SIZE, out.dtype)
    for y0 in range(y_first, y_stop, _ROW_CHUNK):
        n_out = min(_ROW_CHUNK, y_stop - y0)
        for x0 in range(0, width, BLOCK_PX):
            n = min(BLOCK_PX, width - x0)
            _fill_band(flat, y0, n_out + 2 * FILTER_SUPPORT_PX, x0, n, band, coef)
            for g in range(n_out):
                y = y0 + g
                energy[:] = 0.0
                _add_block_energies(band[g * _ROW :], energy, coef)
                for r in range(r_first, r_stop):
                    cy = _coarse_centre(r, scale)
                    if cy - COARSE_WINDOW_BEFORE_PX <= y <= cy + COARSE_WINDOW_AFTER_PX:
                        _add_block_rows(columns, r * per_row + x0, width, energy, n)
    prefix = np.empty((width + 1, N_FILTERS), np.float64)
    for r in range(r_first, r_stop):
        prefix[0, :] = 0.0
        window_columns = columns[r * per_row : (r + 1) * per_row]
        for x in range(width):
            for k in range(N_FILTERS):
                prefix[x + 1, k] = prefix[x, k] + window_columns[k * width + x]
        for c in range(n_cols):
            cx = _coarse_centre(c, scale)
            x0 = max(cx - COARSE_WINDOW_BEFORE_PX, 0)
            x1 = min(cx + COARSE_WINDOW_AFTER_PX, width - 1)
            for k in range(N_FILTERS):
                out[r * n_cols + c, first_column + k] = prefix[x1 + 1, k] - prefix[x0, k]


@njit(cache=True, parallel=True, nogil=True)
def _coarse_and_neighbourhood(own, sums3, sums9, n_tasks, columns3, columns9, out, coef3, coef9):
    """The second parallel region: both coarse scales and the own + neighbour columns.

    The patch rows are cut into ``n_tasks`` runs; iteration 2 t does scale 3 for run t, iteration
    2 t + 1 scale 9 and the neighbourhood columns (similar costs), so that numba's static split of
    the iterations gives each thread a balanced share. Runs recompute the few coarse rows that
    windows of two runs share.
    """
    n_rows, n_cols = own.shape[0], own.shape[1]
    n_tasks = min(n_tasks, n_rows)
    for i in prange(2 * n_tasks):
        task = i // 2
        r_first = task * n_rows // n_tasks
        r_stop = (task + 1) * n_rows // n_tasks
        if i % 2 == 0:
            _coarse_window_sums(sums3, 3, r_first, r_stop, n_cols, columns3, out, _SCALE3_COLUMN, coef3)
        else:
            _coarse_window_sums(sums9, 9, r_first, r_stop, n_cols, columns9, out, _SCALE9_COLUMN, coef9)
            _assemble_rows(own, out, r_first, r_stop)


# ------------------------------------------------------------------------------------------------
# Public API


def _checked_image(rgb, *, whole_patches: bool) -> np.ndarray:
    """The image as a C-contiguous uint8 (H, W, 3) array, or a ValueError saying what was expected."""
    image = np.asarray(rgb)
    expected = "an RGB image as a uint8 array of shape (H, W, 3)"
    if image.dtype != np.uint8:
        raise InputError(f"expected {expected}; got dtype {image.dtype}")
    if image.ndim != 3 or image.shape[2] != 3:
        what = f"{image.shape[2]} channels" if image.ndim == 3 else f"{image.ndim} dimensions"
        raise InputError(f"expected {expected}; got shape {image.shape} ({what})")
    height, width = image.shape[:2]
    if height == 0 or width == 0:
        raise InputError(f"expected {expected} with H, W >= 1; got an empty image of shape {image.shape}")
    if whole_patches and (height % PATCH_SIZE_PX or width % PATCH_SIZE_PX):
        raise InputError(
            f"expected image sides that are multiples of the {PATCH_SIZE_PX}-pixel patch "
            f"(the camera's 480 × 640 is); got H = {height}, W = {width}"
        )
    return np.ascontiguousarray(image)


def _checked_dtype(dtype) -> np.dtype:
    """``dtype`` as one of :data:`DTYPES`, or a ValueError listing them."""
    try:
        dt = np.dtype(dtype)
    except TypeError:
        dt = None
    if dt is None or dtype is None or dt not in DTYPES:
        valid = ", ".join(str(d) for d in DTYPES)
        raise ValueError(f"dtype must be one of {valid}; got {dtype!r}")
    return dt


def patch_grid_shape(height: int, width: int) -> tuple[int, int]:
    """(R, C): the number of patch rows and columns of an H×W image (H // 10, W // 10)."""
    return height // PATCH_SIZE_PX, width // PATCH_SIZE_PX


class _Workspace(threading.local):
    """Per-thread scratch arrays, reused across calls for the same image size and dtype."""

    def __init__(self) -> None:
        self.key = None
        self.arrays: dict[str, np.ndarray] = {}

    def get(self, height: int, width: int, dt: np.dtype) -> dict[str, np.ndarray]:
        key = (height, width, dt)
        if key != self.key:
            rows, cols = patch_grid_shape(height, width)
            arrays = {"own": np.empty((rows, cols, N_FILTERS), dt)}
            for s in COARSE_SCALES:
                arrays[f"sums{s}"] = np.empty((height // s, width // s, 3), dt)
                arrays[f"columns{s}"] = np.empty(rows * N_FILTERS * (width // s), dt)
            self.key, self.arrays = key, arrays
        return self.arrays


_WORKSPACE = _Workspace()


def patch_features(rgb, *, dtype=np.float32, out: np.ndarray | None = None) -> np.ndarray:
    """The 459-dim feature of every 10×10 patch of an RGB image (``tests/data/spec/features.md``).

    Parameters
    ----------
    rgb : ndarray of uint8, shape (H, W, 3)
        The image, channels R, G, B in 0..255; H and W multiples of 10 (the camera gives 480×640).
    dtype : {numpy.float32, numpy.float64}, default float32
        Precision of the work and of the result. float32 matches the float64 definition to a
        relative error of a few 1e-6 (within the spec's 1e-4) and is about 1.75× as fast.
    out : ndarray, shape (R·C, 459), optional
        C-contiguous, writeable, of ``dtype``: the result is written there and returned. Passing
        the same buffer every frame avoids allocating 5.6 MB (float32, 640×480) per call.

    Returns
    -------
    ndarray, shape (R·C, 459)
        Row ``p = r * C + c`` is the feature of the patch in patch row r, patch column c, with
        R = H // 10, C = W // 10. Columns: :data:`OWN_COLUMNS`, :data:`NEIGHBOUR_COLUMNS`,
        :data:`COARSE_COLUMNS`, named by :data:`FEATURE_NAMES`. Energies in (0..255 units)².

    Raises
    ------
    ValueError
        (:class:`thomas.errors.InputError`) for an image that is not uint8 (H, W, 3), is empty, or
        has a side that is not a multiple of 10; for an unsupported dtype or an unfit ``out``.

    Notes
    -----
    The first call per dtype in a fresh environment compiles the numba kernels (several seconds);
    they are cached on disk next to this module, so later processes start in well under a second.
    Thread count: ``numba.set_num_threads``.
    """
    image = _checked_image(rgb, whole_patches=True)
    dt = _checked_dtype(dtype)
    height, width = image.shape[:2]
    rows, cols = patch_grid_shape(height, width)
    shape = (rows * cols, N_FEATURES)
    if out is None:
        out = np.empty(shape, dt)
    elif not isinstance(out, np.ndarray) or out.shape != shape or out.dtype != dt:
        got = f"{type(out).__name__} {getattr(out, 'shape', '')} {getattr(out, 'dtype', '')}".strip()
        raise ValueError(f"out must be an ndarray of shape {shape} and dtype {dt}; got {got}")
    elif not out.flags.c_contiguous or not out.flags.writeable:
        raise ValueError("out must be C-contiguous and writeable")
    work = _WORKSPACE.get(height, width, dt)
    _own_patch_sums(image, work["own"], work["sums3"], work["sums9"], _COEFFICIENTS[dt])
    _coarse_and_neighbourhood(
        work["own"],
        work["sums3"],
        work["sums9"],
        numba.get_num_threads(),
        work["columns3"],
        work["columns9"],
        out,
        _BLOCK_MEAN_COEFFICIENTS[3, dt],
        _BLOCK_MEAN_COEFFICIENTS[9, dt],
    )
    return out


def energy_images(rgb, *, dtype=np.float32) -> np.ndarray:
    """The 17 filtered energy images (squared filter responses) of an RGB image, for figures.

    Parameters
    ----------
    rgb : ndarray of uint8, shape (H, W, 3)
        The image, channels R, G, B in 0..255; any H, W >= 1.
    dtype : {numpy.float32, numpy.float64}, default float32

    Returns
    -------
    ndarray, shape (17, H, W)
        Image k is the square of filter k's response (:data:`thomas.vision.filters.FILTER_NAMES`)
        on its channel of the JPEG YCbCr image, with reflect-101 borders; (0..255 units)².
        Summed over a patch, these are the patch's own 17 features.
    """
    image = _checked_image(rgb, whole_patches=False)
    dt = _checked_dtype(dtype)
    out = np.empty((N_FILTERS,) + image.shape[:2], dt)
    _energy_image_rows(image, out, _COEFFICIENTS[dt])
    return out
