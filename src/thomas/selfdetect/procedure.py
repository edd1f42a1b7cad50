"""A self-detection test running on one recording: the interface every test gives the estimator.

A test (:mod:`thomas.selfdetect.tests`) is a recipe; :meth:`~thomas.selfdetect.tests.SelfTest.start`
turns it into a :class:`Procedure` for one recording, given the :class:`Setup` (level, movement
threshold, delay binning, ...). The estimator (:class:`thomas.selfdetect.estimator.SelfDetector`)
only ever calls the four methods below, in this order, for a batch fit and a stream alike:

``advance(features, frames_s, positions, command_times_s)``
    run whatever is due by the latest frame (a fixed-sample test: its looks; a sequential test:
    its blocks); the results when something ran;
``decided()``
    the features declared self so far, with when;
``decide(variables)``
    the decision on the whole recording (:class:`Decision`);
``evidence(variables, times_s)``
    nominal evidence over time (Fig. 4c).

and :meth:`Procedure.keep_from_s` tells a stream which old frames it may forget.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pandas as pd

from thomas.selfdetect.schedule import RenewalLaw
from thomas.selfdetect.variables import DelayBinning, FrameVariables, MovementThreshold

__all__ = ["Decision", "Procedure", "Setup"]


@dataclass(frozen=True)
class Setup:
    """What a test needs to know to run on one recording (the estimator's fitted settings).

    Attributes
    ----------
    alpha : float
        Error level.
    threshold : MovementThreshold
    binning : DelayBinning
    correction : str
        Correction across features of the fixed-sample tests
        (:data:`thomas.information.significance.CORRECTIONS`).
    looks : LookSchedule
        Looks of the fixed-sample tests' stream.
    min_frames : int
        Fewer frames with M and D defined: undecided.
    min_onsets : int
        Fewer movement onsets: p = 1 (fixed-sample tests).
    law : RenewalLaw or None
        The babbling law, when known.
    commands : pandas.DataFrame or None
        The whole commands table (a batch fit); ``None`` for a stream, which learns its commands
        as they come.
    command_times_s : ndarray or None
        The distinct command times of the whole recording (a batch fit); ``None`` for a stream.
    """

    alpha: float
    threshold: MovementThreshold
    binning: DelayBinning
    correction: str
    looks: object
    min_frames: int
    min_onsets: int
    law: RenewalLaw | None = None
    commands: pd.DataFrame | None = None
    command_times_s: np.ndarray | None = None

    @property
    def stream(self) -> bool:
        """True for a stream (commands not known in advance)."""
        return self.command_times_s is None


@dataclass(frozen=True)
class Decision:
    """A test's decision on a whole recording, per feature (arrays of shape (K,)).

    Attributes
    ----------
    mi_bits : ndarray
        Plug-in I(M; D), bits (NaN if untestable).
    p_value, q_value : ndarray
        p-value and its adjustment across features.
    is_self : ndarray of bool
    testable : ndarray of bool
        Enough frames to decide.
    """

    mi_bits: np.ndarray
    p_value: np.ndarray
    q_value: np.ndarray
    is_self: np.ndarray
    testable: np.ndarray


class Procedure(ABC):
    """One test running on one recording (module docstring)."""

    @abstractmethod
    def advance(self, features: tuple[str, ...], frames_s: np.ndarray, positions: np.ndarray,
                command_times_s: Sequence[float]) -> list | None:
        """Run what is due by the latest frame.

        Parameters
        ----------
        features : tuple of str, length K
        frames_s : ndarray, shape (N,)
            Frame times so far (or kept), seconds, increasing.
        positions : ndarray, shape (K, N, 2)
            Pixels, NaN where not seen.
        command_times_s : sequence of float, shape (C,)
            Distinct command times so far, seconds, increasing.

        Returns
        -------
        list of FeatureResult or None
            The results when a test ran (a look, a scored block), else ``None``.
        """

    @abstractmethod
    def decided(self) -> dict[str, tuple[float, int | None]]:
        """Feature -> (time it was declared self, s; distinct commands issued by then)."""

    @abstractmethod
    def decide(self, variables: FrameVariables) -> Decision:
        """The decision on the whole recording."""

    @abstractmethod
    def evidence(self, variables: FrameVariables, times_s: np.ndarray) -> pd.DataFrame:
        """Nominal evidence at the given times: columns ``t_s, feature, mi_bits, p_value``."""

    def keep_from_s(self, latest_s: float) -> float:
        """Earliest frame time (s) the procedure still reads; a stream may forget older frames."""
        return -math.inf

    @property
    def looks(self) -> list:
        """The looks taken (fixed-sample tests; empty for sequential ones)."""
        return []
