"""What self-detection reports per feature: :class:`FeatureResult`, and how it is assembled."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Mapping

import numpy as np

from thomas.selfdetect.procedure import Decision
from thomas.selfdetect.variables import FrameVariables

__all__ = ["FeatureResult", "feature_results"]

RESULT_FIELDS = ("feature", "self", "decision", "mi_bits", "p_value", "q_value", "n_frames", "n_moved",
                 "decided_at_s", "n_commands_at_decision", "delay_s", "delay_ci_s", "threshold_px", "joints")
"""Keys of :meth:`FeatureResult.to_dict`, in order (the JSON of ``thomas selfdetect``)."""


@dataclass(frozen=True)
class FeatureResult:
    """Self-detection outcome for one feature.

    Attributes
    ----------
    feature : str
    decision : {"self", "not self", "undecided"}
    mi_bits : float
        Plug-in I(M; D), bits (NaN if untestable).
    p_value, q_value : float
        Test p-value and its adjustment across features (BH q-value by default; Bonferroni for
        the sequential tests, whose p-value is the anytime-valid ``1 / max_t W_t``).
    n_frames : int
        Frames with M and D defined.
    n_moved : int
        Of those, frames with M = 1.
    decided_at_s : float or None
        Time (s, the recording's clock) at which the stream declared the feature self (None if
        it did not).
    delay_s : float or None
        Efferent-afferent delay estimate, seconds (lag maximising I(onset; command)).
    delay_ci_s : tuple of float or None
        Bootstrap 95% interval of the delay, seconds.
    threshold_px : float
        Movement threshold used, pixels.
    n_commands_at_decision : int or None
        Distinct motor commands issued by ``decided_at_s``.
    joints : tuple of str
        Commanded joints whose commands move the feature (empty unless self;
        :mod:`thomas.selfdetect.joints`).
    """

    feature: str
    decision: str
    mi_bits: float
    p_value: float
    q_value: float
    n_frames: int
    n_moved: int
    decided_at_s: float | None
    delay_s: float | None
    delay_ci_s: tuple[float, float] | None
    threshold_px: float
    n_commands_at_decision: int | None = None
    joints: tuple[str, ...] = ()

    @property
    def self(self) -> bool | None:
        """True (self), False (not self) or None (undecided)."""
        return None if self.decision == "undecided" else self.decision == "self"

    def to_dict(self) -> dict:
        """JSON-ready dict (NaN -> None), keys in the order of :data:`RESULT_FIELDS`."""
        out = asdict(self)
        out["self"] = self.self
        for key, value in out.items():
            if isinstance(value, float) and not math.isfinite(value):
                out[key] = None
        if out["delay_ci_s"] is not None:
            out["delay_ci_s"] = list(out["delay_ci_s"])
        out["joints"] = list(out["joints"])
        return {key: out[key] for key in RESULT_FIELDS}


def feature_results(
    variables: FrameVariables,
    decision: Decision,
    decided: Mapping[str, tuple[float, int | None]],
    delays: Mapping[str, tuple[float, tuple[float, float]]] | None = None,
) -> list[FeatureResult]:
    """One :class:`FeatureResult` per feature of ``variables``.

    Parameters
    ----------
    variables : FrameVariables
    decision : Decision
        The test's decision (arrays in the order of ``variables.features``).
    decided : mapping
        Feature -> (time declared self by the stream, s; distinct commands by then, or ``None``:
        counted from ``variables.command_times``).
    delays : mapping, optional
        Feature -> (delay s, 95% interval s).

    Returns
    -------
    list of FeatureResult
        A feature that is neither testable nor self is ``"undecided"``.
    """
    delays = delays or {}
    out = []
    for k, name in enumerate(variables.features):
        is_self = bool(decision.is_self[k])
        testable = bool(decision.testable[k])
        label = "undecided" if not testable and not is_self else ("self" if is_self else "not self")
        at, n_at = decided.get(name, (None, None))
        if n_at is None and at is not None:
            n_at = int(np.searchsorted(variables.command_times, at, side="right"))
        delay, ci = delays.get(name, (None, None))
        out.append(FeatureResult(
            feature=name,
            decision=label,
            mi_bits=float(decision.mi_bits[k]) if testable else math.nan,
            p_value=float(decision.p_value[k]),
            q_value=float(decision.q_value[k]),
            n_frames=int(variables.n_frames[k]),
            n_moved=int((variables.moved[k] & variables.defined[k]).sum()),
            decided_at_s=at,
            delay_s=delay,
            delay_ci_s=ci,
            threshold_px=float(variables.threshold_px[k]),
            n_commands_at_decision=n_at,
        ))
    return out
