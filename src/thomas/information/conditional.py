"""Conditional mutual information and transfer entropy of integer-coded samples, bits by default.

``I(X;Y|Z) = H(X,Z) + H(Y,Z) - H(X,Y,Z) - H(Z)``, each entropy estimated with one estimator of
:mod:`thomas.information.entropy`; the plug-in value is computed directly from the joint table as
``(1/N) [sum f(n_xyz) - sum f(n_xz) - sum f(n_yz) + sum f(n_z)]``, ``f(n) = n log n``.

Transfer entropy from a source series to a target series [Schreiber2000]_ is a conditional MI of
embedded histories:

``T(source -> target) = I(target_t ; source_{t-delay-l+1 .. t-delay} | target_{t-k .. t-1})``,

over the times ``t`` at which every index is inside the series. It is the information the
source's past adds about the target's next value beyond what the target's own past already
tells: the standard directed measure of neuroscience (JIDT [Lizier2014]_, IDTxl). For a robot,
"does my command stream drive this feature's movement?".

Significance (:func:`transfer_entropy_test`) must respect autocorrelation: an iid test on frame
data flags independent bursty movers. Two valid nulls, as for MI
(:mod:`thomas.information.significance`):

- circular shift of the *source* (its embedded history series), all shifts at once: by the
  chain rule ``I(X;Y|Z) = I((X,Z);Y) - I(Z;Y)``, which the plug-in estimates satisfy exactly, the
  TE at every shift is the difference of two masked circular-shift MIs
  (:func:`thomas.information.significance.circular_shift_mi`);
- schedule redraw, where the source is the robot's own commands drawn from a known law: the TE
  with re-drawn sources against the same target data (exact).

Both take many targets (and many sources) at once; Benjamini–Hochberg (or any correction of
:data:`thomas.information.significance.CORRECTIONS`) runs across all pairs.

References
----------
.. [Schreiber2000] T. Schreiber, "Measuring information transfer", *Phys. Rev. Lett.* 85 (2000)
   461-464.
.. [Lizier2014] J. T. Lizier, "JIDT: an information-theoretic toolkit for studying the dynamics of
   complex systems", *Front. Robot. AI* 1 (2014) 11.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from scipy.special import xlogy

from thomas.errors import InputError
from thomas.information.entropy import (
    EntropyEstimator,
    PluginEstimator,
    _check_base,
    get_estimator,
    nats_to_base,
    validate_counts,
)
from thomas.information.mutual_information import (
    MAX_TABLE_CELLS,
    _category_count,
    contingency_table,
    validate_codes,
)
from thomas.information.significance import (
    DEFAULT_CLUSTER_QUANTILE,
    ScheduleRedrawNull,
    circular_shift_mi,
    correct,
    declustered_p_values,
    min_shift_for,
    resampling_p_values,
    shift_null,
)

__all__ = [
    "conditional_mutual_information",
    "conditional_mutual_information_table",
    "transfer_entropy",
    "transfer_entropy_test",
    "TransferEntropyResult",
    "TE_TESTS",
]

TE_TESTS = ("circular-shift", "schedule-redraw")
"""Null models of :func:`transfer_entropy_test`."""


# ------------------------------------------------------------------------------ conditional MI


def _joint_codes(columns: np.ndarray, name: str) -> tuple[np.ndarray, int]:
    """One code per row of an (N, d) array of codes (mixed radix), and the number of codes."""
    codes = np.zeros(columns.shape[0], dtype=np.int64)
    cells = 1
    for column in range(columns.shape[1]):
        values = validate_codes(columns[:, column], name=f"{name}[:, {column}]").astype(np.int64)
        if values.min() < 0:
            index = int(np.flatnonzero(values < 0)[0])
            raise InputError(f"{name}[{index}, {column}] = {values[index]} is negative; codes must be 0, 1, ...")
        size = int(values.max()) + 1
        if cells * size > MAX_TABLE_CELLS:
            raise InputError(
                f"{name} has more than {MAX_TABLE_CELLS} joint values; recode it first, e.g. "
                "numpy.unique(z, axis=0, return_inverse=True)"
            )
        codes = codes * size + values
        cells *= size
    return codes, cells


def _conditioning_codes(z, size: int) -> np.ndarray:
    array = np.asarray(z)
    if array.ndim == 1:
        array = array[:, None]
    if array.ndim != 2 or array.shape[1] == 0:
        raise InputError(f"z must be 1-D codes or 2-D (N, d) columns of codes, got shape {np.shape(z)}")
    if array.shape[0] != size:
        raise InputError(f"z must have the length of x and y, got {array.shape[0]} and {size}")
    codes, _ = _joint_codes(array, "z")
    return np.unique(codes, return_inverse=True)[1].reshape(-1)  # dense codes 0 .. n_z-1


def _cmi_table(x, y, z_codes) -> np.ndarray:
    """Joint counts, shape (n_z, n_x, n_y)."""
    x = validate_codes(x, name="x")
    y = validate_codes(y, name="y")
    if x.size != y.size or x.size != z_codes.size:
        raise InputError(f"x, y and z must have the same length, got {x.size}, {y.size} and {z_codes.size}")
    n_x = _category_count(x, None, "x")
    n_z = int(z_codes.max()) + 1
    table = contingency_table(z_codes * n_x + x.astype(np.int64), y, n_z * n_x)
    return table.reshape(n_z, n_x, -1)


def conditional_mutual_information(
    x, y, z, estimator: str | EntropyEstimator = "plugin", base: float = 2.0
) -> float:
    """Conditional mutual information ``I(X;Y|Z)`` of integer-coded samples.

    Parameters
    ----------
    x, y : array_like of int, shape (N,)
        Paired samples coded ``0, 1, ...``.
    z : array_like of int, shape (N,) or (N, d)
        The conditioning variable, or ``d`` conditioning variables (taken jointly).
    estimator : str or EntropyEstimator
        Entropy estimator for the four entropies (see
        :data:`thomas.information.entropy.ESTIMATORS`).
    base : float
        2 for bits (default), ``numpy.e`` for nats.

    Returns
    -------
    float
        ``I(X;Y|Z)`` in units of ``base``; ``>= 0`` for the plug-in estimator.

    Examples
    --------
    >>> x = [0, 0, 1, 1]; z = [0, 1, 0, 1]; y = [0, 1, 1, 0]   # y = x XOR z
    >>> conditional_mutual_information(x, y, z)
    1.0
    """
    size = np.shape(x)[0] if np.ndim(x) == 1 else -1
    if size < 0:
        raise InputError(f"x must be a 1-D array of integer codes, got shape {np.shape(x)}")
    table = _cmi_table(x, y, _conditioning_codes(z, size))
    return float(conditional_mutual_information_table(table, estimator=estimator, base=base))


def conditional_mutual_information_table(table, estimator: str | EntropyEstimator = "plugin", base: float = 2.0):
    """``I(X;Y|Z)`` of a joint table ``(k_z, k_x, k_y)`` or of a stack ``(..., k_z, k_x, k_y)``.

    Parameters
    ----------
    table : array_like
        Joint counts ``n[z, x, y]`` (non-negative integers, each table with a positive total).
    estimator : str or EntropyEstimator
        Entropy estimator; estimators that use the number of bins (``nsb``) take the full table
        sizes ``K = k_x k_z``, ``k_y k_z``, ``k_x k_y k_z``, ``k_z``.
    base : float
        2 for bits (default), ``numpy.e`` for nats.

    Returns
    -------
    float or numpy.ndarray of shape (...)
    """
    chosen = get_estimator(estimator)
    base = _check_base(base)
    array = np.asarray(table)
    if array.ndim < 3:
        raise InputError(f"table must have shape (k_z, k_x, k_y) or (..., k_z, k_x, k_y), got {array.shape}")
    batch_shape = array.shape[:-3]
    k_z, k_x, k_y = array.shape[-3:]
    joint = validate_counts(array.reshape(-1, k_z * k_x * k_y), name="table").reshape(-1, k_z, k_x, k_y)
    xz = joint.sum(axis=3).reshape(joint.shape[0], -1)
    yz = joint.sum(axis=2).reshape(joint.shape[0], -1)
    zs = joint.sum(axis=(2, 3))
    flat = joint.reshape(joint.shape[0], -1)
    if isinstance(chosen, PluginEstimator):
        total = flat.sum(axis=1)
        nats = (
            xlogy(flat, flat).sum(axis=1)
            - xlogy(xz, xz).sum(axis=1)
            - xlogy(yz, yz).sum(axis=1)
            + xlogy(zs, zs).sum(axis=1)
        ) / total
        nats = np.maximum(nats, 0.0)
    else:
        nats = chosen.nats(xz) + chosen.nats(yz) - chosen.nats(flat) - chosen.nats(zs)
    result = nats_to_base(nats, base).reshape(batch_shape)
    return float(result) if result.ndim == 0 else result


# ---------------------------------------------------------------------------- transfer entropy


def _check_lags(k, l, delay) -> tuple[int, int, int]:
    def integer(value, name, minimum):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
            raise InputError(f"{name} must be an integer >= {minimum}, got {value!r}")
        return int(value)

    return integer(k, "k", 0), integer(l, "l", 1), integer(delay, "delay", 0)


def _series(values, mask, name: str) -> tuple[np.ndarray, np.ndarray, bool]:
    """(rows, N) codes with undefined entries set to 0, the (rows, N) mask, and whether 1-D."""
    array = np.asarray(values)
    if array.ndim not in (1, 2):
        raise InputError(f"{name} must be 1-D (one series) or 2-D (one series per row), got shape {array.shape}")
    single = array.ndim == 1
    array = np.atleast_2d(array)
    if mask is None:
        defined = np.ones(array.shape, dtype=bool)
    else:
        defined = np.asarray(mask)
        if defined.dtype != np.bool_:
            raise InputError(f"{name}_mask must be a boolean array (True where defined), got dtype {defined.dtype}")
        defined = np.atleast_2d(defined)
        if defined.shape != array.shape:
            raise InputError(f"{name}_mask must have the shape of {name}, got {defined.shape} and {array.shape}")
        if not defined.any():  # nothing to estimate from: refuse rather than return NaN
            raise InputError(f"{name}_mask is False everywhere: no sample of the {name} is defined")
    filled = np.where(defined, array, 0)
    if filled.shape[1] == 0:
        raise InputError(f"{name} is empty: transfer entropy needs samples")
    codes = validate_codes(filled.reshape(-1), name=f"{name} (flattened)").astype(np.int64).reshape(filled.shape)
    if codes.min() < 0:
        row, column = (int(i) for i in np.argwhere(codes < 0)[0])
        where = f"[{column}]" if single else f"[{row}, {column}]"
        raise InputError(f"{name}{where} = {codes[row, column]} is negative; codes must be 0, 1, ...")
    return codes, defined, single


def _histories(codes, defined, first_lag: int, count: int, start: int, alphabet: int):
    """Codes of ``(s_{t-first_lag-count+1}, ..., s_{t-first_lag})`` for ``t = start .. N-1`` per
    row, mixed radix with ``alphabet``, and where all of them are defined."""
    size = codes.shape[1]
    history = np.zeros((codes.shape[0], size - start), dtype=np.int64)
    valid = np.ones((codes.shape[0], size - start), dtype=bool)
    for lag in range(first_lag, first_lag + count):
        history = history * alphabet + codes[:, start - lag : size - lag]
        valid &= defined[:, start - lag : size - lag]
    return history, valid


@dataclass(frozen=True)
class _Embedding:
    """Target's next value and past (``joint`` = next * n_past + past), source's past, masks."""

    joint: np.ndarray  # (F, M)
    past: np.ndarray  # (F, M)
    past_codes: int  # joint // past_codes is the next value
    target_valid: np.ndarray  # (F, M)
    source: np.ndarray  # (S, M)
    source_valid: np.ndarray  # (S, M)
    single_source: bool
    single_target: bool
    masked: bool


def _embed(source, target, k, l, delay, source_mask, target_mask) -> _Embedding:
    k, l, delay = _check_lags(k, l, delay)
    source_codes, source_defined, single_source = _series(source, source_mask, "source")
    target_codes, target_defined, single_target = _series(target, target_mask, "target")
    size = target_codes.shape[1]
    if source_codes.shape[1] != size:
        raise InputError(f"source and target must have the same length, got {source_codes.shape[1]} and {size}")
    start = _first_time(k, l, delay)
    if size - start < 2:
        raise InputError(
            f"{size} samples leave {max(size - start, 0)} times with the whole history "
            f"(k = {k}, l = {l}, delay = {delay}); need at least 2"
        )
    n_target = int(target_codes.max()) + 1
    n_source = int(source_codes.max()) + 1
    if n_target ** (k + 1) * n_source**l > MAX_TABLE_CELLS:
        raise InputError(
            f"the histories have {n_target}^{k + 1} x {n_source}^{l} joint values (> {MAX_TABLE_CELLS}); "
            "use shorter histories or fewer codes"
        )
    past, past_valid = _histories(target_codes, target_defined, 1, k, start, n_target)
    next_value, next_valid = _histories(target_codes, target_defined, 0, 1, start, n_target)
    source_past, source_valid = _histories(source_codes, source_defined, delay, l, start, n_source)
    return _Embedding(
        joint=next_value * n_target**k + past,
        past=past,
        past_codes=n_target**k,
        target_valid=past_valid & next_valid,
        source=source_past,
        source_valid=source_valid,
        single_source=single_source,
        single_target=single_target,
        masked=source_mask is not None or target_mask is not None,
    )


def _first_time(k: int, l: int, delay: int) -> int:  # noqa: E741
    """First time with the whole history inside the series."""
    return max(k, delay + l - 1)


def _with_source(embedding: _Embedding, source, k, l, delay, source_mask) -> _Embedding:  # noqa: E741
    """The embedding with a new source series (same shape), e.g. one from a re-drawn schedule."""
    codes, defined, single = _series(source, source_mask, "source")
    if codes.shape[1] != embedding.joint.shape[1] + _first_time(k, l, delay) or single != embedding.single_source:
        raise InputError(f"a re-drawn source must have the shape of the source, got {np.shape(source)}")
    history, valid = _histories(codes, defined, delay, l, _first_time(k, l, delay), int(codes.max()) + 1)
    return dataclasses.replace(embedding, source=history, source_valid=valid)


def _shape_pairs(values: np.ndarray, embedding: _Embedding):
    """(S, F, ...) -> the shape the inputs ask for: drop the axes of 1-D source / target."""
    if embedding.single_target:
        values = values[:, 0]
    if embedding.single_source:
        values = values[0]
    return values


def _te_pairs(embedding: _Embedding, estimator, base) -> np.ndarray:
    """TE for every (source row, target row), shape (S, F)."""
    n_sources, n_targets = embedding.source.shape[0], embedding.joint.shape[0]
    out = np.empty((n_sources, n_targets))
    for s in range(n_sources):
        for f in range(n_targets):
            keep = embedding.target_valid[f] & embedding.source_valid[s]
            if not keep.any():
                out[s, f] = np.nan
                continue
            past = embedding.past[f][keep]
            next_value = embedding.joint[f][keep] // embedding.past_codes
            table = _cmi_table(next_value, embedding.source[s][keep], past)
            out[s, f] = conditional_mutual_information_table(table, estimator=estimator, base=base)
    return out


def transfer_entropy(
    source,
    target,
    k: int = 1,
    l: int = 1,  # noqa: E741 - the standard name of the source history length
    delay: int = 1,
    estimator: str | EntropyEstimator = "plugin",
    base: float = 2.0,
    *,
    source_mask=None,
    target_mask=None,
):
    """Transfer entropy ``T(source -> target)`` of integer-coded series.

    ``T = I(target_t ; source_{t-delay-l+1 .. t-delay} | target_{t-k .. t-1})`` over the times
    ``t >= max(k, delay + l - 1)`` (module docstring). With ``k = 0`` it is the lagged MI
    ``I(target_t ; source history)``.

    Parameters
    ----------
    source : array_like of int, shape (N,) or (S, N)
        Source series (e.g. "a command was issued in this frame"), or one per row.
    target : array_like of int, shape (N,) or (F, N)
        Target series (e.g. "the feature moved in this frame"), or one per row.
    k : int
        Target history length (>= 0).
    l : int
        Source history length (>= 1).
    delay : int
        Lag of the most recent source value used (>= 0; 1 = the previous sample).
    estimator : str or EntropyEstimator
        Entropy estimator for the four entropies of the conditional MI.
    base : float
        2 for bits (default), ``numpy.e`` for nats.
    source_mask, target_mask : array_like of bool, shapes of ``source`` and ``target``, optional
        True where defined; a time ``t`` counts only if every sample it uses is defined (codes
        where the mask is False are ignored).

    Returns
    -------
    float or numpy.ndarray
        In units of ``base``: a float for 1-D source and target; shape (F,) for one source and
        many targets, (S,) for many sources and one target, (S, F) for all pairs. NaN for a pair
        with no time defined throughout.
    """
    base = _check_base(base)
    chosen = get_estimator(estimator)
    embedding = _embed(source, target, k, l, delay, source_mask, target_mask)
    values = _shape_pairs(_te_pairs(embedding, chosen, base), embedding)
    return float(values) if np.ndim(values) == 0 else values


@dataclass(frozen=True)
class TransferEntropyResult:
    """Outcome of :func:`transfer_entropy_test`; arrays shaped as :func:`transfer_entropy`'s value.

    Attributes
    ----------
    statistic : float or numpy.ndarray
        Plug-in transfer entropy (units of ``base``).
    p_value : float or numpy.ndarray
        ``(k + 1) / (n_null + 1)`` resampling p-values.
    adjusted : float or numpy.ndarray
        p-values adjusted across all pairs by ``correction`` (q-values for ``"bh"``).
    reject : bool or numpy.ndarray of bool
        ``adjusted <= alpha``.
    method : str
        ``"circular-shift"`` or ``"schedule-redraw"``.
    correction : str
    n_null : int
        Null statistics behind each p-value.
    """

    statistic: Any
    p_value: Any
    adjusted: Any
    reject: Any
    method: str
    correction: str
    n_null: int


def transfer_entropy_test(
    source,
    target,
    k: int = 1,
    l: int = 1,  # noqa: E741
    delay: int = 1,
    *,
    test: str = "circular-shift",
    min_shift: int | None = None,
    cluster_quantile: float | None = DEFAULT_CLUSTER_QUANTILE,
    redraw: Callable[[np.random.Generator], Any] | None = None,
    n_redraws: int = 200,
    seed: int | np.random.Generator | None = None,
    source_mask=None,
    target_mask=None,
    correction: str = "bh",
    alpha: float = 0.05,
    base: float = 2.0,
) -> TransferEntropyResult:
    """Is ``T(source -> target) > 0``? Tests valid on autocorrelated series, corrected across pairs.

    ``test="circular-shift"`` (default): the null is the TE with the source's embedded history
    series shifted circularly by ``s``, ``min_shift <= s <= M - min_shift`` (``M`` the number of
    embedded times), all shifts at once by FFT through the chain rule
    ``I(X;Y|Z) = I((X,Z);Y) - I(Z;Y)`` (plug-in, exact). Shifting keeps each series' own temporal
    structure and breaks any coupling. Assumptions as
    :func:`thomas.information.significance.circular_shift_test`: source and target independent
    processes under the null, one (approximately) stationary, autocorrelation much shorter than
    ``min_shift``.

    ``test="schedule-redraw"``: the source is a function of the robot's own command schedule,
    drawn from a known law; ``redraw(rng)`` returns a new source series (shape of ``source``)
    from that law. Exact at any autocorrelation when the law is right.

    Parameters
    ----------
    source, target, k, l, delay, source_mask, target_mask
        As in :func:`transfer_entropy`.
    test : {"circular-shift", "schedule-redraw"}
    min_shift : int, optional
        Circular shift: smallest shift used, default ``max(1, M // 20)``.
    cluster_quantile : float or None
        Circular shift: p-values count the null in clusters of neighbouring shifts
        (:func:`thomas.information.significance.declustered_p_values`, clusters = runs above this
        quantile of the null; default 0.9), because neighbouring shifts give nearly the same
        statistic; ``None``: the plain ``(k + 1) / (n + 1)``, whose tail is anti-conservative.
    redraw : callable ``(numpy.random.Generator) -> source``, optional
        Schedule redraw: required. With ``source_mask``, the mask is kept for re-drawn sources.
    n_redraws : int
        Schedule redraw: number of re-drawn sources.
    seed : int, numpy.random.Generator or None
        Schedule redraw: randomness for ``redraw``.
    correction : str
        Multiple-testing correction across all (source, target) pairs
        (:func:`thomas.information.significance.correct`: ``bh``, ``by``, ``holm``, ``bonferroni``).
    alpha : float
        Level of the correction, in (0, 1).
    base : float
        Units of the statistic.

    Returns
    -------
    TransferEntropyResult
    """
    base = _check_base(base)
    if test not in TE_TESTS:
        raise InputError(f"unknown transfer-entropy test {test!r}; valid: {', '.join(TE_TESTS)}")
    correct(np.zeros(0), correction, alpha)  # checks the name and alpha before any work
    if cluster_quantile is not None and not 0.0 < cluster_quantile < 1.0:
        raise InputError(f"cluster_quantile must be in (0, 1) or None, got {cluster_quantile!r}")
    embedding = _embed(source, target, k, l, delay, source_mask, target_mask)
    plugin = get_estimator("plugin")
    if test == "circular-shift":
        if redraw is not None:
            raise InputError("redraw= is for test='schedule-redraw'; the circular shift needs none")
        observed, null = _circular_shift_te(embedding, min_shift, base)
    else:
        if redraw is None:
            raise InputError("test='schedule-redraw' needs redraw=, a function (Generator) -> new source series")
        observed = _te_pairs(embedding, plugin, base)

        def statistic(new_source):
            drawn = _with_source(embedding, new_source, k, l, delay, source_mask)
            return np.nan_to_num(_te_pairs(drawn, plugin, base), nan=0.0).reshape(-1)

        null = ScheduleRedrawNull(redraw, n_redraws, seed).null(statistic)
        null = np.moveaxis(null, 0, -1).reshape(observed.shape + (-1,))
    testable = np.isfinite(observed)
    if test == "circular-shift" and cluster_quantile is not None:
        flat = declustered_p_values(np.nan_to_num(observed).reshape(-1), null.reshape(-1, null.shape[-1]),
                                    cluster_quantile)
        p = np.where(testable, flat.reshape(observed.shape), 1.0)
    else:
        p = np.where(testable, resampling_p_values(np.nan_to_num(observed), null), 1.0)
    reject, adjusted = correct(p.reshape(-1), correction, alpha)
    return TransferEntropyResult(
        statistic=_scalar(_shape_pairs(observed, embedding)),
        p_value=_scalar(_shape_pairs(p, embedding)),
        adjusted=_scalar(_shape_pairs(adjusted.reshape(p.shape), embedding)),
        reject=_scalar(_shape_pairs(reject.reshape(p.shape), embedding)),
        method=test,
        correction=correction,
        n_null=int(null.shape[-1]),
    )


def _scalar(value):
    if np.ndim(value) == 0:
        value = np.asarray(value).item()
    return value


def _circular_shift_te(embedding: _Embedding, min_shift, base) -> tuple[np.ndarray, np.ndarray]:
    """Observed TE (S, F) and the null at the allowed shifts (S, F, n)."""
    size = embedding.joint.shape[1]
    min_shift = min_shift_for(size, min_shift)
    n_sources, n_targets = embedding.source.shape[0], embedding.joint.shape[0]
    shifted = np.empty((n_sources, n_targets, size))
    for s in range(n_sources):
        masks = {}
        if embedding.masked:
            masks = {"x_mask": embedding.target_valid, "y_mask": embedding.source_valid[s]}
        with_next = circular_shift_mi(embedding.joint, embedding.source[s], base=base, **masks)
        past_only = circular_shift_mi(embedding.past, embedding.source[s], base=base, **masks)
        shifted[s] = np.maximum(with_next - past_only, 0.0)
    observed = shifted[..., 0].copy()
    if embedding.masked:  # a pair with no time defined throughout has no statistic
        for s in range(n_sources):
            empty = ~(embedding.target_valid & embedding.source_valid[s][None, :]).any(axis=1)
            observed[s, empty] = np.nan
    return observed, shift_null(shifted, min_shift)
