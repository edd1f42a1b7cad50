"""One battery of protocol checks for every estimator, detector and strategy of the package.

:mod:`test_estimator_battery` finds what to check in the public exports and the registries (a
new estimator, detector, strategy, self test, entropy estimator or correction is checked
without editing it) and calls the checks below; each check raises ``AssertionError`` naming
what broke, and each is shown to fail on a deliberately broken subclass of a real
implementation.

Estimators (scikit-learn protocol, :func:`check_estimator_protocol`)
    the constructor stores its arguments unchanged and nothing else; :func:`sklearn.base.clone`
    gives an equal, unfitted estimator; ``set_params`` round-trips; ``fit`` returns self, leaves
    the parameters alone and is idempotent; a clone fitted on the same data agrees; a fitted
    estimator pickles and the copy gives the same result.
Exploration strategies (:data:`thomas.exploration.STRATEGIES`)
    constructible by name (:func:`check_strategy_by_name`); every constructor argument is stored
    under its own name, as given, and a strategy rebuilt from them has the same parameters and repr
    (:func:`check_strategy_params`); the same seed and state give the same decisions
    (:func:`check_strategy_determinism`); a clone makes the same decisions
    (:func:`check_strategy_clone`); a strategy pickled in mid-run continues with the same
    decisions (:func:`check_strategy_pickle`).
Other detectors (exported classes that fit or detect, :func:`check_detector_protocol`)
    constructor arguments stored under their names, as given, and round-tripping; the same result from
    running twice, from a rebuilt and from a pickled detector; a stream pickled in mid-run
    finishes with the same result.
Self tests (:data:`thomas.selfdetect.TESTS`, :func:`check_self_test`)
    ``start`` gives a fresh :class:`~thomas.selfdetect.procedure.Procedure` on every call; on a
    small synthetic recording it advances, decides (arrays of shape (K,), p-values in [0, 1],
    adjusted ones not smaller) and gives evidence; the same recipe gives the same evidence
    twice, and so do a pickled recipe and a procedure pickled after it ran.
Entropy estimators (:data:`thomas.information.entropy.ESTIMATORS`, :func:`check_entropy_estimator`)
    the registry key is the estimator's name; the value is deterministic, survives pickling,
    does not depend on the order of the bins, and a batch of rows gives what each row gives alone.
Corrections (:data:`thomas.information.significance.CORRECTIONS`, :func:`check_correction`)
    adjusted p-values in [p, 1], ``reject == (adjusted <= alpha)``, equivariant to the order of
    the input and monotone in p; equal to an independent oracle where one exists (scipy's
    :func:`scipy.stats.false_discovery_control` for BH and BY, the textbook formulas for Holm and
    Bonferroni).
"""

from __future__ import annotations

import copy
import dataclasses
import importlib
import inspect
import pickle
import pkgutil
from typing import Any, Callable

import numpy as np
import pandas as pd
from scipy.stats import false_discovery_control
from sklearn.base import BaseEstimator, clone

import thomas

# ----------------------------------------------------------------------------- discovery


def _missing_extra(error: ImportError) -> bool:
    """Whether ``error`` comes from an optional dependency (an extra of ``pyproject.toml``) that is
    not installed, as opposed to a defect of the package."""
    cause = error.__cause__ if isinstance(error.__cause__, ImportError) else error
    return getattr(cause, "name", None) in _EXTRA_MODULES or "extra" in str(error)


#: Top-level modules of the optional extras (sim, io, video, ray).
_EXTRA_MODULES = {"mujoco", "gymnasium", "mcap", "mcap_ros2", "rosbags", "imageio", "imageio_ffmpeg", "ray"}


def exported_classes() -> list[type]:
    """Every class in a subpackage's ``__all__``, once, sorted by module and name."""
    found: dict[str, type] = {}
    for module in pkgutil.iter_modules(thomas.__path__):
        if not module.ispkg:
            continue
        try:
            package = importlib.import_module(f"thomas.{module.name}")
        except ImportError as error:
            if _missing_extra(error):
                continue  # a subpackage of an extra that is not installed (the core-only suite)
            raise
        for name in getattr(package, "__all__", ()):
            value = getattr(package, name)
            if inspect.isclass(value):
                found[f"{value.__module__}.{value.__qualname__}"] = value
    return [found[key] for key in sorted(found)]


def public_estimators() -> list[type]:
    """The exported :class:`sklearn.base.BaseEstimator` subclasses."""
    return [cls for cls in exported_classes() if issubclass(cls, BaseEstimator)]


def public_detectors() -> list[type]:
    """The other exported classes that fit or detect (a stream detector, a signal detector); not
    the exploration strategies, checked on their own."""
    from thomas.exploration import ExplorationStrategy

    return [cls for cls in exported_classes() if not issubclass(cls, (BaseEstimator, ExplorationStrategy))
            and (hasattr(cls, "fit") or hasattr(cls, "detect"))]


# ----------------------------------------------------------------------------- estimators


def _same(a: Any, b: Any) -> bool:
    """Equal values (frames and arrays exactly, NaN equal to NaN, dataclasses and sequences item
    by item); ``False`` otherwise."""
    try:
        if isinstance(a, pd.DataFrame):
            pd.testing.assert_frame_equal(a, b)
            return True
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b)
            return True
    except AssertionError:
        return False
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        return type(a) is type(b) and all(_same(getattr(a, f.name), getattr(b, f.name))
                                          for f in dataclasses.fields(a))
    if isinstance(a, (list, tuple)):
        return isinstance(b, (list, tuple)) and len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float) and a != a:
        return b != b
    return bool(a == b)


def _pickled(value: Any) -> Any:
    try:
        return pickle.loads(pickle.dumps(value))
    except Exception as error:  # noqa: BLE001 -- any failure to pickle is a failed check
        raise AssertionError(f"{value!r} does not pickle: {error}") from error


def check_estimator_protocol(
    estimator, *, fit_args: tuple, fitted: Callable[[Any], Any], fit_kwargs: dict | None = None
) -> None:
    """Run the scikit-learn protocol checks on ``estimator`` (unfitted, non-default parameters if possible).

    Parameters
    ----------
    estimator
        An unfitted estimator.
    fit_args, fit_kwargs
        Passed to ``fit``.
    fitted : callable
        Extracts a comparable result from a fitted estimator (DataFrame, array or plain value).
    """
    fit_kwargs = fit_kwargs or {}
    params = estimator.get_params()
    # __init__ stores arguments only: no other public attribute, no fitted attribute
    public = {name for name in vars(estimator) if not name.startswith("_")}
    assert public == set(params), f"__init__ sets {sorted(public - set(params))} beyond its parameters"
    assert not any(name.endswith("_") for name in public)
    # clone: same parameters, a different object
    copied = clone(estimator)
    assert copied is not estimator
    assert copied.get_params().keys() == params.keys()
    for name, value in params.items():
        assert copied.get_params()[name] is value or copied.get_params()[name] == value, name
    # set_params round-trips
    again = clone(estimator).set_params(**params)
    assert again.get_params().keys() == params.keys()
    # fit returns self, is idempotent and leaves the parameters unchanged
    result = estimator.fit(*fit_args, **fit_kwargs)
    assert result is estimator, "fit does not return self"
    first = fitted(estimator)
    for name, value in params.items():
        assert estimator.get_params()[name] is value, f"fit changed parameter {name}"
    estimator.fit(*fit_args, **fit_kwargs)
    assert _same(first, fitted(estimator)), "fitting twice on the same data gives another result"
    # a clone fitted on the same data agrees
    assert _same(first, fitted(clone(estimator).fit(*fit_args, **fit_kwargs))), "a fitted clone disagrees"
    # pickling a fitted estimator keeps its result
    assert _same(first, fitted(_pickled(estimator))), "a pickled estimator gives another result"


# ----------------------------------------------------------------------------- not estimators


def constructor_params(obj) -> dict[str, Any]:
    """``obj``'s constructor arguments, read back from the attributes of the same names."""
    names = [p.name for p in inspect.signature(type(obj).__init__).parameters.values()
             if p.name != "self" and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]
    missing = [name for name in names if not hasattr(obj, name)]
    assert not missing, f"{type(obj).__name__} does not store {missing} under their own names"
    return {name: getattr(obj, name) for name in names}


def rebuilt(obj):
    """A new object built from ``obj``'s constructor arguments (scikit-learn's clone, for objects
    that are not estimators)."""
    return type(obj)(**copy.deepcopy(constructor_params(obj)))


# ----------------------------------------------------------------------------- strategies


def decision_problems(n_decisions: int = 40, seed: int = 0, n_patches: int = 64) -> list:
    """Candidate sets and outcomes of ``n_decisions`` decisions, fixed by ``seed``.

    Returns
    -------
    list of (CandidatePatches, ndarray of bool)
        Each decision's candidates and, per candidate, whether pressing it rings (used to update
        stateful strategies with the outcome of the chosen patch).
    """
    from thomas.exploration import CandidatePatches

    rng = np.random.default_rng(seed)
    problems = []
    for step in range(n_decisions):
        size = int(rng.integers(2, 12))
        patches = np.sort(rng.choice(n_patches, size, replace=False))
        buzzer = rng.uniform(0.0, 1.0, size)
        if step % 3 == 0:  # exact ties: the tie-breaking draw is exercised
            buzzer[:] = 0.5
        visual = np.column_stack([1.0 - buzzer, buzzer])
        counts = rng.integers(0, 4, size=(size, 2)) * (step % 2)
        problems.append((CandidatePatches(patches, visual, counts, smoothing=1.0), rng.random(size) < buzzer))
    return problems


def strategy_decisions(strategy, problems, rng: np.random.Generator, start: int = 0, stop: int | None = None):
    """Run ``strategy`` through ``problems[start:stop]`` (choose, then learn the outcome).

    Returns
    -------
    list of (int, float)
        Chosen position and its score (NaN for strategies that do not rank).
    """
    out = []
    for candidates, rings in problems[start:stop]:
        position, score = strategy.choose(candidates, rng)
        assert 0 <= position < len(candidates), f"position {position} outside the {len(candidates)} candidates"
        out.append((int(position), float(score)))
        strategy.update(int(candidates.patches[position]), float(candidates.visual_proba[position, 1]),
                        bool(rings[position]))
    return out


def check_strategy_by_name(name: str, strategies=None, make: Callable[[str], Any] | None = None) -> None:
    """``make_strategy(name)`` builds the registered class, whose ``name`` is ``name``.

    ``strategies`` and ``make`` default to :data:`thomas.exploration.STRATEGIES` and
    :func:`thomas.exploration.make_strategy`.
    """
    from thomas.exploration import STRATEGIES, make_strategy

    strategies = STRATEGIES if strategies is None else strategies
    strategy = (make or make_strategy)(name)
    assert type(strategy) is strategies[name], f"make_strategy({name!r}) gave a {type(strategy).__name__}"
    assert strategy.name == name, f"strategy registered as {name!r} calls itself {strategy.name!r}"


def _other_value(value):
    """A value of the same type as a numeric or boolean default, different from it; else ``None``."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 1
    if isinstance(value, float):
        return value / 2 if value else 0.5
    return None


def _check_stored_as_given(obj) -> None:
    """Each numeric or boolean constructor argument, set to another value, is stored as given."""
    params = constructor_params(obj)
    for name, value in params.items():
        other = _other_value(value)
        if other is not None:
            stored = constructor_params(type(obj)(**{**params, name: other}))[name]
            assert stored == other and type(stored) is type(other), f"{name}={other!r} is stored as {stored!r}"


def check_strategy_params(strategy) -> None:
    """Every constructor argument is stored under its name, as given (numbers and flags are also
    tried at another value, one at a time); a rebuilt strategy has the same ones and repr."""
    params = constructor_params(strategy)
    _check_stored_as_given(strategy)
    twin = rebuilt(strategy)
    assert constructor_params(twin).keys() == params.keys()
    for name, value in params.items():
        assert _same(constructor_params(twin)[name], value), f"parameter {name} does not round-trip"
    assert repr(twin) == repr(strategy), f"{twin!r} != {strategy!r}"


def check_strategy_determinism(make: Callable[[], Any], seed: int = 0) -> None:
    """Two strategies from ``make()`` decide the same on the same problems and seed."""
    problems = decision_problems(seed=seed)
    first = strategy_decisions(make(), problems, np.random.default_rng(seed))
    second = strategy_decisions(make(), problems, np.random.default_rng(seed))
    assert _same(first, second), "the same seed and state gave other decisions"


def check_strategy_clone(strategy, seed: int = 0) -> None:
    """A clone of an unused ``strategy`` makes the decisions ``strategy`` makes (it is used up)."""
    problems = decision_problems(seed=seed)
    twin = rebuilt(strategy)
    expected = strategy_decisions(strategy, problems, np.random.default_rng(seed))
    assert _same(strategy_decisions(twin, problems, np.random.default_rng(seed)), expected), (
        "a clone made other decisions (configuration outside the constructor?)"
    )


def check_strategy_pickle(strategy, seed: int = 0, split: int = 20) -> None:
    """A strategy pickled after ``split`` decisions continues as the original does (it is used up)."""
    problems = decision_problems(seed=seed)
    rng = np.random.default_rng(seed)
    strategy_decisions(strategy, problems, rng, stop=split)
    restored, restored_rng = _pickled((strategy, rng))
    expected = strategy_decisions(strategy, problems, rng, start=split)
    assert _same(strategy_decisions(restored, problems, restored_rng, start=split), expected), (
        "a pickled strategy continued with other decisions"
    )


# ----------------------------------------------------------------------------- other detectors


def check_detector_protocol(detector, run: Callable[[Any], Any],
                            halves: tuple[Callable[[Any], None], Callable[[Any], Any]] | None = None) -> None:
    """The protocol of a detector that is not a scikit-learn estimator (``detector`` is used up).

    Parameters
    ----------
    detector
        A new detector, with non-default parameters if possible.
    run : callable
        ``run(detector)`` fits or detects on fixed data and returns a comparable result.
    halves : (callable, callable), optional
        For a stream: ``first(detector)`` feeds the first part of the data, ``second(detector)``
        the rest and returns the result; a detector pickled in between must finish the same.

    Checks: every constructor argument is stored under its name, as given (numbers and flags are
    also tried at another value, one at a time), and a detector rebuilt from them has the same
    ones (and repr, where the class writes one); running twice gives the same result, and so do
    a rebuilt and a pickled detector; a stream pickled in mid-run finishes with the same result.
    """
    params = constructor_params(detector)
    _check_stored_as_given(detector)
    twin = rebuilt(detector)
    for name, value in params.items():
        assert _same(constructor_params(twin)[name], value), f"parameter {name} does not round-trip"
    if type(detector).__repr__ is not object.__repr__:
        assert repr(twin) == repr(detector), f"{twin!r} != {detector!r}"
    fresh = _pickled(detector)
    first = run(detector)
    assert _same(first, run(detector)), "running twice on the same data gives another result"
    assert _same(first, run(twin)), "a rebuilt detector gives another result (set outside the constructor?)"
    assert _same(first, run(fresh)), "a pickled detector gives another result"
    if halves is not None:
        start, finish = halves
        stream = rebuilt(detector)
        start(stream)
        restored = _pickled(stream)
        assert _same(finish(stream), finish(restored)), "a detector pickled in mid-stream finishes otherwise"


# ----------------------------------------------------------------------------- self tests


def procedure_inputs(recording, law=None):
    """What the estimator hands a self test for a batch fit of ``recording``.

    Returns
    -------
    setup : Setup
        The estimator's default settings, ``law`` (default: the recording's) and the commands.
    grid : tuple
        ``(features, frames_s, positions, command_times_s)`` for ``Procedure.advance``.
    variables : FrameVariables
    """
    from thomas.selfdetect import DelayBinning, LookSchedule, MovementThreshold, SelfDetector
    from thomas.selfdetect.procedure import Setup
    from thomas.selfdetect.validation import check_recording
    from thomas.selfdetect.variables import position_grid, variables_from_grid

    defaults = SelfDetector().get_params()
    command_times, tracks = check_recording(recording.commands, recording.tracks)
    features, frames_s, positions = position_grid(tracks)
    threshold, binning = MovementThreshold(), DelayBinning()
    setup = Setup(alpha=0.1, threshold=threshold, binning=binning, correction="bh", looks=LookSchedule(),
                  min_frames=int(defaults["min_frames"]), min_onsets=int(defaults["min_onsets"]),
                  law=recording.law if law is None else law, commands=recording.commands,
                  command_times_s=command_times)
    variables = variables_from_grid(features, frames_s, positions, command_times, threshold, binning)
    return setup, (features, frames_s, positions, command_times), variables


def _run(procedure, grid, variables, times_s):
    procedure.advance(*grid)
    return procedure.decide(variables), procedure.evidence(variables, times_s)


def _check_same_decision(a, b, what: str) -> None:
    for field in ("mi_bits", "p_value", "q_value", "is_self", "testable"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field), err_msg=f"{what}: {field}")


def check_self_test(test, recording, n_times: int = 6) -> None:
    """The self-test protocol of ``test`` (a :class:`~thomas.selfdetect.SelfTest`) on ``recording``."""
    from thomas.selfdetect.procedure import Procedure

    setup, grid, variables = procedure_inputs(recording)
    times_s = np.linspace(variables.frame_times[setup.min_frames], variables.frame_times[-1], n_times)
    first, other = test.start(setup), test.start(setup)
    assert isinstance(first, Procedure), f"start gave a {type(first).__name__}, not a Procedure"
    assert first is not other, "start gave the same procedure twice"
    decision, evidence = _run(first, grid, variables, times_s)
    k = len(variables.features)
    for field in ("mi_bits", "p_value", "q_value", "is_self", "testable"):
        assert np.shape(getattr(decision, field)) == (k,), f"decision.{field} is not of shape ({k},)"
    p, q = decision.p_value, decision.q_value
    known = ~np.isnan(p)
    assert np.all((p[known] >= 0) & (p[known] <= 1)), "p-values outside [0, 1]"
    assert np.all(q[known] >= p[known] - 1e-12), "an adjusted p-value is smaller than its p-value"
    assert list(evidence.columns) == ["t_s", "feature", "mi_bits", "p_value"]
    assert len(evidence), "no evidence on a recording long enough to decide"
    # a second procedure from the same recipe is fresh (nothing shared with the first) and agrees
    _check_same_decision(decision, _run(other, grid, variables, times_s)[0], "a second start disagrees")
    # a pickled procedure that ran gives the same decision and evidence
    restored = _pickled(first)
    _check_same_decision(decision, restored.decide(variables), "decision after pickling")
    pd.testing.assert_frame_equal(evidence, restored.evidence(variables, times_s), obj="evidence after pickling")
    # a pickled recipe runs to the same evidence
    again = _run(_pickled(test).start(setup), grid, variables, times_s)[1]
    pd.testing.assert_frame_equal(evidence, again, obj="evidence of a pickled recipe")


# ----------------------------------------------------------------------------- entropy


def count_rows(seed: int = 0, n_rows: int = 12, n_bins: int = 9) -> np.ndarray:
    """Histograms of every kind an estimator meets: sparse, singletons, one bin, well sampled."""
    rng = np.random.default_rng(seed)
    rows = [rng.poisson(rng.uniform(0.2, 30.0), n_bins) for _ in range(n_rows)]
    rows.append(np.eye(n_bins, dtype=np.int64)[0] * 7)  # one bin
    rows.append(np.ones(n_bins, dtype=np.int64))  # all singletons
    rows.append(np.r_[np.ones(3, dtype=np.int64), np.zeros(n_bins - 3, dtype=np.int64)])
    counts = np.array(rows, dtype=np.int64)
    counts[counts.sum(axis=1) == 0, 0] = 1
    return counts


def check_entropy_estimator(name: str, estimator=None, seed: int = 0) -> None:
    """The entropy-estimator protocol of the estimator registered as ``name`` (or ``estimator``)."""
    from thomas.information.entropy import ESTIMATORS, entropy

    estimator = ESTIMATORS[name] if estimator is None else estimator
    assert estimator.name == name, f"estimator registered as {name!r} calls itself {estimator.name!r}"
    counts = count_rows(seed)
    values = entropy(counts, estimator)
    assert values.shape == (len(counts),) and np.all(np.isfinite(values)), f"{name}: {values}"
    np.testing.assert_array_equal(values, entropy(counts, estimator), err_msg=f"{name}: not deterministic")
    np.testing.assert_array_equal(values, entropy(counts, _pickled(estimator)), err_msg=f"{name}: pickling")
    one_by_one = np.array([entropy(row, estimator) for row in counts])
    np.testing.assert_allclose(values, one_by_one, rtol=1e-12, atol=1e-12, err_msg=f"{name}: rows interact")
    order = np.random.default_rng(seed + 1).permutation(counts.shape[1])
    np.testing.assert_allclose(values, entropy(counts[:, order], estimator), rtol=1e-12, atol=1e-12,
                               err_msg=f"{name}: depends on the order of the bins")


# ----------------------------------------------------------------------------- corrections


def _holm_oracle(p: np.ndarray) -> np.ndarray:
    """Holm's step-down adjustment, written out: for the i-th smallest p, max over j <= i of (m - j + 1) p_(j)."""
    m = p.size
    order = np.argsort(p, kind="stable")
    adjusted = np.empty(m)
    running = 0.0
    for rank, index in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[index]))
        adjusted[index] = running
    return adjusted


CORRECTION_ORACLES: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "bh": lambda p: false_discovery_control(p, method="bh"),
    "by": lambda p: false_discovery_control(p, method="by"),
    "holm": _holm_oracle,
    "bonferroni": lambda p: np.minimum(1.0, p.size * p),
}
"""Adjusted p-values computed independently of the package, by correction name."""


def p_value_sets(seed: int = 0) -> list[np.ndarray]:
    """p-values with ties, exact zeros and ones, a few strong signals among uniform nulls (also
    sorted)."""
    rng = np.random.default_rng(seed)
    sets = [rng.uniform(size=m) for m in (1, 2, 7, 50)]
    mixed = np.r_[rng.uniform(size=30), rng.uniform(0, 1e-3, size=8)]
    sets += [mixed, np.sort(mixed), np.array([0.01, 0.01, 0.02, 0.02, 0.5, 1.0, 0.0]),
             np.round(rng.uniform(size=40), 1)]
    return sets


def check_correction(name: str, correction=None, alpha: float = 0.1, seed: int = 0) -> None:
    """The correction protocol of the correction registered as ``name`` (or ``correction``)."""
    from thomas.information.significance import CORRECTIONS

    correction = CORRECTIONS[name] if correction is None else correction
    oracle = CORRECTION_ORACLES.get(name)
    for p in p_value_sets(seed):
        reject, adjusted = correction(p, alpha)
        assert reject.shape == adjusted.shape == p.shape
        assert np.all(adjusted >= p - 1e-12) and np.all(adjusted <= 1.0), f"{name}: adjusted outside [p, 1]"
        np.testing.assert_array_equal(reject, adjusted <= alpha, err_msg=f"{name}: reject != adjusted <= alpha")
        order = np.argsort(p, kind="stable")
        assert np.all(np.diff(adjusted[order]) >= -1e-12), f"{name}: adjusted p-values not monotone in p"
        shuffle = np.random.default_rng(seed).permutation(p.size)
        np.testing.assert_allclose(correction(p[shuffle], alpha)[1], adjusted[shuffle], rtol=0, atol=1e-15,
                                   err_msg=f"{name}: depends on the order of the input")
        if oracle is not None:
            np.testing.assert_allclose(adjusted, oracle(p), rtol=1e-12, atol=1e-15, err_msg=f"{name} != oracle")
