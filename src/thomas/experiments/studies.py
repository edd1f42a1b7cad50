"""Sweepable learning-curve experiments for the phase study (``docs/research-question.md``).

Two experiments are registered with :func:`thomas.experiments.sweep.register_experiment`; each is
``fn(config: dict, seed: int) -> pandas.DataFrame`` with one row per step of the learning curve, a
step column and metric columns that are finite on every row (the phase detector rejects NaN), so
that :func:`thomas.analysis.study.analyse_sweep` can analyse any of them and test whether their
transitions coincide.

``selfdetect_evidence``
    A projected-tracking babbling recording (:func:`thomas.experiments.babbling.record_babbling`),
    the :class:`~thomas.selfdetect.SelfDetector` fitted on it, and its nominal evidence over
    time (:meth:`~thomas.selfdetect.SelfDetector.evidence`) averaged per feature *class*
    (the recording's ground truth: ``self``, ``other`` arm, ``static`` scenery). Step: ``t_s`` (s).
``buttons_curve``
    One button-learning run (:func:`thomas.buttons.run_buttons`) reduced to per-push
    curves of the training pushes, each a trailing mean over ``window`` pushes. Step:
    ``training_pushes``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from thomas.experiments.sweep import register_experiment
from thomas.params import (BUDGET, Choice, Integer, ListOf, Optional, Real, Seed, refuse,
                           validate)

__all__ = [
    "FEATURE_CLASSES",
    "SELFDETECT_DEFAULTS",
    "BUTTONS_DEFAULTS",
    "selfdetect_evidence",
    "buttons_curve",
]

FEATURE_CLASSES = ("self", "other", "static")
"""Ground-truth classes of babbling features (``BabblingRun.truth`` values)."""
SELFDETECT_DEFAULTS = {"duration_s": 60.0, "fps": 30.0, "tracking": "projected", "n_points": 40}
"""Config of ``selfdetect_evidence``: recording length (s), frame rate (Hz), tracking mode and
the number of equally spaced evidence times."""
BUTTONS_DEFAULTS = {"strategy": "uncertainty_reduction", "n_pushes": 150, "window": 20,
                    "panel_seed": 0, "novel_panel_seeds": [], "checkpoint_every": 0, "eval_pushes": 25}
"""Config of ``buttons_curve``; other ``ButtonsConfig`` fields (:data:`BUTTONS_CONFIG_FIELDS`)
may be given too. With ``checkpoint_every = 0`` no evaluation pushes are run (the curves are of
training); with ``k > 0`` the run is evaluated every ``k`` pushes (``eval_pushes`` held-out pushes
each) and :data:`BUTTONS_CHECKPOINT_METRICS` fill those rows."""
BUTTONS_CONFIG_FIELDS = {"n_candidates", "smoothing", "push_depth", "landing", "exploit_criterion",
                         "switch_threshold_bits", "switch_patience", "n_refined_candidates"}
"""``ButtonsConfig`` fields a ``buttons_curve`` config may set (declared in ``_buttons_parameters``)."""
MAX_NOVEL_PANELS = 100
"""Most novel panels of one ``buttons_curve`` run (each is a detection AUC per checkpoint)."""
BUTTONS_CHECKPOINT_METRICS = ("success_rate", "landing_in_chosen_rate", "auc_mean", "auc_board_mean",
                              "auc_in_buttons_mean", "eval_forward_error_px", "exploring", "switch_push")
"""Columns of ``ButtonsResult.evaluation`` carried into the curve at checkpoint rows (NaN between
checkpoints; the AUCs need ``novel_panel_seeds``)."""
BUTTONS_METRIC_SOURCES = {
    "buzzer_rate": "buzzer_detected",
    "forward_error_px": "forward_error_px",
    "memory_p_buzzer": "memory_p_buzzer",
    "visual_p_buzzer": "visual_p_buzzer",
}
"""Metric column -> per-push column of ``ButtonsResult.pushes`` it is the trailing mean of."""
BUTTONS_STATE_METRICS = ("h_m_given_v_image_bits", "h_m_given_v_reachable_bits")
"""Per-push columns taken as they are (states of the learner after the push, not outcomes)."""


def _selfdetect_parameters() -> dict:
    from thomas.experiments.babbling import TRACKING_MODES

    return {"duration_s": Real(0.0, BUDGET.simulated_s, closed="right"),
            "fps": Real(0.0, BUDGET.fps, closed="right"),
            "tracking": Choice(TRACKING_MODES),
            "n_points": Integer(1, BUDGET.evaluations)}


def _selfdetect_settings(config: dict) -> dict:
    options = validate(config, _selfdetect_parameters(), SELFDETECT_DEFAULTS,
                       where="selfdetect_evidence")
    frames = options["duration_s"] * options["fps"]
    if frames > BUDGET.frames:
        raise refuse("duration_s", f"at most {BUDGET.frames} frames with fps = {options['fps']:g} "
                     f"({BUDGET.frames / options['fps']:g} s)", options["duration_s"])
    return options


def check_selfdetect_evidence(config: dict) -> None:
    """Refuse a config ``selfdetect_evidence`` cannot run (before a sweep starts)."""
    _selfdetect_settings(config)


@register_experiment("selfdetect_evidence", check=check_selfdetect_evidence)
def selfdetect_evidence(config: dict, seed: int) -> pd.DataFrame:
    """Self-detection evidence over time, averaged per feature class.

    Parameters
    ----------
    config : dict
        Keys of :data:`SELFDETECT_DEFAULTS` (missing keys take those values).
    seed : int
        Seeds the babbling recording and the detector's permutation tests.

    Returns
    -------
    DataFrame
        One row per evidence time with every class testable: ``t_s`` (s, the prefix of the
        recording tested), and for each class ``c`` in :data:`FEATURE_CLASSES`: ``c_mi_bits``
        (mean I(M;D) over the class's testable features, bits), ``c_log10p`` (mean log10 of the
        permutation p-values; floored by the permutation count, a metric artefact) and
        ``c_detected`` (fraction of the class's testable features with p <= the detector's alpha).
        Plus ``n_features`` (testable features at that time).
    """
    from thomas.experiments.babbling import record_babbling
    from thomas.selfdetect import SelfDetector

    options = _selfdetect_settings(config)
    recording = record_babbling(float(options["duration_s"]), float(options["fps"]), int(seed),
                                tracking=str(options["tracking"]))
    detector = SelfDetector(test="circular-shift", seed=int(seed)).fit(recording.commands, recording.tracks)
    evidence = detector.evidence(n_points=int(options["n_points"]))
    classes = evidence["feature"].map(recording.truth)
    if classes.isna().any():
        missing = sorted(set(evidence["feature"][classes.isna()]))
        raise ValueError(f"selfdetect_evidence: features without a ground-truth class: {missing}")
    evidence = evidence.assign(
        cls=classes.to_numpy(),
        log10p=np.log10(evidence["p_value"].to_numpy()),
        detected=(evidence["p_value"] <= detector.alpha).astype(float),
    )
    means = evidence.groupby(["t_s", "cls"])[["mi_bits", "log10p", "detected"]].mean().unstack("cls")
    columns = {}
    for name in FEATURE_CLASSES:
        for quantity in ("mi_bits", "log10p", "detected"):
            key = (quantity, name)
            columns[f"{name}_{quantity}"] = means[key] if key in means else np.nan
    table = pd.DataFrame(columns, index=means.index)
    table["n_features"] = evidence.groupby("t_s").size()
    table = table.dropna().reset_index()
    return table


def _buttons_parameters() -> dict:
    """The declaration of ``buttons_curve``'s config (its keys and the ``ButtonsConfig`` fields
    it passes on)."""
    from thomas.exploration import EXPLOITATION_CRITERIA, LANDING_MODES, available_strategies

    return {
        "strategy": Choice(available_strategies()),
        "n_pushes": Integer(1, BUDGET.pushes),
        "window": Integer(1, BUDGET.pushes),
        "panel_seed": Seed(),
        "novel_panel_seeds": ListOf(Seed(), max_length=MAX_NOVEL_PANELS, distinct=True),
        "checkpoint_every": Integer(0, BUDGET.pushes),
        "eval_pushes": Integer(0, BUDGET.eval_pushes),
        "n_candidates": Integer(1, BUDGET.candidates),
        "smoothing": Real(0.0, None),
        "push_depth": Optional(Real(-1.0, 1.0)),
        "landing": Choice(LANDING_MODES),
        "exploit_criterion": Choice(EXPLOITATION_CRITERIA),
        "switch_threshold_bits": Real(0.0, None),
        "switch_patience": Integer(1, BUDGET.pushes),
        "n_refined_candidates": Optional(Integer(0, BUDGET.candidates)),
    }


def _buttons_settings(config: dict, seed: int):
    """``(ButtonsConfig, window, checkpoint_every)`` of a ``buttons_curve`` config."""
    from dataclasses import fields

    from thomas.buttons.config import ButtonsConfig

    declared = _buttons_parameters()
    passed_on = {f.name: f.default for f in fields(ButtonsConfig) if f.name in declared}
    options = validate(config, declared, {**passed_on, **BUTTONS_DEFAULTS}, where="buttons_curve")
    n_pushes = options["n_pushes"]
    window, every = options.pop("window"), options.pop("checkpoint_every")
    eval_pushes = options.pop("eval_pushes")
    if window > n_pushes:
        raise refuse("window", f"an integer in [1, n_pushes = {n_pushes}]", window)
    if every > n_pushes:
        raise refuse("checkpoint_every", f"0 or an integer in [1, n_pushes = {n_pushes}]", every)
    if options["panel_seed"] in options["novel_panel_seeds"]:
        raise refuse("novel_panel_seeds", f"panels other than panel_seed = {options['panel_seed']}",
                     list(options["novel_panel_seeds"]))
    checkpoints = tuple(range(every, n_pushes + 1, every)) if every else ()
    settings = ButtonsConfig(**options, seed=int(seed), checkpoints=checkpoints,
                             n_eval_pushes=eval_pushes if every else 0)
    return settings, window, every


def check_buttons_curve(config: dict) -> None:
    """Refuse a config ``buttons_curve`` cannot run (before a sweep starts): unknown keys, bad
    counts, and whatever :class:`~thomas.buttons.config.ButtonsConfig` refuses."""
    _buttons_settings(config, 0)


@register_experiment("buttons_curve", check=check_buttons_curve)
def buttons_curve(config: dict, seed: int) -> pd.DataFrame:
    """Per-push training curves of one button-learning run.

    Parameters
    ----------
    config : dict
        Keys of :data:`BUTTONS_DEFAULTS` and ``n_candidates``, ``smoothing``, ``push_depth``.
        ``window`` is the trailing-mean length (pushes); it smooths the 0/1 outcomes into a rate,
        and by the same token widens any jump by up to ``window`` pushes.
    seed : int
        The run's seed (``ButtonsConfig.seed``).

    Returns
    -------
    DataFrame
        One row per training push from the ``window``-th on: ``training_pushes`` and, each the
        trailing mean over ``window`` pushes of the column named in
        :data:`BUTTONS_METRIC_SOURCES`: ``buzzer_rate`` (acoustic buzzer detections per push),
        ``forward_error_px`` (forward-model error at the press, pixels), ``memory_p_buzzer`` and
        ``visual_p_buzzer`` (the chosen patch's Pr(buzzer) under the memory and the visual model).
        Pushes without a value (before the forward model is used, fingertip not seen) are skipped
        in the mean; a window with none carries the previous value forward (or the next one
        backward at the start). Plus ``buzzer`` (the push's own 0/1 outcome) and, untouched,
        ``h_m_given_v_image_bits`` and ``h_m_given_v_reachable_bits`` (H(M|V) after the push over
        every image patch and over the reachable patches S, bits).
    """
    from thomas.buttons import run_buttons

    settings, window, every = _buttons_settings(config, seed)
    result = run_buttons(settings)
    pushes = result.pushes
    train = pushes[pushes["phase"] == "train"].sort_values("training_pushes")
    table = pd.DataFrame({"training_pushes": train["training_pushes"].to_numpy(),
                          "buzzer": train["buzzer_detected"].astype(float).to_numpy()})
    for metric, source in BUTTONS_METRIC_SOURCES.items():
        values = pd.Series(train[source].astype(float).to_numpy())
        table[metric] = values.rolling(window, min_periods=1).mean().ffill().bfill().to_numpy()
    for metric in BUTTONS_STATE_METRICS:
        if metric in train:
            table[metric] = train[metric].astype(float).to_numpy()
    table = table.iloc[window - 1:].reset_index(drop=True)
    if table.isna().any().any():
        empty = [c for c in table if table[c].isna().any()]
        raise ValueError(f"buttons_curve: no value at all for {empty} in seed {seed}")
    if every:
        evaluation = result.evaluation.set_index("training_pushes")
        for metric in BUTTONS_CHECKPOINT_METRICS:
            if metric in evaluation:
                table[metric] = table["training_pushes"].map(evaluation[metric].astype(float))
    return table


# the control-parameter experiments of self-detection (selfdetect_coupling_sweep,
# selfdetect_move) register themselves in their own module
import thomas.experiments.perturbation  # noqa: E402,F401
