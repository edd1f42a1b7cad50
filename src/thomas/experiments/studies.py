"""Sweepable learning-curve experiments for the phase study (``docs/research-question.md``).

Two experiments are registered with :func:`thomas.experiments.sweep.register_experiment`; each is
``fn(config: dict, seed: int) -> pandas.DataFrame`` with one row per step of the learning curve, a
step column and metric columns that are finite on every row (the phase detector rejects NaN), so
that :func:`thomas.analysis.study.analyse_sweep` can analyse any of them and test whether their
transitions coincide.

``selfdetect_evidence``
    A projected-tracking babbling recording (:func:`thomas.experiments.babbling.record_babbling`),
    the :class:`~thomas.selfdetect.detector.SelfDetector` fitted on it, and its nominal evidence over
    time (:meth:`~thomas.selfdetect.detector.SelfDetector.evidence`) averaged per feature *class*
    (the recording's ground truth: ``self``, ``other`` arm, ``static`` scenery). Step: ``t_s`` (s).
``buttons_curve``
    One button-learning run (:func:`thomas.buttons.run_buttons`) reduced to per-push
    curves of the training pushes, each a trailing mean over ``window`` pushes. Step:
    ``training_pushes``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from thomas.errors import InputError

from thomas.experiments.sweep import config_options, register_experiment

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


def _number(options: dict, key: str, experiment: str, *, integer: bool = False, low: float = 0.0,
            low_open: bool = True) -> float:
    """``options[key]`` as a finite number above ``low`` (an integer if asked), else InputError."""
    value = options[key]
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{experiment}: {key} must be a number; got {value!r}", option=key) from None
    bad = not np.isfinite(number) or (number <= low if low_open else number < low)
    if bad or (integer and number != int(number)):
        kind = "an integer" if integer else "a finite number"
        relation = ">" if low_open else ">="
        raise InputError(f"{experiment}: {key} must be {kind} {relation} {low:g}; got {value!r}",
                         option=key)
    return int(number) if integer else number


def _selfdetect_settings(config: dict) -> dict:
    options = config_options(config, SELFDETECT_DEFAULTS, "selfdetect_evidence")
    for key in ("duration_s", "fps"):
        options[key] = _number(options, key, "selfdetect_evidence")
    options["n_points"] = _number(options, "n_points", "selfdetect_evidence", integer=True)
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
    from thomas.selfdetect.detector import SelfDetector

    options = _selfdetect_settings(config)
    recording = record_babbling(float(options["duration_s"]), float(options["fps"]), int(seed),
                                tracking=str(options["tracking"]))
    detector = SelfDetector(seed=int(seed)).fit(recording.commands, recording.tracks)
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


def _buttons_settings(config: dict, seed: int):
    """``(ButtonsConfig, window, checkpoint_every)`` of a ``buttons_curve`` config."""
    from thomas.buttons.config import ButtonsConfig

    options = config_options(config, BUTTONS_DEFAULTS, "buttons_curve", BUTTONS_CONFIG_FIELDS)
    n_pushes = _number(options, "n_pushes", "buttons_curve", integer=True)
    window = _number(options, "window", "buttons_curve", integer=True)
    every = _number(options, "checkpoint_every", "buttons_curve", integer=True, low_open=False)
    eval_pushes = _number(options, "eval_pushes", "buttons_curve", integer=True, low_open=False)
    for key in ("window", "checkpoint_every", "eval_pushes"):
        options.pop(key)
    if window > n_pushes:
        raise InputError(f"buttons_curve: window must be in [1, n_pushes]; got {window}", option="window")
    seeds = options["novel_panel_seeds"]
    if isinstance(seeds, (str, bytes)) or not hasattr(seeds, "__iter__"):
        raise InputError(f"buttons_curve: novel_panel_seeds must be a list of integers; got {seeds!r}",
                         option="novel_panel_seeds")
    options["novel_panel_seeds"] = tuple(int(s) for s in seeds)
    options["n_pushes"] = n_pushes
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
