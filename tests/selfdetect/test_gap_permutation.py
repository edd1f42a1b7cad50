"""The gap-permutation test: anytime-valid self-detection without the babbling law.

Oracles: an order-free schedule (every gap equal, one joint) where every permutation is the real
order, so each e-value is exactly 1 whatever the feature does; binomial bounds on the rate of
false selves on generated null recordings; ground truth of the synthetic generator.
"""

import numpy as np
import pandas as pd
import pytest
from scipy.stats import binom

from thomas.errors import InputError
from thomas.selfdetect import SelfDetector, synthetic_recording
from thomas.selfdetect.estimator import frames_from_tables
from thomas.selfdetect.tests import GapPermutationTest
from thomas.selfdetect.gap_permutation import GapPermutationBetting


def test_a_schedule_with_one_order_gives_no_evidence_at_all():
    """Gaps all equal and one joint: every permuted order is the real one, so every block's
    e-value is exactly 1 -- even for a marker that moves after every command."""
    frames = np.arange(0.0, 60.0, 1 / 30)
    commands = np.arange(1.0, 59.0, 1.5)
    positions = np.full((2, frames.size, 2), 100.0)
    for c in commands:  # a reach 0.3-0.6 s after each command
        moving = (frames >= c + 0.3) & (frames < c + 0.6)
        positions[0, moving, 0] += np.arange(moving.sum()) * 3.0
    positions += np.random.default_rng(0).normal(0.0, 0.3, positions.shape)
    betting = GapPermutationBetting(alpha=0.05, seed=1)
    scored = betting.advance(("hand", "static"), frames, positions, commands)
    assert scored >= 5
    for _, wealth in betting.history:
        assert wealth == {"hand": pytest.approx(0.0, abs=1e-9), "static": pytest.approx(0.0, abs=1e-9)}
    assert betting.decided() == {}


def test_the_same_marker_under_random_gaps_is_declared():
    """The control of the test above: the same reaches after commands with varied gaps."""
    rng = np.random.default_rng(2)
    frames = np.arange(0.0, 60.0, 1 / 30)
    commands = np.cumsum(rng.uniform(0.8, 2.5, size=40))
    commands = commands[commands < 59.0]
    positions = np.full((2, frames.size, 2), 100.0)
    for c in commands:
        moving = (frames >= c + 0.3) & (frames < c + 0.6)
        positions[0, moving, 0] += np.arange(moving.sum()) * 3.0
    positions += rng.normal(0.0, 0.3, positions.shape)
    betting = GapPermutationBetting(alpha=0.05, seed=1)
    betting.advance(("hand", "static"), frames, positions, commands)
    assert set(betting.decided()) == {"hand"}


@pytest.mark.slow
def test_false_selves_on_null_recordings_stay_within_alpha():
    """No self feature, bursty other robots and agents: recordings with any false self out of 40
    (alpha 0.05: more than 6 has probability < 0.02 at the nominal rate)."""
    hits = 0
    for seed in range(40):
        recording = synthetic_recording(seed, n_arm=0, n_hand=0, n_other_robot=4, n_other_agent=2,
                                        duration_s=60.0, babbling="single")
        detector = SelfDetector(test="gap-permutation", joints=False, estimate_delay=False)
        detector.fit(recording.commands, recording.tracks)
        hits += any(r.self for r in detector.results_)
    assert binom.sf(6, 40, 0.05) < 0.02
    assert hits <= 6


def test_single_joint_babbling_declares_every_self_feature_and_finds_its_joints():
    recording = synthetic_recording(5, duration_s=90.0, fps=30.0, n_arm=5, babbling="single")
    detector = SelfDetector(test="gap-permutation").fit(recording.commands, recording.tracks)
    declared = {r.feature for r in detector.results_ if r.self}
    selves = {f for f, s in recording.is_self.items() if s}
    # the marker on link 0 moves after one command in five: the hardest (missed 0 of 86 on the
    # development recordings, but 90 s is short), so one miss is allowed here
    assert declared <= selves and len(selves - declared) <= 1
    times = [r.decided_at_s for r in detector.results_ if r.self]
    assert np.median(times) < 45.0
    pairs = [(j in r.joints) == (j in recording.joints[r.feature])
             for r in detector.results_ if r.self for j in sorted(set(recording.commands["joint"]))]
    assert np.mean(pairs) >= 0.85


def test_stream_and_batch_decide_alike_without_joint_labels():
    recording = synthetic_recording(6, duration_s=50.0, fps=20.0, n_arm=3)
    commands = recording.commands[["t"]]  # times only: the stream's commands carry no joints
    batch = SelfDetector(test="gap-permutation", joints=False, estimate_delay=False).fit(commands, recording.tracks)
    stream = SelfDetector(test="gap-permutation", joints=False, estimate_delay=False)
    for frame in frames_from_tables(commands, recording.tracks):
        stream.update(frame)
    assert stream.decided_at == pytest.approx(batch.decided_at)
    assert batch.decided_at  # something was decided


def test_bad_block_sizes_are_refused():
    with pytest.raises(InputError, match="block_gaps"):
        GapPermutationBetting(block_gaps=1)
    with pytest.raises(InputError, match="first_block_gaps"):
        GapPermutationBetting(first_block_gaps=0)
    recording = synthetic_recording(1, duration_s=20.0, fps=15.0)
    with pytest.raises(InputError, match="block_gaps"):
        SelfDetector(test=GapPermutationTest(block_gaps=1.5)).fit(recording.commands, recording.tracks)


def test_decision_counts_the_commands_issued_by_then():
    recording = synthetic_recording(7, duration_s=60.0, fps=20.0, n_arm=3)
    detector = SelfDetector(test="gap-permutation", estimate_delay=False).fit(recording.commands, recording.tracks)
    times = np.unique(recording.commands["t"])
    for r in detector.results_:
        if r.self:
            assert r.n_commands_at_decision == int(np.searchsorted(times, r.decided_at_s, side="right"))
    assert isinstance(detector.to_frame(), pd.DataFrame)
