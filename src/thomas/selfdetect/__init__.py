"""thomas.selfdetect: which tracked features are my body, and which joints move them; and which
image regions of a video are (``RegionSelfDetector``, ``segment_recording``).

>>> from thomas.selfdetect import SelfDetector, synthetic_recording
>>> from thomas.selfdetect import RegionSelfDetector, segment_recording
"""

from thomas.selfdetect.detector import TESTS, FeatureResult, Frame, LookSchedule, SelfDetector, make_test
from thomas.selfdetect.motion import RegionMotion
from thomas.selfdetect.regions import RegionResults, RegionSelfDetector
from thomas.selfdetect.schedule import EmpiricalGaps, RenewalLaw, ShiftedExponentialGaps, UniformGaps
from thomas.selfdetect.segmentation import Segmentation, segment_recording
from thomas.selfdetect.synthetic import SyntheticRecording, synthetic_recording
from thomas.selfdetect.synthetic_video import SyntheticVideo, synthetic_video
from thomas.selfdetect.variables import DelayBinning, MovementThreshold, frame_variables

__all__ = [
    "TESTS",
    "DelayBinning",
    "EmpiricalGaps",
    "FeatureResult",
    "Frame",
    "LookSchedule",
    "MovementThreshold",
    "RegionMotion",
    "RegionResults",
    "RegionSelfDetector",
    "RenewalLaw",
    "SelfDetector",
    "Segmentation",
    "ShiftedExponentialGaps",
    "SyntheticRecording",
    "SyntheticVideo",
    "UniformGaps",
    "frame_variables",
    "make_test",
    "segment_recording",
    "synthetic_recording",
    "synthetic_video",
]
