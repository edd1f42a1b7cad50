"""The visuospatial memory: counts, smoothing, entropies, labels."""

import numpy as np
import pytest

from thomas.learning.memory import VisuospatialMemory, smoothed_probabilities


def test_laplace_probabilities_and_entropy_in_bits():
    memory = VisuospatialMemory(4, smoothing=1.0)
    for _ in range(3):
        memory.record(2, 1)
    memory.record(2, 0)
    np.testing.assert_allclose(memory.probability([2]), [[2 / 6, 4 / 6]])
    expected_bits = -(1 / 3) * np.log2(1 / 3) - (2 / 3) * np.log2(2 / 3)
    np.testing.assert_allclose(memory.entropy([2]), [expected_bits])
    # unpressed patches: uniform, 1 bit
    np.testing.assert_allclose(memory.entropy([0, 1, 3]), 1.0)
    np.testing.assert_allclose(memory.entropy([0], base=np.e), np.log(2.0))


def test_zero_smoothing_is_maximum_likelihood_with_uniform_for_unvisited():
    memory = VisuospatialMemory(3, smoothing=0.0)
    memory.record(1, 1)
    np.testing.assert_array_equal(memory.probability(), [[0.5, 0.5], [0.0, 1.0], [0.5, 0.5]])
    np.testing.assert_allclose(memory.entropy(), [1.0, 0.0, 1.0])


@pytest.mark.parametrize("bad", [-0.5, -1e-12, float("nan"), float("inf")])
def test_negative_or_non_finite_smoothing_rejected(bad):
    with pytest.raises(ValueError, match="smoothing"):
        VisuospatialMemory(3, smoothing=bad)
    with pytest.raises(ValueError, match="smoothing"):
        smoothed_probabilities(np.zeros((1, 2)), bad)


def test_labels_only_for_pressed_patches_buzzer_majority():
    memory = VisuospatialMemory(6)
    memory.record(4, 1)
    memory.record(4, 1)
    memory.record(4, 0)
    memory.record(1, 0)
    memory.record(5, 1)
    memory.record(5, 0)  # a tie is not "more buzzer than silent"
    patches, labels = memory.labels()
    np.testing.assert_array_equal(patches, [1, 4, 5])
    np.testing.assert_array_equal(labels, [0, 1, 0])
    np.testing.assert_array_equal(memory.n_presses([1, 4, 5]), [1, 3, 2])


def test_bad_patch_and_outcome_rejected():
    memory = VisuospatialMemory(3)
    with pytest.raises(ValueError, match="patch indices"):
        memory.record(3, 0)
    with pytest.raises(ValueError, match="outcome"):
        memory.record(0, 2)
    with pytest.raises(ValueError, match="n_patches"):
        VisuospatialMemory(0)
