"""The full demo: self-detection, button learning and phase analysis, written up as one report.

:func:`run_demo` is what ``thomas demo`` (and ``make demo``) runs. It writes, under ``out``::

    selfdetect/   babbling.mcap, commands.csv, tracks.csv, results.json, evidence.png (Fig. 4c)
    buttons/      the button run (Parquet, figures: Figs. 6 and 8, novel-panel heat map)
    phase/        curves.csv and phase.json for the curves analysed, phase.png
    report.md     what was run, the numbers, and the figures

Every stage uses the library's public functions with their defaults, so the report shows what a
user gets out of the box; the demo adds no tuning of its own.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd

from thomas.io.atomic import write_csv_atomic, write_json_atomic, write_text_atomic
from thomas.io.markdown import markdown_table

__all__ = ["DemoSettings", "run_demo"]

ROLLING_WINDOW_PUSHES = 20
"""Width of the rolling mean that turns training pushes' outcomes into a learning curve."""
N_SYNTHETIC_RUNS = 20
"""Ground-truth curves per generator kind in the demo's calibration check."""


@dataclass(frozen=True)
class DemoSettings:
    """Sizes of the demo's runs (defaults fit in <= 10 minutes on 2 cores).

    Parameters
    ----------
    babbling_s : float
        Duration of the motor-babbling recording, seconds.
    fps : float
        Camera frame rate of the babbling recording, frames per second.
    pushes : int
        Training pushes of the button-learning run.
    strategy : str
        Exploration strategy of the button-learning run.
    seed : int
        Seeds every stage.
    panel_family : str
        Panel family of the button-learning run (``thomas.sim.panel.available_panel_families()``).
    """

    babbling_s: float = 60.0
    fps: float = 30.0
    pushes: int = 150
    strategy: str = "uncertainty_reduction"
    seed: int = 0
    panel_family: str = "classic"
    timings_s: dict = field(default_factory=dict, compare=False)


def _selfdetect_stage(settings: DemoSettings, out: Path) -> dict:
    """Babble in the MuJoCo world, record it, and decide which features are self."""
    from thomas.experiments.babbling import record_babbling
    from thomas.selfdetect import SelfDetector
    from thomas.selfdetect.figure import plot_evidence

    out.mkdir(parents=True, exist_ok=True)
    run = record_babbling(
        duration_s=settings.babbling_s, fps=settings.fps, seed=settings.seed,
        tracking="image", mcap_path=out / "babbling.mcap",
    )
    run.write_csv(out)
    # the robot knows the law it babbles by (stored with the run), so the exact, anytime-valid
    # schedule-redraw test decides each feature as soon as the evidence allows
    detector = SelfDetector(test="schedule-redraw", law=run.law, seed=settings.seed).fit(run)
    plot_evidence(detector, out / "evidence.png")
    rows = run.score(detector.results_)
    payload = {"test": detector.test_.name, "alpha": detector.alpha, "features": rows}
    write_json_atomic(payload, out / "results.json", default=float)
    evidence = detector.evidence()
    evidence = evidence.assign(value=-np.log10(np.clip(evidence["p_value"], 1e-300, 1.0)))
    return {"features": pd.DataFrame(rows), "evidence": evidence}


def _buttons_stage(settings: DemoSettings, out: Path, progress: Callable[[int, int], None] | None) -> dict:
    """Learn to press the default panel's buttons; evaluate on held-out pushes and novel panels."""
    from functools import partial

    from thomas.buttons.figures import write_figures
    from thomas.buttons import ButtonsConfig, make_doorbell_env, run_buttons, save_result

    config = ButtonsConfig(strategy=settings.strategy, n_pushes=settings.pushes, seed=settings.seed,
                           panel_family=settings.panel_family)
    result = run_buttons(config, env_factory=partial(make_doorbell_env, panel_family=settings.panel_family),
                         progress=progress)
    save_result(result, out)
    figures = write_figures(out)
    return {"result": result, "figures": figures}


def _learning_curves(buttons: dict, selfdetect: dict) -> pd.DataFrame:
    """Curves for the phase analysis: the button run's rolling success and each feature's evidence."""
    pushes = buttons["result"].pushes
    train = pushes[pushes["phase"] == "train"].sort_values("index")
    rolling = train["buzzer_detected"].astype(float).rolling(ROLLING_WINDOW_PUSHES, min_periods=1).mean()
    curves = [pd.DataFrame({"run": "buttons: rolling buzzer rate", "step": np.arange(len(train)),
                            "value": rolling.to_numpy()})]
    for feature, rows in selfdetect["evidence"].groupby("feature", sort=True):
        rows = rows.sort_values("t_s")
        curves.append(pd.DataFrame({"run": f"selfdetect: -log10 p, {feature}",
                                    "step": rows["t_s"].to_numpy(), "value": rows["value"].to_numpy()}))
    return pd.concat(curves, ignore_index=True)


def _phase_stage(curves: pd.DataFrame, settings: DemoSettings, out: Path) -> dict:
    """Transitions in the demo's own curves, and the detector's record on ground-truth curves."""
    from thomas.analysis.figures import plot_phase_runs
    from thomas.analysis.generators import curve_collection
    from thomas.analysis.phase import PhaseDetector, phase_report, results_frame

    out.mkdir(parents=True, exist_ok=True)
    detector = PhaseDetector(seed=settings.seed)
    found = detector.detect(curves)
    write_csv_atomic(curves, out / "curves.csv")
    write_json_atomic(phase_report(found), out / "phase.json", default=float)
    plot_phase_runs(curves, found, out / "phase.png")
    checks = []
    for kind in ("logistic_jump", "exponential", "power", "linear"):
        synthetic, truths = curve_collection(kind, N_SYNTHETIC_RUNS, seed=settings.seed)
        calls = results_frame(detector.detect(synthetic))
        checks.append({"generator": kind, "runs": N_SYNTHETIC_RUNS,
                       "truth": "transition" if kind == "logistic_jump" else "smooth",
                       "called transition": int(calls["transition"].sum())})
    return {"runs": results_frame(found), "checks": pd.DataFrame(checks)}


def _report(settings: DemoSettings, selfdetect: dict, buttons: dict, phase: dict, timings: dict) -> str:
    from thomas import __version__

    features = selfdetect["features"]
    decided = features[features["decision"] != "undecided"]
    correct = int(decided["correct"].sum()) if len(decided) else 0
    result = buttons["result"]
    figures = {name: Path(path).name for name, path in buttons["figures"].items()}
    lines = [
        "# thomas demo",
        "",
        f"thomas {__version__}, seed {settings.seed}. Stage wall times (s): "
        + ", ".join(f"{k} {v:.0f}" for k, v in timings.items()) + ".",
        "",
        "## 1. Self-detection on a motor-babbling run",
        "",
        f"The robot babbled for {settings.babbling_s:g} s at {settings.fps:g} frames/s in the MuJoCo "
        "world (its own markers, a second arm babbling on its own schedule, static markers); markers "
        "were tracked by colour in the rendered camera images. Test: "
        "MI with the anytime-valid schedule-redraw test (the robot knows the law it babbles by; "
        f"decided_at_s = when a feature was declared self). Correct on {correct} of {len(decided)} decided "
        f"features ({len(features) - len(decided)} undecided).",
        "",
        markdown_table(features, ["feature", "truth", "decision", "mi_bits", "p_value", "n_frames",
                                  "decided_at_s", "delay_s"]),
        "",
        "![evidence over time (Fig. 4c)](selfdetect/evidence.png)",
        "",
        "## 2. Learning to press doorbell buttons",
        "",
        f"Strategy `{settings.strategy}`, {settings.pushes} training pushes; exploitation success is "
        "measured on held-out evaluation pushes never used for training; detection AUC on novel "
        "panels never pressed.",
        "",
        markdown_table(result.evaluation),
        "",
        "Summary: " + ", ".join(f"{k} = {v}" for k, v in result.summary.items()),
        "",
    ]
    lines += [f"![{name}](buttons/{file})" for name, file in figures.items()]
    lines += [
        "",
        "## 3. Phase transitions in these curves",
        "",
        "The phase detector compares a logistic jump with smooth learning (exponential, power, "
        "linear); a change point alone is not called a transition. Steps are training pushes for "
        "the button run and seconds of recording for self-detection evidence. Read the evidence "
        "curves with care: a resampling p-value cannot fall below about 1/(number of null draws), "
        "so -log10 p rises and then saturates at a floor set by the test, not by the robot -- a "
        "metric artefact of the kind Schaeffer et al. (2023) warn about.",
        "",
        markdown_table(phase["runs"], ["run", "transition", "onset", "ci_low", "ci_high", "width",
                                       "best_smooth_model", "delta_bic"]),
        "",
        "The same detector on ground-truth curves from the generators:",
        "",
        markdown_table(phase["checks"]),
        "",
        "![phase](phase/phase.png)",
        "",
    ]
    return "\n".join(lines)


def run_demo(out: str | PathLike = "runs/demo", settings: DemoSettings | None = None, *,
             progress: bool = True) -> Path:
    """Run the three stages and write ``out/report.md``.

    Parameters
    ----------
    out : path
        Output folder (created).
    settings : DemoSettings, optional
    progress : bool
        Show a rich progress bar.

    Returns
    -------
    Path
        The report.
    """
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    settings = settings or DemoSettings()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    timings: dict[str, float] = {}
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with Progress(*columns, disable=not progress, transient=False) as bar:
        task = bar.add_task("self-detection: babbling + tracking", total=1)
        start = time.perf_counter()
        selfdetect = _selfdetect_stage(settings, out / "selfdetect")
        timings["self-detection"] = time.perf_counter() - start
        bar.update(task, completed=1)

        task = bar.add_task("button learning: pushes", total=None)
        start = time.perf_counter()
        buttons = _buttons_stage(settings, out / "buttons",
                                 lambda done, total: bar.update(task, completed=done, total=total))
        timings["button learning"] = time.perf_counter() - start

        task = bar.add_task("phase analysis", total=1)
        start = time.perf_counter()
        phase = _phase_stage(_learning_curves(buttons, selfdetect), settings, out / "phase")
        timings["phase analysis"] = time.perf_counter() - start
        bar.update(task, completed=1)
    report = out / "report.md"
    write_text_atomic(_report(settings, selfdetect, buttons, phase, timings), report)
    return report
