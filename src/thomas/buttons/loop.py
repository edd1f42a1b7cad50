"""The training loop and its checkpoints: :func:`run_buttons` (module docs of :mod:`thomas.buttons`)."""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field

import numpy as np
import pandas as pd

from thomas.buttons.changes import Scene, WorldChange, apply_change, build_env, check_changes
from thomas.buttons.config import ButtonsConfig, make_doorbell_env
from thomas.buttons.evaluation import (
    DETECTION_MEASURES,
    NovelPanel,
    detection_auc,
    detection_measures,
    env_truth,
    load_novel_panels,
    novel_scores,
)
from thomas.buttons.contacts import ContactFrames, contact_columns
from thomas.buttons.labels import EventCloud
from thomas.buttons.learner import ButtonLearner
from thomas.buttons.measures import area_under_curve, pushes_to_threshold, surprise_bits
from thomas.buttons.robot import SavedRobot
from thomas.errors import InputError
from thomas.vision.features import patch_features

__all__ = ["ButtonsResult", "run_buttons", "SWITCHING_STRATEGY", "FORWARD_ERROR_WINDOW", "AULC_RANGE",
           "SUCCESS_THRESHOLD", "AP_THRESHOLD"]

SWITCHING_STRATEGY = "uncertainty_then_exploit"
"""The strategy whose switch from exploration to exploitation is logged (``switch_push``)."""
FORWARD_ERROR_WINDOW = 10
"""Training pushes over which a checkpoint's ``train_forward_error_px`` median is taken."""
AULC_RANGE = (10, 150)
"""Training pushes between which the areas under the learning curves are taken (both must be
checkpoints of the run; otherwise ``aulc_*`` is None)."""
SUCCESS_THRESHOLD = 0.9
"""``pushes_to_success_90``: the first checkpoint with exploitation success >= this."""
AP_THRESHOLD = 0.5
"""``pushes_to_ap_50``: the first checkpoint with mean novel-panel AP >= this."""


@dataclass
class ButtonsResult:
    """Everything one run produced.

    Attributes
    ----------
    config : ButtonsConfig
    pushes : DataFrame
        One row per push, training and evaluation (column ``phase``). Training rows also carry
        ``surprise_bits`` (-log2 Pr(V = o | p) of the observed outcome under the visual model
        *before* the push was learned from; NaN if the press was not seen) and the learner's
        state after the push: ``h_m_given_v_image_bits`` and, over S,
        ``h_m_reachable_bits``, ``h_m_given_v_reachable_bits``, ``i_m_v_reachable_bits``.
    evaluation : DataFrame
        One row per checkpoint, every measure at every checkpoint: ``training_pushes``,
        ``n_eval_pushes``, ``success_rate`` (exploitation pushes that really rang),
        ``landing_in_chosen_rate`` (exploitation pushes whose tracked press fell in the chosen
        patch), ``eval_forward_error_px`` / ``train_forward_error_px`` (median forward-model
        error of the evaluation pushes / the last :data:`FORWARD_ERROR_WINDOW` training pushes),
        ``h_m_given_v_image_bits`` (H(M|V) over every patch of the image: a coverage measure),
        ``h_m_reachable_bits``, ``h_m_given_v_reachable_bits``, ``i_m_v_reachable_bits`` (H(M),
        H(M|V), I(M;V) over the training panel's reachable patches S),
        ``surprise_bits_mean`` (mean prequential surprise of the training pushes since the
        previous checkpoint), ``exploring`` and ``switch_push`` (the
        training push at which ``uncertainty_then_exploit`` switched, NaN before / for others),
        over the reachable patches S of the novel panels against their physics truth (mean over
        panels): ``ap_mean``, ``lookalike_ap_mean``, ``precision_at_k_mean``,
        ``log_loss_bits_mean``, ``brier_mean``, and one ``ap_panel_<seed>`` per panel
        (:func:`~thomas.buttons.evaluation.detection_measures`); the earlier AUCs against cap
        pixels: ``auc_mean`` (all patches of each novel panel, caps vs everything else),
        ``auc_board_mean`` (only the panel's patches: board, housings, caps -- not the walls),
        ``auc_in_buttons_mean`` (only patches that are mostly button: cap vs housing) and one
        ``auc_panel_<seed>`` column per novel panel. Without evaluation pushes the success,
        landing and evaluation-error columns are NaN; the rest is still recorded.
    summary : dict
        Scalars: final success, final mean AUC and AP, ``pushes_to_first_reliable`` (None if
        never), ``aulc_success`` / ``aulc_ap`` (mean level of the curve over
        :data:`AULC_RANGE`), ``pushes_to_success_90`` / ``pushes_to_ap_50`` (first checkpoint
        at the threshold; None = censored), ``mean_surprise_bits`` ...
    panel_image : ndarray (H, W, 3) uint8
    novel_image : ndarray (H, W, 3) uint8
        The first novel panel.
    novel_buzzer_probability : ndarray (R, C)
        The final visual model's Pr(V = buzzer | p) over the first novel panel.
    novel_functional_patches : ndarray (R, C) bool
    novel_board_patches : ndarray (R, C) bool or None
        The first novel panel's board patches (outlined on the heat map).
    robot : SavedRobot or None
        The learned models at the end of the run (:mod:`thomas.buttons.robot`).
    figure_arrays : dict of str -> ndarray
        What Figs. 7 and 8a need beyond the tables: frames of presses that rang with a part
        other than the tip (:class:`thomas.buttons.contacts.ContactFrames`) and the auditory
        event cloud (:class:`thomas.buttons.labels.EventCloud`); saved into ``images.npz``.

    With world changes, ``evaluation`` has an ``after_change`` column (the changes made right
    before that checkpoint, "" for the regular ones) and ``summary["changes"]`` one entry per
    push with changes: ``push``, ``what``, ``success_rate_after`` (the checkpoint right after),
    ``pushes_to_success_90_after`` (training pushes from the change to the first checkpoint
    before the next change with success >= :data:`SUCCESS_THRESHOLD`; None = not reached),
    ``forgotten_cells`` (memory cells the robot stopped trusting when it saw the changed world)
    and ``noticed_push`` (the push at which it did; None = it saw nothing different). A run
    started from a carried ``robot`` has ``summary["carried_forgotten_cells"]``: the carried
    memory cells whose place looked different in this world.
    """

    config: ButtonsConfig
    pushes: pd.DataFrame
    evaluation: pd.DataFrame
    summary: dict
    panel_image: np.ndarray
    novel_image: np.ndarray | None
    novel_buzzer_probability: np.ndarray | None
    novel_functional_patches: np.ndarray | None = field(default=None)
    novel_board_patches: np.ndarray | None = field(default=None)
    robot: SavedRobot | None = field(default=None)
    figure_arrays: dict = field(default_factory=dict)


def _info_location(info) -> tuple[float, float] | None:
    location = info.get("press_location_px")
    if location is None:
        return None
    location = np.asarray(location, dtype=np.float64).reshape(-1)
    if location.size != 2 or not np.all(np.isfinite(location)):
        return None
    return float(location[0]), float(location[1])


def _push(env, behaviour):
    return _step(env, behaviour)[1]


def _step(env, behaviour):
    """One push: (the frame seen after it, info)."""
    observation, _, terminated, truncated, info = env.step(np.asarray(behaviour, dtype=env.action_space.dtype))
    if terminated or truncated:
        observation, _ = env.reset()
    return observation, info


def run_buttons(
    config: ButtonsConfig,
    *,
    env_factory: Callable[[int], object] | None = None,
    progress: Callable[[int, int], None] | None = None,
    novel_panels: list[NovelPanel] | None = None,
    changes: tuple[WorldChange, ...] = (),
    robot: SavedRobot | None = None,
) -> ButtonsResult:
    """Train on ``config.panel_seed`` for ``config.n_pushes`` pushes and evaluate (module docs).

    Parameters
    ----------
    config : ButtonsConfig
    env_factory : callable, optional
        ``env_factory(panel_seed)`` -> a Gymnasium env with the doorbell interface; default
        :func:`make_doorbell_env` with ``config.panel_family``.
    progress : callable, optional
        Called as ``progress(done, total)`` after every push (training and evaluation).
    novel_panels : list of NovelPanel, optional
        Prepared novel panels (:func:`load_novel_panels`), to share them between runs; rendered
        here from ``config.novel_panel_seeds`` if None.
    changes : sequence of WorldChange
        World changes during the run (:mod:`thomas.buttons.changes`; at pushes 0 .. n_pushes).
        The changed worlds are MuJoCo doorbell envs of ``config.panel_family``, whatever
        ``env_factory`` is.
    robot : SavedRobot, optional
        Start from these learned models instead of untrained ones (:mod:`thomas.buttons.robot`).

    Returns
    -------
    ButtonsResult
    """
    if env_factory is None:
        env_factory = functools.partial(make_doorbell_env, panel_family=config.panel_family,
                                        contacts=config.contacts)
    changes = sorted(changes, key=lambda change: change.push)
    late = [c.text for c in changes if c.push > config.n_pushes]
    if late:
        raise InputError(f"--change {late[0]}: the run has only {config.n_pushes} training pushes")
    seeds = np.random.SeedSequence([config.seed, config.panel_seed])
    train_seq, eval_seq, env_seq = seeds.spawn(3)
    train_rng = np.random.default_rng(train_seq)
    eval_rng = np.random.default_rng(eval_seq)
    env_seed, eval_env_seed = (int(s.generate_state(1)[0]) for s in env_seq.spawn(2))

    env = env_factory(config.panel_seed)
    observation, _ = env.reset(seed=env_seed)
    panel_image = np.asarray(observation, dtype=np.uint8).copy()
    truth = env_truth(env)
    reachable = None if truth is None else np.flatnonzero(np.asarray(truth.reachable, bool))
    features = patch_features(panel_image, dtype=np.float64)
    space = env.action_space
    learner = ButtonLearner(features, panel_image.shape[:2], space.low, space.high, config, train_rng,
                            frame=panel_image)
    carried_forgotten = None
    if robot is not None:
        robot.install(learner)
        carried_forgotten = learner.observe(panel_image)  # the carried memory meets this world
    observation = panel_image
    scene = Scene(config.panel_seed, config.panel_family)
    if changes and hasattr(env.unwrapped, "camera"):
        check_changes(changes, scene, env.unwrapped.camera)
    change_records: list[dict] = []

    checkpoints = config.active_checkpoints
    eval_env = None
    if checkpoints and config.n_eval_pushes > 0:
        eval_env = env_factory(config.panel_seed)
        eval_env.reset(seed=eval_env_seed)
    if novel_panels is None:
        novel_panels = load_novel_panels(config.novel_panel_seeds, env_factory=env_factory)
    if tuple(panel.panel_seed for panel in novel_panels) != config.novel_panel_seeds:
        raise InputError("novel_panels do not match config.novel_panel_seeds")
    novel = list(novel_panels)

    n_evaluations = len(checkpoints) + len({c.push for c in changes})
    total = config.n_pushes + n_evaluations * (config.n_eval_pushes if eval_env is not None else 0)
    done = 0
    rows: list[dict] = []
    evaluation: list[dict] = []
    first_reliable = None
    switch_push = None
    surprises: list[float] = []
    contact_frames, event_cloud = ContactFrames(), EventCloud()

    def state() -> dict:
        """The learner's information measures after the latest push."""
        entry = {"h_m_given_v_image_bits": learner.conditional_entropy_bits()}
        parts = learner.information_bits(reachable) if reachable is not None and reachable.size else {}
        for key in ("h_m_bits", "h_m_given_v_bits", "i_m_v_bits"):
            entry[key.replace("_bits", "_reachable_bits")] = parts.get(key, np.nan)
        return entry

    def evaluate(training_pushes: int, after: str = "") -> None:
        """Every measure at one checkpoint (exploitation pushes only if there is an eval env)."""
        nonlocal done
        successes = aimed = landed = 0
        errors = []
        n_eval = config.n_eval_pushes if eval_env is not None else 0
        for k in range(n_eval):
            decision = learner.propose(learner.exploit, eval_rng)
            info = _push(eval_env, decision["behaviour"])
            successes += bool(info.get("buzzer_true", False))
            row = _row(decision, info, learner, "eval", training_pushes, k)
            rows.append(row)
            if decision["forward_model_used"]:
                aimed += 1
                landed += row["observed_patch"] == decision["chosen_patch"]
            errors.append(row["forward_error_px"])
            done += 1
            if progress is not None:
                progress(done, total)
        train_errors = [r["forward_error_px"] for r in rows if r["phase"] == "train"][-FORWARD_ERROR_WINDOW:]
        entry = {"training_pushes": training_pushes, "n_eval_pushes": n_eval,
                 "success_rate": successes / n_eval if n_eval else np.nan,
                 "landing_in_chosen_rate": landed / aimed if aimed else np.nan,
                 "eval_forward_error_px": _nanmedian(errors),
                 "train_forward_error_px": _nanmedian(train_errors),
                 **state(),
                 "surprise_bits_mean": _nanmean(surprises),
                 "exploring": bool(getattr(learner.strategy, "exploring_", True)),
                 "switch_push": np.nan if switch_push is None else float(switch_push)}
        if changes:
            entry["after_change"] = after
        aucs, aucs_board, aucs_in_buttons, panel_scores = [], [], [], []
        for panel in novel:
            scores = novel_scores(learner, panel.features)
            panel_scores.append(scores)
            labels = panel.functional
            entry[f"auc_panel_{panel.panel_seed}"] = auc = detection_auc(scores, labels)
            aucs.append(auc)
            board = panel.on_board
            aucs_board.append(np.nan if board is None else detection_auc(scores[board], labels[board]))
            aucs_in_buttons.append(detection_auc(scores[panel.in_buttons], labels[panel.in_buttons]))
        entry["auc_mean"] = _nanmean(aucs)
        entry["auc_board_mean"] = _nanmean(aucs_board)
        entry["auc_in_buttons_mean"] = _nanmean(aucs_in_buttons)
        measured = [detection_measures(scores, panel.live, panel.lookalike, panel.reachable)
                    for panel, scores in zip(novel, panel_scores) if panel.reachable is not None]
        for key in DETECTION_MEASURES:
            entry[f"{key}_mean"] = _nanmean([m[key] for m in measured])
        for panel, m in zip((p for p in novel if p.reachable is not None), measured):
            entry[f"ap_panel_{panel.panel_seed}"] = m["ap"]
        surprises.clear()
        evaluation.append(entry)

    def change_world(push: int) -> None:
        """Make the changes due after ``push`` training pushes, let the robot see the new world,
        and evaluate it there before any training push."""
        nonlocal env, eval_env, scene, observation, reachable
        due = [c for c in changes if c.push == push]
        if not due:
            return
        before = scene
        for change in due:
            if change.kind == "forget":
                learner.forget(str(change.value))
            else:
                scene = apply_change(scene, change)
        if (scene.panel_seed, scene.shift_px) != (before.panel_seed, before.shift_px):
            env.close()
            env, observation = build_env(scene, seed=int(env_seq.spawn(1)[0].generate_state(1)[0]),
                                         contacts=config.contacts)
            if eval_env is not None:
                eval_env.close()
                eval_env, _ = build_env(scene, seed=int(env_seq.spawn(1)[0].generate_state(1)[0]),
                                        contacts=config.contacts)
            truth = env_truth(env)
            reachable = None if truth is None else np.flatnonzero(np.asarray(truth.reachable, bool))
        elif scene.light_level != before.light_level:
            for world in (env, eval_env):
                if world is not None:
                    world.unwrapped.set_light_level(scene.light_level)
            observation = np.asarray(env.reset()[0], dtype=np.uint8)
            if eval_env is not None:
                eval_env.reset()
        forgotten = learner.observe(observation)
        evaluate(push, after=" ".join(c.text for c in due))
        change_records.append({"push": push, "what": " ".join(c.what for c in due),
                               "success_rate_after": evaluation[-1]["success_rate"],
                               "pushes_to_success_90_after": None, "forgotten_cells": forgotten,
                               "noticed_push": push if forgotten else None,
                               "_checkpoint": len(evaluation) - 1})

    if 0 in checkpoints:
        evaluate(0)
    for push in range(config.n_pushes):
        change_world(push)
        started = time.perf_counter()
        learner.observe(observation)
        decision = learner.propose(learner.strategy, train_rng)
        observation, info = _step(env, decision["behaviour"])
        location = _info_location(info)
        detected = bool(info.get("buzzer_detected", False))
        seen = learner.patch_of(location)
        surprise = np.nan if seen is None else \
            float(surprise_bits(learner.visual_buzzer_probability([seen])[0], detected)[0])
        observed_patch = learner.learn(decision["behaviour"], location, detected, info.get("audio_track_px"))
        contact_frames.add(push + 1, info)
        event_cloud.add(push + 1, info)
        row = _row(decision, info, learner, "train", push + 1, push)
        row["observed_patch"] = -1 if observed_patch is None else observed_patch
        row["step_s"] = time.perf_counter() - started
        row["surprise_bits"] = surprise
        surprises.append(surprise)
        row.update(state())
        rows.append(row)
        if first_reliable is None and learner.reliable():
            first_reliable = push + 1
        if switch_push is None and decision["forward_model_used"] and not decision["exploring"] \
                and config.strategy == SWITCHING_STRATEGY:
            switch_push = push + 1
        done += 1
        if progress is not None:
            progress(done, total)
        if push + 1 in checkpoints:
            evaluate(push + 1)
    change_world(config.n_pushes)
    env.close()
    if eval_env is not None:
        eval_env.close()

    pushes = pd.DataFrame(rows)
    evaluation_frame = pd.DataFrame(evaluation)
    _recovery(change_records, evaluation)
    novel_probability = novel_patches = novel_image = novel_board = None
    if novel:
        first = novel[0]
        novel_image = first.image
        novel_probability = novel_scores(learner, first.features).reshape(learner.rows, learner.cols)
        novel_patches = first.functional.reshape(learner.rows, learner.cols)
        if first.on_board is not None:
            novel_board = first.on_board.reshape(learner.rows, learner.cols)
    final = evaluation[-1] if evaluation else {}
    train_rows = pushes.loc[pushes.phase == "train"]
    summary = {
        **{f"config_{k}": (list(v) if isinstance(v, tuple) else v) for k, v in asdict(config).items()},
        "final_training_pushes": final.get("training_pushes"),
        "final_success_rate": final.get("success_rate"),
        "final_auc_mean": final.get("auc_mean"),
        "final_auc_in_buttons_mean": final.get("auc_in_buttons_mean"),
        "pushes_to_first_reliable": first_reliable,
        "final_auc_board_mean": final.get("auc_board_mean"),
        "final_landing_in_chosen_rate": final.get("landing_in_chosen_rate"),
        "final_h_m_given_v_bits": final.get("h_m_given_v_image_bits"),
        "final_h_m_given_v_image_bits": final.get("h_m_given_v_image_bits"),
        **{f"final_{key}": final.get(key) for key in (
            "h_m_reachable_bits", "h_m_given_v_reachable_bits", "i_m_v_reachable_bits")},
        **{f"final_{key}_mean": final.get(f"{key}_mean") for key in DETECTION_MEASURES},
        "final_log_loss_mean": final.get("log_loss_bits_mean"),
        **_curve_summary(evaluation_frame),
        "mean_surprise_bits": _nanmean(train_rows["surprise_bits"]),
        "switch_push": switch_push,
        "refined_candidates": config.refined_candidates,
        "train_buzzer_rate": float(pushes.loc[pushes.phase == "train", "buzzer_detected"].mean()),
        "n_unseen_presses": int((pushes.loc[pushes.phase == "train", "observed_x"].isna()).sum()),
        "changes": change_records,
    }
    if robot is not None:
        summary["carried_forgotten_cells"] = carried_forgotten
    return ButtonsResult(config, pushes, evaluation_frame, summary, panel_image, novel_image,
                         novel_probability, novel_patches, novel_board, SavedRobot.of(learner),
                         {**contact_frames.arrays(), **event_cloud.arrays()})


def _recovery(records: list[dict], evaluation: list[dict]) -> None:
    """Fill each change's ``pushes_to_success_90_after``: training pushes from the change to the
    first checkpoint at or after it (and before the next change) with success >= the threshold."""
    for k, record in enumerate(records):
        start = record.pop("_checkpoint")
        stop = records[k + 1]["_checkpoint"] if k + 1 < len(records) else len(evaluation)
        after = evaluation[start:stop]
        reached = [e["training_pushes"] for e in after
                   if np.isfinite(e["success_rate"]) and e["success_rate"] >= SUCCESS_THRESHOLD]
        record["pushes_to_success_90_after"] = int(reached[0] - record["push"]) if reached else None


def _curve_summary(evaluation: pd.DataFrame) -> dict:
    """Areas under the success and AP curves and pushes to their thresholds (None = censored or
    not measured)."""
    summary = {"aulc_success": None, "aulc_ap": None, "pushes_to_success_90": None, "pushes_to_ap_50": None}
    if evaluation.empty:
        return summary
    if "after_change" in evaluation:  # the learning curve of the regular checkpoints
        evaluation = evaluation.loc[evaluation["after_change"] == ""]
    pushes = evaluation["training_pushes"].to_numpy(dtype=np.float64)
    start, stop = AULC_RANGE
    for column, aulc_key, threshold, threshold_key in (
            ("success_rate", "aulc_success", SUCCESS_THRESHOLD, "pushes_to_success_90"),
            ("ap_mean", "aulc_ap", AP_THRESHOLD, "pushes_to_ap_50")):
        if column not in evaluation:
            continue
        values = evaluation[column].to_numpy(dtype=np.float64)
        if start in pushes and stop in pushes:
            inside = (pushes >= start) & (pushes <= stop)
            if np.isfinite(values[inside]).all():
                summary[aulc_key] = area_under_curve(pushes, values, start=start, stop=stop)
        if np.isfinite(values).any():
            summary[threshold_key] = pushes_to_threshold(pushes, np.nan_to_num(values, nan=-np.inf), threshold)
    return summary


def _nanmedian(values) -> float:
    values = np.asarray(values, dtype=np.float64)
    return float(np.nanmedian(values)) if np.isfinite(values).any() else float("nan")


def _nanmean(values) -> float:
    values = np.asarray(values, dtype=np.float64)
    return float(np.nanmean(values)) if np.isfinite(values).any() else float("nan")


def _row(decision: dict, info: dict, learner: ButtonLearner, phase: str, training_pushes: int, index: int) -> dict:
    location = _info_location(info)
    behaviour = np.asarray(decision["behaviour"], dtype=np.float64)
    row = {
        "seed": learner.config.seed,
        "strategy": learner.config.strategy if phase == "train" else "exploitation",
        "phase": phase,
        "training_pushes": training_pushes,
        "index": index,
        **{f"b{i}": float(v) for i, v in enumerate(behaviour)},
        "forward_model_used": bool(decision["forward_model_used"]),
        "n_candidate_patches": int(decision["n_candidate_patches"]),
        "chosen_patch": int(decision["chosen_patch"]),
        "predicted_x": float(decision["predicted_x"]),
        "predicted_y": float(decision["predicted_y"]),
        "predicted_std_px": float(decision["predicted_std_px"]),
        "visual_p_buzzer": float(decision["visual_p_buzzer"]),
        "memory_p_buzzer": float(decision["memory_p_buzzer"]),
        "score": float(decision["score"]),
        "landing_p_chosen": float(decision["landing_p_chosen"]),
        "refined_choice": bool(decision.get("refined_choice", False)),
        "exploring": bool(decision["exploring"]),
        "signal_bits": float(decision["signal_bits"]),
        "observed_x": np.nan if location is None else location[0],
        "observed_y": np.nan if location is None else location[1],
        "observed_patch": -1 if location is None or learner.patch_of(location) is None else learner.patch_of(location),
        "buzzer_detected": bool(info.get("buzzer_detected", False)),
        "buzzer_true": bool(info.get("buzzer_true", False)),
        "pressed_button": -1 if info.get("pressed_button") is None else int(info.get("pressed_button")),
        **contact_columns(info),
    }
    if location is not None and np.isfinite(row["predicted_x"]):
        row["forward_error_px"] = float(math.hypot(location[0] - row["predicted_x"], location[1] - row["predicted_y"]))
    else:
        row["forward_error_px"] = np.nan
    return row
