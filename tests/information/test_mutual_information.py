"""Mutual information: properties (Hypothesis), sklearn agreement, analytic values, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from sklearn.metrics import mutual_info_score

from thomas.information.entropy import ESTIMATORS, entropy
from thomas.information.mutual_information import (
    contingency_table,
    mutual_information,
    mutual_information_table,
)


@st.composite
def paired_samples(draw, max_categories=6, max_size=120):
    size = draw(st.integers(min_value=1, max_value=max_size))
    k_x = draw(st.integers(min_value=1, max_value=max_categories))
    k_y = draw(st.integers(min_value=1, max_value=max_categories))
    x = draw(st.lists(st.integers(0, k_x - 1), min_size=size, max_size=size))
    y = draw(st.lists(st.integers(0, k_y - 1), min_size=size, max_size=size))
    return np.array(x), np.array(y)


def _binary_entropy(p: float) -> float:
    return -p * math.log2(p) - (1 - p) * math.log2(1 - p)


@settings(max_examples=100, deadline=None)
@given(paired_samples())
def test_plugin_properties(pair):
    x, y = pair
    mi = mutual_information(x, y)
    assert mi >= 0.0
    assert mi == pytest.approx(mutual_information(y, x), abs=1e-12)
    h_x = entropy(np.bincount(x))
    h_y = entropy(np.bincount(y))
    assert mi <= min(h_x, h_y) + 1e-12
    assert mutual_information(x, y, base=np.e) == pytest.approx(mutual_info_score(x, y), abs=1e-12)


@settings(max_examples=40, deadline=None)
@given(paired_samples(), st.randoms(use_true_random=False))
def test_every_estimator_is_symmetric_and_invariant_under_relabelling(pair, random):
    x, y = pair
    relabel_x = list(range(x.max() + 1))
    relabel_y = list(range(y.max() + 1))
    random.shuffle(relabel_x)
    random.shuffle(relabel_y)
    x2, y2 = np.array(relabel_x)[x], np.array(relabel_y)[y]
    k_x, k_y = len(relabel_x), len(relabel_y)  # fixed, since NSB depends on the number of bins
    table = contingency_table(x, y, k_x, k_y)
    relabelled = contingency_table(x2, y2, k_x, k_y)
    for name in ESTIMATORS:
        value = mutual_information_table(table, name)
        assert math.isfinite(value), name
        assert mutual_information(x, y, name) == value, name
        assert mutual_information(y, x, name) == pytest.approx(value, rel=1e-9, abs=1e-12), name
        assert mutual_information_table(relabelled, name) == pytest.approx(value, rel=1e-9, abs=1e-12), name


def test_analytic_uniform():
    x = np.repeat(np.arange(8), 25)
    assert mutual_information(x, x) == pytest.approx(3.0, abs=1e-14)
    assert mutual_information(x, np.zeros_like(x)) == 0.0


def test_analytic_xor():
    """Z = X xor Y for independent fair bits: Z tells nothing about X alone, 1 bit about (X, Y)."""
    x = np.array([0, 0, 1, 1] * 50)
    y = np.array([0, 1, 0, 1] * 50)
    z = x ^ y
    assert mutual_information(x, z) == pytest.approx(0.0, abs=1e-15)
    assert mutual_information(y, z) == pytest.approx(0.0, abs=1e-15)
    assert mutual_information(2 * x + y, z) == pytest.approx(1.0, abs=1e-14)


@pytest.mark.parametrize("flip", [0.0, 0.1, 0.25, 0.5])
def test_analytic_binary_symmetric_channel(flip):
    """Uniform input through a BSC(ε): I = 1 - h(ε) bits; counts exactly proportional."""
    n = 1000
    table = np.array([[(1 - flip) * n / 2, flip * n / 2], [flip * n / 2, (1 - flip) * n / 2]])
    expected = 1.0 - (_binary_entropy(flip) if 0 < flip < 1 else 0.0)
    assert mutual_information_table(table) == pytest.approx(expected, abs=1e-13)


def test_bias_corrected_estimators_reduce_the_bias_on_independent_data():
    rng = np.random.default_rng(5)
    tables = rng.multinomial(60, np.full(24, 1 / 24), size=300).reshape(300, 4, 6)
    plugin = mutual_information_table(tables).mean()
    for name in ("miller_madow", "jackknife", "nsb"):
        assert abs(mutual_information_table(tables, name).mean()) < plugin, name


def test_contingency_table_counts_pairs_for_any_integer_dtype():
    rng = np.random.default_rng(2)
    x = rng.integers(0, 3, 500)
    y = rng.integers(0, 5, 500)
    expected = np.zeros((3, 5), dtype=np.int64)
    np.add.at(expected, (x, y), 1)
    for dtype in (np.uint8, np.int16, np.int32, np.int64, np.uint64, np.float64):
        table = contingency_table(x.astype(dtype), y.astype(dtype))
        assert table.dtype == np.int64
        np.testing.assert_array_equal(table, expected)
    np.testing.assert_array_equal(contingency_table(x, y, n_x=4, n_y=6)[:3, :5], expected)
    assert contingency_table(x, y, n_x=4, n_y=6).shape == (4, 6)
    np.testing.assert_array_equal(contingency_table(x > 0, y), np.vstack([expected[0], expected[1:].sum(0)]))


@pytest.mark.parametrize(("k_x", "k_y"), [(2, 64), (65, 3), (300, 2), (1, 1), (64, 64)])
def test_contingency_table_beyond_the_speculative_codes(k_x, k_y):
    """The counting pass assumes codes < 64 and checks them; larger codes take a second pass."""
    rng = np.random.default_rng(k_x * 1000 + k_y)
    x, y = rng.integers(0, k_x, 3001), rng.integers(0, k_y, 3001)
    x[0], y[0] = k_x - 1, k_y - 1  # the largest codes are present
    expected = np.zeros((k_x, k_y), dtype=np.int64)
    np.add.at(expected, (x, y), 1)
    for dtype in (np.int64, np.uint16) if max(k_x, k_y) > 255 else (np.int64, np.uint8, np.int32):
        np.testing.assert_array_equal(contingency_table(x.astype(dtype), y.astype(dtype)), expected)
    declared = contingency_table(x, y, n_x=k_x + 2, n_y=k_y)
    assert declared.shape == (k_x + 2, k_y) and declared[k_x:].sum() == 0


def test_bad_codes_are_found_wherever_they_are():
    x = np.zeros(1000, dtype=np.int64)
    y = np.ones(1000, dtype=np.int64)
    for index in (0, 7, 8, 999):  # inside the interleaved streams and in the tail
        bad = x.copy()
        bad[index] = -3
        with pytest.raises(ValueError, match=rf"x\[{index}\] = -3 is negative"):
            contingency_table(bad, y)
        big = y.copy()
        big[index] = 70
        with pytest.raises(ValueError, match=rf"y\[{index}\] = 70 is outside the codes 0..1"):
            contingency_table(x, big, n_y=2)


def test_stacked_tables_match_one_at_a_time():
    rng = np.random.default_rng(4)
    tables = rng.integers(0, 7, size=(3, 5, 2, 4))
    tables[..., 0, 0] += 1
    for name in ESTIMATORS:
        stacked = mutual_information_table(tables, name)
        assert stacked.shape == (3, 5)
        alone = np.array([[mutual_information_table(t, name) for t in row] for row in tables])
        np.testing.assert_allclose(stacked, alone, rtol=1e-12, atol=1e-12, err_msg=name)


@pytest.mark.parametrize(
    ("x", "y", "message"),
    [
        ([], [], "x is empty"),
        ([0, 1, 2], [0, 1], "same length"),
        ([0, -1], [0, 1], r"x\[1\] = -1 is negative"),
        ([0, 1], [0.5, 1], r"y\[0\] = 0.5 is not an integer"),
        ([0, 1], [np.nan, 1], r"y\[0\] = nan is not an integer"),
        ([[0, 1]], [[0, 1]], "1-D"),
        (["a", "b"], [0, 1], "integer codes"),
    ],
)
def test_bad_samples_raise_a_value_error_saying_what_and_where(x, y, message):
    with pytest.raises(ValueError, match=message):
        mutual_information(x, y)


def test_codes_outside_the_declared_categories():
    with pytest.raises(ValueError, match=r"y\[2\] = 5 is outside the codes 0..4"):
        contingency_table([0, 1, 0], [0, 1, 5], n_y=5)
    with pytest.raises(ValueError, match="n_x must be a positive integer"):
        contingency_table([0, 1], [0, 1], n_x=0)
    with pytest.raises(ValueError, match="too large.*numpy.unique"):
        contingency_table([0, 10**6], [0, 10**6])


def test_bad_tables():
    with pytest.raises(ValueError, match="shape"):
        mutual_information_table([1, 2, 3])
    with pytest.raises(ValueError, match="row 1 has no observations"):
        mutual_information_table(np.array([[[1, 2], [3, 4]], [[0, 0], [0, 0]]]))
    with pytest.raises(ValueError, match="negative"):
        mutual_information_table([[1, -2], [3, 4]])
    with pytest.raises(ValueError, match="unknown entropy estimator"):
        mutual_information_table([[1, 2], [3, 4]], estimator="ksg")


@pytest.mark.parametrize("dtype", [np.uint8, np.int64])
@pytest.mark.parametrize("bad", [2.5, 0, -1, 0.5])
def test_declared_category_counts_must_be_positive_integers(dtype, bad):
    # codes 0 and 1 are valid for any declared count >= 2; 2.5 is not an integer, 0 and -1 not positive
    x = np.array([0, 1, 1, 0], dtype=dtype)
    with pytest.raises(ValueError, match=f"n_x must be a positive integer, got {bad!r}"):
        contingency_table(x, x, n_x=bad)
    with pytest.raises(ValueError, match=f"n_y must be a positive integer, got {bad!r}"):
        contingency_table(x, x, n_y=bad)
