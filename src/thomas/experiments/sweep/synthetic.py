"""``synthetic_curve``: the built-in experiment, a learning curve with its ground truth."""

from __future__ import annotations

import time

import numpy as np
import pandas as pd

from thomas.errors import InputError
from thomas.experiments.sweep.registry import register_experiment
from thomas.params import Real, check


SYNTHETIC_DEFAULTS = {"kind": "logistic_jump", "n_steps": 300, "delay_s": 0.0}
"""Config of ``synthetic_curve`` besides the generator's own options."""
MAX_DELAY_S = 3600.0
"""Longest emulated run of ``synthetic_curve`` (``delay_s``), seconds."""


def _synthetic_settings(config: dict) -> tuple[str, int, float, dict]:
    """``(kind, n_steps, delay_s, generator options)`` of a ``synthetic_curve`` config, checked
    completely (:func:`thomas.analysis.generators.check_curve`) without drawing anything."""
    from thomas.analysis.generators import check_curve

    if not isinstance(config, dict):
        raise InputError(f"must be an object, got {config!r}", option="config")
    options = dict(config)
    kind = options.pop("kind", SYNTHETIC_DEFAULTS["kind"])
    delay_s = check("delay_s", options.pop("delay_s", SYNTHETIC_DEFAULTS["delay_s"]),
                    Real(0.0, MAX_DELAY_S))
    checked = check_curve(kind, options.pop("n_steps", SYNTHETIC_DEFAULTS["n_steps"]), **options)
    n_steps = checked.pop("n_steps")
    return kind, n_steps, delay_s, checked


def _check_synthetic_curve(config: dict) -> None:
    _synthetic_settings(config)


@register_experiment("synthetic_curve", check=_check_synthetic_curve)
def synthetic_curve(config: dict, seed: int) -> pd.DataFrame:
    """A learning curve from :mod:`thomas.analysis.generators`, with its ground truth.

    Config keys: ``kind`` (a generator name, default ``"logistic_jump"``), ``n_steps`` (300), the
    generator's options and its noise model's (``noise``, ``sd``, ``phi``, ``trials``, ``width``,
    ``onset``, ``direction``, ...: :data:`thomas.analysis.generators.CURVE_PARAMETERS`), and
    ``delay_s`` (seconds to sleep, to emulate a slow experiment; default 0, at most
    :data:`MAX_DELAY_S`). Unknown keys are refused.

    Returns
    -------
    DataFrame
        Columns ``step``, ``value``, ``true_transition``, ``true_onset`` (NaN without a jump).
    """
    from thomas.analysis.generators import CURVE_GENERATORS

    kind, n_steps, delay_s, options = _synthetic_settings(config)
    values, truth = CURVE_GENERATORS[kind](n_steps, seed=np.random.default_rng(seed), **options)
    if delay_s > 0:
        time.sleep(delay_s)
    return pd.DataFrame({
        "step": np.arange(n_steps),
        "value": values,
        "true_transition": truth.transition,
        "true_onset": np.nan if truth.onset is None else truth.onset,
    })
