"""The protocol battery (:mod:`estimator_checks`) over everything the package exports or registers.

What is checked is found, not listed: the :class:`sklearn.base.BaseEstimator` subclasses and the
other classes that fit or detect in the subpackages' ``__all__``, and the registries of
exploration strategies, self tests, entropy estimators and corrections. A classifier or
regressor gets scikit-learn's own check suite and the battery on generic data; any other
estimator or detector needs a recipe here (its data), and its test fails until it is given one.
The last tests break a real implementation on purpose, once per check, to show that the check
can fail.
"""

from __future__ import annotations

import dataclasses
import inspect
import itertools

import numpy as np
import pytest
from sklearn.base import is_classifier, is_regressor
from sklearn.datasets import make_classification, make_regression
from sklearn.utils.estimator_checks import parametrize_with_checks

from tests.estimator_checks import (
    check_correction,
    check_detector_protocol,
    check_entropy_estimator,
    check_estimator_protocol,
    check_self_test,
    check_strategy_by_name,
    check_strategy_clone,
    check_strategy_determinism,
    check_strategy_params,
    check_strategy_pickle,
    public_detectors,
    public_estimators,
)
from thomas.exploration import (
    STRATEGIES,
    EpsilonGreedy,
    LearningProgress,
    RandomChoice,
    ThompsonSampling,
    UncertaintySampling,
    make_strategy,
)
from thomas.information.entropy import ESTIMATORS, PluginEstimator
from thomas.information.significance import CORRECTIONS, bonferroni, holm
from thomas.learning import LWPR
from thomas.selfdetect import (
    TESTS,
    CircularShiftTest,
    GapPermutationTest,
    RegionSelfDetector,
    make_test,
    synthetic_recording,
)
from thomas.selfdetect.looks import LookProcedure
from thomas.selfdetect.tests import BettingProcedure
from thomas.sim.audio import BuzzerDetector

ESTIMATORS_FOUND = public_estimators()
PREDICTORS = [cls for cls in ESTIMATORS_FOUND if is_classifier(cls()) or is_regressor(cls())]


def _seeded(cls):
    """``cls()`` with ``random_state=0`` where it takes one."""
    return cls(random_state=0) if "random_state" in cls().get_params() else cls()


def test_the_battery_finds_the_package_estimators():
    names = {cls.__name__ for cls in ESTIMATORS_FOUND}
    assert {"SelfDetector", "PhaseDetector", "LWPR", "VisualModel"} <= names
    assert {"RegionSelfDetector", "BuzzerDetector"} <= {cls.__name__ for cls in public_detectors()}
    assert {"random", "uncertainty_reduction", "thompson_sampling"} <= set(STRATEGIES)


@pytest.fixture(scope="module")
def recording():
    return synthetic_recording(5, duration_s=40.0, fps=15.0)


# ------------------------------------------------------------------------ estimators


def _self_detector_cases(recording):
    from thomas.selfdetect import SelfDetector

    for name, cls in TESTS.items():
        law = recording.law if cls.uses_law else None
        yield name, SelfDetector(test=name, alpha=0.1, correction="holm", law=law, estimate_delay=False,
                                 seed=2), (recording.commands, recording.tracks), lambda d: d.to_frame()


def _phase_detector_cases(recording):
    from thomas.analysis.generators import curve_collection
    from thomas.analysis.phase import PhaseDetector, results_frame

    curves, _ = curve_collection("logistic_jump", 2, n_steps=80, seed=0, width=2)
    yield "logistic_jump", PhaseDetector(smooth_models=["linear", "exponential"], n_bootstrap=9, seed=3,
                                         n_onsets=30, n_widths=6), (curves,), lambda d: results_frame(d.results_)


def _predictor_cases(cls):
    def cases(recording):
        if is_classifier(cls()):
            X, y = make_classification(n_samples=120, n_features=4, random_state=0)
        else:
            X, y = make_regression(n_samples=120, n_features=2, noise=0.1, random_state=0)
        yield "generic", _seeded(cls), (X, y), lambda e: e.predict(X)

    return cases


ESTIMATOR_RECIPES = {"SelfDetector": _self_detector_cases, "PhaseDetector": _phase_detector_cases}
"""Estimator class name -> its cases, given the synthetic recording: (name, unfitted estimator
with non-default parameters, fit arguments, fitted estimator -> comparable result)."""


@pytest.mark.parametrize("cls", ESTIMATORS_FOUND, ids=lambda cls: cls.__name__)
def test_estimator_protocol(cls, recording):
    recipe = ESTIMATOR_RECIPES.get(cls.__name__) or (_predictor_cases(cls) if cls in PREDICTORS else None)
    assert recipe is not None, f"no data for {cls.__name__}: add a recipe to ESTIMATOR_RECIPES"
    cases = list(recipe(recording))
    assert cases
    for case, estimator, fit_args, fitted in cases:
        assert type(estimator) is cls
        try:
            check_estimator_protocol(estimator, fit_args=fit_args, fitted=fitted)
        except AssertionError as error:
            raise AssertionError(f"{cls.__name__} ({case}): {error}") from error


@parametrize_with_checks([_seeded(cls) for cls in PREDICTORS])
def test_predictors_pass_scikit_learn_checks(estimator, check):
    check(estimator)


# ------------------------------------------------------------------------ other detectors


def _small_video():
    from thomas.selfdetect import synthetic_video

    video = synthetic_video(1, width=96, height=64, fps=10.0, duration_s=40.0, n_self=2, n_other=2)
    return video, list(video.frames())


def _region_detector_case():
    from thomas.selfdetect import RegionSelfDetector

    video, frames = _small_video()
    half = len(frames) // 2
    times = np.array([t_s for t_s, _ in frames])
    # the commands given before frame k: those after frame k - 1, up to frame k
    before = np.searchsorted(times, video.command_times_s - 1e-9, side="left")

    def feed(detector, start, stop):
        for k in range(start, stop):
            for c in video.command_times_s[before == k]:
                detector.command(c)
            detector.update(*frames[k])

    def first(detector):
        detector.start(video.fps, video.height, video.width)
        feed(detector, 0, half)

    def second(detector):
        feed(detector, half, len(frames))
        return detector.results()

    def run(detector):
        return detector.fit(frames, video.command_times_s, video.fps).results_

    return RegionSelfDetector(alpha=0.1, min_onsets=3), run, (first, second)


def _buzzer_detector_case():
    from thomas.sim.audio import BuzzerDetector, synthesize_push_audio

    rng = np.random.default_rng(0)
    audios = []
    for ring in (False, True, True, False):
        ringing = np.zeros((300, 1), dtype=bool)
        ringing[120:220] = ring
        audios.append(synthesize_push_audio(ringing, np.array([3100.0]), rng.uniform(0, 2, 300), 0.002, rng))

    def run(detector):
        return [(detector.detect(audio), detector.events(audio)) for audio in audios]

    return BuzzerDetector(snr_db=8.0), run, None


DETECTOR_RECIPES = {"RegionSelfDetector": _region_detector_case, "BuzzerDetector": _buzzer_detector_case}
"""Detector class name -> (new detector, ``run``, ``halves`` or None) for :func:`check_detector_protocol`."""
DETECTORS_FOUND = public_detectors()


@pytest.mark.parametrize("cls", DETECTORS_FOUND, ids=lambda cls: cls.__name__)
def test_detector_protocol(cls):
    assert cls.__name__ in DETECTOR_RECIPES, f"no data for {cls.__name__}: add a recipe to DETECTOR_RECIPES"
    detector, run, halves = DETECTOR_RECIPES[cls.__name__]()
    assert type(detector) is cls
    check_detector_protocol(detector, run, halves)


@pytest.mark.parametrize("name", sorted(TESTS))
def test_self_detector_streams_by_the_detector_protocol(name, recording):
    """A streaming :class:`~thomas.selfdetect.SelfDetector` pickled in mid-stream goes on the same."""
    import pandas as pd

    from thomas.selfdetect import LookSchedule, SelfDetector
    from thomas.selfdetect.estimator import frames_from_tables

    frames = frames_from_tables(recording.commands, recording.tracks)
    half = len(frames) // 2

    def first(detector):
        for frame in frames[:half]:
            detector.update(frame)

    def second(detector):
        for frame in frames[half:]:
            detector.update(frame)
        assert detector.status(), "the stream never ran its test"
        return pd.DataFrame([r.to_dict() for r in detector.status()]), detector.decided_at

    def run(detector):
        return detector.fit(recording.commands, recording.tracks).to_frame()

    law = recording.law if TESTS[name].uses_law else None
    looks = LookSchedule(10.0, 2.0, 2)  # at 10 and 20 s: within the recording
    detector = SelfDetector(test=name, alpha=0.1, law=law, looks=looks, estimate_delay=False, joints=False, seed=2)
    check_detector_protocol(detector, run, (first, second))


# ------------------------------------------------------------------------ strategies


@pytest.mark.parametrize("name", sorted(STRATEGIES))
def test_strategy_protocol(name):
    check_strategy_by_name(name)
    check_strategy_params(make_strategy(name))
    check_strategy_determinism(lambda: make_strategy(name))
    check_strategy_clone(make_strategy(name))
    check_strategy_pickle(make_strategy(name))


# ------------------------------------------------------------------------ self tests


@pytest.mark.parametrize("name", sorted(TESTS))
def test_self_test_protocol(name, recording):
    test = make_test(name)
    assert isinstance(test, TESTS[name]) and test.name == name
    check_self_test(test, recording)


# ------------------------------------------------------------------------ entropy and corrections


@pytest.mark.parametrize("name", sorted(ESTIMATORS))
def test_entropy_estimator_protocol(name):
    check_entropy_estimator(name)


@pytest.mark.parametrize("name", CORRECTIONS.names())
def test_correction_protocol(name):
    check_correction(name)


def test_the_oracle_of_plugin_entropy_is_scipy():
    from scipy.stats import entropy as scipy_entropy

    from tests.estimator_checks import count_rows
    from thomas.information.entropy import entropy

    counts = count_rows()
    np.testing.assert_allclose(entropy(counts, "plugin", base=2.0), scipy_entropy(counts, base=2, axis=1),
                               rtol=1e-12, atol=1e-12)


# ------------------------------------------------------------------------ every check can fail

_tags = itertools.count(1)


class _Busy(LWPR):
    """Sets an attribute in ``__init__`` that is not a parameter."""

    def __init__(self, **params):
        super().__init__(**params)
        self.n_seen = 0

    __init__.__signature__ = inspect.signature(LWPR.__init__)


class _Selfless(LWPR):
    """``fit`` does not return self."""

    def fit(self, X, y):
        super().fit(X, y)


class _Meddling(LWPR):
    """``fit`` replaces a parameter."""

    def fit(self, X, y):
        self.random_state = np.random.RandomState(0)
        return super().fit(X, y)


class _Drifting(LWPR):
    """Each fit shifts the predictions a little more: not idempotent."""

    def fit(self, X, y):
        self._fits = getattr(self, "_fits", 0) + 1
        return super().fit(X, y)

    def predict(self, X, return_confidence=False):
        return super().predict(X) + self._fits


class _Tagged(LWPR):
    """Its predictions depend on a hidden per-instance tag: a fitted clone disagrees."""

    def __new__(cls, *args, **params):
        estimator = super().__new__(cls)
        estimator._tag = next(_tags)
        return estimator

    def predict(self, X, return_confidence=False):
        return super().predict(X) + self._tag


class _Unpicklable(LWPR):
    """Keeps a lambda once fitted."""

    def fit(self, X, y):
        self._callback = lambda: None
        return super().fit(X, y)


@pytest.mark.parametrize("cls, message", [
    (_Busy, r"\['n_seen'\] beyond its parameters"), (_Selfless, "does not return self"),
    (_Meddling, "fit changed parameter"),
    (_Drifting, "fitting twice"), (_Tagged, "fitted clone disagrees"), (_Unpicklable, "does not pickle"),
], ids=lambda value: value.__name__ if isinstance(value, type) else None)
def test_the_estimator_checks_catch_broken_estimators(cls, message):
    X, y = make_regression(n_samples=60, n_features=1, noise=0.1, random_state=0)
    check_estimator_protocol(LWPR(random_state=0), fit_args=(X, y), fitted=lambda e: e.predict(X))  # the real one
    with pytest.raises(AssertionError, match=message):
        check_estimator_protocol(cls(random_state=0), fit_args=(X, y), fitted=lambda e: e.predict(X))


class _Renamed(EpsilonGreedy):
    """Takes ``greed`` but does not store it."""

    def __init__(self, *, greed: float = 0.9, criterion: str = "ring"):
        super().__init__(epsilon=1.0 - greed, criterion=criterion)


class _Stubborn(ThompsonSampling):
    """Keeps its prior weight whatever it is given."""

    def __init__(self, *, prior_presses: float = 2.0):
        super().__init__(prior_presses=2.0)


class _GlobalRandom(RandomChoice):
    """Draws from a generator shared by all its instances, not the run's."""

    shared = np.random.default_rng(0)

    def choose(self, candidates, rng, landing=None):
        return int(self.shared.integers(len(candidates))), float("nan")


class _Tilted(UncertaintySampling):
    """Its preference for the last candidates is set after construction, not in it."""

    tilt = 0.0

    def scores(self, candidates):
        return super().scores(candidates) + self.tilt * np.arange(len(candidates))


class _Amnesiac(LearningProgress):
    """Forgets its error history when pickled."""

    def __getstate__(self):
        state = dict(self.__dict__)
        state["errors_"] = LearningProgress(window=self.window).errors_
        return state


def test_the_strategy_checks_catch_broken_strategies():
    with pytest.raises(AssertionError, match="calls itself 'random'"):
        check_strategy_by_name("misnamed", {"misnamed": RandomChoice}, lambda name: RandomChoice())
    with pytest.raises(AssertionError, match=r"does not store \['greed'\]"):
        check_strategy_params(_Renamed())
    with pytest.raises(AssertionError, match="prior_presses=1.0 is stored as 2.0"):
        check_strategy_params(_Stubborn())
    with pytest.raises(AssertionError, match="same seed and state"):
        check_strategy_determinism(_GlobalRandom)
    tilted = _Tilted()
    tilted.tilt = 5.0
    with pytest.raises(AssertionError, match="a clone made other decisions"):
        check_strategy_clone(tilted)
    with pytest.raises(AssertionError, match="pickled strategy continued"):
        check_strategy_pickle(_Amnesiac(epsilon=0.0))
    check_strategy_pickle(LearningProgress(epsilon=0.0))  # the real one remembers


class _LenientProcedure(LookProcedure):
    def decide(self, variables):
        decision = super().decide(variables)
        return dataclasses.replace(decision, q_value=decision.p_value / 2)


class _Lenient(CircularShiftTest):
    """Adjusts its p-values downwards."""

    def start(self, setup):
        return _LenientProcedure(self, setup)


class _SharedStart(CircularShiftTest):
    """Hands out one procedure, whoever asks."""

    def start(self, setup):
        if not hasattr(self, "_procedure"):
            self._procedure = super().start(setup)
        return self._procedure


class _UnseededTest(GapPermutationTest):
    """Permutes with a new seed of its own at every start."""

    seeds = itertools.count(1)

    def monitor(self, setup):
        return GapPermutationTest(n_permutations=self.n_permutations, seed=next(self.seeds)).monitor(setup)


class _ForgetfulProcedure(BettingProcedure):
    def __setstate__(self, state):
        self.__dict__.update(state)
        self.monitor.history = []


class _ForgetfulTest(GapPermutationTest):
    """Its procedure loses the wealth history when pickled."""

    def start(self, setup):
        procedure = super().start(setup)
        return _ForgetfulProcedure(procedure.monitor, procedure.setup)


@pytest.mark.parametrize("test, message", [
    (_Lenient(), "adjusted p-value is smaller"), (_SharedStart(), "the same procedure twice"), (_UnseededTest(), "second start disagrees"),
    (_ForgetfulTest(), "evidence after pickling"),
], ids=lambda value: type(value).__name__ if not isinstance(value, str) else None)
def test_the_self_test_checks_catch_broken_tests(test, message, recording):
    with pytest.raises(AssertionError, match=message):
        check_self_test(test, recording)


class _Counting(PluginEstimator):
    def nats(self, counts):
        self._calls = getattr(self, "_calls", 0) + 1
        return super().nats(counts) + 1e-6 * self._calls


class _Lopsided(PluginEstimator):
    def nats(self, counts):
        return super().nats(counts) + 0.01 * counts[:, 0] / counts.sum(axis=1)


class _Pooled(PluginEstimator):
    def nats(self, counts):
        return super().nats(counts) + 1e-3 * len(counts)


class _NoPickle(PluginEstimator):
    def __reduce__(self):
        raise TypeError("cannot pickle")


@pytest.mark.parametrize("name, estimator, message", [
    ("miller_madow", PluginEstimator(), "calls itself 'plugin'"), ("plugin", _Counting(), "not deterministic"),
    ("plugin", _Lopsided(), "order of the bins"), ("plugin", _Pooled(), "rows interact"),
    ("plugin", _NoPickle(), "does not pickle"),
], ids=lambda value: type(value).__name__ if not isinstance(value, str) else None)
def test_the_entropy_checks_catch_broken_estimators(name, estimator, message):
    with pytest.raises(AssertionError, match=message):
        check_entropy_estimator(name, estimator)


def _unsorted_holm(p, alpha):
    """Holm's adjustment left in sorted order."""
    adjusted = np.maximum.accumulate(np.minimum(1.0, np.sort(p) * (p.size - np.arange(p.size))))
    return adjusted <= alpha, adjusted


def _strict(p, alpha):
    """Rejects at half the level it reports."""
    reject, adjusted = bonferroni(p, alpha)
    return adjusted <= alpha / 2, adjusted


def _raw(p, alpha):
    """No step-up: BH's ``m p / rank`` without the running minimum."""
    rank = np.argsort(np.argsort(p, kind="stable"), kind="stable") + 1
    adjusted = np.minimum(1.0, p * p.size / rank)
    return adjusted <= alpha, adjusted


def _moody(p, alpha):
    """Holm on sorted input, Bonferroni otherwise."""
    return holm(p, alpha) if np.all(np.diff(p) >= 0) else bonferroni(p, alpha)


@pytest.mark.parametrize("name, correction, message", [
    ("bh", bonferroni, "bh != oracle"), ("holm", _unsorted_holm, r"holm: adjusted outside \[p, 1\]"),
    ("bonferroni", _strict, "reject !="), ("new", _raw, "not monotone"), ("new", _moody, "order of the input"),
], ids=lambda value: getattr(value, "__name__", None) if callable(value) else None)
def test_the_correction_checks_catch_broken_corrections(name, correction, message):
    with pytest.raises(AssertionError, match=message):
        check_correction(name, correction)


class _Deaf(BuzzerDetector):
    """Takes ``margin_db`` but does not store it."""

    def __init__(self, *, margin_db: float = 6.0):
        super().__init__(snr_db=margin_db)


class _Tiring(BuzzerDetector):
    """Hears the tone the first three times only."""

    def detect(self, audio):
        self._heard = getattr(self, "_heard", 0) + 1
        return bool(super().detect(audio) and self._heard <= 3)


class _Gained(BuzzerDetector):
    """Its input gain is set after construction, not in it."""

    gain = 1.0

    def detect(self, audio):
        return super().detect(audio * self.gain)

    def events(self, audio):
        return super().events(audio * self.gain)


class _Unpickled(BuzzerDetector):
    """Comes back from pickling deaf."""

    def __setstate__(self, state):
        self.__dict__.update(state, snr_db=1e3)


class _ForgetsOnsets(RegionSelfDetector):
    """Comes back from pickling with its onset counts lost."""

    def __setstate__(self, state):
        self.__dict__.update(state)
        if "_onsets" in state:
            self._onsets = np.zeros_like(state["_onsets"])


def _muted():
    detector = _Gained(snr_db=8.0)
    detector.gain = 0.0
    return detector


@pytest.mark.parametrize("make, message", [
    (lambda: _Deaf(), r"does not store \['margin_db'\]"), (lambda: _Tiring(snr_db=8.0), "running twice"),
    (_muted, "a rebuilt detector"), (lambda: _Unpickled(snr_db=8.0), "a pickled detector"),
    (lambda: _ForgetsOnsets(alpha=0.1, min_onsets=3), "pickled in mid-stream"),
], ids=["params", "determinism", "clone", "pickle", "mid-stream"])
def test_the_detector_checks_catch_broken_detectors(make, message):
    detector = make()
    _, run, halves = DETECTOR_RECIPES[type(detector).__mro__[1].__name__]()
    with pytest.raises(AssertionError, match=message):
        check_detector_protocol(detector, run, halves)
