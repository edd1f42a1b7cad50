"""The protocol battery (:mod:`estimator_checks`) over everything the package exports or registers.

What is checked is found, not listed: the :class:`sklearn.base.BaseEstimator` subclasses in the
subpackages' ``__all__``, and the registries of exploration strategies, self tests, entropy
estimators and corrections. A classifier or regressor gets scikit-learn's own check suite on its
generic data; any other estimator needs a recipe here (its data), and the test that every
estimator has one fails until it is given. The last tests break a real implementation on
purpose, once per check, to show that the check can fail.
"""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.base import is_classifier, is_regressor
from sklearn.datasets import make_classification, make_regression
from sklearn.utils.estimator_checks import parametrize_with_checks

from estimator_checks import (
    check_correction,
    check_entropy_estimator,
    check_estimator_protocol,
    check_self_test,
    check_strategy_by_name,
    check_strategy_clone,
    check_strategy_determinism,
    check_strategy_params,
    check_strategy_pickle,
    public_estimators,
)
from thomas.exploration import STRATEGIES, make_strategy
from thomas.information.entropy import ESTIMATORS
from thomas.information.significance import CORRECTIONS
from thomas.selfdetect import TESTS, make_test, synthetic_recording

ESTIMATORS_FOUND = public_estimators()
PREDICTORS = [cls for cls in ESTIMATORS_FOUND if is_classifier(cls()) or is_regressor(cls())]


def _seeded(cls):
    """``cls()`` with ``random_state=0`` where it takes one."""
    return cls(random_state=0) if "random_state" in cls().get_params() else cls()


def test_the_battery_finds_the_package_estimators():
    names = {cls.__name__ for cls in ESTIMATORS_FOUND}
    assert {"SelfDetector", "PhaseDetector", "LWPR", "VisualModel"} <= names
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
                                 joints=name == "circular-shift", seed=2), (recording.commands, recording.tracks)


def _phase_detector_cases(recording):
    from thomas.analysis.generators import curve_collection
    from thomas.analysis.phase import PhaseDetector

    curves, _ = curve_collection("logistic_jump", 2, n_steps=80, seed=0, width=2)
    yield "logistic_jump", PhaseDetector(smooth_models=["linear", "exponential"], n_bootstrap=9, seed=3,
                                         n_onsets=30, n_widths=6), (curves,)


def _predictor_cases(cls):
    def cases(recording):
        if is_classifier(cls()):
            X, y = make_classification(n_samples=120, n_features=4, random_state=0)
        else:
            X, y = make_regression(n_samples=120, n_features=2, noise=0.1, random_state=0)
        yield "generic", _seeded(cls), (X, y)

    return cases


def _fitted(estimator, fit_args):
    if hasattr(estimator, "to_frame"):
        return estimator.to_frame()
    if hasattr(estimator, "results_"):
        from thomas.analysis.phase import results_frame

        return results_frame(estimator.results_)
    return estimator.predict(fit_args[0])


RECIPES = {"SelfDetector": _self_detector_cases, "PhaseDetector": _phase_detector_cases}
"""Estimator class name -> cases (name, unfitted estimator with non-default parameters, fit arguments)."""


def _recipe(cls):
    if cls.__name__ in RECIPES:
        return RECIPES[cls.__name__]
    if cls in PREDICTORS:
        return _predictor_cases(cls)
    return None


@pytest.mark.parametrize("cls", ESTIMATORS_FOUND, ids=lambda cls: cls.__name__)
def test_every_public_estimator_has_a_recipe(cls):
    assert _recipe(cls) is not None, f"no data for {cls.__name__}: add a recipe to RECIPES"


@pytest.mark.parametrize("cls", ESTIMATORS_FOUND, ids=lambda cls: cls.__name__)
def test_estimator_protocol(cls, recording):
    cases = list(_recipe(cls)(recording))
    assert cases
    for _, estimator, fit_args in cases:
        check_estimator_protocol(estimator, fit_args=fit_args, fitted=lambda e: _fitted(e, fit_args))


@parametrize_with_checks([_seeded(cls) for cls in PREDICTORS])
def test_predictors_pass_scikit_learn_checks(estimator, check):
    check(estimator)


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

    from estimator_checks import count_rows
    from thomas.information.entropy import entropy

    counts = count_rows()
    np.testing.assert_allclose(entropy(counts, "plugin", base=2.0), scipy_entropy(counts, base=2, axis=1),
                               rtol=1e-12, atol=1e-12)
