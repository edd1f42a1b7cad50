"""The proposal's Fig. 4c: evidence for "self" over time, one line per feature."""

from __future__ import annotations

from os import PathLike
from pathlib import Path

import numpy as np

from thomas.io.atomic import save_figure
from thomas.selfdetect.estimator import SelfDetector

__all__ = ["plot_evidence"]

P_VALUE_FLOOR = 1e-300
"""p-values are clipped here before taking -log10."""


def plot_evidence(detector: SelfDetector, path: str | PathLike, n_points: int = 40) -> Path:
    """Draw I(M;D) (bits) and -log10 p over time for every feature of a fitted detector.

    Solid lines are features the whole-recording test calls self, dashed the others; a dot marks
    the stream look that declared a feature self (``decided_at_s``). Written atomically.

    Parameters
    ----------
    detector : SelfDetector
        After :meth:`SelfDetector.fit`.
    path : path
        Output image (format from the suffix, e.g. ``.png``, ``.pdf``).
    n_points : int
        Evaluation times per line.

    Returns
    -------
    pathlib.Path
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    evidence = detector.evidence(n_points=n_points)
    decisions = {r.feature: r for r in detector.results_}
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(7.5, 6.0), sharex=True)
    for feature, rows in evidence.groupby("feature", sort=True):
        result = decisions[feature]
        style = "-" if result.decision == "self" else "--"
        (line,) = top.plot(rows["t_s"], rows["mi_bits"], style, label=feature, linewidth=1.4)
        strength = -np.log10(np.clip(rows["p_value"].to_numpy(), P_VALUE_FLOOR, 1.0))
        bottom.plot(rows["t_s"], strength, style, color=line.get_color(), linewidth=1.4)
        if result.decided_at_s is not None:
            at = rows.iloc[int(np.argmin(np.abs(rows["t_s"].to_numpy() - result.decided_at_s)))]
            top.plot([at["t_s"]], [at["mi_bits"]], "o", color=line.get_color())
    bottom.axhline(-np.log10(detector.alpha), color="grey", linewidth=0.8, linestyle=":")
    top.set_ylabel("I(M; D)  [bits]")
    bottom.set_ylabel("-log10 p  (" + detector.test_.name + ")")
    bottom.set_xlabel("time  [s]")
    top.set_title("Self-detection evidence over time (solid: self; dot: stream decision)")
    if not evidence.empty:  # a recording too short for any evidence draws empty axes, no legend
        top.legend(fontsize=7, ncol=3, loc="upper left")
    figure.tight_layout()
    return save_figure(figure, path)
