"""The ideal observer of the synthetic generator (the limit of self-detection speed).

Oracles: the first crossing of a sum of constant log likelihood ratios (ceil of threshold over
the step), a mixture evaluated by a plain loop, the generator's ground truth, and an upper bound
on the evidence one command can carry.
"""

import math

import numpy as np
import pytest

from thomas.errors import InputError
from thomas.selfdetect import synthetic_recording
from thomas.selfdetect.ideal_observer import ideal_decisions, movement_threshold_px, sprt_crossing


@pytest.mark.parametrize("step, threshold", [(0.7, 5.0), (1.0, 3.0), (0.3, 6.2)])
def test_one_hypothesis_crosses_after_ceil_threshold_over_step(step, threshold):
    log_lr = np.full((100, 1), step)
    assert sprt_crossing(log_lr, threshold) == math.ceil(threshold / step - 1e-12) - 1


def test_a_mixture_crosses_where_a_plain_loop_says():
    rng = np.random.default_rng(3)
    log_lr = rng.normal(0.2, 1.0, size=(200, 4))
    threshold = math.log(14 / 0.05)
    sums, expected = [0.0] * 4, None
    for i, row in enumerate(log_lr):
        sums = [s + v for s, v in zip(sums, row)]
        if math.log(sum(math.exp(s) for s in sums) / 4) >= threshold:
            expected = i
            break
    assert expected is not None
    assert sprt_crossing(log_lr, threshold) == expected


def test_no_crossing_and_bad_shapes():
    assert sprt_crossing(np.full((50, 2), -0.1), 1.0) is None
    assert sprt_crossing(np.zeros((0, 2)), 1.0) is None
    with pytest.raises(InputError):
        sprt_crossing(np.zeros(5), 1.0)


def test_threshold_is_five_sd_of_a_jittered_difference():
    assert movement_threshold_px(1.0) == pytest.approx(5 * math.sqrt(2))
    assert movement_threshold_px(0.0) == 0.5


@pytest.mark.parametrize("babbling", ["single", "all"])
def test_it_declares_the_self_features_and_only_them(babbling):
    recording = synthetic_recording(4, duration_s=90.0, n_arm=5, babbling=babbling)
    decisions = ideal_decisions(recording).set_index("feature")
    assert decisions["declared"].to_dict() == recording.is_self
    # one command (a response and a rest window) carries at most the largest log ratio of
    # each window for any hypothesis, and a mixture never exceeds its best hypothesis: at
    # least threshold / (that sum) commands are needed
    threshold = math.log(len(decisions) / 0.05)
    for name, row in decisions[decisions["declared"]].iterrows():
        p0, p1, q1 = row["p0"], row["p1"], row["q1"]
        best = max(math.log(p1 / p0), math.log((1 - p1) / (1 - p0)), math.log(q1 / p0),
                   math.log((1 - q1) / (1 - p0)), 0.0)
        best += max(math.log(q1 / p0), math.log((1 - q1) / (1 - p0)), 0.0)
        assert row["deciding_command"] >= threshold / best - 1
        assert row["n_commands_at_decision"] >= row["deciding_command"]
        assert row["decided_at_s"] <= recording.duration_s


def test_bad_input():
    recording = synthetic_recording(0, duration_s=30.0)
    with pytest.raises(InputError, match="alpha"):
        ideal_decisions(recording, alpha=1.5)
    with pytest.raises(InputError, match="no self feature"):
        ideal_decisions(synthetic_recording(0, duration_s=30.0, n_arm=0, n_hand=0))
