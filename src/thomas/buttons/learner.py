"""The robot's learning state on one panel (steps 1-9 of the loop in :mod:`thomas.buttons`)."""

from __future__ import annotations

import math

import numpy as np

from thomas.buttons.labels import DEFAULT_LABELS, make_label_source
from thomas.buttons.measures import entropy_parts
from thomas.buttons.refinement import elite_positions, refine_behaviours
from thomas.errors import InputError
from thomas.exploration import CandidatePatches, landing_distribution, make_strategy
from thomas.exploration.uncertainty_reduction import conditional_entropy
from thomas.learning.lwpr import LWPR
from thomas.learning.memory import (
    N_OUTCOMES_DOORBELL,
    OUTCOME_BUZZER,
    OUTCOME_SILENT,
    VisuospatialMemory,
)
from thomas.learning.visual_model import VisualModel
from thomas.vision.features import PATCH_SIZE_PX, patch_features

__all__ = [
    "ButtonLearner",
    "MIN_FORWARD_MODEL_SAMPLES",
    "PRIOR_VISUAL_BUZZER",
    "RELIABLE_MIN_BUZZER_PRESSES",
    "RELIABLE_MIN_BUZZER_FRACTION",
    "APPEARANCE_CHANGE_THRESHOLD",
    "APPEARANCE_FEATURES",
    "DARK_PIXEL_LEVEL",
    "MODELS",
]

MIN_FORWARD_MODEL_SAMPLES = 5
"""Presses the forward model must have seen before its predictions are used (random before)."""
DEPTH_COMPONENT = 3
"""Index of the push depth in the doorbell env's behaviour vector (``thomas.sim.push``)."""
PRIOR_VISUAL_BUZZER = 0.5
"""Pr(V = buzzer | p) before the visual model has seen any label."""
RELIABLE_MIN_BUZZER_PRESSES = 3
"""A patch is *reliable* once it has at least this many buzzer presses ..."""
RELIABLE_MIN_BUZZER_FRACTION = 0.75
"""... and at least this fraction of its presses rang."""
LWPR_INIT_D = 25.0
"""Initial receptive-field metric of the forward model, in normalised input units."""
BEHAVIOUR_NORMALISATION = math.sqrt(12.0)
"""Std of a uniform variable is its range / sqrt(12): the forward model's fixed input scale."""
APPEARANCE_FEATURES = slice(0, 17)
"""Columns of the patch feature that describe the patch itself (its 17 filter energies,
:mod:`thomas.vision.features`): what a memory cell remembers of how its place looked."""
APPEARANCE_CHANGE_THRESHOLD = 1.0
"""A remembered patch whose appearance now differs by more than this
(:func:`thomas.learning.memory.appearance_distance`, log-energy RMS) is no longer trusted:
its memory is cleared. Measured in ``tests/buttons/test_changes.py``: 0 for the same patch of a
re-rendered panel; above it for the patches of live caps once the panel moves by 20 px."""
DARK_PIXEL_LEVEL = 8
"""A patch whose brightest pixel value (0..255, any channel) is at most this shows nothing: its
look is no evidence (the visual model predicts the prior there and its memory is kept)."""
MODELS = ("visual", "memory", "forward")
"""What :meth:`ButtonLearner.forget` can reset."""


class ButtonLearner:
    """The robot's learning state on one panel: forward model, memory, visual model, strategy.

    Parameters
    ----------
    features : ndarray of shape (R * C, 459)
        Patch features of the first frame (arm parked); later frames come through :meth:`observe`.
    image_shape : (int, int)
        (H, W) of the camera image, pixels.
    action_low, action_high : ndarray of shape (d,)
        Bounds of the behaviour box.
    config : ButtonsConfig
    rng : numpy.random.Generator
        The training stream (candidate draws, strategy randomness).
    frame : ndarray of shape (H, W, 3) uint8, optional
        The camera frame ``features`` were computed from; :meth:`observe` compares later frames
        with it (without it, the first :meth:`observe` recomputes the features).

    Notes
    -----
    The robot reads the current frame when it decides (:meth:`observe`, features computed once
    per distinct frame). Its forward model (its body) and visual model (what buttons look like)
    are kept across scenes; its memory is of places as they looked: a remembered patch that now
    looks different is forgotten (:data:`APPEARANCE_CHANGE_THRESHOLD`), a patch that shows
    nothing (dark, :data:`DARK_PIXEL_LEVEL`) keeps its memory and gets the visual prior.
    Swapping a model through its property (``learner.visual_model = ...``) or :meth:`forget`
    invalidates the cached predictions.
    """

    def __init__(self, features, image_shape, action_low, action_high, config, rng, *, frame=None) -> None:
        self.features = np.asarray(features, dtype=np.float64)
        self._frame = None if frame is None else np.array(frame, dtype=np.uint8)
        self.visible = np.ones(self.features.shape[0], dtype=bool)
        self.noticed_: list[tuple[int, int]] = []
        self.height, self.width = int(image_shape[0]), int(image_shape[1])
        self.rows, self.cols = self.height // PATCH_SIZE_PX, self.width // PATCH_SIZE_PX
        self.n_patches = self.rows * self.cols
        if self.features.shape[0] != self.n_patches:
            raise InputError(
                f"features have {self.features.shape[0]} rows; the {self.height}x{self.width} image "
                f"has {self.n_patches} patches"
            )
        self.action_low = np.asarray(action_low, dtype=np.float64)
        self.action_high = np.asarray(action_high, dtype=np.float64)
        self.fixed_behaviour = np.full(self.action_low.size, np.nan)
        if config.push_depth is not None:
            if self.action_low.size <= DEPTH_COMPONENT:
                raise InputError(
                    f"push_depth needs a behaviour with a depth component {DEPTH_COMPONENT}; the "
                    f"action space has {self.action_low.size} components"
                )
            low, high = self.action_low[DEPTH_COMPONENT], self.action_high[DEPTH_COMPONENT]
            if not low <= config.push_depth <= high:
                raise InputError(f"push_depth {config.push_depth} is outside the action box [{low}, {high}]")
            self.fixed_behaviour[DEPTH_COMPONENT] = config.push_depth
        self.free = np.isnan(self.fixed_behaviour)
        self.config = config
        self.rng = rng
        self.strategy = make_strategy(config.strategy, **_strategy_params(config, config.strategy, self.cols))
        self.exploit = make_strategy("exploitation", criterion=config.exploit_criterion)
        self.memory = VisuospatialMemory(
            self.n_patches, n_outcomes=N_OUTCOMES_DOORBELL, smoothing=config.smoothing
        )
        self._visual_cache = None
        self._sgd_seed = int(rng.integers(2**31 - 1))
        self.visual_model = VisualModel(random_state=self._sgd_seed)
        self.forward_model = self._new_forward_model()
        self.n_forward_samples = 0
        self.n_observed = 0
        #: Where the visual model's labels come from (:mod:`thomas.buttons.labels`).
        self.label_source = make_label_source(getattr(config, "labels", DEFAULT_LABELS), self.rows, self.cols)

    def _new_forward_model(self) -> LWPR:
        return LWPR(
            init_D=LWPR_INIT_D,
            norm_in=(self.action_high - self.action_low)[self.free] / BEHAVIOUR_NORMALISATION,
            norm_out=np.array([self.width, self.height], dtype=np.float64)
            / BEHAVIOUR_NORMALISATION,
        )

    # -- the models, swappable -----------------------------------------------------------------
    @property
    def visual_model(self) -> VisualModel:
        """Pr(V | p); assigning a model (e.g. a carried one) invalidates the cached predictions."""
        return self._visual_model

    @visual_model.setter
    def visual_model(self, model) -> None:
        self._visual_model = model
        self._visual_cache = None

    @property
    def memory(self) -> VisuospatialMemory:
        """The visuospatial memory; assigning one checks its size against the image."""
        return self._memory

    @memory.setter
    def memory(self, memory: VisuospatialMemory) -> None:
        if memory.n_patches != self.n_patches:
            raise InputError(f"a memory of {memory.n_patches} patches cannot serve an image of "
                             f"{self.n_patches} patches")
        self._memory = memory
        self._memory_checked = False  # compared with the current frame at the next observe()

    def forget(self, what: str) -> None:
        """Reset one model to its untrained state: ``"visual"``, ``"memory"`` or ``"forward"``."""
        if what == "visual":
            self.visual_model = VisualModel(random_state=self._sgd_seed)
        elif what == "memory":
            self.memory = VisuospatialMemory(self.n_patches, n_outcomes=N_OUTCOMES_DOORBELL,
                                             smoothing=self.config.smoothing)
            self.label_source = make_label_source(getattr(self.config, "labels", DEFAULT_LABELS),
                                                  self.rows, self.cols)
        elif what == "forward":
            self.forward_model = self._new_forward_model()
            self.n_forward_samples = 0
        else:
            raise InputError(f"cannot forget {what!r}; valid: {', '.join(MODELS)}")

    def observe(self, frame) -> int:
        """Read the camera frame the next decision is made on.

        Features are computed only when the frame differs from the last one; the memory is
        compared with the frame when either is new (a carried memory meets a new view). Remembered patches
        that now look different (and are not dark) are forgotten; the count is returned and, if
        positive, logged in ``noticed_`` as (frame number, patches forgotten).

        Parameters
        ----------
        frame : ndarray of shape (H, W, 3) uint8

        Returns
        -------
        int
            Memory cells forgotten because their place changed (0 for an unchanged frame).
        """
        frame = np.asarray(frame)
        if frame.shape[:2] != (self.height, self.width) or frame.ndim != 3:
            raise InputError(f"frame has shape {frame.shape}; the learner's image is "
                             f"{self.height}x{self.width}x3")
        same = self._frame is not None and np.array_equal(frame, self._frame)
        if same and self._memory_checked:
            return 0
        if not same:
            self._frame = np.array(frame, dtype=np.uint8)
            self.n_observed += 1
            self.features = patch_features(self._frame, dtype=np.float64)
            brightest = self._frame.reshape(self.rows, PATCH_SIZE_PX, self.cols, PATCH_SIZE_PX,
                                            -1).max(axis=(1, 3, 4))
            self.visible = brightest.reshape(-1) > DARK_PIXEL_LEVEL
            self._visual_cache = None
        self._memory_checked = True
        changed = self.memory.changed(self.features[:, APPEARANCE_FEATURES], APPEARANCE_CHANGE_THRESHOLD)
        changed = changed[self.visible[changed]]
        if changed.size:
            self.memory.forget(changed)
            self.noticed_.append((self.n_observed, int(changed.size)))
        return int(changed.size)

    # -- model queries -----------------------------------------------------------------------
    def patch_of(self, location_px) -> int | None:
        """Patch index of an image position (x, y) in pixels, or None outside the image / NaN."""
        if location_px is None:
            return None
        x, y = (float(v) for v in location_px)
        if not (np.isfinite(x) and np.isfinite(y)):
            return None
        if not (0 <= x < self.width and 0 <= y < self.height):
            return None
        return int(y) // PATCH_SIZE_PX * self.cols + int(x) // PATCH_SIZE_PX

    def visual_buzzer_probability(self, patches=None) -> np.ndarray:
        """Pr(V = buzzer | p), shape (n,); the prior before any label.

        The visual model changes only in :meth:`learn`, so its predictions over all patches are
        computed once per model state and indexed (a push and its evaluation pushes share them).
        """
        if self._visual_cache is None:
            if not hasattr(self.visual_model, "classifier_"):
                self._visual_cache = np.full(self.n_patches, PRIOR_VISUAL_BUZZER)
            else:
                column = int(np.flatnonzero(self.visual_model.classes_ == OUTCOME_BUZZER)[0])
                self._visual_cache = self.visual_model.predict_proba(self.features)[:, column]
                if not self.visible.all():
                    self._visual_cache[~self.visible] = PRIOR_VISUAL_BUZZER
        return (self._visual_cache if patches is None else self._visual_cache[patches]).copy()

    def conditional_entropy_bits(self) -> float:
        """H(M | V) in bits over every patch of the image, walls and floor included.

        An unpressed patch has a uniform memory, so after k pressed patches of n this stays
        above about 1 - (k / n)(1 - mean H(M | p)): it measures how much of the image has been
        pressed (coverage) more than what was learned. :meth:`information_bits` over the
        reachable patches S is the measure of the proposal's uncertainty."""
        buzzer = self.visual_buzzer_probability()
        return conditional_entropy(np.column_stack([1.0 - buzzer, buzzer]), self.memory.probability())

    def information_bits(self, patches=None) -> dict[str, float]:
        """H(M), H(M | V) and I(M; V) in bits of the proposal's mixture over ``patches`` (all if None).

        Parameters
        ----------
        patches : array of int, optional
            Patch indices, e.g. the reachable patches S of the training panel.

        Returns
        -------
        dict with keys ``h_m_bits``, ``h_m_given_v_bits``, ``i_m_v_bits``
            (:func:`thomas.buttons.measures.entropy_parts`)
        """
        buzzer = self.visual_buzzer_probability(patches)
        return entropy_parts(np.column_stack([1.0 - buzzer, buzzer]), self.memory.probability(patches))

    def _random_decision(self, behaviour, predicted=None, std_px=np.nan) -> dict:
        """A push made without the forward model (warm-up, or no prediction inside the image)."""
        predicted = (np.nan, np.nan) if predicted is None else predicted
        return {"forward_model_used": False, "behaviour": behaviour, "chosen_patch": -1,
                "n_candidate_patches": 0, "predicted_x": float(predicted[0]),
                "predicted_y": float(predicted[1]), "predicted_std_px": float(std_px),
                "visual_p_buzzer": np.nan, "memory_p_buzzer": np.nan, "score": np.nan,
                "landing_p_chosen": np.nan, "exploring": True, "signal_bits": np.nan}

    def propose(self, strategy, rng) -> dict:
        """Steps 1-5: draw candidates, predict, build S, choose. Returns the decision record."""
        n_candidates = self.config.n_candidates
        behaviours = np.tile(self.fixed_behaviour, (n_candidates, 1))
        behaviours[:, self.free] = rng.uniform(
            self.action_low[self.free], self.action_high[self.free],
            (n_candidates, int(self.free.sum())),
        )
        if self.n_forward_samples < MIN_FORWARD_MODEL_SAMPLES:
            return self._random_decision(behaviours[0])
        predicted, std, std_px, inside = self._predict(behaviours)
        x, y = predicted[:, 0], predicted[:, 1]
        if not inside.any():
            return self._random_decision(behaviours[0], predicted[0], std_px[0])
        index = np.flatnonzero(inside)
        if self.config.landing == "distribution" and strategy.ranks_candidates:
            landing = self._landing(predicted[index], std[index])
            if self.config.refined_candidates > 0:
                behaviours, predicted, std_px, index, landing = self._refine(
                    strategy, rng, behaviours, index, predicted, std, std_px, landing)
            return self._landing_decision(strategy, rng, behaviours, index, predicted, std_px, landing,
                                          n_candidates)
        patches = (y[index].astype(np.int64) // PATCH_SIZE_PX) * self.cols + (
            x[index].astype(np.int64) // PATCH_SIZE_PX
        )
        # one representative behaviour per patch: the most confident prediction
        order = np.lexsort((std_px[index], patches))
        patches, index = patches[order], index[order]
        first = np.r_[True, patches[1:] != patches[:-1]]
        patches, index = patches[first], index[first]
        buzzer = self.visual_buzzer_probability(patches)
        candidates = CandidatePatches(patches, np.column_stack([1.0 - buzzer, buzzer]),
                                      self.memory.counts(patches), self.memory.smoothing)
        choice, score = strategy.choose(candidates, rng)
        chosen = int(index[choice])
        return {
            "forward_model_used": True, "behaviour": behaviours[chosen],
            "chosen_patch": int(patches[choice]), "n_candidate_patches": int(patches.size),
            "predicted_x": float(x[chosen]), "predicted_y": float(y[chosen]),
            "predicted_std_px": float(std_px[chosen]), "visual_p_buzzer": float(buzzer[choice]),
            "memory_p_buzzer": float(candidates.memory_proba[choice, OUTCOME_BUZZER]),
            "score": score, "landing_p_chosen": np.nan, **_strategy_state(strategy),
        }

    def _predict(self, behaviours):
        """The forward model's press locations for ``behaviours`` (B, d): mean and std per output
        (pixels, (B, 2) each), the std's length (B,) and whether the mean is inside the image (B,)."""
        predicted, std = self.forward_model.predict(behaviours[:, self.free], return_confidence=True)
        x, y = predicted[:, 0], predicted[:, 1]
        inside = (x >= 0) & (x < self.width) & (y >= 0) & (y < self.height)
        return predicted, std, np.hypot(std[:, 0], std[:, 1]), inside

    def _landing(self, predicted, std):
        """Pr(q | b) of the given predictions (pixels), shape (K, 2) each."""
        return landing_distribution(predicted, std, (self.height, self.width), patch_size_px=PATCH_SIZE_PX)

    def _candidates(self, patches) -> CandidatePatches:
        """The candidate set S = ``patches`` with the visual model's and the memory's view of it."""
        buzzer = self.visual_buzzer_probability(patches)
        return CandidatePatches(patches, np.column_stack([1.0 - buzzer, buzzer]),
                                self.memory.counts(patches), self.memory.smoothing)

    def _refine(self, strategy, rng, behaviours, index, predicted, std, std_px, landing):
        """Local refinement (:mod:`thomas.buttons.refinement`): N more candidates around the ones
        the strategy itself scores best (side-effect free: :meth:`behaviour_scores`). Returns the
        K + N behaviours, their predictions, the positions of those inside the image and their
        landing distributions (the K candidates' are reused, not recomputed)."""
        elites = index[elite_positions(strategy.behaviour_scores(self._candidates(landing.patches), landing))]
        new = refine_behaviours(behaviours[elites], self.config.refined_candidates,
                                self.action_low, self.action_high, self.free, rng)
        new_predicted, new_std, new_std_px, inside = self._predict(new)
        inside = np.flatnonzero(inside)
        if inside.size:
            landing = landing.concatenate(self._landing(new_predicted[inside], new_std[inside]))
        return (np.vstack([behaviours, new]), np.vstack([predicted, new_predicted]),
                np.concatenate([std_px, new_std_px]),
                np.concatenate([index, behaviours.shape[0] + inside]), landing)

    def _landing_decision(self, strategy, rng, behaviours, index, predicted, std_px, landing,
                          n_drawn) -> dict:
        """Step 5 with Pr(q | b): S = the patches the K behaviours may land in; the behaviour with
        the best expected score is chosen, and its most probable patch is the chosen patch.
        Behaviours from position ``n_drawn`` on are refined ones (``refined_choice``)."""
        patches = landing.patches
        candidates = self._candidates(patches)
        buzzer = candidates.visual_proba[:, 1]
        choice, score = strategy.choose(candidates, rng, landing)
        chosen = int(index[choice])
        mode_position = int(landing.positions[landing.indptr[choice]])
        return {
            "forward_model_used": True, "behaviour": behaviours[chosen],
            "chosen_patch": int(patches[mode_position]), "n_candidate_patches": int(patches.size),
            "predicted_x": float(predicted[chosen, 0]), "predicted_y": float(predicted[chosen, 1]),
            "predicted_std_px": float(std_px[chosen]),
            "visual_p_buzzer": float(buzzer[mode_position]),
            "memory_p_buzzer": float(candidates.memory_proba[mode_position, OUTCOME_BUZZER]),
            "score": score, "landing_p_chosen": float(landing.probability[landing.indptr[choice]]),
            "refined_choice": bool(chosen >= n_drawn), **_strategy_state(strategy),
        }

    def learn(self, behaviour, location_px, buzzer_detected: bool, track_px=None) -> int | None:
        """Steps 8-9. Returns the observed patch (None if the fingertip was not seen).

        ``track_px`` (n, 2): the fingertip's image track during the heard events, for the
        audio-density labels (:mod:`thomas.buttons.labels`; ``config.labels``)."""
        patch = self.patch_of(location_px)
        if location_px is None or not np.all(np.isfinite(np.asarray(location_px, dtype=float))):
            return None
        self.label_source.update(patch, bool(buzzer_detected), np.zeros((0, 2)) if track_px is None else track_px)
        free = np.asarray(behaviour, dtype=np.float64)[self.free]
        location = np.asarray(location_px, dtype=np.float64)
        self.forward_model.partial_fit(free[None, :], location[None, :])
        self.n_forward_samples += 1
        if patch is None:
            return None
        self.strategy.update(patch, float(self.visual_buzzer_probability([patch])[0]), bool(buzzer_detected))
        seen = bool(self.visible[patch])
        self.memory.record(patch, OUTCOME_BUZZER if buzzer_detected else OUTCOME_SILENT,
                           self.features[patch, APPEARANCE_FEATURES] if seen else None)
        labelled, labels = self.label_source.labels(self.memory)
        if not self.visible.all():  # a dark patch's features say nothing about what it looks like
            keep = self.visible[labelled]
            labelled, labels = labelled[keep], labels[keep]
        self._visual_cache = None
        if labelled.size:
            self.visual_model.partial_fit(self.features[labelled], labels,
                                          classes=[OUTCOME_SILENT, OUTCOME_BUZZER])
        return patch

    def reliable(self) -> bool:
        """Whether the memory holds a patch that reliably rings (see the module constants)."""
        counts = self.memory.counts_
        presses = counts.sum(axis=1)
        buzzer = counts[:, OUTCOME_BUZZER]
        with np.errstate(invalid="ignore", divide="ignore"):
            fraction = np.where(presses > 0, buzzer / np.maximum(presses, 1), 0.0)
        reliable = (buzzer >= RELIABLE_MIN_BUZZER_PRESSES) & (fraction >= RELIABLE_MIN_BUZZER_FRACTION)
        return bool(np.any(reliable))


def _strategy_params(config, name: str, n_columns: int) -> dict:
    """Constructor parameters of strategy ``name`` taken from the run's config (and the image's
    ``n_columns`` of patches, for the regions of ``learning_progress``)."""
    if name == "learning_progress":
        return {"n_columns": n_columns}
    if name == "exploitation":
        return {"criterion": config.exploit_criterion}
    if name == "uncertainty_then_exploit":
        return {"threshold_bits": config.switch_threshold_bits, "patience": config.switch_patience,
                "criterion": config.exploit_criterion}
    return {}


def _strategy_state(strategy) -> dict:
    """Whether the decision explored, and the switching signal (``uncertainty_then_exploit``)."""
    exploring = getattr(strategy, "exploring_", strategy.name != "exploitation")
    return {"exploring": bool(exploring), "signal_bits": float(getattr(strategy, "signal_bits_", np.nan))}
