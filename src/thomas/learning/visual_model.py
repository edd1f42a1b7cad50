"""The visual model: Pr(V = buzzer | patch features), learned online.

Online logistic regression on the 459-dim patch features (:mod:`thomas.vision.features`), with the
features standardised online: every :meth:`VisualModel.partial_fit` first updates a running
mean/variance (:class:`sklearn.preprocessing.StandardScaler` ``partial_fit``, Chan et al.'s
parallel update), then takes one SGD epoch of :class:`sklearn.linear_model.SGDClassifier` with
``loss="log_loss"`` on the batch scaled with the updated statistics.

Feature energies span many orders of magnitude (squared filter responses summed over 100 pixels:
~1e2 to ~1e9), so unscaled SGD diverges or learns nothing; the running standardisation is what
makes a fixed learning-rate schedule work from the first press. The scale drifts as more patches
are seen, so weights learned early were learned in slightly different units -- the usual price of
online standardisation, small once a few dozen presses have been seen.

With ``log_energy=True`` (default) each feature x is first mapped to sign(x) log1p(|x|): the
energies are sums of squares, roughly log-normal across patches, and a logistic regression on raw
standardised energies is dominated by a few heavy-tailed patches (on a synthetic log-normal
problem, see ``tests/learning/test_visual_model.py``, 60 online batches of 10 reach 0.69 test accuracy
on raw features and 0.81 on log-energies). The map is odd and monotone, so it is defined for any real input.
"""

from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.linear_model import SGDClassifier
from sklearn.preprocessing import StandardScaler
from sklearn.utils.multiclass import _check_partial_fit_first_call
from sklearn.utils.validation import check_is_fitted, validate_data

__all__ = ["VisualModel", "DEFAULT_L2_PENALTY"]

DEFAULT_L2_PENALTY = 0.1
"""L2 penalty of the logistic regression (SGD ``alpha``); a few hundred labelled patches of 459
correlated features need far more shrinkage than sklearn's 1e-4 default, whose early "optimal"
learning rates drive the logits so far that Pr(V=buzzer|p) rounds to 0 or 1. Chosen on the
training panel 0 and validation panels 1 and 2 (never on the evaluation's novel panels), replaying
random presses' true labels: after 25 presses, alpha = 0.01 / 0.1 / 1 left 8 / 51 / 100 % of the
reachable patches unsaturated (0 < p < 1 beyond 1e-6) with validation AUC 0.74 / 0.95 / 0.93."""


class VisualModel(ClassifierMixin, BaseEstimator):
    """Online logistic regression with online feature standardisation.

    Parameters
    ----------
    alpha : float, default 0.1
        L2 penalty (SGD's ``alpha``); also sets the "optimal" learning-rate schedule.
    learning_rate : str, default "optimal"
        SGD schedule (see :class:`~sklearn.linear_model.SGDClassifier`).
    eta0 : float, default 0.01
        Initial learning rate for the "constant", "invscaling" and "adaptive" schedules.
    max_iter : int, default 20
        Epochs :meth:`fit` runs (each one :meth:`partial_fit` pass); :meth:`partial_fit` always
        runs exactly one.
    random_state : int, Generator-free seed or None, default None
        Seed of SGD's per-epoch shuffling.

    Attributes
    ----------
    classes_ : ndarray of shape (n_classes,)
    n_features_in_ : int
    scaler_ : StandardScaler
        Running mean and variance of the features seen so far.
    classifier_ : SGDClassifier
        The logistic regression on standardised features.
    n_iter_ : int
        Epochs taken so far (one per :meth:`partial_fit` call).
    """

    def __init__(
        self,
        *,
        alpha: float = DEFAULT_L2_PENALTY,
        learning_rate: str = "optimal",
        eta0: float = 0.01,
        max_iter: int = 20,
        log_energy: bool = True,
        random_state=None,
    ) -> None:
        self.alpha = alpha
        self.learning_rate = learning_rate
        self.eta0 = eta0
        self.max_iter = max_iter
        self.log_energy = log_energy
        self.random_state = random_state

    def _new_classifier(self) -> SGDClassifier:
        return SGDClassifier(
            loss="log_loss",
            alpha=self.alpha,
            learning_rate=self.learning_rate,
            eta0=self.eta0,
            max_iter=1,
            tol=None,
            shuffle=True,
            random_state=self.random_state,
        )

    def partial_fit(self, X, y, classes=None):
        """Update the feature statistics, then take one SGD epoch over (X, y).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Patch features (459 per patch for :func:`thomas.vision.features.patch_features`).
        y : array-like of shape (n_samples,)
            Labels (1 = functional / buzzer, 0 = silent).
        classes : array-like of shape (n_classes,), optional
            All labels that will ever occur; required on the first call.

        Returns
        -------
        self
        """
        first_call = _check_partial_fit_first_call(self, classes)
        observed = getattr(self, "observed_", False)
        X, y = validate_data(self, X, y, reset=first_call and not observed, dtype=np.float64)
        if first_call:
            if not observed:
                self.scaler_ = StandardScaler()
            self.classifier_ = self._new_classifier()
        unknown = np.setdiff1d(np.unique(y), self.classes_)
        if unknown.size:
            raise ValueError(f"labels {unknown.tolist()} are not in classes {self.classes_.tolist()}")
        X = self._transformed(X)
        if not observed:
            self.scaler_.partial_fit(X)
        self.classifier_.partial_fit(self.scaler_.transform(X), y, classes=self.classes_)
        self.n_iter_ = getattr(self, "n_iter_", 0) + 1
        return self

    def observe(self, X):
        """Standardise with the statistics of unlabelled patches: every patch the camera shows.

        Updates the running mean and variance with ``X`` (labels are not needed); once a model
        has observed, :meth:`partial_fit` no longer updates them from the labelled patches, so
        the scale is that of the whole view, not of the few patches pressed so far.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)

        Returns
        -------
        self
        """
        X = validate_data(self, X, reset=not getattr(self, "observed_", False), dtype=np.float64)
        if not getattr(self, "observed_", False):
            self.scaler_ = StandardScaler()
        self.scaler_.partial_fit(self._transformed(X))
        self.observed_ = True
        return self

    def fit(self, X, y):
        """A fresh model: ``max_iter`` :meth:`partial_fit` epochs over (X, y).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
        y : array-like of shape (n_samples,)

        Returns
        -------
        self
        """
        X, y = validate_data(self, X, y, reset=True, dtype=np.float64)
        for name in ("classes_", "scaler_", "classifier_", "n_iter_", "observed_"):
            self.__dict__.pop(name, None)
        classes = np.unique(y)
        self.partial_fit(X, y, classes=classes)
        for _ in range(int(self.max_iter) - 1):
            self.partial_fit(X, y)
        return self

    def _transformed(self, X: np.ndarray) -> np.ndarray:
        return np.sign(X) * np.log1p(np.abs(X)) if self.log_energy else X

    def _scaled(self, X) -> np.ndarray:
        check_is_fitted(self, "classifier_")
        X = validate_data(self, X, reset=False, dtype=np.float64)
        return self.scaler_.transform(self._transformed(X))

    def decision_function(self, X):
        """Logit(s) of the standardised features, shape (n,) (binary) or (n, n_classes)."""
        scaled = self._scaled(X)
        return self.classifier_.decision_function(scaled)

    def predict_proba(self, X):
        """Class probabilities, shape (n_samples, n_classes), columns ordered as ``classes_``."""
        scaled = self._scaled(X)
        return self.classifier_.predict_proba(scaled)

    def predict(self, X):
        """Most probable class, shape (n_samples,)."""
        scaled = self._scaled(X)
        return self.classifier_.predict(scaled)
