"""The law a babbling robot draws its command times from: renewal processes.

A babbling robot issues motor commands at random times; the gaps between successive commands are
drawn independently from one distribution (a *renewal process*). The robot knows this law -- it is
its own babbling program -- and that knowledge makes the schedule-redraw tests of
:mod:`thomas.selfdetect.sequential` exact. A law here can

* draw a whole schedule (:meth:`RenewalLaw.draw`, for the synthetic recordings and the
  fixed-sample schedule-redraw test), and
* draw the *continuation* of a schedule given its past (:meth:`RenewalLaw.continuations`): the
  command times in ``[start_s, end_s)`` given that the last command before ``start_s`` came at
  ``last_s``. For a renewal process the past enters only through the time elapsed since the last
  command, and the next gap is the remaining part of a gap known to be longer than that
  (:meth:`RenewalLaw.sample_residual`).

Laws:

``UniformGaps(min_s, max_s)``
    gaps uniform on ``[min_s, max_s]`` -- the simulated world's babbling
    (:func:`thomas.sim.babbling.draw_command_times`, 0.8-2.5 s).

Every generator of babbling recordings draws its schedule from one of these
(:meth:`RenewalLaw.draw`) and stores the law with the recording
(:class:`thomas.selfdetect.recording.Recording`).
``ShiftedExponentialGaps(min_s, mean_wait_s)``
    a refractory minimum plus an exponential wait -- the synthetic recordings'
    (their default, ``ShiftedExponentialGaps(0.5, 1.0)``).
``EmpiricalGaps(gaps_s)``
    gaps resampled from observed ones: a stand-in when the law is not known (an assumption, not
    the robot's knowledge; the tests built on it are then approximate).

**A law the recording contradicts is refused** (:meth:`RenewalLaw.check_gaps`). A test that
re-draws the schedule from a wrong law compares the real schedule with schedules unlike it and
calls everything "self". Two checks, both before any work:

* *support*: a gap between distinct command times shorter than ``min_gap_s - tolerance`` or longer
  than ``max_gap_s + tolerance`` cannot come from the law (``tolerance``: clock jitter, by default
  :data:`GAP_TOLERANCE_S` or one frame interval, whichever is larger, since robots stamp commands
  at frame times);
* *fit*: a Kolmogorov-Smirnov test of the gaps against the law, with the law's CDF widened by the
  tolerance on both sides (``D = max_g max(F_n(g) - F(g + tol), F(g - tol) - F_n(g-))``, which
  under the law with jitter at most ``tol`` is never larger than the plain KS statistic), refused
  at :data:`LAW_REFUSAL_LEVEL` (a right law is refused once in a million recordings). It catches a
  law whose support covers the gaps but which could not have drawn them
  (``shifted-exponential:0.01,0.01`` against gaps of 1-2 s).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from scipy.stats import kstwo

from thomas.errors import InputError
from thomas.params import Real, check

__all__ = [
    "MAX_CONTINUATION_COMMANDS",
    "RenewalLaw",
    "UniformGaps",
    "ShiftedExponentialGaps",
    "EmpiricalGaps",
    "LAW_FORMS",
    "GAP_TOLERANCE_S",
    "LAW_REFUSAL_LEVEL",
    "clock_tolerance_s",
    "parse_law",
]

MAX_CONTINUATION_COMMANDS = 256
"""At most this many commands are drawn per continuation window (a guard against tiny gaps)."""
GAP_TOLERANCE_S = 0.05
"""Clock jitter allowed on an observed command gap, seconds (at least; see :meth:`RenewalLaw.check_gaps`)."""
LAW_REFUSAL_LEVEL = 1e-6
"""A law is refused when the widened KS test of the recording's gaps against it has p below this."""


class RenewalLaw(ABC):
    """Command times with independent, identically distributed gaps (seconds)."""

    @property
    @abstractmethod
    def min_gap_s(self) -> float:
        """Smallest possible gap, seconds (> 0)."""

    @property
    def max_gap_s(self) -> float:
        """Largest possible gap, seconds (``inf`` when unbounded)."""
        return math.inf

    def cdf(self, gaps_s: np.ndarray) -> np.ndarray:
        """``P(G <= g)`` for each gap ``g`` (seconds); ``None`` when the law has no closed form."""
        return None

    def check_gaps(self, command_times_s, *, tolerance_s: float = GAP_TOLERANCE_S, option: str = "law") -> None:
        """Refuse this law if the recording's command gaps contradict it (module docstring).

        Parameters
        ----------
        command_times_s : array_like, shape (C,)
            Command times of the recording, seconds (repeats, e.g. one row per joint, count once).
        tolerance_s : float
            Clock jitter allowed on each gap, seconds (>= 0).
        option : str
            The option named in the error (``"--law"`` on the command line).

        Raises
        ------
        InputError
            A gap outside the law's support (widened by ``tolerance_s``), or gaps the law could
            not have drawn (widened KS p-value below :data:`LAW_REFUSAL_LEVEL`).
        """
        times = np.unique(np.asarray(command_times_s, dtype=np.float64))
        if times.size < 2:
            return
        gaps = np.diff(times)
        low, high = self.min_gap_s - tolerance_s, self.max_gap_s + tolerance_s
        outside = (gaps < low) | (gaps > high)
        if outside.any():
            i = int(np.flatnonzero(outside)[0])
            raise InputError(
                f"the recording has a command gap of {gaps[i]:.6g} s (t = {times[i]:.6g} to {times[i + 1]:.6g} s), "
                f"outside this law's gaps [{self.min_gap_s:g}, {self.max_gap_s:g}] s (clock tolerance "
                f"{tolerance_s:g} s): the robot did not babble by {self.describe()}",
                option=option,
            )
        ordered = np.sort(gaps)
        upper = self.cdf(ordered + tolerance_s)
        if upper is None:
            return
        lower = self.cdf(ordered - tolerance_s)
        n = ordered.size
        # empirical CDF just after and just before each sorted gap
        after = np.arange(1, n + 1) / n
        before = np.arange(n) / n
        distance = float(max(0.0, np.max(after - upper), np.max(lower - before)))
        p = float(kstwo.sf(distance, n)) if distance > 0 else 1.0
        if p < LAW_REFUSAL_LEVEL:
            raise InputError(
                f"the recording's {n} command gaps (median {np.median(gaps):.3g} s, {ordered[0]:.3g} to "
                f"{ordered[-1]:.3g} s) do not fit {self.describe()} (Kolmogorov-Smirnov p = {p:.2g} with "
                f"{tolerance_s:g} s clock tolerance): give the law the robot babbled by",
                option=option,
            )

    def describe(self) -> str:
        """The law in the text form of :func:`parse_law` (or its repr)."""
        return repr(self)

    @abstractmethod
    def sample_gaps(self, size, rng: np.random.Generator) -> np.ndarray:
        """Independent gaps, seconds, array of shape ``size``."""

    @abstractmethod
    def sample_residual(self, elapsed_s: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Time until the next command given ``elapsed_s`` seconds since the last one.

        Parameters
        ----------
        elapsed_s : ndarray, shape (n,)
            Time since the last command, seconds (>= 0), with no command since.

        Returns
        -------
        ndarray, shape (n,)
            ``G - elapsed_s`` for a gap ``G`` drawn given ``G > elapsed_s``, seconds (>= 0).
        """

    @property
    @abstractmethod
    def mean_gap_s(self) -> float:
        """Mean gap, seconds."""

    def draw(self, duration_s: float, rng: np.random.Generator, *, random_phase: bool = False) -> np.ndarray:
        """A whole schedule in ``[0, duration_s)``, seconds, increasing.

        Parameters
        ----------
        duration_s : float
            Length of the schedule, seconds.
        rng : numpy.random.Generator
        random_phase : bool
            ``False`` (default): the first command comes one gap after 0 (a robot that starts
            babbling at 0). ``True``: 0 falls uniformly inside the first gap, as if the process
            had started long before (the synthetic recordings' scenes, whose other robots are
            already babbling).

        Notes
        -----
        Gaps are drawn in chunks (``ceil(duration / min_gap) + 2`` gaps; with a random phase
        ``ceil(2 duration / mean_gap + 10)``, the phase drawn after the first chunk): the chunk
        sizes fix which draws of ``rng`` a seed gives, so they are part of the recordings'
        reproducibility and stay as they are.
        """
        if random_phase:
            chunk = int(np.ceil(duration_s / self.mean_gap_s * 2 + 10))
            gaps = self.sample_gaps(chunk, rng)
            times = np.cumsum(gaps) - rng.uniform(0.0, gaps[0])
            while times[-1] < duration_s:
                times = np.concatenate([times, times[-1] + np.cumsum(self.sample_gaps(chunk, rng))])
            return times[(times >= 0.0) & (times < duration_s)]
        pieces: list[np.ndarray] = []
        t = 0.0
        chunk = int(np.ceil(duration_s / max(self.min_gap_s, 1e-3))) + 2
        chunk = min(chunk, 100_000)
        while t < duration_s:
            more = t + np.cumsum(self.sample_gaps(chunk, rng))
            pieces.append(more)
            t = float(more[-1])
        out = np.concatenate(pieces) if pieces else np.zeros(0)
        return out[(out > 0.0) & (out < duration_s)]

    def continuations(
        self, last_s: float, start_s: float, end_s: float, n: int, rng: np.random.Generator
    ) -> np.ndarray:
        """``n`` independent draws of the command times in ``[start_s, end_s)`` given the past.

        Parameters
        ----------
        last_s : float
            Time of the last command before ``start_s``, seconds.
        start_s, end_s : float
            The window, seconds (``last_s <= start_s < end_s``).
        n : int
            Number of draws.
        rng : numpy.random.Generator

        Returns
        -------
        ndarray, shape (n, J)
            Command times of each draw in increasing order, padded with ``inf``.
        """
        span = end_s - start_s
        width = int(min(np.ceil(span / self.min_gap_s) + 1, MAX_CONTINUATION_COMMANDS))
        first = start_s + self.sample_residual(np.full(n, start_s - last_s), rng)
        if width > 1:
            later = first[:, None] + np.cumsum(self.sample_gaps((n, width - 1), rng), axis=1)
            times = np.concatenate([first[:, None], later], axis=1)
        else:
            times = first[:, None]
        return np.where(times < end_s, times, np.inf)


def clock_tolerance_s(frames_s: np.ndarray) -> float:
    """Clock jitter allowed on a command gap, seconds: :data:`GAP_TOLERANCE_S` or the median frame
    interval of ``frames_s`` (robots stamp commands at frame times), whichever is larger."""
    frames = np.unique(np.asarray(frames_s, dtype=np.float64))
    if frames.size < 2:
        return GAP_TOLERANCE_S
    return max(GAP_TOLERANCE_S, float(np.median(np.diff(frames))))


_GAP = Real(0.0, None, closed="neither")
"""A gap parameter: a positive, finite number of seconds."""


@dataclass(frozen=True)
class UniformGaps(RenewalLaw):
    """Gaps uniform on ``[min_s, max_s]`` seconds.

    Parameters
    ----------
    min_s, max_s : float
        ``0 < min_s <= max_s``, seconds.
    """

    min_s: float = 0.8
    max_s: float = 2.5

    def __post_init__(self) -> None:
        object.__setattr__(self, "min_s", check("min_s", self.min_s, _GAP))
        object.__setattr__(self, "max_s", check("max_s", self.max_s, _GAP))
        if self.max_s < self.min_s:
            raise InputError(f"need min_s <= max_s, got {self.min_s} > {self.max_s}")

    @property
    def min_gap_s(self) -> float:
        return self.min_s

    @property
    def max_gap_s(self) -> float:
        return self.max_s

    @property
    def mean_gap_s(self) -> float:
        return 0.5 * (self.min_s + self.max_s)

    def cdf(self, gaps_s):
        gaps = np.asarray(gaps_s, dtype=np.float64)
        if self.max_s == self.min_s:
            return (gaps >= self.min_s).astype(np.float64)
        return np.clip((gaps - self.min_s) / (self.max_s - self.min_s), 0.0, 1.0)

    def describe(self) -> str:
        return f"uniform:{self.min_s:g},{self.max_s:g}"

    def sample_gaps(self, size, rng):
        return rng.uniform(self.min_s, self.max_s, size=size)

    def sample_residual(self, elapsed_s, rng):
        elapsed = np.asarray(elapsed_s, dtype=np.float64)
        low = np.minimum(np.maximum(elapsed, self.min_s), self.max_s)
        # G | G > e is uniform on [max(e, min), max]; past max_s a command is overdue: at once
        return np.maximum(rng.uniform(low, self.max_s) - elapsed, 0.0)


@dataclass(frozen=True)
class ShiftedExponentialGaps(RenewalLaw):
    """Gaps ``min_s + Exp(mean_wait_s)`` seconds (memoryless after the refractory minimum).

    Parameters
    ----------
    min_s : float
        Refractory minimum, seconds (> 0).
    mean_wait_s : float
        Mean of the exponential part, seconds (> 0).
    """

    min_s: float = 0.5
    mean_wait_s: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "min_s", check("min_s", self.min_s, _GAP))
        object.__setattr__(self, "mean_wait_s", check("mean_wait_s", self.mean_wait_s, _GAP))

    @property
    def min_gap_s(self) -> float:
        return self.min_s

    @property
    def mean_gap_s(self) -> float:
        return self.min_s + self.mean_wait_s

    def cdf(self, gaps_s):
        gaps = np.asarray(gaps_s, dtype=np.float64)
        return -np.expm1(-np.maximum(gaps - self.min_s, 0.0) / self.mean_wait_s)

    def describe(self) -> str:
        return f"shifted-exponential:{self.min_s:g},{self.mean_wait_s:g}"

    def sample_gaps(self, size, rng):
        return self.min_s + rng.exponential(self.mean_wait_s, size=size)

    def sample_residual(self, elapsed_s, rng):
        elapsed = np.asarray(elapsed_s, dtype=np.float64)
        return np.maximum(self.min_s - elapsed, 0.0) + rng.exponential(self.mean_wait_s, size=elapsed.shape)


@dataclass(frozen=True)
class EmpiricalGaps(RenewalLaw):
    """Gaps resampled from observed ones (an assumed law, see the module docstring).

    Parameters
    ----------
    gaps_s : tuple of float
        Observed gaps, seconds (at least one, all > 0).
    """

    gaps_s: tuple[float, ...]

    def __post_init__(self) -> None:
        gaps = np.asarray(self.gaps_s, dtype=np.float64)
        if gaps.size == 0 or not np.all(np.isfinite(gaps)) or np.any(gaps <= 0):
            raise InputError("an empirical gap law needs at least one positive, finite gap")
        object.__setattr__(self, "gaps_s", tuple(np.sort(gaps).tolist()))

    @classmethod
    def from_times(cls, command_times_s: np.ndarray) -> "EmpiricalGaps":
        """The law of the gaps between the given command times (at least 2 distinct)."""
        times = np.unique(np.asarray(command_times_s, dtype=np.float64))
        if times.size < 2:
            raise InputError("an empirical gap law needs at least 2 distinct command times")
        return cls(tuple(np.diff(times).tolist()))

    @property
    def min_gap_s(self) -> float:
        return max(self.gaps_s[0], 1e-3)

    @property
    def max_gap_s(self) -> float:
        return self.gaps_s[-1]

    @property
    def mean_gap_s(self) -> float:
        return float(np.mean(self.gaps_s))

    def describe(self) -> str:
        return f"the empirical law of {len(self.gaps_s)} gaps"

    def sample_gaps(self, size, rng):
        return rng.choice(np.asarray(self.gaps_s), size=size, replace=True)

    def sample_residual(self, elapsed_s, rng):
        gaps = np.asarray(self.gaps_s)
        elapsed = np.asarray(elapsed_s, dtype=np.float64)
        # gaps longer than e: the upper part of the sorted gaps, drawn uniformly
        first_longer = np.searchsorted(gaps, elapsed, side="right")
        available = gaps.size - first_longer
        pick = first_longer + np.floor(rng.random(elapsed.shape) * np.maximum(available, 1)).astype(np.int64)
        pick = np.minimum(pick, gaps.size - 1)
        residual = gaps[pick] - elapsed
        # longer than every gap seen: the next command is overdue, it comes at once
        return np.where(available > 0, residual, 0.0)


LAW_FORMS = ("uniform:MIN,MAX", "shifted-exponential:MIN,MEAN_WAIT")
"""Text forms accepted by :func:`parse_law` (seconds)."""


def parse_law(text: str, *, option: str = "law") -> RenewalLaw:
    """A law from text: ``uniform:0.8,2.5`` or ``shifted-exponential:0.5,1.0`` (seconds).

    Parameters
    ----------
    text : str
    option : str
        The option named in the error (``"--law"`` on the command line).

    Raises
    ------
    InputError
        For any other text or out-of-range numbers (the message shows the accepted forms).
    """
    kind, _, values = str(text).partition(":")
    laws = {"uniform": UniformGaps, "shifted-exponential": ShiftedExponentialGaps}
    try:
        numbers = [float(v) for v in values.split(",")]
    except ValueError:
        numbers = []
    if kind not in laws or len(numbers) != 2:
        raise InputError(f"bad schedule law {text!r}; use one of {', '.join(LAW_FORMS)}", option=option)
    try:
        return laws[kind](*numbers)
    except InputError as error:
        raise InputError(f"bad schedule law {text!r}: {error.message}", option=option) from None
