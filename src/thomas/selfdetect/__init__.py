"""thomas.selfdetect: which tracked features are my body, and which joints move them; and which
image regions of a video are (``RegionSelfDetector``, ``segment_recording``).

>>> from thomas.selfdetect import SelfDetector, load_recording, synthetic_recording
>>> from thomas.selfdetect import RegionSelfDetector, segment_recording

Modules, one concept each: ``recording`` (the :class:`Recording` every source returns),
``schedule`` (babbling laws), ``variables`` (M and D), ``tests`` (the tests and their registry),
``procedure`` (a test running on one recording), ``looks`` (fixed-sample tests on a stream),
``sequential`` / ``gap_permutation`` (the betting tests), ``results``, ``estimator``
(:class:`SelfDetector`), ``validation``, ``joints``, ``delay``, ``synthetic``,
``ideal_observer``; the video modules ``motion``, ``regions``, ``segmentation``.
"""

from thomas.selfdetect.delay import efferent_afferent_delay
from thomas.selfdetect.estimator import Frame, SelfDetector
from thomas.selfdetect.looks import LookSchedule
from thomas.selfdetect.motion import RegionMotion
from thomas.selfdetect.recording import Recording, load_recording
from thomas.selfdetect.regions import RegionResults, RegionSelfDetector
from thomas.selfdetect.results import FeatureResult
from thomas.selfdetect.schedule import EmpiricalGaps, RenewalLaw, ShiftedExponentialGaps, UniformGaps
from thomas.selfdetect.segmentation import Segmentation, segment_recording
from thomas.selfdetect.synthetic import SyntheticRecording, synthetic_recording
from thomas.selfdetect.synthetic_video import SyntheticVideo, synthetic_video
from thomas.selfdetect.tests import (
    TESTS,
    CircularShiftTest,
    GapPermutationTest,
    ScheduleRedrawTest,
    SelfTest,
    make_test,
)
from thomas.selfdetect.variables import DelayBinning, FrameVariables, MovementThreshold, frame_variables

__all__ = [
    "TESTS",
    "CircularShiftTest",
    "DelayBinning",
    "EmpiricalGaps",
    "FeatureResult",
    "Frame",
    "FrameVariables",
    "GapPermutationTest",
    "LookSchedule",
    "MovementThreshold",
    "Recording",
    "RegionMotion",
    "RegionResults",
    "RegionSelfDetector",
    "RenewalLaw",
    "ScheduleRedrawTest",
    "SelfDetector",
    "SelfTest",
    "Segmentation",
    "ShiftedExponentialGaps",
    "SyntheticRecording",
    "SyntheticVideo",
    "UniformGaps",
    "efferent_afferent_delay",
    "frame_variables",
    "load_recording",
    "make_test",
    "segment_recording",
    "synthetic_recording",
    "synthetic_video",
]
