"""Anytime-valid self-detection by betting against the robot's own schedule law.

The question per tracked feature is whether its motion depends on the robot's motor commands.
The robot knows the law its babbling schedule is drawn from (:mod:`thomas.selfdetect.schedule`),
and that is enough for a **test martingale** -- a running product of bets that is fair under the
null hypothesis -- so a feature can be declared self at *any* time with a guarantee that holds
however long the stream runs (testing by betting; G. Shafer, "Testing by betting", *J. R. Stat.
Soc. A* 184 (2021) 407-431; A. Ramdas et al., "Game-theoretic statistics and safe anytime-valid
inference", *Statist. Sci.* 38 (2023) 576-601).

**Blocks.** Time from the first command is cut into blocks ``[tau_b, tau_{b+1})`` of
``block_s`` seconds. Block ``b`` is scored once the frames up to ``tau_{b+1} + lag_s`` are in, on
the frames from ``tau_b`` up to ``tau_{b+1} + h_k`` with ``h_k <= lag_s`` the shortest lag at
which feature ``k``'s past showed a response (learned from the past, so predictable): later
frames can be moved by commands after the block, which the real schedule's score cannot see and
a re-drawn one could "explain" (scoring them made true self features' wealth drift down).

**The bet.** Under the null hypothesis the feature's track is independent of the commands, so
given the whole track and the commands up to ``tau_b``, the commands in ``(tau_b, tau_{b+1}]``
follow the law's continuation (:meth:`~thomas.selfdetect.schedule.RenewalLaw.continuations`).
``n_redraws`` continuations are drawn; each schedule ``r`` (the real one is ``r = 0``) gets a score
``S_r = sum_i log q(M_i | commands of r and before)`` over the block's frames, with ``q`` a
predictive **noisy-OR** model fitted on the frames *before* ``tau_b``: a command at lag ``l``
(0.1 s bins up to the delay cap) moves the feature in a frame with probability ``h(l)``, anything
else with ``h0``, so ``P(still) = (1 - h0) prod_c (1 - h(l_c))``. ``h0`` and ``h(l)`` come from
the frames with no / exactly one command within the cap, smoothed over neighbouring lags and
towards "no effect" with ``prior_frames`` pseudo-frames (untrained, every score is the same).
The block's e-value is

    e_b(lam) = (n_redraws + 1) exp(lam S_0) / sum_r exp(lam S_r),

and since the real schedule is exchangeable with the redrawn ones given the past (null),
``E[e_b | past] = 1`` exactly, whatever the model and however good or bad it is. The wealth
``W_t = mean_lam prod_{b scored by t} e_b(lam)`` (a mixture over a few bet sizes ``lam``) is then a
nonnegative martingale with ``W_0 = 1`` under the null, and by Ville's inequality
``P(sup_t W_t >= 1/a) <= a``: a feature whose wealth ever reaches ``m / alpha`` (``m`` features)
is declared self, with **P(any not-self feature ever declared) <= alpha** (Bonferroni over the
features; this also bounds the false discovery rate by ``alpha``). There is no resolution floor:
each block can multiply the wealth by up to ``n_redraws + 1``, and blocks keep coming. ``1 /
max_t W_t`` is an anytime-valid p-value.

**Why betting and not alpha-spending.** A spending design tests at looks with levels that sum to
alpha; resampling p-values (circular shift: ``>= 1/N``; fixed-sample redraws: ``>= 1/(n + 1)``)
then cannot reach early looks' small levels, which is why the look-based stream needs 20-50 s. The
martingale accumulates evidence multiplicatively from block to block, needs no look schedule and
no floor; the price is that it needs the schedule's law (hence it is the robot's privilege), and
with an estimated law (:class:`~thomas.selfdetect.schedule.EmpiricalGaps`) it is approximate.

**Stream and replay agree.** The movement thresholds (:mod:`thomas.selfdetect.variables`) are
re-estimated from the prefix of the recording at ``1, 2, 4, 8, ...`` s after the first frame, and
every block uses the thresholds of the latest such time before it is scored, so scoring a whole
recording block by block (:meth:`RedrawBetting.advance` on all frames) gives exactly what a
stream gives frame by frame. A threshold depends on the feature's own track only, so it keeps the
martingale property.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from thomas.errors import InputError
from thomas.params import Integer, ListOf, Optional, Real, check, refuse
from thomas.selfdetect.schedule import RenewalLaw
from thomas.selfdetect.variables import (
    DelayBinning,
    MovementThreshold,
    jitter_scale,
    consecutive_frames,
    lagged_steps,
)

__all__ = [
    "DEFAULT_BLOCK_S",
    "DEFAULT_N_BET_REDRAWS",
    "DEFAULT_BETS",
    "DEFAULT_PRIOR_FRAMES",
    "RedrawBetting",
]

DEFAULT_BLOCK_S = 1.0
"""Length of a betting block, seconds."""
DEFAULT_N_BET_REDRAWS = 99
"""Re-drawn continuations per block (an e-value is at most this + 1)."""
DEFAULT_BETS = (0.25, 0.5, 1.0, 2.0)
"""Bet sizes ``lam`` mixed with equal weights."""
DEFAULT_PRIOR_FRAMES = 5.0
"""Smoothing of the predictive model: pseudo-frames per delay bin at the feature's overall rate."""
LAG_SMOOTHING = 0.25
"""Weight of each neighbouring lag bin when the hazard of a lag is estimated."""
RESPONSE_SHARE = 0.5
"""A lag shows the response when its hazard reaches this share of the peak hazard."""
MIN_RATE = 1e-4
"""Model probabilities are kept in [MIN_RATE, 1 - MIN_RATE]."""
FIRST_REFRESH_S = 1.0
"""Movement thresholds are re-estimated at this many seconds x 2^k after the first frame (up to
:data:`REFRESH_WINDOW_S`)."""
REFRESH_WINDOW_S = 128.0
"""Thresholds are estimated from at most this many seconds of frames before the refresh time;
after it they are re-estimated every ``REFRESH_WINDOW_S`` (so a stream keeps a bounded window)."""
KEEP_MARGIN_S = 1.0
"""Frames kept before the next block's first frame (the movement window looks back ~0.1 s)."""


def _refresh_point(due: float, origin: float) -> float:
    """The latest threshold-refresh time <= ``due`` (seconds; ``origin`` the first frame's)."""
    elapsed = due - origin
    if elapsed < FIRST_REFRESH_S:
        return due
    if elapsed < REFRESH_WINDOW_S:
        return origin + FIRST_REFRESH_S * 2.0 ** math.floor(math.log2(elapsed / FIRST_REFRESH_S))
    return origin + REFRESH_WINDOW_S * math.floor(elapsed / REFRESH_WINDOW_S)


def _logsumexp(values: np.ndarray, axis: int) -> np.ndarray:
    """``log sum exp`` along an axis (finite inputs)."""
    top = values.max(axis=axis, keepdims=True)
    return np.squeeze(top, axis=axis) + np.log(np.exp(values - top).sum(axis=axis))


def _bincount_rows(bins: np.ndarray, weights: np.ndarray, n_bins: int) -> np.ndarray:
    """Per-row weighted histogram: ``out[k, b] = sum_i weights[k, i] [bins[i] == b]`` (bins < n_bins kept)."""
    keep = (bins >= 0) & (bins < n_bins)
    rows = weights.shape[0]
    flat = (np.arange(rows)[:, None] * n_bins + bins[None, keep]).ravel()
    return np.bincount(flat, weights=weights[:, keep].astype(np.float64).ravel(), minlength=rows * n_bins).reshape(rows, n_bins)


@dataclass
class _FeatureState:
    counts: np.ndarray  # (n_bins, 2): frames with (D bin, moved) before the current block
    log_wealth: np.ndarray  # (n_bets,)
    max_log_wealth: float = 0.0
    decided_at_s: float | None = None
    n_commands_at_decision: int | None = None
    n_frames: int = 0  # frames scored with the feature's motion defined
    n_moved: int = 0


@dataclass
class RedrawBetting:
    """Per-feature test martingales from the robot's schedule law (see module docstring).

    Parameters
    ----------
    law : RenewalLaw
        The law the command schedule was drawn from.
    alpha : float
        P(any not-self feature ever declared self) <= alpha.
    threshold : MovementThreshold
    binning : DelayBinning
    block_s : float
        Block length, seconds.
    lag_s : float or None
        Frames up to this long after a block still count for it, seconds (default: the delay cap
        of ``binning``).
    n_redraws : int
        Re-drawn continuations per block.
    bets : tuple of float
        Bet sizes mixed with equal weights (all > 0).
    prior_frames : float
        Smoothing of the predictive model (pseudo-frames per delay bin).
    n_features : int or None
        Number of features ``m`` of the Bonferroni split; default: the number seen so far (valid
        when every feature is in view from the start, as with a tracker initialised on the scene).
    seed : int
        Seeds the re-drawn continuations.

    keep_history : bool
        Record :attr:`history` (a stream that must keep constant memory turns it off).

    Attributes
    ----------
    history : list of (float, dict)
        Per scored block: evaluation time (s) and feature -> log wealth (natural log).
    """

    law: RenewalLaw
    alpha: float = 0.05
    threshold: MovementThreshold = field(default_factory=MovementThreshold)
    binning: DelayBinning = field(default_factory=DelayBinning)
    block_s: float = DEFAULT_BLOCK_S
    lag_s: float | None = None
    n_redraws: int = DEFAULT_N_BET_REDRAWS
    bets: tuple[float, ...] = DEFAULT_BETS
    prior_frames: float = DEFAULT_PRIOR_FRAMES
    n_features: int | None = None
    seed: int = 0
    keep_history: bool = True

    _parameter_constraints = {
        "alpha": Real(0.0, 1.0, closed="neither"),
        "block_s": Real(0.0, None, closed="neither"),
        "lag_s": Optional(Real(0.0, None)),
        "n_redraws": Integer(1),
        "bets": ListOf(Real(0.0, None, closed="neither")),
    }
    """Declared constraints of the numeric parameters (:mod:`thomas.params`)."""

    def __post_init__(self) -> None:
        if not isinstance(self.law, RenewalLaw):
            raise InputError(f"law must be a RenewalLaw (thomas.selfdetect.schedule), got {self.law!r}")
        for name, constraint in self._parameter_constraints.items():
            check(name, getattr(self, name), constraint)
        if not self.bets:
            raise refuse("bets", "at least one bet size", self.bets)
        self._rng = np.random.default_rng(self.seed)
        self._states: dict[str, _FeatureState] = {}
        self._next_block = 0
        self._origin: float | None = None
        self._refresh_at: float | None = None
        self._thresholds: dict[str, float] = {}
        self._median_dt = math.nan
        self._lag_frames = 1
        self._seen: set[str] = set()
        self._seen_upto_s = -math.inf
        self._first_frame_s: float | None = None
        self.history: list[tuple[float, dict[str, float]]] = []

    # ----------------------------------------------------------------------------- public

    @property
    def lag(self) -> float:
        """Lag window, seconds."""
        return self.binning.cap_s if self.lag_s is None else float(self.lag_s)

    def next_due_s(self, first_command_s: float, command_times_s=None) -> float:
        """When the next block can be scored (seconds), given the first command's time
        (``command_times_s``, the commands so far, is not needed: blocks are fixed in time)."""
        origin = self._origin if self._origin is not None else float(first_command_s)
        return origin + (self._next_block + 1) * self.block_s + self.lag

    def decided(self) -> dict[str, tuple[float, int]]:
        """Feature -> (decision time s, distinct commands issued by then) for declared features."""
        return {
            name: (state.decided_at_s, state.n_commands_at_decision)
            for name, state in self._states.items()
            if state.decided_at_s is not None
        }

    def p_values(self) -> dict[str, float]:
        """Feature -> anytime-valid p-value ``min(1, 1 / max_t W_t)``."""
        return {name: float(min(1.0, math.exp(-s.max_log_wealth))) for name, s in self._states.items()}

    def log_wealth(self) -> dict[str, float]:
        """Feature -> current log wealth (mixture over bets, natural log)."""
        return {name: self._mixture(s.log_wealth) for name, s in self._states.items()}

    def advance(
        self,
        features: tuple[str, ...],
        frames_s: np.ndarray,
        positions: np.ndarray,
        command_times_s: np.ndarray,
    ) -> int:
        """Score every block whose frames are all in; returns the number of blocks scored.

        Parameters
        ----------
        features : tuple of str, length K
        frames_s : ndarray, shape (N,)
            Frame times so far, seconds, increasing.
        positions : ndarray, shape (K, N, 2)
            Pixels, NaN where not seen.
        command_times_s : ndarray, shape (C,)
            Distinct command times so far, seconds, increasing.
        """
        if frames_s.size == 0 or command_times_s.size == 0:
            return 0
        if self._origin is None:
            self._origin = float(command_times_s[0])
        scored = 0
        latest = float(frames_s[-1])
        while True:
            start = self._origin + self._next_block * self.block_s
            end = start + self.block_s
            due = end + self.lag
            if latest < due:
                return scored
            self._score_block(features, frames_s, positions, command_times_s, start, end, due)
            self._next_block += 1
            scored += 1

    # --------------------------------------------------------------------------- internals

    def _mixture(self, log_wealth: np.ndarray) -> float:
        return float(_logsumexp(log_wealth, axis=0) - math.log(len(self.bets)))

    def _bet(self, state: _FeatureState, log_e: np.ndarray, decision_time: float, n_commands: int,
             decide_log: float) -> float:
        """Multiply a feature's wealth by one block's e-values; record its first crossing.

        Returns the mixture log-wealth after the block.
        """
        state.log_wealth = state.log_wealth + log_e
        mixture = self._mixture(state.log_wealth)
        state.max_log_wealth = max(state.max_log_wealth, mixture)
        if state.decided_at_s is None and mixture >= decide_log:
            state.decided_at_s = decision_time
            state.n_commands_at_decision = n_commands
        return mixture

    def _refresh(self, features, frames_s, positions, due: float) -> None:
        """Thresholds from the frames in ``[point - REFRESH_WINDOW_S, point)``, ``point`` the
        latest refresh time <= due (1, 2, 4, ... s after the first frame, then every
        :data:`REFRESH_WINDOW_S`)."""
        if self._first_frame_s is None:
            self._first_frame_s = float(frames_s[0])
        origin = self._first_frame_s
        point = _refresh_point(due, origin)
        if self._refresh_at == point and all(f in self._thresholds for f in features):
            return
        self._refresh_at = point
        lo = int(np.searchsorted(frames_s, point - REFRESH_WINDOW_S, side="left"))
        n = int(np.searchsorted(frames_s, point, side="left"))
        n = max(n, min(lo + 2, frames_s.size))
        consecutive = consecutive_frames(frames_s[lo:n], self.threshold.gap_factor)
        jitter = jitter_scale(positions[:, lo:n], consecutive)
        scaled = np.where(np.isfinite(jitter), jitter * self.threshold.jitter_multiplier, 0.0)
        values = np.maximum(self.threshold.min_threshold_px, scaled)
        self._thresholds = {name: float(v) for name, v in zip(features, values)}
        self._median_dt = float(np.median(np.diff(frames_s[lo:n]))) if n - lo >= 2 else math.nan
        self._lag_frames = self.threshold.lag(self._median_dt)

    def _refresh_keep_s(self, latest_s: float) -> float:
        """Earliest frame time a later threshold refresh can read, seconds."""
        if self._first_frame_s is None:
            return -math.inf
        elapsed = latest_s - self._first_frame_s
        if elapsed < 2 * REFRESH_WINDOW_S:
            return self._first_frame_s
        return self._first_frame_s + REFRESH_WINDOW_S * (math.floor(elapsed / REFRESH_WINDOW_S) - 1)

    def _frame_margin_s(self) -> float:
        frame_s = self._median_dt if np.isfinite(self._median_dt) else 0.0
        return max(KEEP_MARGIN_S, 10.0 * frame_s)

    def keep_from_s(self, latest_s: float) -> float:
        """Earliest frame time (seconds) any later block or refresh reads; a stream may drop
        the frames before it (``latest_s``: the latest frame's time)."""
        start = (self._origin if self._origin is not None else -math.inf) + self._next_block * self.block_s
        return min(start - self._frame_margin_s(), self._refresh_keep_s(latest_s))

    def _lag_weights(self, features, n_lags: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The noisy-OR model from past counts (see the module docstring).

        Returns
        -------
        log_keep : ndarray, shape (K, n_lags)
            ``log(1 - h(l))``: log-probability that a command at lag bin ``l`` does *not* move
            the feature in a frame.
        log_keep_background : ndarray, shape (K,)
            ``log(1 - h0)``: ... that nothing else moves it.
        responds : ndarray of bool, shape (K, n_lags)
            Lags where the hazard reaches :data:`RESPONSE_SHARE` of its peak (and the peak
            exceeds ``h0``): the feature's response.
        """
        counts = np.stack([self._states[f].counts for f in features])  # (K, n_lags + 1, 2): (frames, moved)
        prior = self.prior_frames
        overall = (counts[:, :, 1].sum(axis=1) + 1.0) / (counts[:, :, 0].sum(axis=1) + 2.0)
        background = (counts[:, n_lags, 1] + prior * overall) / (counts[:, n_lags, 0] + prior)
        background = np.clip(background, MIN_RATE, 1.0 - MIN_RATE)
        # single-command frames: rate r(l) smoothed towards "no effect" (r = h0)
        lagged = counts[:, :n_lags, :]
        if LAG_SMOOTHING > 0:  # responses are contiguous in lag: pool neighbouring bins
            padded = np.pad(lagged, ((0, 0), (1, 1), (0, 0)), mode="edge")
            lagged = (1 - 2 * LAG_SMOOTHING) * lagged + LAG_SMOOTHING * (padded[:, :-2] + padded[:, 2:])
        rates = (lagged[:, :, 1] + prior * background[:, None]) / (lagged[:, :, 0] + prior)
        hazard = np.clip((rates - background[:, None]) / (1.0 - background[:, None]), 0.0, 1.0 - MIN_RATE)
        peak = hazard.max(axis=1, keepdims=True)
        responds = (hazard >= RESPONSE_SHARE * peak) & (peak > background[:, None])
        return np.log1p(-hazard), np.log1p(-background), responds

    @staticmethod
    def _lag_sum(weights, t, schedules, width, n_lags) -> np.ndarray:
        """Sum of the lag weights of every command within the cap before each frame.

        weights (K, n_lags); t (F,); schedules (R, J) padded with inf -> (K, R, F).
        """
        lags = t[None, None, :] - schedules[:, :, None]  # (R, J, F)
        lag_bin = np.floor(lags / width + 1e-9)
        inside = (lags >= 0) & (lag_bin < n_lags)
        # an extra zero weight for "no command at a lag below the cap"
        padded = np.concatenate([weights, np.zeros((weights.shape[0], 1))], axis=1).T  # (n_lags + 1, K)
        index = np.where(inside, lag_bin, n_lags).astype(np.int64)
        gathered = padded[index].sum(axis=1)  # (R, F, K)
        return np.moveaxis(gathered, 2, 0)

    def _score_block(self, features, frames_s, positions, commands, start, end, due) -> None:
        self._refresh(features, frames_s, positions, due)
        n_bins = self.binning.n_bins
        n_bets = len(self.bets)
        for name in features:
            if name not in self._states:
                self._states[name] = _FeatureState(np.zeros((n_bins, 2)), np.zeros(n_bets))
        lo = int(np.searchsorted(frames_s, start, side="left"))
        mid = int(np.searchsorted(frames_s, end, side="left"))
        hi = int(np.searchsorted(frames_s, due, side="left"))
        if self.n_features is not None:
            m = self.n_features
        else:
            upto = int(np.searchsorted(frames_s, self._seen_upto_s, side="left"))
            window_seen = np.isfinite(positions[:, upto:hi, 0]).any(axis=1)
            self._seen.update(name for name, hit in zip(features, window_seen) if hit)
            self._seen_upto_s = max(self._seen_upto_s, float(due))
            m = max(len(self._seen), 1)
        decide_log = math.log(m / self.alpha)
        wealth_now: dict[str, float] = {}
        first = max(lo, self._lag_frames)
        if hi > first:
            t = frames_s[first:hi]
            step, defined = lagged_steps(
                positions, frames_s, self._lag_frames, self.threshold.gap_factor * self._median_dt, first, hi
            )
            thresholds = np.array([self._thresholds[f] for f in features])
            moved = defined & (np.where(defined, step, 0.0) > thresholds[:, None])
            cap = self.binning.cap_s
            width = self.binning.bin_width_s
            n_lags = self.binning.n_bins - 1  # lag bins [l w, (l + 1) w) below the cap
            before = int(np.searchsorted(commands, start, side="right"))
            last_s = float(commands[before - 1])
            past = commands[int(np.searchsorted(commands, start - cap - self.block_s - self.lag, side="left")) : before]
            real_block = commands[before : int(np.searchsorted(commands, end, side="right"))]
            drawn = self.law.continuations(last_s, start, end, self.n_redraws, self._rng)
            drawn = np.where(drawn <= end, drawn, np.inf)
            width_block = max(drawn.shape[1], real_block.size, 1)
            block = np.full((self.n_redraws + 1, width_block), np.inf)
            block[0, : real_block.size] = real_block
            block[1:, : drawn.shape[1]] = drawn
            weights, background, responds = self._lag_weights(features, n_lags)
            # frames after the block count only while no later command can have moved the feature
            # yet: up to the shortest lag at which the feature's past shows a response
            first = np.where(responds.any(axis=1), responds.argmax(axis=1), 0)
            horizon = end + np.minimum(np.maximum(first - 1, 0) * width, self.lag)  # (K,)
            scored = defined & (t[None, :] < horizon[:, None])
            # frames before the first block command of every schedule score the same for all
            # schedules (the e-value does not see them): leave them out
            earliest = float(np.min(block[:, 0]))
            useful = (t >= earliest) & scored.any(axis=0)
            scores = np.zeros((len(features), self.n_redraws + 1))
            if useful.any():
                tu = t[useful]
                fixed = background[:, None] + self._lag_sum(weights, tu, past[None, :], width, n_lags)[:, 0, :]  # (K, F)
                log_still = fixed[:, None, :] + self._lag_sum(weights, tu, block, width, n_lags)  # (K, R + 1, F)
                log_q = np.minimum(log_still, -MIN_RATE)
                moving = np.broadcast_to(moved[:, useful][:, None, :], log_q.shape)
                log_q[moving] = np.log(-np.expm1(log_q[moving]))  # only the (few) moving frames
                scores = (log_q * scored[:, useful][:, None, :]).sum(axis=2)  # (K, R + 1)
            bets = np.asarray(self.bets)[:, None, None]
            weighted = bets * scores[None, :, :]
            log_e = math.log(self.n_redraws + 1) + weighted[:, :, 0] - _logsumexp(weighted, axis=2)  # (n_bets, K)
            n_commands = int(np.searchsorted(commands, frames_s[hi] if hi < frames_s.size else due, side="right"))
            decision_time = float(frames_s[hi]) if hi < frames_s.size else float(frames_s[-1])
            # update the model with the block's own frames and every real command up to them
            in_block = t < end
            known = np.concatenate([past, real_block])
            lags = t[in_block][None, :] - known[:, None]  # (C, F_block)
            lag_bin = np.floor(lags / width + 1e-9).astype(np.int64)
            hit = (lags >= 0) & (lag_bin < n_lags)
            visible = hit.sum(axis=0)
            none = visible == 0
            hit = hit & (visible == 1)[None, :]  # the hazards are learnt from single-command frames
            use = defined[:, in_block]  # (K, F_block)
            m_block = moved[:, in_block].astype(np.float64)
            frames_per_lag = np.zeros((len(features), n_lags + 1))
            moved_per_lag = np.zeros((len(features), n_lags + 1))
            for c in range(known.size):  # few commands: one pass each over the block's frames
                cells = hit[c][None, :] & use
                frames_per_lag[:, :n_lags] += _bincount_rows(lag_bin[c], cells, n_lags)
                moved_per_lag[:, :n_lags] += _bincount_rows(lag_bin[c], cells * m_block, n_lags)
            frames_per_lag[:, n_lags] = (none[None, :] & use).sum(axis=1)
            moved_per_lag[:, n_lags] = (m_block * (none[None, :] & use)).sum(axis=1)
            for k, name in enumerate(features):
                state = self._states[name]
                wealth_now[name] = self._bet(state, log_e[:, k], decision_time, n_commands, decide_log)
                state.counts[:, 0] += frames_per_lag[k]
                state.counts[:, 1] += moved_per_lag[k]
                state.n_frames += int(use[k].sum())
                state.n_moved += int((use[k] & (m_block[k] > 0)).sum())
        if self.keep_history:
            self.history.append((float(due), wealth_now))
