"""Which joints move a feature: a conditional randomisation test per (feature, joint).

A babbling command sets targets for some joints (``commands.csv``: one row per commanded joint,
``t, joint, target``). For a feature and a joint ``j`` the question is whether the feature's
response to a command depends on what the command did to joint ``j``, *given what it did to the
other joints*.

* **Drive** of joint ``j`` at command ``c``: ``|target_j(c) - target_j(previous command of j)|``
  (radians or whatever unit the targets have) if ``j`` is commanded at ``c``, else 0; the first
  command of a joint counts its distance to that joint's mean target.
* **Response** of the feature to command ``c``: its net displacement vector (pixels) between the first
  and the last frame it is seen in ``[c + delay, c_next + delay)``, ``delay`` the feature's
  efferent-afferent delay (:func:`thomas.selfdetect.delay.efferent_afferent_delay`; 0 if it
  cannot be estimated). A reach moves a marker by many pixels, jitter by about one; commands
  whose window holds fewer than 2 sightings are left out.
* **Statistics**, each after taking out what the *other* joints explain (least squares; the
  residual depends only on the response and the other joints, so it is the same under every
  permutation below):

  - *size*: the ranks of the response's length, regressed on the other joints (whether each was
    commanded where that varies, else the size of its target change); the residual's correlation
    with "joint ``j`` commanded" or with its drive, whichever is larger (one-sided: moving a joint
    that carries the feature moves it more);
  - *linear*: the displacement vector, regressed on the other joints' signed target changes; the
    residual's sum of squares explained by joint ``j``'s signed change (an image displacement is
    locally linear in the joint changes, its Jacobian).

  The two are standardised over the observed value and its permutations and the larger one is
  the test statistic (a symmetric function of the permutations, so the test stays exact); the
  linear one only where the other joints' signed changes explain at least
  :data:`LINEAR_MIN_EXPLAINED` of the displacement (a choice made without joint ``j``).
* **Null** (the feature does not depend on joint ``j`` given the other joints): joint ``j``'s
  rows (whether it was commanded, and its target) are permuted across the commands that command
  at least one *other* joint, and the drive is recomputed. This is exact (a conditional
  randomisation test) when joint ``j``'s (commanded, target) pairs are exchangeable across those
  commands and independent of the other joints -- true for babbling that picks joints and targets
  independently at random (the synthetic recordings; the simulated world, which commands every
  joint, or with ``joint_probability < 1`` a random subset, with uniform random targets). p-values are ``(k + 1) / (n + 1)``.
* **Joint j's targets** are also shuffled among the commands that set it (the drive recomputed):
  exact for the same reason, and the only randomisation left when every command sets one joint
  (single-joint babbling: no command sets ``j`` together with another joint, so the first
  permutation moves nothing) or every joint (all-joint babbling: only the sizes of the target
  changes tell the joints apart).
* **Commands that set joint j alone** (single-joint babbling): a one-sided binomial test of the
  number of them after which the feature's net displacement exceeds its movement threshold,
  against :data:`ALONE_NULL_MOVE_RATE` (an assumption about the null, stated there; not exact).
  Where both tests run the pair's p-value is ``2 min(p_permutation, p_alone)`` (Bonferroni).
* **Error control**: Benjamini-Hochberg at ``alpha`` over all (feature, joint) pairs tested
  (:func:`thomas.information.significance.correct`); only features already declared self are
  tested (the others get no joints).

On ground truth: a marker on link ``k`` moves with joints ``0 .. k`` (synthetic ``arm{k}`` and
``hand``: :mod:`thomas.selfdetect.synthetic`; the simulated robot:
:mod:`thomas.experiments.babbling`).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.stats import binom, rankdata

from thomas.errors import InputError
from thomas.information.significance import correct
from thomas.selfdetect.delay import efferent_afferent_delay
from thomas.selfdetect.variables import FrameVariables

__all__ = ["DEFAULT_N_PERMUTATIONS", "command_matrix", "joint_p_values", "joint_sets"]

DEFAULT_N_PERMUTATIONS = 999
"""Permutations per (feature, joint) pair."""
LINEAR_MIN_EXPLAINED = 0.2
"""The linear statistic is used when the other joints' signed changes explain this share of the
displacements (a Jacobian-like world such as the simulated arm; not random-direction reaches)."""
ALONE_NULL_MOVE_RATE = 0.1
"""Commands that set joint ``j`` alone: under "joint j does not move the feature" its net
displacement over the response window exceeds its movement threshold in at most this share of
them (jitter alone: the false-move rate, 1%; the rest allows for the tail of an earlier reach)."""
DELAY_BOOTSTRAP = 10
"""Bootstrap resamples when a delay has to be estimated here (only the point estimate is used)."""


def command_matrix(commands: pd.DataFrame) -> tuple[np.ndarray, tuple[str, ...], np.ndarray, np.ndarray]:
    """Commands as matrices over (command time, joint).

    Parameters
    ----------
    commands : pandas.DataFrame
        Columns ``t, joint`` and optionally ``target`` (default 1 for every row).

    Returns
    -------
    times : ndarray, shape (C,)
        Distinct command times, seconds, increasing.
    joints : tuple of str, length J
        Joint names in order of first appearance.
    commanded : ndarray of bool, shape (C, J)
    targets : ndarray, shape (C, J)
        NaN where not commanded.
    """
    if "joint" not in commands.columns:
        raise InputError("which joints move a feature needs a 'joint' column in the commands")
    t = commands["t"].to_numpy(dtype=np.float64)
    names = commands["joint"].astype(str).to_numpy()
    times, row = np.unique(t, return_inverse=True)
    # joints in the order the commands list them: mean position of a joint's row within its command
    within = np.zeros(t.size)
    order = np.argsort(row, kind="stable")
    starts = np.searchsorted(row[order], np.arange(times.size))
    within[order] = np.arange(t.size) - starts[row[order]]
    frame = pd.DataFrame({"joint": names, "within": within})
    ranked = frame.groupby("joint", sort=False)["within"].mean().sort_values(kind="stable")
    joints = tuple(str(j) for j in ranked.index)
    column = np.array([joints.index(n) for n in names], dtype=np.int64) if names.size else np.zeros(0, np.int64)
    commanded = np.zeros((times.size, len(joints)), dtype=bool)
    targets = np.full((times.size, len(joints)), np.nan)
    commanded[row, column] = True
    values = commands["target"].to_numpy(dtype=np.float64) if "target" in commands.columns else np.ones(t.size)
    targets[row, column] = values
    return times, joints, commanded, targets


def _drive(commanded: np.ndarray, targets: np.ndarray, signed: bool = False) -> np.ndarray:
    """Drive per command for one joint's columns, shape (..., C) from (..., C) inputs.

    ``signed``: the change of target itself instead of its size.
    """
    filled = np.where(commanded, targets, np.nan)
    mean = np.nanmean(np.where(commanded, targets, np.nan), axis=-1, keepdims=True)
    # previous commanded target: forward fill along the commands
    size = filled.shape[-1]
    index = np.where(commanded, np.arange(size), -1)
    previous_index = np.maximum.accumulate(index, axis=-1)
    previous_index = np.concatenate([np.full(previous_index.shape[:-1] + (1,), -1), previous_index[..., :-1]], axis=-1)
    previous = np.take_along_axis(filled, np.maximum(previous_index, 0), axis=-1)
    previous = np.where(previous_index >= 0, previous, mean)
    change = targets - previous
    return np.where(commanded, change if signed else np.abs(change), 0.0)


def _ranks(values: np.ndarray) -> np.ndarray:
    """Average ranks along the last axis (ties share the mean rank)."""
    return rankdata(values, axis=-1)


def _correlation(x: np.ndarray, residual: np.ndarray) -> np.ndarray:
    """Pearson correlation of each row of ``x`` (..., C) with a fixed vector (C,); 0 if constant."""
    x = x - x.mean(axis=-1, keepdims=True)
    centred = residual - residual.mean()
    norm = np.sqrt((x**2).sum(axis=-1)) * np.sqrt((centred**2).sum())
    return np.where(norm > 1e-12, (x * centred).sum(axis=-1) / np.where(norm > 1e-12, norm, 1.0), 0.0)


def _explained(change: np.ndarray, residual: np.ndarray) -> np.ndarray:
    """Share of the residual displacement (C, 2) along each row of ``change`` (..., C): a linear fit."""
    centred = change - change.mean(axis=-1, keepdims=True)
    projection = centred @ residual  # (..., 2)
    norm = (centred**2).sum(axis=-1)
    return np.where(norm > 1e-12, (projection**2).sum(axis=-1) / np.where(norm > 1e-12, norm, 1.0), 0.0)


def _standardised(values: np.ndarray) -> np.ndarray:
    """(v - mean) / sd over the observed value and its permutations (a symmetric function of them)."""
    spread = values.std()
    return (values - values.mean()) / spread if spread > 0 else np.zeros_like(values)


def _statistic(commanded: np.ndarray, drive: np.ndarray, residual: np.ndarray) -> np.ndarray:
    """max(corr(commanded, residual), corr(drive, residual)) per row."""
    return np.maximum(_correlation(commanded.astype(np.float64), residual), _correlation(drive, residual))


def _responses(frames_s: np.ndarray, positions: np.ndarray, times: np.ndarray, delay_s: float) -> np.ndarray:
    """Net displacement vector (pixels, shape (C, 2)) of one feature over each command's window.

    NaN where the feature is seen fewer than 2 times in the window.

    positions (N, 2), NaN where not seen; windows ``[c + delay, c_next + delay)``.
    """
    seen = np.isfinite(positions[:, 0])
    size = frames_s.size
    index = np.arange(size)
    next_seen = np.where(seen, index, size)
    next_seen = np.minimum.accumulate(next_seen[::-1])[::-1]  # first seen frame >= i
    previous_seen = np.maximum.accumulate(np.where(seen, index, -1))  # last seen frame <= i
    starts = np.searchsorted(frames_s, times + delay_s, side="left")
    ends = np.concatenate([starts[1:], [size]])
    first = np.where(starts < size, next_seen[np.minimum(starts, size - 1)], size)
    last = np.where(ends > 0, previous_seen[np.maximum(ends - 1, 0)], -1)
    ok = (first < ends) & (last > first)
    out = np.full((times.size, 2), np.nan)
    out[ok] = positions[last[ok]] - positions[first[ok]]
    return out


def joint_p_values(
    commands: pd.DataFrame,
    variables: FrameVariables,
    positions: np.ndarray,
    features: list[str],
    *,
    n_permutations: int = DEFAULT_N_PERMUTATIONS,
    seed: int = 0,
    delays: dict[str, float | None] | None = None,
) -> tuple[tuple[str, ...], np.ndarray]:
    """p-values of "feature responds to joint j" for every (feature, joint) pair.

    Parameters
    ----------
    commands : pandas.DataFrame
        ``t, joint, target``.
    variables : FrameVariables
    positions : ndarray, shape (K, N, 2)
        Positions of every feature of ``variables`` on its frame grid, pixels (NaN not seen).
    features : list of str
        Features to test.
    n_permutations : int
    seed : int
    delays : dict of str to float, optional
        Known efferent-afferent delays (seconds); the others are estimated.

    Returns
    -------
    joints : tuple of str, length J
    p : ndarray, shape (len(features), J)
    """
    times, joints, commanded, targets = command_matrix(commands)
    rng = np.random.default_rng(seed)
    p = np.ones((len(features), len(joints)))
    # one set of permutations per joint, shared by the features
    permuted, permuted_targets = [], []
    for j in range(len(joints)):
        others = np.delete(commanded, j, axis=1).any(axis=1) if len(joints) > 1 else np.ones(times.size, bool)
        eligible = np.flatnonzero(others)
        index = np.tile(np.arange(times.size), (n_permutations, 1))
        if eligible.size > 1:
            shuffled = np.argsort(rng.random((n_permutations, eligible.size)), axis=1)
            index[:, eligible] = eligible[shuffled]
        # and joint j's targets shuffled among the commands that (after the first step) set it
        target_index = index.copy()
        for row in range(n_permutations):
            setting = np.flatnonzero(commanded[index[row], j])
            target_index[row, setting] = index[row, setting[rng.permutation(setting.size)]]
        permuted.append(index)
        permuted_targets.append(target_index)
    for row, name in enumerate(features):
        k = variables.features.index(name)
        delay = (delays or {}).get(name)
        if delay is None:
            estimate = efferent_afferent_delay(variables, k, seed=seed, n_bootstrap=DELAY_BOOTSTRAP)
            delay = estimate.delay_s if estimate is not None else 0.0
        displacement = _responses(variables.frame_times, positions[k], times, delay)
        keep = np.isfinite(displacement[:, 0])
        if keep.sum() < 3:
            continue
        y = _ranks(np.linalg.norm(displacement[keep], axis=1))
        vector = displacement[keep] - displacement[keep].mean(axis=0)
        for j in range(len(joints)):
            # what the other joints did explains part of the response: take it out first
            # (a function of the other joints only, so it is the same under every permutation)
            others = [c for c in range(len(joints)) if c != j]
            # which joints were commanded, where that varies; the target changes where it does not
            varies = [c for c in others if 0 < commanded[keep, c].sum() < keep.sum()]
            size_design = np.column_stack(
                [np.ones(int(keep.sum()))]
                + [commanded[keep, c].astype(np.float64) for c in varies]
                + [_drive(commanded[:, c], targets[:, c])[keep] for c in others if c not in varies]
            )
            residual = y - size_design @ np.linalg.lstsq(size_design, y, rcond=None)[0]
            signed_design = np.column_stack(
                [np.ones(int(keep.sum()))] + [_drive(commanded[:, c], targets[:, c], signed=True)[keep] for c in others]
            )
            vector_residual = vector - signed_design @ np.linalg.lstsq(signed_design, vector, rcond=None)[0]
            index = np.concatenate([np.arange(times.size)[None, :], permuted[j]])  # row 0: as observed
            target_index = np.concatenate([np.arange(times.size)[None, :], permuted_targets[j]])
            moved_j = commanded[index, j][:, keep]
            permuted_target = np.where(commanded[index, j], targets[target_index, j], np.nan)
            size_stat = _statistic(moved_j, _drive(commanded[index, j], permuted_target)[:, keep], residual)
            linear_stat = _explained(_drive(commanded[index, j], permuted_target, signed=True)[:, keep], vector_residual)
            # the linear statistic only where the other joints' signed changes already explain the
            # displacement (decided without joint j, so the choice is the same under permutation)
            explained = 1.0 - (vector_residual**2).sum() / max((vector**2).sum(), 1e-12)
            combined = _standardised(size_stat)
            if explained >= LINEAR_MIN_EXPLAINED:
                combined = np.maximum(combined, _standardised(linear_stat))
            p[row, j] = (1.0 + np.sum(combined[1:] >= combined[0] - 1e-12)) / (n_permutations + 1.0)
            # commands that set joint j alone: does the feature move after them at all?
            alone = keep & commanded[:, j] & (commanded.sum(axis=1) == 1)
            if alone.any():
                moves = int((np.linalg.norm(displacement[alone], axis=1) > variables.threshold_px[k]).sum())
                p_alone = float(binom.sf(moves - 1, int(alone.sum()), ALONE_NULL_MOVE_RATE))
                p[row, j] = min(1.0, 2.0 * min(p[row, j], p_alone))
    return joints, p


def joint_sets(
    commands: pd.DataFrame,
    variables: FrameVariables,
    positions: np.ndarray,
    features: list[str],
    *,
    alpha: float = 0.05,
    correction: str = "bh",
    n_permutations: int = DEFAULT_N_PERMUTATIONS,
    seed: int = 0,
    delays: dict[str, float | None] | None = None,
) -> dict[str, list[str]]:
    """The joints that move each feature (BH at ``alpha`` over all pairs; see module docstring).

    Returns
    -------
    dict of str to list of str
        Feature -> joint names (in the commands' order), for every feature in ``features``.
    """
    if not features:
        return {}
    joints, p = joint_p_values(
        commands, variables, positions, features, n_permutations=n_permutations, seed=seed, delays=delays
    )
    reject, _ = correct(p.ravel(), correction, alpha)
    reject = reject.reshape(p.shape)
    return {name: [joints[j] for j in np.flatnonzero(reject[row])] for row, name in enumerate(features)}
