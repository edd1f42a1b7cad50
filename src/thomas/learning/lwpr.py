"""Locally Weighted Projection Regression (LWPR), incremental, as a scikit-learn regressor.

LWPR (Vijayakumar & Schaal 2000; Vijayakumar, D'Souza & Schaal, *Neural Computation* 17, 2005)
approximates a nonlinear function by a set of *receptive fields* (RFs). Receptive field ``k`` has
a centre ``c_k``, a Gaussian activation

    w_k(x) = exp(-1/2 (x - c_k)^T D_k (x - c_k)),    D_k = M_k^T M_k  (M_k upper triangular),

and a local linear model fitted by incremental, exponentially forgetting partial least squares
(PLS) along ``R_k`` projection directions. The prediction blends the local models,
``y(x) = sum_k w_k(x) y_k(x) / sum_k w_k(x)``.

Learning is purely incremental (one sample at a time, no stored data):

* a new RF is created at ``x`` when no existing RF is activated more than ``w_gen`` (with the
  metric of the most active RF if that one is trusted and activated above ``0.1 w_gen``);
* every RF activated above ``ACTIVATION_CUTOFF`` updates its weighted means, its PLS statistics
  (forgetting factor ``lambda`` annealed from ``init_lambda`` to ``final_lambda`` at rate
  ``tau_lambda``) and, if ``update_D`` and once it has seen enough data
  (``n_data (1 - lambda) > METRIC_START_FRACTION``), its distance metric by stochastic gradient
  descent on the weighted leave-one-out cross-validation error plus the penalty
  ``penalty / d * sum_ij D_ij^2``, optionally with per-element learning rates adapted by
  incremental delta-bar-delta with second derivatives (``meta``);
* a PLS projection is added when the last projection still reduced the leave-one-out error by
  more than the factor ``add_threshold``;
* when two RFs are both activated above ``w_prune`` by the same sample, the narrower one (larger
  ``trace(D)``) is removed.

Each output dimension has its own, independent set of receptive fields (as in the reference
library). Inputs and outputs are divided by fixed scales (``norm_in``, ``norm_out``); all of
``init_D``, ``penalty`` and the learning rates act in these normalised units.

The derivation of the incremental leave-one-out gradient used here and the predictive-variance
formula are written out in ``docs/lwpr.md``.
"""

from __future__ import annotations

import numbers

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from thomas.errors import InputError

__all__ = ["LWPR"]

#: RFs activated below this are neither updated nor counted (as in the reference library).
ACTIVATION_CUTOFF = 1e-3
#: An RF's local model is *trusted* (used for prediction and metric learning) once its
#: effective number of samples exceeds this many per local-model parameter (d_in + 1).
TRUST_SAMPLES_PER_PARAMETER = 2.0
#: A distance-metric step changing ||M||_F by more than this fraction is rejected and the RF's
#: learning rates are halved (guards against divergence of the gradient descent).
MAX_RELATIVE_METRIC_STEP = 0.1
#: Error sums, metric learning and its memory terms H, R start (per projection) once
#: ``n_data * (1 - lambda)`` exceeds this: about 100 updates at lambda = 0.999 (the reference
#: library's rule); before that leave-one-out residuals are dominated by the leverage.
METRIC_START_FRACTION = 0.1
#: Numerical guard on the leverage h of one sample (1 / (1 - h) <= 100).
MAX_LEVERAGE = 0.99
#: Largest change of a log learning rate in one meta-learning step.
MAX_META_CHANGE = 0.1
#: Exponent of the transient multiplier (fit error / leave-one-out error)^4 that damps metric
#: learning while an RF's local model has seen too little data to be trusted.
TRANSIENT_EXPONENT = 4
#: A new projection is considered only when the last projection has seen this fraction of the
#: RF's data and at least ``PROJECTION_MIN_SAMPLES_PER_INPUT * d_in`` effective samples.
PROJECTION_DATA_FRACTION = 0.99
PROJECTION_MIN_SAMPLES_PER_INPUT = 10.0
#: A new RF copies the metric of the most active RF only if that RF is trusted and activated
#: above this fraction of ``w_gen`` (else it starts from ``init_D``).
TEMPLATE_MIN_FRACTION = 0.1
#: Bounds on the log learning rates of the meta learner (keeps exp() finite).
LOG_ALPHA_BOUNDS = (-10.0, 10.0)
#: Cap on log(1 / sum_k w_k) in the predictive variance (keeps it finite far from all RFs).
MAX_LOG_VARIANCE_INFLATION = 600.0
#: Small positive number guarding divisions by sums of weights / squares.
_TINY = 1e-12
#: Added to the leave-one-out error sum in the transient multiplier's ratio.
_SMALL = 1e-10


class _ReceptiveFieldSet:
    """All receptive fields of one output dimension, stored as stacked arrays.

    Parameters
    ----------
    n_inputs : int
        Input dimension ``d``.
    params : dict
        The estimator's hyper-parameters (already validated).
    init_M : ndarray of shape (d, d)
        Upper-triangular factor of the initial distance metric, ``init_D = init_M^T init_M``.

    Notes
    -----
    All quantities are in normalised units. ``n`` RFs are live; arrays have spare capacity and
    grow by doubling. Shapes below use ``C`` for capacity and ``R = d`` for the maximum number of
    PLS projections.
    """

    def __init__(self, n_inputs: int, params: dict, init_M: np.ndarray):
        d = n_inputs
        self.d = d
        self.p = params
        self.init_M = init_M
        self.n_reg_max = d
        self.n_reg_init = max(1, min(int(params["n_reg_init"]), d))
        if params["diag_only"]:
            self.metric_mask = np.eye(d)
        else:
            self.metric_mask = np.triu(np.ones((d, d)))
        self.trust_threshold = TRUST_SAMPLES_PER_PARAMETER * (d + 1)
        self.n = 0
        self._allocate(4)

    # ------------------------------------------------------------------ storage
    def _allocate(self, capacity: int) -> None:
        d, R = self.d, self.n_reg_max
        shapes = {
            "center": (d,),
            "M": (d, d),
            "D": (d, d),
            "log_alpha": (d, d),
            "meta_trace": (d, d),
            "lam": (),
            "sum_w_mean": (),
            "mean_x": (d,),
            "beta0": (),
            "n_reg": (),
            "u_acc": (R, d),
            "P": (R, d),
            "B": (R,),
            "SS": (R,),
            "SR": (R,),
            "SZ": (R, d),
            "sum_w": (R,),
            "sum_e_cv2": (R,),
            "noise_e2": (R,),
            "n_data": (R,),
            "H": (R,),
            "R_acc": (R,),
            "sum_e2": (),
        }
        for name, shape in shapes.items():
            dtype = np.int64 if name == "n_reg" else np.float64
            new = np.zeros((capacity, *shape), dtype=dtype)
            if self.n:
                new[: self.n] = getattr(self, name)[: self.n]
            setattr(self, name, new)
        self.capacity = capacity
        self._fields = tuple(shapes)

    def add(self, x: np.ndarray, template: int | None) -> int:
        """Create an RF centred at ``x`` (metric copied from RF ``template`` if given)."""
        if self.n == self.capacity:
            self._allocate(2 * self.capacity)
        k = self.n
        for name in self._fields:
            getattr(self, name)[k] = 0
        self.center[k] = x
        if template is None:
            self.M[k] = self.init_M
            self.log_alpha[k] = np.log(self.p["init_alpha"]) * self.metric_mask
        else:
            self.M[k] = self.M[template]
            self.log_alpha[k] = self.log_alpha[template]
        self.D[k] = self.M[k].T @ self.M[k]
        self.lam[k] = self.p["init_lambda"]
        self.mean_x[k] = x
        self.n_reg[k] = self.n_reg_init
        # Tiny seed directions so that the first normalisation of u is defined.
        self.u_acc[k] = _TINY * np.eye(self.n_reg_max, self.d)
        self.n += 1
        return k

    def remove(self, k: int) -> None:
        """Delete RF ``k`` (the last RF takes its slot)."""
        last = self.n - 1
        if k != last:
            for name in self._fields:
                getattr(self, name)[k] = getattr(self, name)[last]
        self.n -= 1

    # --------------------------------------------------------------- activations
    def activations(self, x: np.ndarray) -> np.ndarray:
        """Activations ``w_k(x)``, shape (n,), of all RFs for one sample ``x`` of shape (d,)."""
        n = self.n
        diff = x - self.center[:n]
        Mdiff = np.einsum("kij,kj->ki", self.M[:n], diff)
        return np.exp(-0.5 * np.einsum("ki,ki->k", Mdiff, Mdiff))

    def trusted(self) -> np.ndarray:
        """Boolean mask, shape (n,), of RFs with enough data to be trusted."""
        return self.n_data[: self.n, 0] > self.trust_threshold

    # ------------------------------------------------------------------ learning
    def update(self, x: np.ndarray, y: float) -> None:
        """Learn one sample: create, update and prune RFs.

        Parameters
        ----------
        x : ndarray of shape (d,)
            Normalised input.
        y : float
            Normalised target of this output dimension.
        """
        p = self.p
        w = self.activations(x) if self.n else np.zeros(0)
        if self.n == 0 or w.max() < p["w_gen"]:
            template = None
            if self.n:
                nearest = int(np.argmax(w))
                if self.trusted()[nearest] and w[nearest] > TEMPLATE_MIN_FRACTION * p["w_gen"]:
                    template = nearest
            self.add(x, template)
            w = np.append(w, 1.0)
        active = np.flatnonzero(w > ACTIVATION_CUTOFF)
        self._update_active(active, x, y, w[active])
        if p["w_prune"] < 1.0 and self.n > 1:
            w = self.activations(x)
            order = np.argsort(w)
            first, second = order[-1], order[-2]
            if w[second] > p["w_prune"]:
                narrower = (
                    first
                    if np.trace(self.D[first]) > np.trace(self.D[second])
                    else second
                )
                self.remove(int(narrower))

    def _update_active(self, idx: np.ndarray, x: np.ndarray, y: float, w: np.ndarray) -> None:
        """Update the RFs ``idx`` (activations ``w``, shape (A,)) with one sample."""
        p = self.p
        R = self.n_reg_max
        lam = self.lam[idx]
        # ---- weighted, forgetting means of x and y
        sum_w_old = lam * self.sum_w_mean[idx]
        sum_w_new = sum_w_old + w
        mean_x = (sum_w_old[:, None] * self.mean_x[idx] + w[:, None] * x) / sum_w_new[:, None]
        beta0 = (sum_w_old * self.beta0[idx] + w * y) / sum_w_new
        self.sum_w_mean[idx] = sum_w_new
        self.mean_x[idx] = mean_x
        self.beta0[idx] = beta0
        z0 = x - mean_x
        res0 = y - beta0

        u_acc = self.u_acc[idx]
        P = self.P[idx]
        B = self.B[idx]
        SS, SR, SZ = self.SS[idx], self.SR[idx], self.SZ[idx]
        sum_w, sum_e_cv2, n_data = self.sum_w[idx], self.sum_e_cv2[idx], self.n_data[idx]
        n_reg = self.n_reg[idx]
        on = np.arange(R)[None, :] < n_reg[:, None]  # (A, R) live projections

        # ---- residuals with the parameters *before* this sample: the predicted (leave-one-out)
        # residuals e_cv of recursive least squares.
        u_hat = u_acc / np.linalg.norm(u_acc, axis=2, keepdims=True)
        z = z0.copy()
        res = res0.copy()
        e_cv = np.empty((len(idx), R))
        for r in range(R):
            s = np.einsum("ad,ad->a", u_hat[:, r], z)
            res = res - B[:, r] * s
            e_cv[:, r] = res
            z = z - s[:, None] * P[:, r]

        # ---- PLS update, projection by projection
        z = z0.copy()
        res = res0.copy()
        s_all = np.zeros((len(idx), R))
        e_fit = np.zeros((len(idx), R))
        for r in range(R):
            live = on[:, r]
            wr = np.where(live, w, 0.0)
            lr = np.where(live, lam, 1.0)
            u_acc[:, r] = lr[:, None] * u_acc[:, r] + (wr * res)[:, None] * z
            u_r = u_acc[:, r] / np.linalg.norm(u_acc[:, r], axis=1, keepdims=True)
            s = np.einsum("ad,ad->a", u_r, z)
            SS[:, r] = lr * SS[:, r] + wr * s * s
            SR[:, r] = lr * SR[:, r] + wr * s * res
            SZ[:, r] = lr[:, None] * SZ[:, r] + (wr * s)[:, None] * z
            ok = SS[:, r] > _TINY
            inv_ss = np.where(ok, 1.0 / np.where(ok, SS[:, r], 1.0), 0.0)
            B[:, r] = SR[:, r] * inv_ss
            P[:, r] = SZ[:, r] * inv_ss[:, None]
            z = z - s[:, None] * P[:, r]
            res = res - s * B[:, r]
            s_all[:, r] = s
            e_fit[:, r] = res
            sum_w[:, r] = lr * sum_w[:, r] + wr
            n_data[:, r] = lr * n_data[:, r] + live
        # Error sums (and, below, metric learning) start once an RF has seen enough data for
        # its leave-one-out residuals to mean something: n_data (1 - lambda) > 0.1, i.e. about
        # 100 updates at lambda = 0.999 (the reference library's rule).
        ready = n_data[:, 0] * (1.0 - lam) > METRIC_START_FRACTION
        w_ready = np.where(ready, w, 0.0)
        lam_ready = np.where(ready, lam, 1.0)
        # Leave-one-out error sums from the first sample on, for the confidence (C1) only: a
        # young RF must not look certain.
        self.noise_e2[idx] = np.where(
            on, lam[:, None] * self.noise_e2[idx] + w[:, None] * e_cv**2, self.noise_e2[idx]
        )
        sum_e_cv2[:] = np.where(
            on, lam_ready[:, None] * sum_e_cv2 + w_ready[:, None] * e_cv**2, sum_e_cv2
        )
        self.sum_e2[idx] = lam_ready * self.sum_e2[idx] + w_ready * res**2

        for name, value in (
            ("u_acc", u_acc), ("P", P), ("B", B), ("SS", SS), ("SR", SR), ("SZ", SZ),
            ("sum_w", sum_w), ("sum_e_cv2", sum_e_cv2), ("n_data", n_data),
        ):
            getattr(self, name)[idx] = value

        if p["update_D"] and ready.any():
            rows = np.arange(len(idx))
            e_cv_last = e_cv[rows, n_reg - 1]
            self._update_metric(
                idx[ready], x, w[ready], on[ready], s_all[ready], e_cv_last[ready],
                res[ready],
            )
        self._maybe_add_projection(idx)
        self.lam[idx] = p["tau_lambda"] * lam + (1.0 - p["tau_lambda"]) * p["final_lambda"]

    def _update_metric(self, idx, x, w, on, s, e_cv, e) -> None:
        """Gradient step on M for the RFs ``idx`` (docs/lwpr.md, eqs. G1-G6).

        ``w`` (A,) activations, ``on`` (A, R) live projections, ``s`` (A, R) projections of
        this sample, ``e_cv`` (A,) its residual predicted before the update (last projection),
        ``e`` (A,) its residual after the update. The PLS statistics are already updated.
        """
        p = self.p
        d = self.d
        lam = self.lam[idx]
        SS = self.SS[idx]
        # projections with enough data to enter the derivative
        ok = on & (self.n_data[idx] * (1.0 - lam[:, None]) > METRIC_START_FRACTION)
        Ps = np.where(ok, s / np.where(ok, np.maximum(SS, _TINY), 1.0), 0.0)  # s_r / SS_r
        h = np.minimum(w * np.sum(Ps * s, axis=1), MAX_LEVERAGE)  # leverage of this sample
        W = np.maximum(self.sum_w[idx, 0], _TINY)
        rows = np.arange(len(idx))
        E = self.sum_e_cv2[idx][rows, self.n_reg[idx] - 1]
        H, Rm = self.H[idx], self.R_acc[idx]
        # Transient multiplier (fit error / leave-one-out error)^4, at most 1.
        transient = np.minimum(1.0, (self.sum_e2[idx] / (E + _SMALL)) ** TRANSIENT_EXPONENT)

        # (G2) dJ1/dw for the newest sample, with the memory terms H, R before this sample.
        e_cv2 = e_cv**2
        PsH = np.sum(Ps * H, axis=1)
        dJ1_dw = -E / W**2 + (e_cv2 - 2.0 * e * PsH - 2.0 * np.sum(Ps**2 * Rm, axis=1)) / W

        M = self.M[idx]
        D = self.D[idx]
        mask = self.metric_mask
        diff = x - self.center[idx]
        Mdiff = np.einsum("aij,aj->ai", M, diff)
        # (G1) dw/dM_kl = -w (M (x - c))_k (x - c)_l ; dJ2/dM = (4 gamma / d) M D
        dw_dM = -w[:, None, None] * Mdiff[:, :, None] * diff[:, None, :] * mask
        penalty_scale = 4.0 * p["penalty"] / d
        dJ2_dM = penalty_scale * (M @ D) * mask
        grad = dJ1_dw[:, None, None] * dw_dM + (w / W)[:, None, None] * dJ2_dM

        log_alpha = self.log_alpha[idx]
        tm = transient[:, None, None]
        if p["meta"]:
            # (G6) Incremental delta-bar-delta (Sutton 1992) on the log learning rates, with
            # the second derivative of J in the trace decay.
            meta_trace = self.meta_trace[idx]
            change = np.clip(
                p["meta_rate"] * tm * grad * meta_trace, -MAX_META_CHANGE, MAX_META_CHANGE
            )
            log_alpha = np.clip(log_alpha - change, *LOG_ALPHA_BOUNDS) * mask
            alpha = np.exp(log_alpha) * mask
            # d2J1/dw2 of the newest sample (docs/lwpr.md, eq. G5)
            Pse = Ps * e[:, None]
            s_Pse = np.sum(s * Pse, axis=1)
            d2J1_dw2 = (
                -e_cv2 / W**2
                - 2.0 / W * np.sum((-Pse / W[:, None] - 2.0 * Ps * s_Pse[:, None]) * H, axis=1)
                + 2.0 / W * e**2 * h / np.maximum(w, _TINY)
                - (e_cv2 - 2.0 * np.sum(Pse * H, axis=1)) / W**2
                + E / W**3
            )
            d2w_dM2 = w[:, None, None] * (Mdiff[:, :, None] ** 2 - 1.0) * diff[:, None, :] ** 2
            row_sq = np.einsum("akj,akj->ak", M, M)  # sum_j M_kj^2, shape (A, d)
            d2J2_dM2 = penalty_scale * (
                np.einsum("all->al", D)[:, None, :] + row_sq[:, :, None] + M**2
            )
            d2J_dM2 = (
                dJ1_dw[:, None, None] * d2w_dM2
                + d2J1_dw2[:, None, None] * dw_dM**2
                + (w / W)[:, None, None] * d2J2_dM2
            )
            decay = np.maximum(1.0 - alpha * d2J_dM2 * tm, 0.0)
            self.meta_trace[idx] = (meta_trace * decay - alpha * grad * tm) * mask
        else:
            alpha = np.exp(log_alpha) * mask

        # (G4) the step; an element that would shrink by more than 10 % of max |M| is not
        # changed and its learning rate is halved.
        delta = alpha * grad * tm
        limit = MAX_RELATIVE_METRIC_STEP * np.abs(M).max(axis=(1, 2))
        too_big = delta > limit[:, None, None]
        delta[too_big] = 0.0
        log_alpha = np.where(too_big, log_alpha - np.log(2.0), log_alpha)
        new_M = M - delta
        self.M[idx] = new_M
        self.D[idx] = np.einsum("aki,akj->aij", new_M, new_M)
        self.log_alpha[idx] = log_alpha

        # (G3) memory terms, after the step, for the projections with enough data
        scale = transient / (1.0 - h)
        H_new = lam[:, None] * H + (w * e_cv * scale)[:, None] * s
        R_new = lam[:, None] * Rm + (w**2 * e_cv2 * scale)[:, None] * s**2
        self.H[idx] = np.where(ok, H_new, H)
        self.R_acc[idx] = np.where(ok, R_new, Rm)

    def _maybe_add_projection(self, idx: np.ndarray) -> None:
        """Add a PLS projection to RFs whose last projection still paid off (ratio test)."""
        n_reg = self.n_reg[idx]
        can = (n_reg < self.n_reg_max) & (n_reg >= 2)
        if not can.any():
            return
        idx, n_reg = idx[can], n_reg[can]
        rows = np.arange(len(idx))
        sum_w = np.maximum(self.sum_w[idx], _TINY)
        mse = self.sum_e_cv2[idx] / sum_w
        last, before = n_reg - 1, n_reg - 2
        ratio = (mse[rows, last] + _SMALL) / (mse[rows, before] + _SMALL)
        n_last = self.n_data[idx][rows, last]
        grow = (
            (ratio < self.p["add_threshold"])
            & (n_last >= PROJECTION_DATA_FRACTION * self.n_data[idx, 0])
            & (n_last > PROJECTION_MIN_SAMPLES_PER_INPUT * self.d)
        )
        self.n_reg[idx[grow]] += 1

    # ---------------------------------------------------------------- prediction
    def predict(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Blend the local models for all rows of ``X``.

        Parameters
        ----------
        X : ndarray of shape (n_samples, d)
            Normalised inputs.

        Returns
        -------
        y : ndarray of shape (n_samples,)
            Normalised predictions.
        var : ndarray of shape (n_samples,)
            Normalised predictive variance (docs/lwpr.md, eq. C1).
        """
        n, d, R = X.shape[0], self.d, self.n_reg_max
        trusted = self.trusted()
        use = np.flatnonzero(trusted) if trusted.any() else np.arange(self.n)
        K = len(use)
        center, D = self.center[use], self.D[use]
        # q_nk = (x_n - c_k)^T D_k (x_n - c_k) = x^T D x - 2 x^T D c + c^T D c, as matrix products
        XD = (X @ D.transpose(1, 0, 2).reshape(d, K * d)).reshape(n, K, d)
        Dc = np.einsum("kij,kj->ki", D, center)
        q = (
            np.einsum("nkj,nj->nk", XD, X)
            - 2.0 * (X @ Dc.T)
            + np.einsum("ki,ki->k", center, Dc)[None]
        )
        log_w = -0.5 * np.maximum(q, 0.0)
        # Normalised blending weights w_k / sum_j w_j, computed stably in log space so that far
        # from all RFs the nearest one (in its own metric) still gives the prediction.
        log_w_max = log_w.max(axis=1, keepdims=True)
        weights = np.exp(log_w - log_w_max)
        weight_sum = weights.sum(axis=1, keepdims=True)
        weights /= weight_sum
        # log of the total activation sum_k w_k, shape (n,)
        log_total = (log_w_max + np.log(weight_sum))[:, 0]

        # The PLS projections are linear in z = x - mean_x: s_r = a_r . z with
        # a_r = u_r^T T_r, T_1 = I, T_{r+1} = T_r - p_r a_r^T (the deflations composed).
        u_acc = self.u_acc[use]
        u_hat = u_acc / np.linalg.norm(u_acc, axis=2, keepdims=True)
        P = self.P[use]
        A = np.empty((K, R, d))
        T = np.broadcast_to(np.eye(d), (K, d, d)).copy()
        for r in range(R):
            A[:, r] = np.einsum("kd,kde->ke", u_hat[:, r], T)
            T -= P[:, r, :, None] * A[:, r, None, :]
        S = (X @ A.reshape(K * R, d).T).reshape(n, K, R)
        S -= np.einsum("krd,kd->kr", A, self.mean_x[use])[None]
        SS = self.SS[use]
        inv_ss = np.where(SS > _TINY, 1.0 / np.where(SS > _TINY, SS, 1.0), 0.0)
        y_local = self.beta0[use][None] + np.einsum("nkr,kr->nk", S, self.B[use])
        leverage = np.einsum("nkr,kr->nk", S**2, inv_ss)
        last = self.n_reg[use] - 1
        noise_var = self.noise_e2[use, last] / np.maximum(self.sum_w[use, last], _TINY)
        y = np.einsum("nk,nk->n", weights, y_local)
        # sum_k w_k sigma_k^2 (1 + w_k h_k) / (sum_k w_k)^2, with the normalised weights
        # w_k / sum_j w_j: = sum_k wn_k sigma_k^2 (1 + w_k h_k) / sum_j w_j.
        activation = np.exp(log_w)
        local_var = noise_var[None] * (1.0 + activation * leverage)
        scale = np.exp(np.minimum(-log_total, MAX_LOG_VARIANCE_INFLATION))
        var = np.einsum("nk,nk->n", weights, local_var) * scale
        return y, var


def _as_metric_factor(init_D, n_inputs: int) -> np.ndarray:
    """Upper-triangular ``M`` with ``M^T M = init_D``; ``init_D`` scalar or (d, d) SPD."""
    if isinstance(init_D, numbers.Real):
        if not init_D > 0:
            raise ValueError(f"init_D must be positive, got {init_D!r}")
        return np.sqrt(float(init_D)) * np.eye(n_inputs)
    D = np.asarray(init_D, dtype=np.float64)
    if D.shape != (n_inputs, n_inputs):
        raise ValueError(
            f"init_D must be a positive scalar or a ({n_inputs}, {n_inputs}) matrix, "
            f"got shape {D.shape}"
        )
    if not np.allclose(D, D.T):
        raise ValueError("init_D must be symmetric")
    try:
        return np.linalg.cholesky(D).T
    except np.linalg.LinAlgError as error:
        raise ValueError("init_D must be positive definite") from error


def _scales(values, given, name: str, n: int) -> np.ndarray:
    """Per-column scales: ``given`` if set, else the column std of ``values`` (1 where 0)."""
    if given is not None:
        scale = np.broadcast_to(np.asarray(given, dtype=np.float64), (n,)).copy()
        if not np.all(np.isfinite(scale) & (scale > 0)):
            raise ValueError(f"{name} must be finite and positive, got {given!r}")
        return scale
    if values.shape[0] < 2:
        return np.ones(n)
    std = values.std(axis=0)
    return np.where(std > _TINY, std, 1.0)


class LWPR(RegressorMixin, BaseEstimator):
    """Locally Weighted Projection Regression (Vijayakumar, D'Souza & Schaal 2005).

    An incremental nonlinear regressor: a growing set of Gaussian receptive fields, each with a
    local linear model fitted by forgetting partial least squares and a distance metric learned
    online by gradient descent on the leave-one-out error. See the module docstring and
    ``docs/lwpr.md``.

    Parameters
    ----------
    init_D : float or array-like of shape (n_features, n_features), default=20.0
        Distance metric of new receptive fields, in normalised input units (a scalar means
        ``init_D * I``). Larger values mean narrower initial RFs.
    init_alpha : float, default=30.0
        Initial learning rate of every element of ``M``.
    w_gen : float, default=0.2
        A sample whose largest activation is below ``w_gen`` creates a new RF centred on it.
    w_prune : float, default=1.0
        If two RFs are both activated above ``w_prune`` by one sample, the narrower one is
        removed. ``1.0`` disables pruning (the reference library's default).
    penalty : float, default=1e-4
        Weight ``gamma`` of the smoothness penalty ``gamma / d * sum_ij D_ij^2``.
    meta : bool, default=False
        Adapt the per-element learning rates of ``M`` by incremental delta-bar-delta.
    meta_rate : float, default=250.0
        Meta learning rate of the log learning rates.
    init_lambda, final_lambda, tau_lambda : float, default=0.999, 0.99999, 0.9999
        Forgetting factor of each RF: starts at ``init_lambda`` and after every update of the RF
        moves as ``lambda <- tau_lambda * lambda + (1 - tau_lambda) * final_lambda``.
    add_threshold : float, default=0.5
        A projection is added when ``MSE_R / MSE_{R-1} < add_threshold`` (leave-one-out MSEs
        after the last and the second-to-last projection).
    n_reg_init : int, default=2
        Number of PLS projections of a new RF (at most ``n_features``).
    update_D : bool, default=True
        Learn the distance metrics (otherwise they stay at ``init_D``).
    diag_only : bool, default=True
        Learn only the diagonal of ``M`` (axis-aligned receptive fields).
    normalize_input : bool, default=True
        Divide inputs by ``norm_in``, or, if that is None, by the per-feature standard deviation
        of the *first* batch given to ``partial_fit``/``fit`` (1 where it has a single sample).
        When learning one sample at a time, pass ``norm_in`` explicitly: a first
        ``partial_fit`` batch of one sample, or with a constant feature, raises
        :class:`thomas.errors.InputError` saying so (``fit`` keeps the fallback of 1).
    norm_in : float or array-like of shape (n_features,), default=None
        Fixed input scales (input units per normalised unit).
    normalize_output : bool, default=True
        Likewise for outputs, with ``norm_out``.
    norm_out : float or array-like of shape (n_outputs,), default=None
        Fixed output scales.
    n_passes : int, default=1
        ``fit`` only: number of passes over the training data.
    shuffle : bool, default=False
        ``fit`` only: visit the samples of each pass in a random order drawn from
        ``random_state``.
    random_state : int, numpy.random.Generator or None, default=None
        Seed for the shuffling in ``fit`` (the only randomness; no global RNG is used).

    Attributes
    ----------
    n_features_in_ : int
        Input dimension.
    n_outputs_ : int
        Output dimension.
    norm_in_ : ndarray of shape (n_features_in_,)
        Input scales in use.
    norm_out_ : ndarray of shape (n_outputs_,)
        Output scales in use.
    n_receptive_fields_ : ndarray of shape (n_outputs_,)
        Number of receptive fields of each output dimension.
    n_samples_seen_ : int
        Number of training samples processed (counting repeated passes).

    Examples
    --------
    >>> import numpy as np
    >>> from thomas.learning.lwpr import LWPR
    >>> rng = np.random.default_rng(0)
    >>> X = rng.uniform(-1, 1, size=(300, 1))
    >>> y = np.sin(3 * X[:, 0])
    >>> model = LWPR(n_passes=5, shuffle=True, random_state=0).fit(X, y)
    >>> float(np.abs(model.predict([[0.5]])[0] - np.sin(1.5))) < 0.1
    True
    """

    def __init__(
        self,
        *,
        init_D=20.0,
        init_alpha=30.0,
        w_gen=0.2,
        w_prune=1.0,
        penalty=1e-4,
        meta=False,
        meta_rate=250.0,
        init_lambda=0.999,
        final_lambda=0.99999,
        tau_lambda=0.9999,
        add_threshold=0.5,
        n_reg_init=2,
        update_D=True,
        diag_only=True,
        normalize_input=True,
        norm_in=None,
        normalize_output=True,
        norm_out=None,
        n_passes=1,
        shuffle=False,
        random_state=None,
    ):
        self.init_D = init_D
        self.init_alpha = init_alpha
        self.w_gen = w_gen
        self.w_prune = w_prune
        self.penalty = penalty
        self.meta = meta
        self.meta_rate = meta_rate
        self.init_lambda = init_lambda
        self.final_lambda = final_lambda
        self.tau_lambda = tau_lambda
        self.add_threshold = add_threshold
        self.n_reg_init = n_reg_init
        self.update_D = update_D
        self.diag_only = diag_only
        self.normalize_input = normalize_input
        self.norm_in = norm_in
        self.normalize_output = normalize_output
        self.norm_out = norm_out
        self.n_passes = n_passes
        self.shuffle = shuffle
        self.random_state = random_state

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = True
        return tags

    # ------------------------------------------------------------ validation
    def _check_params(self) -> dict:
        def in_range(name, low, high, low_open=False, high_open=False):
            value = getattr(self, name)
            if not isinstance(value, numbers.Real) or isinstance(value, bool):
                raise ValueError(f"{name} must be a real number, got {value!r}")
            below = value <= low if low_open else value < low
            above = value >= high if high_open else value > high
            if below or above or not np.isfinite(value):
                lo = "(" if low_open else "["
                hi = ")" if high_open else "]"
                raise ValueError(f"{name} must be in {lo}{low}, {high}{hi}, got {value!r}")
            return float(value)

        params = {
            "init_alpha": in_range("init_alpha", 0.0, np.inf, low_open=True, high_open=True),
            "w_gen": in_range("w_gen", 0.0, 1.0, low_open=True, high_open=True),
            "w_prune": in_range("w_prune", 0.0, 1.0, low_open=True),
            "penalty": in_range("penalty", 0.0, np.inf, high_open=True),
            "meta_rate": in_range("meta_rate", 0.0, np.inf, high_open=True),
            "init_lambda": in_range("init_lambda", 0.0, 1.0, low_open=True),
            "final_lambda": in_range("final_lambda", 0.0, 1.0, low_open=True),
            "tau_lambda": in_range("tau_lambda", 0.0, 1.0),
            "add_threshold": in_range("add_threshold", 0.0, np.inf, high_open=True),
            "meta": bool(self.meta),
            "update_D": bool(self.update_D),
            "diag_only": bool(self.diag_only),
        }
        if params["w_prune"] <= params["w_gen"]:
            raise ValueError(
                f"w_prune ({self.w_prune}) must be larger than w_gen ({self.w_gen})"
            )
        if not isinstance(self.n_reg_init, numbers.Integral) or self.n_reg_init < 1:
            raise ValueError(f"n_reg_init must be an integer >= 1, got {self.n_reg_init!r}")
        params["n_reg_init"] = int(self.n_reg_init)
        return params

    def _reset(self, X: np.ndarray, Y: np.ndarray) -> None:
        params = self._check_params()
        d, m = X.shape[1], Y.shape[1]
        init_M = _as_metric_factor(self.init_D, d)
        self.norm_in_ = (
            _scales(X, self.norm_in, "norm_in", d) if self.normalize_input else np.ones(d)
        )
        self.norm_out_ = (
            _scales(Y, self.norm_out, "norm_out", m) if self.normalize_output else np.ones(m)
        )
        self.n_outputs_ = m
        self.n_samples_seen_ = 0
        self._models = [_ReceptiveFieldSet(d, params, init_M) for _ in range(m)]

    @staticmethod
    def _as_2d_target(y: np.ndarray) -> np.ndarray:
        return y[:, None] if y.ndim == 1 else y

    # ---------------------------------------------------------------- learning
    def partial_fit(self, X, y):
        """Learn samples incrementally, in the given order.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
            Inputs.
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)
            Targets. The number of outputs must not change between calls.

        Returns
        -------
        self : LWPR
        """
        first = not hasattr(self, "_models")
        X, y = validate_data(
            self, X, y, reset=first, multi_output=True, y_numeric=True, dtype=np.float64
        )
        Y = self._as_2d_target(y)
        if first:
            self._check_first_batch_scales(X, Y)
            self._reset(X, Y)
            self._y_is_1d = y.ndim == 1
        elif Y.shape[1] != self.n_outputs_:
            raise ValueError(
                f"y has {Y.shape[1]} outputs, but this LWPR was trained with "
                f"{self.n_outputs_} outputs"
            )
        self._learn(X, Y)
        return self

    def _check_first_batch_scales(self, X: np.ndarray, Y: np.ndarray) -> None:
        """Refuse to estimate scales from a first batch that cannot give them.

        The scales are fixed by the first batch; one sample (or a constant column) would fix them
        at 1 in whatever units the data come in, and online learning one sample at a time then
        builds a useless model (one huge receptive field, or thousands of tiny ones) silently.
        """
        for name, flag, given, values, what in (
            ("norm_in", self.normalize_input, self.norm_in, X, "input feature"),
            ("norm_out", self.normalize_output, self.norm_out, Y, "output"),
        ):
            if not flag or given is not None:
                continue
            if values.shape[0] < 2:
                raise InputError(
                    f"the first partial_fit batch has 1 sample, so {name} (the typical range of "
                    f"each {what}) cannot be estimated from it; pass {name}= explicitly (e.g. the "
                    f"joint or image range), or normalize_{name[5:]}put=False, or start with a "
                    "batch of several samples", option=name)
            constant = np.flatnonzero(values.std(axis=0) <= _TINY)
            if constant.size:
                raise InputError(
                    f"{what} {int(constant[0])} is constant in the first partial_fit batch, so "
                    f"its scale cannot be estimated; pass {name}= explicitly (or "
                    f"normalize_{name[5:]}put=False)", option=name)

    def _learn(self, X: np.ndarray, Y: np.ndarray) -> None:
        Xn = X / self.norm_in_
        Yn = Y / self.norm_out_
        for x, targets in zip(Xn, Yn):
            for model, target in zip(self._models, targets):
                model.update(x, float(target))
        self.n_samples_seen_ += X.shape[0]

    def fit(self, X, y):
        """Learn from scratch: ``n_passes`` incremental passes over ``(X, y)``.

        With the defaults (``n_passes=1``, ``shuffle=False``) this equals ``partial_fit`` on a
        fresh estimator. With ``shuffle=True`` each pass visits the samples in a fresh random
        order from ``random_state`` (the offline protocol of the LWPR papers).

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
        y : array-like of shape (n_samples,) or (n_samples, n_outputs)

        Returns
        -------
        self : LWPR
        """
        if not isinstance(self.n_passes, numbers.Integral) or self.n_passes < 1:
            raise ValueError(f"n_passes must be an integer >= 1, got {self.n_passes!r}")
        for name in ("_models", "_y_is_1d"):
            if hasattr(self, name):
                delattr(self, name)
        X, y = validate_data(
            self, X, y, reset=True, multi_output=True, y_numeric=True, dtype=np.float64
        )
        Y = self._as_2d_target(y)
        self._reset(X, Y)
        self._y_is_1d = y.ndim == 1
        rng = np.random.default_rng(self.random_state) if self.shuffle else None
        for _ in range(self.n_passes):
            order = rng.permutation(X.shape[0]) if rng is not None else slice(None)
            self._learn(X[order], Y[order])
        return self

    # -------------------------------------------------------------- prediction
    def predict(self, X, return_confidence=False):
        """Predict, optionally with the predictive standard deviation.

        Parameters
        ----------
        X : array-like of shape (n_samples, n_features)
        return_confidence : bool, default=False
            Also return the predictive standard deviation of every output (same units as
            ``y``): local leave-one-out noise, each local model's parameter uncertainty and
            the disagreement between receptive fields (docs/lwpr.md, eq. C1). It grows with
            the distance from the training data.

        Returns
        -------
        y : ndarray of shape (n_samples,) or (n_samples, n_outputs)
        confidence : ndarray of the same shape, only if ``return_confidence``
        """
        check_is_fitted(self)
        X = validate_data(self, X, reset=False, dtype=np.float64)
        Xn = X / self.norm_in_
        means, stds = [], []
        for model, scale in zip(self._models, self.norm_out_):
            mean, var = model.predict(Xn)
            means.append(mean * scale)
            stds.append(np.sqrt(np.maximum(var, 0.0)) * scale)
        y, std = np.column_stack(means), np.column_stack(stds)
        if self._y_is_1d:
            y, std = y[:, 0], std[:, 0]
        return (y, std) if return_confidence else y

    # ----------------------------------------------------------- introspection
    @property
    def n_receptive_fields_(self) -> np.ndarray:
        if not hasattr(self, "_models"):
            raise AttributeError("n_receptive_fields_ is set by fit or partial_fit")
        return np.array([model.n for model in self._models], dtype=np.int64)

    def receptive_fields(self, output: int = 0) -> dict[str, np.ndarray]:
        """The receptive fields of one output, in input units.

        Parameters
        ----------
        output : int, default=0
            Output dimension.

        Returns
        -------
        dict
            ``centers`` (K, n_features); ``D`` (K, n_features, n_features), the distance metric
            in input units (activation ``exp(-1/2 (x-c)^T D (x-c))``); ``n_data`` (K,), the
            effective (forgetting-weighted) number of samples; ``n_projections`` (K,).
        """
        check_is_fitted(self)
        if not 0 <= output < self.n_outputs_:
            raise ValueError(f"output must be in [0, {self.n_outputs_}), got {output!r}")
        model = self._models[output]
        k = model.n
        inv = 1.0 / self.norm_in_
        return {
            "centers": model.center[:k] * self.norm_in_,
            "D": model.D[:k] * inv[None, :, None] * inv[None, None, :],
            "n_data": model.n_data[:k, 0].copy(),
            "n_projections": model.n_reg[:k].copy(),
        }
