"""The visual model: a scikit-learn classifier with partial_fit, standardising online."""

import numpy as np
import pytest

from thomas.learning.visual_model import VisualModel


def _energy_like_problem(n, seed):
    """Two classes whose log-energies differ in 5 of 459 features, at feature-energy scale."""
    rng = np.random.default_rng(seed)
    y = rng.integers(0, 2, n)
    log_energy = rng.normal(12.0, 1.0, (n, 459))
    log_energy[:, :5] += 1.5 * y[:, None]
    return np.exp(log_energy), y


def test_partial_fit_learns_unscaled_energy_features_online():
    X, y = _energy_like_problem(600, seed=1)
    X_test, y_test = _energy_like_problem(400, seed=2)
    model = VisualModel(random_state=0)
    for start in range(0, 600, 10):  # 60 small online batches, as presses arrive
        model.partial_fit(X[start : start + 10], y[start : start + 10], classes=[0, 1])
    assert model.score(X_test, y_test) > 0.78
    raw = VisualModel(log_energy=False, random_state=0)
    for start in range(0, 600, 10):
        raw.partial_fit(X[start : start + 10], y[start : start + 10], classes=[0, 1])
    assert raw.score(X_test, y_test) < model.score(X_test, y_test)
    proba = model.predict_proba(X_test)
    assert proba.shape == (400, 2)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)


def test_online_standardisation_equals_batch_statistics():
    X, y = _energy_like_problem(90, seed=3)
    model = VisualModel(random_state=0)
    for start in range(0, 90, 7):
        model.partial_fit(X[start : start + 7], y[start : start + 7], classes=[0, 1])
    log_X = np.log1p(X)
    np.testing.assert_allclose(model.scaler_.mean_, log_X.mean(axis=0), rtol=1e-10)
    np.testing.assert_allclose(model.scaler_.var_, log_X.var(axis=0), rtol=1e-8)
    raw = VisualModel(log_energy=False).partial_fit(X, y, classes=[0, 1])
    np.testing.assert_allclose(raw.scaler_.mean_, X.mean(axis=0), rtol=1e-10)


def test_first_partial_fit_needs_classes_and_rejects_unknown_labels():
    X, y = _energy_like_problem(20, seed=4)
    with pytest.raises(ValueError, match="classes"):
        VisualModel().partial_fit(X, y)
    model = VisualModel().partial_fit(X, y, classes=[0, 1])
    with pytest.raises(ValueError, match="not in classes"):
        model.partial_fit(X, np.full(20, 7))


def test_one_class_seen_so_far_still_predicts_both_columns():
    X, _ = _energy_like_problem(10, seed=5)
    model = VisualModel(random_state=0).partial_fit(X, np.zeros(10, int), classes=[0, 1])
    proba = model.predict_proba(X)
    assert proba.shape == (10, 2)
    assert proba[:, 0].mean() > 0.5


def test_observe_standardises_with_the_whole_view_and_labels_leave_it_alone():
    X, y = _energy_like_problem(120, seed=6)
    view, labelled = X, slice(0, 15)
    model = VisualModel(random_state=0).observe(view)
    for _ in range(3):
        model.partial_fit(X[labelled], y[labelled], classes=[0, 1])
    log_view = np.log1p(view)
    np.testing.assert_allclose(model.scaler_.mean_, log_view.mean(axis=0), rtol=1e-10)
    np.testing.assert_allclose(model.scaler_.var_, log_view.var(axis=0), rtol=1e-8)
    unobserved = VisualModel(random_state=0).partial_fit(X[labelled], y[labelled], classes=[0, 1])
    np.testing.assert_allclose(unobserved.scaler_.mean_, log_view[labelled].mean(axis=0), rtol=1e-10)
    assert "observed_" not in VisualModel(random_state=0).observe(view).fit(X, y).__dict__
    with pytest.raises(ValueError, match="features"):
        model.observe(X[:, :10])
