"""Fixed-sample tests on a stream: pre-set looks, alpha split between them.

A fixed-sample test (circular shift, transfer entropy, G, p*) gives one p-value per feature for
the frames it is shown. On a stream it is run at ``n_looks`` pre-set *looks*
(:class:`LookSchedule`, 40 and 80 s after the first frame by default), look ``k`` at level
``alpha / n_looks`` with the correction across features; a feature declared self at a look stays
self. The union of the look-wise discoveries has false discovery proportion at most the sum of
the look-wise ones, so the FDR of everything the stream ever declares is at most ``alpha``, and
with no self feature P(any false self) <= alpha, however long one watches. After the last look
no new decisions are made; the decision on the whole recording (:meth:`LookProcedure.decide`)
is the fixed-sample test at the full ``alpha``.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np
import pandas as pd

from thomas.information.significance import correct
from thomas.params import Integer, Real, check, refuse
from thomas.selfdetect.procedure import Decision, Procedure, Setup
from thomas.selfdetect.results import FeatureResult, feature_results
from thomas.selfdetect.variables import FrameVariables, variables_from_grid

__all__ = ["DEFAULT_FIRST_LOOK_S", "DEFAULT_LOOK_RATIO", "DEFAULT_N_LOOKS", "Look", "LookProcedure",
           "LookSchedule"]

DEFAULT_FIRST_LOOK_S = 40.0
"""Stream: seconds from the first frame to the first look."""
DEFAULT_LOOK_RATIO = 2.0
"""Stream: each look comes this many times later than the previous one."""
DEFAULT_N_LOOKS = 2
"""Stream: number of looks (alpha is split equally between them)."""
LOOK_TIME_SLACK_S = 1e-9
"""A frame this close before a look's time belongs to the look (float rounding of frame times)."""


@dataclass(frozen=True)
class Look:
    """One stream look: its time, frame count, level and per-feature evidence."""

    index: int
    n_frames: int
    t_s: float
    alpha: float
    features: tuple[str, ...]
    mi_bits: np.ndarray
    p_value: np.ndarray
    rejected: np.ndarray


@dataclass(frozen=True)
class LookSchedule:
    """Stream looks at geometric times with a Bonferroni split of alpha.

    Look ``k = 1 .. n_looks`` happens at the first frame at least ``first_s * ratio^(k-1)``
    seconds after the stream's first frame and tests at level ``alpha / n_looks``. After the last
    look no new decisions are made (the results stay as they were).

    Parameters
    ----------
    first_s : float
        Time of look 1 after the first frame, seconds (> 0).
    ratio : float
        Growth of the look time per look (> 1).
    n_looks : int
        Number of looks (>= 1). Defaults: 40 and 80 s (2 looks at ``alpha / 2``): with the
        declustered circular-shift p-values and M on a 0.1 s time scale, fewer, later looks
        decide sooner than many early ones (measured in ``docs/selfdetect.md``).
    """

    first_s: float = DEFAULT_FIRST_LOOK_S
    ratio: float = DEFAULT_LOOK_RATIO
    n_looks: int = DEFAULT_N_LOOKS

    def __post_init__(self) -> None:
        if isinstance(self.first_s, bool) or not isinstance(self.first_s, numbers.Real) or not self.first_s > 0:
            raise refuse("first_s", "a number > 0 (inf: no look)", self.first_s)
        check("ratio", self.ratio, Real(1.0, None, closed="neither"))
        check("n_looks", self.n_looks, Integer(1))

    def time(self, k: int) -> float:
        """Elapsed time of look ``k`` (1-based), seconds; ``inf`` after the last look."""
        return self.first_s * self.ratio ** (k - 1) if k <= self.n_looks else math.inf

    def alpha(self, k: int, alpha: float) -> float:
        """Level of look ``k``: ``alpha / n_looks`` (the levels sum to ``alpha``)."""
        return alpha / self.n_looks


class LookProcedure(Procedure):
    """A fixed-sample test (:class:`thomas.selfdetect.tests.IndependenceTest`) run at looks.

    Parameters
    ----------
    test : IndependenceTest
    setup : Setup
    """

    def __init__(self, test, setup: Setup) -> None:
        self.test = test
        self.setup = setup
        self._looks: list[Look] = []
        self._decided: dict[str, float] = {}

    @property
    def looks(self) -> list[Look]:
        return list(self._looks)

    def advance(self, features, frames_s, positions, command_times_s):
        """Take every look due by the latest frame, each on the frames up to its time (a batch
        fit replays the stream's looks; a stream takes one look when its frame comes)."""
        results = None
        schedule = self.setup.looks
        while frames_s.size:
            k = len(self._looks) + 1
            n = int(np.searchsorted(frames_s, frames_s[0] + schedule.time(k) - LOOK_TIME_SLACK_S))
            if n >= frames_s.size:
                break
            commands = np.asarray(command_times_s, dtype=np.float64)
            results = self._look(features, frames_s[: n + 1], positions[:, : n + 1],
                                 commands[commands <= frames_s[n]])
        return results

    def decided(self):
        return {name: (t, None) for name, t in self._decided.items()}

    def test_at(self, variables: FrameVariables, level: float) -> tuple[Decision, np.ndarray]:
        """The fixed-sample test at ``level``: the decision and the rejections (shape (K,))."""
        setup = self.setup
        testable = variables.n_frames >= setup.min_frames
        mi, p = self.test.p_values(variables, testable)
        testable = testable & np.isfinite(p)  # NaN: the test cannot run on this little data
        p = np.where(testable, p, 1.0)
        # a feature that (almost) never starts moving shows no evidence of being moved by me
        p = np.where(variables.onset_counts() < setup.min_onsets, 1.0, p)
        rejected, q = correct(p, setup.correction, level)
        rejected = rejected & testable
        return Decision(mi, p, q, rejected, testable), rejected

    def decide(self, variables):
        decision, _ = self.test_at(variables, float(self.setup.alpha))
        return decision

    def evidence(self, variables, times_s):
        """Each row: the prefix of the recording up to ``t_s`` tested at the full ``alpha``
        (nominal, not the stream's levels)."""
        frames_s = variables.frame_times
        rows = []
        for t in times_s:
            n = int(np.searchsorted(frames_s, t, side="right"))
            if n < 2:
                continue
            decision, _ = self.test_at(variables.head(n), float(self.setup.alpha))
            for k, name in enumerate(variables.features):
                if decision.testable[k]:
                    rows.append((float(frames_s[n - 1]), name, float(decision.mi_bits[k]),
                                 float(decision.p_value[k])))
        return pd.DataFrame(rows, columns=["t_s", "feature", "mi_bits", "p_value"])

    def _look(self, features, frames_s, positions, command_times):
        setup = self.setup
        order = np.argsort(np.asarray(features, dtype=object)) if features else np.zeros(0, np.int64)
        features = tuple(features[i] for i in order)
        positions = positions[order]
        k = len(self._looks) + 1
        level = setup.looks.alpha(k, float(setup.alpha))
        t_look = float(frames_s[-1])
        if command_times.size == 0:
            variables = None
            n = len(features)
            decision = Decision(np.full(n, np.nan), np.ones(n), np.ones(n), np.zeros(n, bool), np.zeros(n, bool))
            rejected = decision.is_self
        else:
            variables = variables_from_grid(features, frames_s, positions, command_times, setup.threshold,
                                            setup.binning)
            decision, rejected = self.test_at(variables, level)
            for name, hit in zip(features, rejected):
                if hit and name not in self._decided:
                    self._decided[name] = t_look
        self._looks.append(Look(k, len(frames_s), t_look, level, features, decision.mi_bits,
                                decision.p_value, rejected))
        if variables is None:
            return _undecided(features)
        stream_self = np.array([name in self._decided for name in features], dtype=bool)
        shown = Decision(decision.mi_bits, decision.p_value, decision.q_value, stream_self, decision.testable)
        return feature_results(variables, shown, self.decided())


def _undecided(features) -> list[FeatureResult]:
    """Results of a look taken before any command: nothing can be decided."""
    return [FeatureResult(f, "undecided", math.nan, 1.0, 1.0, 0, 0, None, None, None, math.nan) for f in features]
