"""The error level of the video detector and the ideal observer is checked as every other alpha:
``alpha: must be a finite number in (0, 1), got ...`` (:data:`thomas.params.LEVEL`)."""

from __future__ import annotations

import pytest

from thomas.errors import InputError
from thomas.selfdetect.ideal_observer import ideal_decisions
from thomas.selfdetect.regions import RegionSelfDetector


@pytest.mark.parametrize("alpha, shown", [(0, "0"), (1.0, "1.0"), (-0.5, "-0.5"), (float("nan"), "nan"),
                                          ("0.1", "'0.1'")])
def test_a_level_outside_0_1_is_refused_in_the_one_message_shape(alpha, shown):
    expected = f"alpha: must be a finite number in (0, 1), got {shown}"
    with pytest.raises(InputError) as region:
        RegionSelfDetector(alpha=alpha)
    assert str(region.value) == expected
    with pytest.raises(InputError) as ideal:
        ideal_decisions(None, alpha=alpha)  # refused before the recording is read
    assert str(ideal.value) == expected


def test_a_level_inside_is_kept():
    assert RegionSelfDetector(alpha=0.2).alpha == 0.2
