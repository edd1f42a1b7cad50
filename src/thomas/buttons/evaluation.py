"""Evaluation of a button learner on novel panels: patch-level ground truth and detection measures.

The ground truth of a doorbell env is its physics (:func:`thomas.buttons.truth.patch_truth`: a
patch is *live* when a full-depth press at its centre rings, *look-alike* when it is on a dead
button or decoration, *reachable* when it is on the panel and a push can land there -- the proposal's
S). :func:`detection_measures` scores the visual model over S only (:mod:`thomas.buttons.measures`).
The AUCs of the earlier protocol (:func:`detection_auc` against the cap-pixel labels of
:func:`patch_labels`, over the whole image, the board, within buttons) are kept beside them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from sklearn.metrics import roc_auc_score

from thomas.buttons.config import make_doorbell_env
from thomas.buttons.learner import PRIOR_VISUAL_BUZZER, ButtonLearner
from thomas.buttons.measures import average_precision, brier_score, log_loss_bits, precision_at_k
from thomas.learning.memory import OUTCOME_BUZZER
from thomas.vision.features import PATCH_SIZE_PX, patch_features

BOARD_GEOM = "panel_board"
"""Name of the panel's board geom in the MuJoCo world (``thomas.sim.panel``)."""

__all__ = [
    "board_mask",
    "NovelPanel",
    "load_novel_panels",
    "patch_labels",
    "detection_auc",
    "novel_scores",
    "env_truth",
    "detection_measures",
    "DETECTION_MEASURES",
    "FUNCTIONAL_PATCH_FRACTION",
]

DETECTION_MEASURES = ("ap", "lookalike_ap", "precision_at_k", "log_loss_bits", "brier")
"""Keys of :func:`detection_measures`, each over the reachable patches S of one novel panel."""

FUNCTIONAL_PATCH_FRACTION = 0.5
"""A patch is functional (for the AUC) if at least this fraction of its pixels is a visible cap."""


def patch_labels(functional_mask: np.ndarray, *, fraction: float = FUNCTIONAL_PATCH_FRACTION):
    """Patch-level ground truth from a pixel mask.

    Parameters
    ----------
    functional_mask : ndarray of shape (H, W), bool
        Pixels of visible functional components (caps).
    fraction : float
        Minimum fraction of a patch's pixels that must be functional.

    Returns
    -------
    ndarray of shape (R * C,), bool
        Patch p = r * C + c is functional; R = H // 10, C = W // 10.
    """
    mask = np.asarray(functional_mask, dtype=bool)
    rows, cols = mask.shape[0] // PATCH_SIZE_PX, mask.shape[1] // PATCH_SIZE_PX
    blocks = mask[: rows * PATCH_SIZE_PX, : cols * PATCH_SIZE_PX].reshape(
        rows, PATCH_SIZE_PX, cols, PATCH_SIZE_PX
    )
    return (blocks.mean(axis=(1, 3)) >= fraction).reshape(-1)


def detection_auc(scores: np.ndarray, labels: np.ndarray) -> float:
    """ROC AUC of patch scores against patch labels; NaN if only one class is present."""
    labels = np.asarray(labels, dtype=bool)
    if labels.all() or not labels.any():
        return float("nan")
    return float(roc_auc_score(labels, scores))


@dataclass(frozen=True)
class NovelPanel:
    """A panel the learner never presses, prepared for scoring.

    Attributes
    ----------
    panel_seed : int
    image : ndarray (H, W, 3) uint8
        The observation with the arm parked.
    features : ndarray (R * C, 459) float64
    functional : ndarray (R * C,) bool
        Patches that are mostly visible cap (:func:`patch_labels` of ``functional_mask``).
    in_buttons : ndarray (R * C,) bool
        Patches that are mostly cap or housing (of ``button_mask``).
    on_board : ndarray (R * C,) bool or None
        Patches that are mostly panel -- board, housings or caps (:func:`board_mask`); the walls
        and floor around it are not part of the detection task. None if the env cannot tell.
    live, lookalike, reachable : ndarray (R * C,) bool or None
        Physics truth (:func:`env_truth`); None if the env has none.
    """

    panel_seed: int
    image: np.ndarray
    features: np.ndarray
    functional: np.ndarray
    in_buttons: np.ndarray
    on_board: np.ndarray | None = None
    live: np.ndarray | None = None
    lookalike: np.ndarray | None = None
    reachable: np.ndarray | None = None


def load_novel_panels(panel_seeds, *, env_factory: Callable[[int], object] = make_doorbell_env):
    """Render and featurise each novel panel once (the image is deterministic per panel).

    Returns
    -------
    list of NovelPanel
    """
    panels = []
    for panel_seed in panel_seeds:
        env = env_factory(int(panel_seed))
        observation, _ = env.reset(seed=int(panel_seed))
        image = np.asarray(observation, dtype=np.uint8).copy()
        board = board_mask(env.unwrapped)
        truth = env_truth(env)
        panels.append(NovelPanel(
            int(panel_seed), image, patch_features(image, dtype=np.float64),
            patch_labels(env.unwrapped.functional_mask()), patch_labels(env.unwrapped.button_mask()),
            None if board is None else patch_labels(board),
            *((None, None, None) if truth is None else
              (np.asarray(truth.live, bool), np.asarray(truth.lookalike, bool), np.asarray(truth.reachable, bool))),
        ))
        env.close()
    return panels


def env_truth(env):
    """The physics truth of an env's panel (``live``, ``lookalike``, ``reachable``, each (R * C,)
    bool), or None.

    An env that knows its own truth offers ``patch_truth()``; for the MuJoCo doorbell env it is
    simulated by :func:`thomas.buttons.truth.patch_truth` (once per panel, cached).
    """
    base = env.unwrapped
    if hasattr(base, "patch_truth"):
        return base.patch_truth()
    if not (hasattr(base, "panel") and hasattr(base, "world")):
        return None
    from thomas.buttons.truth import patch_truth

    return patch_truth(env)


def detection_measures(scores: np.ndarray, live: np.ndarray, lookalike: np.ndarray,
                       reachable: np.ndarray) -> dict[str, float]:
    """Detection measures of Pr(V = buzzer | p) over the reachable patches S of one panel.

    Parameters
    ----------
    scores : ndarray of shape (R * C,)
        Pr(V = buzzer | p) of every patch.
    live, lookalike, reachable : ndarray of shape (R * C,), bool
        The panel's physics truth.

    Returns
    -------
    dict
        ``ap`` and ``precision_at_k`` (k = live patches of S) of live vs everything else in S;
        ``lookalike_ap``: AP over the live and look-alike patches of S only (telling a dead
        button from a live one); ``log_loss_bits`` and ``brier`` over S. NaN where S has no live
        patch (and ``lookalike_ap`` also where it has no look-alike).
    """
    inside = np.asarray(reachable, bool)
    scores_s, live_s = np.asarray(scores, np.float64)[inside], np.asarray(live, bool)[inside]
    confusable = live_s | np.asarray(lookalike, bool)[inside]
    has_lookalike = bool((confusable & ~live_s).any())
    return {
        "ap": average_precision(scores_s, live_s),
        "lookalike_ap": average_precision(scores_s[confusable], live_s[confusable]) if has_lookalike
        else float("nan"),
        "precision_at_k": precision_at_k(scores_s, live_s),
        "log_loss_bits": log_loss_bits(scores_s, live_s),
        "brier": brier_score(scores_s, live_s),
    }


def board_mask(env) -> np.ndarray | None:
    """(H, W) bool: pixels of the panel (board, housings, caps) with the arm parked, or None.

    Uses the env's ``board_mask()`` if it has one; otherwise, for the MuJoCo doorbell env, the
    camera's segmentation against the ``panel_board`` geom and the button geoms.
    """
    if hasattr(env, "board_mask"):
        return np.asarray(env.board_mask(), dtype=bool)
    world, camera = getattr(env, "world", None), getattr(env, "camera", None)
    if world is None or camera is None or not hasattr(camera, "segmentation"):
        return None
    import mujoco

    board_id = mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_GEOM, BOARD_GEOM)
    if board_id < 0:
        return None
    env.button_mask()  # parks the arm (the masks are of the parked view)
    ids = camera.segmentation()
    return (ids == board_id) | np.asarray(env.button_mask(), dtype=bool)


def novel_scores(learner: ButtonLearner, features: np.ndarray) -> np.ndarray:
    """Pr(V = buzzer | p) of the learner's visual model for every row of ``features``."""
    if not hasattr(learner.visual_model, "classifier_"):
        return np.full(features.shape[0], PRIOR_VISUAL_BUZZER)
    column = int(np.flatnonzero(learner.visual_model.classes_ == OUTCOME_BUZZER)[0])
    return learner.visual_model.predict_proba(features)[:, column]
