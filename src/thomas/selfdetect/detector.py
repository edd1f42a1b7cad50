"""Former home of the self-detection estimator, now split by concept: the names below are
re-exported from :mod:`thomas.selfdetect.estimator`, :mod:`~thomas.selfdetect.tests`,
:mod:`~thomas.selfdetect.looks` and :mod:`~thomas.selfdetect.results`."""

from thomas.selfdetect.estimator import Frame, SelfDetector, frames_from_tables
from thomas.selfdetect.looks import Look, LookSchedule
from thomas.selfdetect.results import FeatureResult
from thomas.selfdetect.tests import (
    TESTS,
    CircularShiftTest,
    GapPermutationTest,
    GTest,
    IndependenceTest,
    PStarTest,
    ScheduleRedrawTest,
    TransferEntropyTest,
    make_test,
)

__all__ = ["TESTS", "CircularShiftTest", "FeatureResult", "Frame", "GTest", "GapPermutationTest",
           "IndependenceTest", "Look", "LookSchedule", "PStarTest", "ScheduleRedrawTest", "SelfDetector",
           "TransferEntropyTest", "frames_from_tables", "make_test"]
