"""A stream keeps only the frames its test still reads: bounded memory, the same decisions.

Oracles: the same stream with forgetting switched off (every decision must be identical), the
batch fit of the whole recording, and the bound on the kept window from the refresh constants.
"""

import numpy as np
import pytest

from thomas.selfdetect import SelfDetector, synthetic_recording
from thomas.selfdetect.estimator import _GrowingGrid, frames_from_tables
from thomas.selfdetect.sequential import KEEP_MARGIN_S, REFRESH_WINDOW_S

FPS = 10.0


def _stream(recording, test="gap-permutation", **options):
    detector = SelfDetector(test=test, joints=False, estimate_delay=False, **options)
    kept = []
    for frame in frames_from_tables(recording.commands[["t"]], recording.tracks):
        detector.update(frame)
        kept.append(detector._stream.grid.frames.size)
    return detector, np.array(kept)


@pytest.fixture(scope="module")
def long_recording():
    return synthetic_recording(7, duration_s=420.0, fps=FPS, n_arm=2, n_hand=1, n_other_robot=1,
                               n_other_agent=1, n_static=1, n_drift=1, babbling="single")


@pytest.mark.parametrize("test", ["gap-permutation", "schedule-redraw"])
def test_forgetting_changes_no_decision_and_bounds_the_window(long_recording, monkeypatch, test):
    options = {"law": long_recording.law} if test == "schedule-redraw" else {}
    forgetting, kept = _stream(long_recording, test, **options)
    decided = forgetting.decided_at
    assert set(decided) >= {"arm0", "arm1", "hand0"}
    # the window: at most two refresh windows, a block and the margin (gaps of 5 commands here)
    times = np.unique(long_recording.commands["t"])
    longest_block = float(np.max(times[5:] - times[:-5]))
    bound = FPS * (2 * REFRESH_WINDOW_S + longest_block + KEEP_MARGIN_S + 2.0) + 1
    assert kept.max() <= bound
    assert kept[-1] < 0.75 * kept.size  # old frames were forgotten
    assert forgetting._stream.grid._frames.size <= 4 * bound  # and their space reused

    monkeypatch.setattr(_GrowingGrid, "drop_before", lambda self, t: None)
    keeping, kept_all = _stream(long_recording, test, **options)
    assert kept_all[-1] == kept_all.size
    assert keeping.decided_at == decided
    assert [r.to_dict() for r in keeping.status()] == [r.to_dict() for r in forgetting.status()]


def test_the_stream_decides_as_the_batch_fit(long_recording):
    stream, _ = _stream(long_recording)
    batch = SelfDetector(test="gap-permutation", joints=False, estimate_delay=False)
    batch.fit(long_recording.commands[["t"]], long_recording.tracks)
    assert {r.feature: r.decided_at_s for r in batch.results_ if r.self} == pytest.approx(stream.decided_at)
