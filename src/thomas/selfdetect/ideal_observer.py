"""The limit of self-detection speed: an ideal observer that knows the synthetic generator.

:mod:`thomas.selfdetect.synthetic` moves a self marker by a reach that starts one
efferent-afferent delay after each command that sets one of the joints carrying it (joints
``0..k`` for the marker on link ``k``, every joint for the hand), lasts 0.25-0.6 s, and leaves the
marker still until the next such command. An observer that knows the delay, the reach timing and
the movement statistics can test each feature by a **sequential probability-ratio test** (Wald)
on two windows per command ``c`` (each :data:`WINDOW_S` long, on the known delay ``d``):

* the *response* window from ``c + d + RESPONSE_START_S``: under "self, carried by joints
  ``0..k``" the feature moves there with probability ``p1`` if ``c`` (or the command before,
  when its reach can still run) set one of those joints, otherwise with ``q1``;
* the *rest* window from ``c + d + REST_START_S`` (only when the next command comes later than
  that window needs): under "self" the reach is over, the feature moves with ``q1``;

and under "not self" the feature moves in any window of that length with its own base rate
``p0``, whatever the commands. "Moved" = some visible position in the window is farther than
:func:`movement_threshold_px` from the window's first one (the generator's jitter is known).
The composite "self" is a uniform mixture over the generator's ``J`` carrying sets
``{0..k}``; the feature is declared when ``log(mean_k LR_k) >= log(m / alpha)`` (``m``
features), the same threshold as the test martingales of :mod:`thomas.selfdetect.gap_permutation`.
A declaration is timed at the end of the window that crossed.

The parameters are an oracle's: ``p1`` and ``q1`` are the rates measured on the recording's own
self features with their true joints, ``p0`` the feature's rate over windows at every 0.1 s of the
whole recording. So the observer uses knowledge no real analysis has (the delay, the reach
timing, the movement rates, the chain of joints); its decision times are a lower bound to
compare with, not a usable test. Only the events "moved in a window" enter, not the trajectories:
an observer of the full likelihood could be faster still, so the bound is conservative for the
ratio thomas / ideal only in that sense.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from thomas.errors import InputError
from thomas.params import LEVEL, check

__all__ = [
    "REACH_END_S",
    "RESPONSE_START_S",
    "REST_START_S",
    "WINDOW_S",
    "IdealObservations",
    "ideal_decisions",
    "movement_threshold_px",
    "sprt_crossing",
]

WINDOW_S = 0.25
"""Length of a response or rest window, seconds (the fastest of 0.1-0.4 s on development seeds)."""
RESPONSE_START_S = 0.05
"""Start of the response window after command + delay, seconds."""
REACH_END_S = 0.7
"""After command + delay + this every reach of the generator is over (0.6 s + 3 s.d. of the
delay's jitter), seconds."""
REST_START_S = REACH_END_S
"""Start of the rest window after command + delay, seconds."""
RATE_CLIP = 0.005
"""Rates are kept in ``[RATE_CLIP, 1 - RATE_CLIP]`` (one window never decides alone)."""
NULL_GRID_S = 0.1
"""Spacing of the windows that measure a feature's base rate ``p0``, seconds."""


def movement_threshold_px(jitter_px: float) -> float:
    """Distance a feature must move within a window to count as moved, pixels.

    Five standard deviations of the difference of two jittered positions
    (``5 sqrt 2 jitter``), at least 0.5 px.
    """
    return max(0.5, 5.0 * math.sqrt(2.0) * float(jitter_px))


def sprt_crossing(log_lr: np.ndarray, threshold: float) -> int | None:
    """First observation at which a mixture of likelihood ratios reaches ``exp(threshold)``.

    Parameters
    ----------
    log_lr : ndarray, shape (n_observations, n_hypotheses)
        Log likelihood ratio (self hypothesis ``k`` against not-self) of each observation.
    threshold : float
        Natural-log threshold, e.g. ``log(m / alpha)``.

    Returns
    -------
    int or None
        Index of the first observation after which ``log mean_k prod LR_k >= threshold``.
    """
    log_lr = np.asarray(log_lr, dtype=np.float64)
    if log_lr.ndim != 2:
        raise InputError(f"log_lr must be 2-d (observations, hypotheses), got shape {log_lr.shape}")
    if log_lr.shape[0] == 0:
        return None
    cumulative = np.cumsum(log_lr, axis=0)
    top = cumulative.max(axis=1, keepdims=True)
    mixture = top[:, 0] + np.log(np.exp(cumulative - top).mean(axis=1))
    crossed = np.flatnonzero(mixture >= threshold)
    return int(crossed[0]) if crossed.size else None


class IdealObservations:
    """Window events of every feature of a synthetic recording (module docstring).

    Parameters
    ----------
    recording : SyntheticRecording

    Attributes
    ----------
    features : list of str
    command_times_s : ndarray, shape (C,)
        Distinct command times, seconds.
    sets : ndarray of bool, shape (C, J)
        Which joints each command set (joints ``j0 .. j{J-1}``).
    response, rest : ndarray of float, shape (K, C)
        1 moved, 0 still, NaN not observed (fewer than two visible frames, or no rest window).
    response_end_s, rest_end_s : ndarray, shape (C,)
        When each window's event is known, seconds.
    base_rate : ndarray, shape (K,)
        ``p0``: each feature's rate of "moved" over windows every :data:`NULL_GRID_S`.
    """

    def __init__(self, recording) -> None:
        commands = recording.commands
        times = np.unique(commands["t"].to_numpy(dtype=np.float64))
        n_joints = int(commands["joint"].str.slice(1).astype(int).max()) + 1
        sets = np.zeros((times.size, n_joints), dtype=bool)
        rows = np.searchsorted(times, commands["t"].to_numpy(dtype=np.float64))
        sets[rows, commands["joint"].str.slice(1).astype(int).to_numpy()] = True
        self.command_times_s, self.sets = times, sets
        self.delay_s = float(recording.delay_s)
        self.threshold_px = movement_threshold_px(recording.jitter_px)
        tracks = recording.tracks
        self.features = list(recording.truth)
        self.frames_s = np.unique(tracks["t"].to_numpy(dtype=np.float64))
        positions = np.full((len(self.features), self.frames_s.size, 2), np.nan)
        index = {name: k for k, name in enumerate(self.features)}
        k = tracks["feature"].map(index).to_numpy()
        n = np.searchsorted(self.frames_s, tracks["t"].to_numpy(dtype=np.float64))
        positions[k, n] = tracks[["x", "y"]].to_numpy(dtype=np.float64)
        self.positions = positions
        start = times + self.delay_s
        self.response_end_s = start + RESPONSE_START_S + WINDOW_S
        self.rest_end_s = start + REST_START_S + WINDOW_S
        self.response = self._events(start + RESPONSE_START_S)
        rest = self._events(start + REST_START_S)
        next_command = np.append(times[1:], np.inf)
        # the next command's reach must not start inside the rest window
        rest[:, ~(next_command - 0.1 > times + REST_START_S + WINDOW_S)] = np.nan
        self.rest = rest
        grid = np.arange(self.frames_s[0], self.frames_s[-1] - WINDOW_S, NULL_GRID_S)
        self.base_rate = np.clip(np.nanmean(self._events(grid), axis=1), RATE_CLIP, 1 - RATE_CLIP)

    def _events(self, starts_s: np.ndarray) -> np.ndarray:
        """Moved (1), still (0) or unobserved (NaN) per feature in ``[s, s + WINDOW_S)``: (K, W)."""
        lo = np.searchsorted(self.frames_s, starts_s, side="left")
        hi = np.searchsorted(self.frames_s, starts_s + WINDOW_S, side="left")
        out = np.full((len(self.features), starts_s.size), np.nan)
        for w, (a, b) in enumerate(zip(lo, hi)):
            if b - a < 2:
                continue
            window = self.positions[:, a:b]
            seen = np.isfinite(window[..., 0])
            first = np.argmax(seen, axis=1)
            enough = seen.sum(axis=1) >= 2
            origin = window[np.arange(window.shape[0]), first]
            distance = np.linalg.norm(window - origin[:, None, :], axis=2)
            moved = np.nanmax(np.where(seen, distance, -1.0), axis=1, initial=-1.0) > self.threshold_px
            out[enough, w] = moved[enough]
        return out

    def active(self) -> np.ndarray:
        """Whether a reach of carrying set ``{0..k}`` can run in command ``c``'s response window.

        Returns
        -------
        ndarray of bool, shape (J, C)
            Command ``c`` set a joint ``<= k``, or the command before did and its reach can
            still run (gap below :data:`REACH_END_S`).
        """
        carried = np.cumsum(self.sets, axis=1) > 0  # (C, J): some joint <= k set
        overlap = np.append(False, np.diff(self.command_times_s) < REACH_END_S)
        previous = np.vstack([np.zeros((1, carried.shape[1]), dtype=bool), carried[:-1]])
        return (carried | (previous & overlap[:, None])).T

    def self_rates(self, joints: dict[str, tuple[str, ...]]) -> tuple[float, float]:
        """``p1, q1`` measured on the self features with their true joints (oracle)."""
        active = self.active()
        moved_active, moved_quiet = [], []
        for k, name in enumerate(self.features):
            carried = joints.get(name, ())
            if not carried:
                continue
            chain = max(int(j[1:]) for j in carried)
            response = self.response[k]
            moved_active.append(response[active[chain]])
            moved_quiet.append(response[~active[chain]])
            moved_quiet.append(self.rest[k])
        if not moved_active:
            raise InputError("the recording has no self feature to measure the movement model on")
        p1 = float(np.nanmean(np.concatenate(moved_active)))
        quiet = np.concatenate(moved_quiet)
        q1 = float(np.nanmean(quiet)) if np.isfinite(quiet).any() else RATE_CLIP
        return float(np.clip(p1, RATE_CLIP, 1 - RATE_CLIP)), float(np.clip(q1, RATE_CLIP, 1 - RATE_CLIP))


def _log_bernoulli(moved: np.ndarray, p) -> np.ndarray:
    """log P(moved) under rate ``p``; 0 where the event is unobserved (NaN)."""
    value = np.where(moved == 1, np.log(p), np.log1p(-p))
    return np.where(np.isfinite(moved), value, 0.0)


def ideal_decisions(recording, *, alpha: float = 0.05, n_features: int | None = None) -> pd.DataFrame:
    """When the ideal observer declares each feature of a synthetic recording self.

    Parameters
    ----------
    recording : SyntheticRecording
        With at least one self feature (its movement model is measured on them).
    alpha : float
        Threshold ``log(m / alpha)`` as in the anytime-valid tests.
    n_features : int, optional
        ``m``; default the recording's number of features.

    Returns
    -------
    pandas.DataFrame
        One row per feature: ``feature``, ``is_self`` (truth), ``declared``, ``decided_at_s``
        (NaN if never), ``deciding_command`` (1-based number of the command whose window
        crossed), ``n_commands_at_decision`` (distinct commands issued by ``decided_at_s``),
        ``p0``; ``p1``, ``q1`` of the recording.
    """
    alpha = check("alpha", alpha, LEVEL)
    observations = IdealObservations(recording)
    p1, q1 = observations.self_rates(recording.joints)
    active = observations.active()  # (J, C)
    m = n_features if n_features is not None else len(observations.features)
    threshold = math.log(m / alpha)
    # observations in the order they become known: response and rest windows of every command
    ends = np.concatenate([observations.response_end_s, observations.rest_end_s])
    order = np.argsort(ends, kind="stable")
    n_commands = observations.command_times_s.size
    rows = []
    for k, name in enumerate(observations.features):
        p0 = observations.base_rate[k]
        response, rest = observations.response[k], observations.rest[k]
        h1 = np.concatenate([
            _log_bernoulli(response[None, :], np.where(active, p1, q1)),  # (J, C)
            np.broadcast_to(_log_bernoulli(rest, q1), active.shape),
        ], axis=1)
        h0 = np.concatenate([_log_bernoulli(response, p0), _log_bernoulli(rest, p0)])
        log_lr = (h1 - h0[None, :]).T[order]  # (2C, J)
        crossing = sprt_crossing(log_lr, threshold)
        at = float(ends[order][crossing]) if crossing is not None else math.nan
        issued = int(np.searchsorted(observations.command_times_s, at, side="right")) if crossing is not None else None
        rows.append({
            "feature": name, "is_self": recording.is_self[name], "declared": crossing is not None,
            "decided_at_s": at,
            "deciding_command": int(order[crossing] % n_commands) + 1 if crossing is not None else None,
            "n_commands_at_decision": issued,
            "p0": float(p0), "p1": p1, "q1": q1,
        })
    return pd.DataFrame(rows)
