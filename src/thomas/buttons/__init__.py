"""Learning to detect and press doorbell buttons: the proposal's 10-step loop, and its evaluation.

Modules: :mod:`~thomas.buttons.config` (:class:`ButtonsConfig`, the env), :mod:`~thomas.buttons.learner`
(:class:`ButtonLearner`), :mod:`~thomas.buttons.loop` (:func:`run_buttons`), :mod:`~thomas.buttons.evaluation`
(novel panels, physics truth, detection measures), :mod:`~thomas.buttons.measures` (AP, precision@k,
log-loss, Brier, surprise, H(M)/H(M|V)/I(M;V), learning-curve summaries), :mod:`~thomas.buttons.storage` (:func:`save_result`), :mod:`~thomas.buttons.figures`,
:mod:`~thomas.buttons.refinement` (local refinement of the candidates).

One push (:meth:`ButtonLearner.propose`, the env step, then :meth:`ButtonLearner.learn`; :func:`run_buttons`
loops over pushes):

1. draw K random candidate behaviours b uniformly from the env's action box;
2. the forward model (:class:`~thomas.learning.lwpr.LWPR`) predicts the fingertip's image position
   x(b) at the press, with its predictive standard deviation;
3. ``landing="point"`` (the proposal): each prediction inside the image is mapped to its 10x10 patch;
   the distinct patches form S (several behaviours on one patch: the one with the smallest
   predicted std represents it). ``landing="distribution"`` (default): each behaviour's predictive
   Gaussian is integrated over the patch grid, Pr(q | b) (:mod:`thomas.exploration.landing`), and
   S is the union of the patches that carry the mass;
4. the visual model gives Pr(V = buzzer | p) from the patch's 459-dim feature (0.5 before it has
   seen a label);
5. the strategy (:mod:`thomas.exploration`) picks a patch, or with landing distributions the
   behaviour with the best expected score under Pr(q | b); with ``n_refined_candidates = N > 0``
   N more candidates are first drawn around the best-scoring ones and the choice is made over all
   K + N (:mod:`~thomas.buttons.refinement`, an option);
6. the behaviour is executed in the env;
7. the press location comes from fingertip *tracking* (``info["press_location_px"]``) and the
   outcome from the *acoustic detector* (``info["buzzer_detected"]``) -- never from physics state;
8. the forward model is updated with (b, observed location);
9. the memory records (observed patch, outcome) and the visual model takes one SGD epoch over the
   memory's labelled patches (label = more buzzer than silent presses; unpressed patches are not
   trained on);
10. repeat.

Until the forward model has seen :data:`MIN_FORWARD_MODEL_SAMPLES` presses, the robot cannot
predict where a behaviour lands, and the push is a uniformly random candidate (logged as such).

**Push depth.** The doorbell env's behaviour is ``b = (waist, lift, reach, depth)``
(:mod:`thomas.sim.push`). Whether a press on a cap rings depends on depth as much as on place:
measured on panel 0 (200 random pushes, 46 on caps), caps rang in 0/11 pushes with depth in
[-1, -0.5), 3/10 in [-0.5, 0), 8/11 in [0, 0.5) and 13/14 in [0.5, 1]. The proposal's memory and
visual model are about *where* to press; with random depths a patch's outcome is a coin flip and
no strategy can exploit above ~50 %. By default (``push_depth=1.0``) every candidate therefore
pushes as deep as the guarded move allows -- the proposal's robot pushed until contact -- and the
forward model learns the 3-D map (waist, lift, reach) -> image position. ``push_depth=None``
draws the depth at random with the rest (the full action box).
A push whose fingertip was not seen at the press updates nothing but the log.

Evaluation (:func:`run_buttons`): at each checkpoint of training pushes a *separate* env instance
(same panel) and a separate random stream run ``n_eval_pushes`` exploitation pushes that update
nothing, so evaluation never changes the training trajectory. Success = the buzzer really rang
(``info["buzzer_true"]``). At the same checkpoints the visual model scores every patch of each
*novel* panel (never pressed) and is measured over the panel's reachable patches S against its
physics truth (:func:`~thomas.buttons.evaluation.env_truth`: a patch is live when a full-depth
press at its centre rings): AP, look-alike AP (live vs dead buttons and decorations), precision@k,
log-loss and Brier score; the earlier AUCs against the cap pixels of ``functional_mask`` (whole
image, board, within buttons) are kept beside them. The learner's H(M), H(M|V) and I(M;V) over the
training panel's S and the prequential surprise of each push are logged too. Every checkpoint
records every measure (:class:`ButtonsResult`).
"""

from thomas.buttons.config import (
    DEFAULT_CHECKPOINTS,
    DEFAULT_N_CANDIDATES,
    DEFAULT_N_EVAL_PUSHES,
    DEFAULT_NOVEL_PANEL_SEEDS,
    DEFAULT_LANDING,
    DEFAULT_PUSH_DEPTH,
    DEFAULT_STRATEGY,
    ENV_ID,
    ButtonsConfig,
    make_doorbell_env,
)
from thomas.buttons.evaluation import (
    NovelPanel,
    detection_auc,
    detection_measures,
    env_truth,
    load_novel_panels,
    patch_labels,
)
from thomas.buttons.learner import ButtonLearner
from thomas.buttons.loop import ButtonsResult, run_buttons
from thomas.buttons.storage import save_result

__all__ = [
    "ButtonsConfig",
    "ButtonLearner",
    "ButtonsResult",
    "run_buttons",
    "save_result",
    "NovelPanel",
    "load_novel_panels",
    "make_doorbell_env",
    "patch_labels",
    "detection_auc",
    "detection_measures",
    "env_truth",
    "ENV_ID",
    "DEFAULT_CHECKPOINTS",
    "DEFAULT_N_CANDIDATES",
    "DEFAULT_N_EVAL_PUSHES",
    "DEFAULT_NOVEL_PANEL_SEEDS",
    "DEFAULT_PUSH_DEPTH",
    "DEFAULT_STRATEGY",
    "DEFAULT_LANDING",
]
