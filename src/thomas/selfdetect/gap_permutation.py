"""Anytime-valid self-detection without the babbling law: betting against permuted gaps.

The schedule-redraw test (:mod:`thomas.selfdetect.sequential`) re-draws the command schedule
from the law the robot babbles by. A user who analyses someone else's recording does not know
that law. What is left is its *form*: a babbling robot draws the gaps between its commands
independently from one distribution (a renewal process; :mod:`thomas.selfdetect.schedule`),
and which joints a command sets independently of when it comes. Then the gaps are
**exchangeable**, and that alone gives an exact test with no law at all.

**Blocks of commands.** Commands are numbered ``0, 1, 2, ...`` and cut into blocks of ``K``
gaps: block ``b`` runs from its anchor command ``i0`` to its end command ``i1 = i0 + K`` (the
first block, which mostly trains the model, has :data:`DEFAULT_FIRST_BLOCK_GAPS`).
Under the null hypothesis (the feature's track ``X`` is independent of the commands), given
``X``, everything up to command ``i0`` and the *multiset* of the block's ``K`` gaps, every order
of those gaps is equally likely (the gaps are i.i.d.), and so is every order of the block's
``K`` joint sets (i.i.d. and independent of the gaps). The end command ``t_i1`` is the same in
every order; the commands in between move. No law enters.

A block is scored once the frames up to its end command plus the longest response horizon
``h_k`` (below) are in, so a decision comes about a delay after the block's last command.

**The bet.** ``R`` random (gap order, joint-set order) pairs are drawn; each schedule ``r`` (the
real one is ``r = 0``) gets a score ``S_r = sum_i log q(M_i | past commands, block r)`` over the
frames from ``t_i0`` up to ``t_i1 + h_k`` (``h_k`` the shortest lag at which feature ``k``'s past
showed a response, so later commands have not yet moved it), with ``q`` a predictive
**noisy-OR per joint** fitted on the frames and commands before the block: a command ``c`` at
lag ``l`` moves the feature with probability ``H_c(l) = max_(j set by c) h_j(l)``, anything else
with ``h0``, ``P(still) = (1 - h0) prod_c (1 - H_c(l_c))``. ``h_j(l)`` is learnt from the frames
whose only command within the delay cap set joint ``j`` (0.1 s lag bins, smoothed over
neighbouring lags and, with ``prior_frames`` pseudo-frames, towards the hazard pooled over all
joints, itself smoothed towards "no effect": a joint not seen yet acts like the others): this is the
*delay since the last command of joint j*, so a marker moved by one joint of six is not diluted
by the five joints that do not move it. The block's e-value

    e_b(lam) = (R + 1) exp(lam S_0) / sum_r exp(lam S_r)

has ``E[e_b | everything before the block] = 1`` under the null (the real order is exchangeable
with the drawn ones), whatever the model. ``W_t = mean_lam prod_b e_b(lam)`` is a test
martingale, and by Ville's inequality a feature declared when ``W`` reaches ``m / alpha`` (``m``
features) gives **P(any not-self feature ever declared) <= alpha however long the stream runs**.
A block's e-value uses nothing after its end command (a later gap known to be long would tell
the next block's order), and the model uses nothing after the anchor.

**What it assumes** (and the schedule-redraw test assumes too): gaps i.i.d. (any law), joint
sets i.i.d. and independent of the gaps; a robot whose next gap depends on the last one (a
Markov schedule) breaks exchangeability. The price of not knowing the law is that the end
command of every block is fixed and only ``K!`` gap orders exist: ``K`` trades evidence per block
(up to ``min(R + 1, K!)``-fold) against how long a block takes (``K`` gaps).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from thomas.errors import InputError
from thomas.params import Integer, ListOf, Optional, Real, check, refuse
from thomas.selfdetect.sequential import (
    LAG_SMOOTHING,
    MIN_RATE,
    RESPONSE_SHARE,
    _FeatureState,
    _logsumexp,
    RedrawBetting,
)
from thomas.selfdetect.variables import lagged_steps

N_MODELS = 1
"""Predictive models mixed in the wealth (adding a second one, each joint smoothed towards "no
effect" instead of the pool, made the decisions later on the development recordings)."""

__all__ = ["DEFAULT_BLOCK_GAPS", "DEFAULT_FIRST_BLOCK_GAPS", "DEFAULT_N_PERMUTATIONS", "GapPermutationBetting"]

DEFAULT_BLOCK_GAPS = 5
"""Gaps per block ``K`` (module docstring; tuned on development seeds in ``docs/selfdetect.md``)."""
DEFAULT_FIRST_BLOCK_GAPS = 1
"""Gaps of the first block: one gap has one order, so its e-value is 1: it only trains the model."""
DEFAULT_N_PERMUTATIONS = 99
"""Random (gap order, joint-set order) pairs per block."""


@dataclass
class GapPermutationBetting(RedrawBetting):
    """Per-feature test martingales from permuted command gaps (see module docstring).

    Parameters
    ----------
    alpha : float
        P(any not-self feature ever declared self) <= alpha.
    threshold : MovementThreshold
    binning : DelayBinning
    block_gaps : int
        Gaps per block ``K`` (>= 2).
    first_block_gaps : int
        Gaps of the first block (>= 1; it mostly trains the model).
    lag_s : float or None
        Longest wait after a block's end command, seconds (default: the delay cap of
        ``binning``); the wait is the features' longest response horizon plus a frame, at most this.
    n_permutations : int
        Random orders per block.
    bets : tuple of float
        Bet sizes mixed with equal weights (all > 0).
    prior_frames : float
        Smoothing of the predictive model (pseudo-frames per delay bin).
    n_features : int or None
        Number of features ``m`` of the Bonferroni split; default: the number seen so far.
    command_sets : ndarray of bool, shape (C, J), optional
        Which joints each distinct command sets, in time order (default: one joint, set by
        every command; then the model is the same for every command).
    seed : int
        Seeds the permutations.

    Attributes
    ----------
    history : list of (float, dict)
        Per scored block: evaluation time (s) and feature -> log wealth (natural log).
    """

    law: None = None
    block_gaps: int = DEFAULT_BLOCK_GAPS
    first_block_gaps: int = DEFAULT_FIRST_BLOCK_GAPS
    n_permutations: int = 99
    command_sets: np.ndarray | None = None
    n_redraws: int = field(default=99, repr=False)

    _parameter_constraints = {
        "alpha": Real(0.0, 1.0, closed="neither"),
        "block_gaps": Integer(2),
        "first_block_gaps": Integer(1),
        "lag_s": Optional(Real(0.0, None)),
        "n_permutations": Integer(1),
        "bets": ListOf(Real(0.0, None, closed="neither")),
    }
    """Declared constraints of the numeric parameters (:mod:`thomas.params`)."""

    def __post_init__(self) -> None:
        for name, constraint in self._parameter_constraints.items():
            check(name, getattr(self, name), constraint)
        if not self.bets:
            raise refuse("bets", "at least one bet size", self.bets)
        self.block_gaps = int(self.block_gaps)
        self.first_block_gaps = int(self.first_block_gaps)
        self.n_redraws = int(self.n_permutations)
        self._rng = np.random.default_rng(self.seed)
        self._states: dict[str, _FeatureState] = {}
        self._next_block = 0
        self._origin = None
        self._refresh_at = None
        self._thresholds: dict[str, float] = {}
        self._median_dt = math.nan
        self._lag_frames = 1
        self._seen: set[str] = set()
        self._seen_upto_s = -math.inf
        self._first_frame_s = None
        self._commands = np.zeros(0)
        self._wait_s = self.lag
        self.history = []

    # ----------------------------------------------------------------------------- public

    def next_due_s(self, first_command_s: float, command_times_s=None) -> float:
        """When the next block can be scored (seconds): its end command + the lag; ``inf`` while
        its end command has not come (``command_times_s``: the distinct command times so far,
        increasing; read at one index, so the cost per frame does not grow with the stream)."""
        commands = self._commands if command_times_s is None else command_times_s
        _, end = self._bounds(self._next_block)
        return float(commands[end]) + self._wait_s if end < len(commands) else math.inf

    def keep_from_s(self, latest_s: float) -> float:
        """Earliest frame time (seconds) any later block or threshold refresh reads: the next
        block's anchor command less a margin (a stream may drop the frames before it)."""
        anchor, _ = self._bounds(self._next_block)
        start = float(self._commands[anchor]) if anchor < self._commands.size else latest_s
        return min(start - self._frame_margin_s(), self._refresh_keep_s(latest_s))

    def _bounds(self, block: int) -> tuple[int, int]:
        """Anchor and end command of a block: the first has ``first_block_gaps`` gaps, the others
        ``block_gaps`` (a fixed rule, so the blocks are known before their commands come)."""
        if block == 0:
            return 0, self.first_block_gaps
        anchor = self.first_block_gaps + (block - 1) * self.block_gaps
        return anchor, anchor + self.block_gaps

    def advance(self, features, frames_s, positions, command_times_s) -> int:
        """Score every block whose end command and frames are in; returns the number scored.

        Parameters
        ----------
        features : tuple of str, length K
        frames_s : ndarray, shape (N,)
            Frame times so far, seconds, increasing.
        positions : ndarray, shape (K, N, 2)
            Pixels, NaN where not seen.
        command_times_s : ndarray, shape (C,)
            Distinct command times so far, seconds, increasing (rows of ``command_sets``).
        """
        commands = np.asarray(command_times_s, dtype=np.float64)
        self._commands = commands
        if frames_s.size == 0 or commands.size == 0:
            return 0
        sets = self.command_sets
        if sets is None:
            sets = np.ones((commands.size, 1), dtype=bool)
        elif sets.shape[0] < commands.size:
            raise InputError(f"command_sets has {sets.shape[0]} rows for {commands.size} commands")
        scored = 0
        latest = float(frames_s[-1])
        while True:
            i0, i1 = self._bounds(self._next_block)
            if i1 >= commands.size or latest < commands[i1] + self._wait_s:
                return scored
            self._score(features, frames_s, positions, commands, sets, i0, i1)
            self._next_block += 1
            scored += 1

    # --------------------------------------------------------------------------- internals

    def _model(self, features, n_joints: int, n_lags: int):
        """Per-joint noisy-OR from past counts (module docstring).

        Returns
        -------
        hazards : ndarray, shape (1, K, J, n_lags)
            ``h_j(l)`` (one model; the leading axis lets the wealth mix several models).
        log_keep_background : ndarray, shape (K,)
            ``log(1 - h0)``.
        responds : ndarray of bool, shape (K, n_lags)
            Lags where some joint's hazard (first model) reaches :data:`RESPONSE_SHARE` of its peak.
        """
        counts = np.stack([self._states[f].counts for f in features])  # (K, J + 1, n_lags, 2); [:, J, 0] background
        prior = self.prior_frames
        background_counts = counts[:, n_joints, 0, :]  # (K, 2)
        totals = counts[:, :n_joints].sum(axis=(1, 2)) + background_counts  # (K, 2)
        overall = (totals[:, 1] + 1.0) / (totals[:, 0] + 2.0)
        background = (background_counts[:, 1] + prior * overall) / (background_counts[:, 0] + prior)
        background = np.clip(background, MIN_RATE, 1.0 - MIN_RATE)
        lagged = counts[:, :n_joints]  # (K, J, n_lags, 2)
        if LAG_SMOOTHING > 0:
            padded = np.pad(lagged, ((0, 0), (0, 0), (1, 1), (0, 0)), mode="edge")
            lagged = (1 - 2 * LAG_SMOOTHING) * lagged + LAG_SMOOTHING * (padded[:, :, :-2] + padded[:, :, 2:])
        # pooled over joints and smoothed towards "no effect"; each joint smoothed towards the pool
        # (a joint not yet seen is expected to act like the others)
        pooled = lagged.sum(axis=1)  # (K, n_lags, 2)
        pooled_rates = (pooled[..., 1] + prior * background[:, None]) / (pooled[..., 0] + prior)
        towards = np.broadcast_to(pooled_rates[:, None, :], lagged.shape[:3])[None]
        rates = (lagged[..., 1] + prior * towards) / (lagged[..., 0] + prior)
        edge = background[None, :, None, None]
        hazard = np.clip((rates - edge) / (1.0 - edge), 0.0, 1.0 - MIN_RATE)
        peak = hazard[0].max(axis=2, keepdims=True)
        responds = ((hazard[0] >= RESPONSE_SHARE * peak) & (peak > background[:, None, None])).any(axis=1)
        return hazard, np.log1p(-background), responds

    def _mixture(self, log_wealth: np.ndarray) -> float:
        return float(_logsumexp(log_wealth, axis=0) - math.log(log_wealth.size))

    @staticmethod
    def _command_weights(hazard: np.ndarray, sets: np.ndarray) -> np.ndarray:
        """log(1 - max_(j in set c) h_j(l)) per feature and command: (K, C, n_lags + 1), last bin 0."""
        chosen = np.where(sets[None, :, :, None], hazard[:, None, :, :], 0.0)  # (K, C, J, n_lags)
        weights = np.log1p(-chosen.max(axis=2))
        return np.concatenate([weights, np.zeros(weights.shape[:2] + (1,))], axis=2)

    def _score(self, features, frames_s, positions, commands, sets, i0: int, i1: int) -> None:
        due = float(commands[i1]) + self._wait_s
        self._refresh(features, frames_s, positions, due)
        n_joints = sets.shape[1]
        n_lags = self.binning.n_bins - 1  # lag bins [l w, (l + 1) w) below the cap
        n_bets = len(self.bets)
        for name in features:
            if name not in self._states:
                self._states[name] = _FeatureState(np.zeros((n_joints + 1, n_lags, 2)), np.zeros(N_MODELS * n_bets))
        t_anchor, t_end = float(commands[i0]), float(commands[i1])
        lo = int(np.searchsorted(frames_s, t_anchor, side="left"))
        hi = int(np.searchsorted(frames_s, due, side="left"))
        if self.n_features is not None:
            m = self.n_features
        else:
            upto = int(np.searchsorted(frames_s, self._seen_upto_s, side="left"))
            window_seen = np.isfinite(positions[:, upto:hi, 0]).any(axis=1)
            self._seen.update(name for name, hit in zip(features, window_seen) if hit)
            self._seen_upto_s = max(self._seen_upto_s, due)
            m = max(len(self._seen), 1)
        decide_log = math.log(m / self.alpha)
        width = self.binning.bin_width_s
        cap = self.binning.cap_s
        first = max(lo, self._lag_frames)
        wealth_now: dict[str, float] = {}
        log_e = np.zeros((N_MODELS * n_bets, len(features)))
        frames_per_lag = np.zeros((len(features), n_joints + 1, n_lags))
        moved_per_lag = np.zeros_like(frames_per_lag)
        if hi > first:
            t = frames_s[first:hi]
            step, defined = lagged_steps(
                positions, frames_s, self._lag_frames, self.threshold.gap_factor * self._median_dt, first, hi
            )
            thresholds = np.array([self._thresholds[f] for f in features])
            moved = defined & (np.where(defined, step, 0.0) > thresholds[:, None])
            hazards, log_background, responds = self._model(features, n_joints, n_lags)
            response_lag = np.where(responds.any(axis=1), responds.argmax(axis=1), 0)
            horizon = t_end + np.minimum(np.maximum(response_lag - 1, 0) * width, self.lag)  # (K,)
            scored = defined & (t[None, :] < horizon[:, None])
            past = np.arange(int(np.searchsorted(commands, t_anchor - cap - width, side="left")), i0 + 1)
            block = np.arange(i0 + 1, i1 + 1)
            useful = scored.any(axis=0) & (t > t_anchor)
            scores = np.zeros((N_MODELS, len(features), self.n_permutations + 1))
            if useful.any():
                tu = t[useful]
                # past commands: the same for every order
                lags = tu[None, :] - commands[past][:, None]  # (P, F)
                past_index = np.where(lags >= 0, np.floor(lags / width + 1e-9), n_lags)
                past_index = np.minimum(past_index, n_lags).astype(np.int64)
                # block commands: real order (row 0) and random orders of gaps and of joint sets
                gaps = np.diff(commands[i0 : i1 + 1])
                rows = self.n_permutations + 1
                gap_order = np.argsort(self._rng.random((rows, gaps.size)), axis=1)
                set_order = np.argsort(self._rng.random((rows, gaps.size)), axis=1)
                gap_order[0] = set_order[0] = np.arange(gaps.size)
                times = t_anchor + np.cumsum(gaps[gap_order], axis=1)  # (R + 1, B)
                lags = tu[None, None, :] - times[:, :, None]  # (R + 1, B, F)
                index = np.where(lags >= 0, np.floor(lags / width + 1e-9), n_lags)
                index = np.minimum(index, n_lags).astype(np.int64)
                moving = moved[:, useful][:, None, :]
                for model, hazard in enumerate(hazards):
                    weights = self._command_weights(hazard, sets[np.concatenate([past, block])])  # (K, P + B, L + 1)
                    fixed = log_background[:, None] + np.take_along_axis(
                        weights[:, : past.size], np.broadcast_to(past_index, (len(features),) + past_index.shape), axis=2
                    ).sum(axis=1)  # (K, F)
                    gathered = weights[:, past.size :][:, set_order[:, :, None], index]  # (K, R + 1, B, F)
                    log_still = fixed[:, None, :] + gathered.sum(axis=2)
                    log_q = np.minimum(log_still, -MIN_RATE)
                    mask = np.broadcast_to(moving, log_q.shape)
                    log_q[mask] = np.log(-np.expm1(log_q[mask]))
                    scores[model] = (log_q * scored[:, useful][:, None, :]).sum(axis=2)  # (K, R + 1)
            weighted = np.asarray(self.bets)[None, :, None, None] * scores[:, None, :, :]  # (M, n_bets, K, R + 1)
            weighted = weighted.reshape(N_MODELS * n_bets, len(features), -1)
            log_e = math.log(self.n_permutations + 1) + weighted[:, :, 0] - _logsumexp(weighted, axis=2)
            # the model learns from the block's own frames [t_i0, t_i1) and the real commands up to them
            in_block = (t >= t_anchor) & (t < t_end)
            known = np.arange(int(np.searchsorted(commands, t_anchor - cap - width, side="left")), i1 + 1)
            lags = t[in_block][None, :] - commands[known][:, None]  # (C, F)
            lag_bin = np.floor(lags / width + 1e-9).astype(np.int64)
            hit = (lags >= 0) & (lag_bin < n_lags)
            visible = hit.sum(axis=0)
            single = visible == 1
            use = defined[:, in_block]
            moved_block = moved[:, in_block]
            which = np.argmax(hit, axis=0)  # the one command of single-command frames
            for f in np.flatnonzero(single):
                c = known[which[f]]
                lag = lag_bin[which[f], f]
                joints = np.flatnonzero(sets[c])
                frames_per_lag[:, joints, lag] += use[:, f][:, None]
                moved_per_lag[:, joints, lag] += (use[:, f] & moved_block[:, f])[:, None]
            none = visible == 0
            scored_frames, scored_moves = use.sum(axis=1), (use & moved_block).sum(axis=1)
            frames_per_lag[:, n_joints, 0] = (use & none[None, :]).sum(axis=1)
            moved_per_lag[:, n_joints, 0] = (use & moved_block & none[None, :]).sum(axis=1)
        else:
            scored_frames = scored_moves = np.zeros(len(features), dtype=np.int64)
        decision_time = float(frames_s[hi]) if hi < frames_s.size else float(frames_s[-1])
        n_commands = int(np.searchsorted(commands, decision_time, side="right"))
        for k, name in enumerate(features):
            state = self._states[name]
            wealth_now[name] = self._bet(state, log_e[:, k], decision_time, n_commands, decide_log)
            state.counts[..., 0] += frames_per_lag[k]
            state.counts[..., 1] += moved_per_lag[k]
            state.n_frames += int(scored_frames[k])
            state.n_moved += int(scored_moves[k])
        if self.keep_history:
            self.history.append((due, wealth_now))
        # the next block waits after its end command only as long as some feature's response
        # lag says its frames still count (a function of the past: predictable)
        _, _, responds = self._model(features, n_joints, n_lags)
        response_lag = np.where(responds.any(axis=1), responds.argmax(axis=1), 0)
        horizon = np.minimum(np.maximum(response_lag - 1, 0) * width, self.lag)
        frame_s = self._median_dt if np.isfinite(self._median_dt) else 0.0
        self._wait_s = float(min(self.lag, horizon.max(initial=0.0) + frame_s))
