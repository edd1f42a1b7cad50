"""H2 in the button domain: does representation change before behaviour? (registered study)

The study registered in ``docs/research-question.md`` ("Registered experiment: H2 in the button
domain"): ``buttons_curve`` runs with a checkpoint every 5 pushes (spec in
``docs/study/buttons-h2/spec.json``), then

* the primary analysis, as H2 is posed: :func:`thomas.analysis.study.analyse_sweep` on H(M|V),
  novel-panel AUC and exploitation success (transitions, coincidence of onsets, flags);
* the secondary analysis on every run: half-change times and their lags
  (:mod:`thomas.analysis.precedence`);
* the matched controls: the detector's false-positive rate on smooth curves sampled like each
  measure, and the half-change lag's false "precedence" rate under a true lag of zero.

Run::

    MUJOCO_GL=egl flock /tmp/thomas-heavy.lock .venv/bin/python benchmarks/h2_study.py --workers 2
    .venv/bin/python benchmarks/h2_study.py --analyse-only      # recorded runs only (partial ok)

The sweep alone is ``thomas sweep run --spec docs/study/buttons-h2/spec.json --out runs/h2``.
Results go to ``docs/study/buttons-h2/`` (``report.md`` and tables of the primary analysis,
``half_change.csv``, ``precedence.csv``, ``controls.csv``, ``lag_null.csv``, ``cost.csv``,
``precedence.png``).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.special import expit

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "docs" / "study" / "buttons-h2"
STEP = "training_pushes"
HMV = "h_m_given_v_image_bits"
"""H(M|V) over every image patch, as registered (named ``h_m_given_v_bits`` in the runs recorded for
the registered study, before the rename; a coverage measure: docs/research-question.md)."""
REPRESENTATION = {HMV: "fall", "auc_mean": "rise"}
BEHAVIOUR = {"success_rate": "rise"}
"""Measures and their registered directions."""
PAIRS = [(HMV, "success_rate"), ("auc_mean", "success_rate"), (HMV, "auc_mean")]
"""(first, second): lag = time(second) - time(first)."""
CONTROL_CURVES = 200
CONTROL_SAMPLING = {  # measure -> (points, noise, noise options), as registered
    "success_rate": (20, "binomial", {"trials": 10}),
    "auc_mean": (20, "gaussian", {}),
    HMV: (100, "ar1", {"phi": 0.9}),
}
POST_HOC_CONTROLS = {  # added after the first results, not registered: success rose to a ceiling
    "success_rate (levels 0.3 -> 1.0, post hoc)": (20, "binomial", {"trials": 10, "low": 0.3, "high": 1.0}),
}
"""Smooth controls at the levels of the data (median success 0.3 at push 5, 1.0 from push 35):
binomial noise vanishes at the ceiling, which a control between the generator's default levels
does not have."""
SMOOTH_KINDS = ("exponential", "power", "linear")
NULL_STUDIES = 200
NULL_RUNS = 100
PUSHES = 100
CHECKPOINT_EVERY = 5
EVAL_PUSHES = 10


def run_sweep_from_spec(runs: Path, workers: int) -> None:
    from thomas.experiments.sweep import SweepSpec, run_sweep

    spec = SweepSpec.from_dict(json.loads((STUDY / "spec.json").read_text()))
    started = time.perf_counter()
    outcome = run_sweep(spec, runs, workers=workers, progress=True)
    print(f"sweep: {outcome} in {time.perf_counter() - started:.0f} s", flush=True)


def detector_controls(seed: int = 0) -> pd.DataFrame:
    """False-positive rate of the default detector on smooth curves sampled like each measure."""
    from thomas.analysis.generators import curve_collection
    from thomas.analysis.phase import PhaseDetector

    rng = np.random.default_rng(seed)
    rows = []
    for measure, (points, noise, options) in {**CONTROL_SAMPLING, **POST_HOC_CONTROLS}.items():
        direction = "fall" if REPRESENTATION.get(measure) == "fall" else "rise"
        for kind in SMOOTH_KINDS:
            curves, _ = curve_collection(kind, CONTROL_CURVES, n_steps=points, noise=noise,
                                         direction=direction, seed=rng, **options)
            found = PhaseDetector().detect(curves)
            rows.append({"measure": measure, "points": points, "noise": noise,
                         "options": json.dumps(options), "kind": kind, "curves": len(found),
                         "false_positives": sum(r.transition for r in found),
                         "rate": float(np.mean([r.transition for r in found]))})
    return pd.DataFrame(rows)


def lag_null(seed: int = 0) -> pd.DataFrame:
    """Half-change lags of simulated studies in which both measures change at the same onset."""
    from thomas.analysis.generators import add_noise
    from thomas.analysis.precedence import half_change_step
    from thomas.analysis.study import paired_lag

    rng = np.random.default_rng(seed)
    every = np.arange(1.0, PUSHES + 1)
    checkpoints = np.arange(CHECKPOINT_EVERY, PUSHES + 1, CHECKPOINT_EVERY, dtype=float)
    rows = []
    for study in range(NULL_STUDIES):
        first, second = [], []
        for _ in range(NULL_RUNS):
            onset, width = rng.uniform(20, 70), rng.uniform(1, 10)
            representation = add_noise(1 - 0.8 * expit((every - onset) / width), "ar1", rng, phi=0.9)
            behaviour = add_noise(0.1 + 0.8 * expit((checkpoints - onset) / width), "binomial", rng,
                                  trials=EVAL_PUSHES)
            first.append(half_change_step(every, representation, direction="fall"))
            second.append(half_change_step(checkpoints, behaviour, direction="rise"))
        a, b = np.array(first), np.array(second)
        keep = np.isfinite(a) & np.isfinite(b)
        stats = paired_lag(a[keep], b[keep], rng)
        low, high = stats["lag_ci"]
        rows.append({"study": study, "n_both": stats["n_both"], "median_lag": stats["median_lag"],
                     "ci_low": low, "ci_high": high, "excludes_zero": bool(low > 0 or high < 0),
                     "wilcoxon_p": stats["wilcoxon_p"]})
    return pd.DataFrame(rows)


def cost(runs: Path) -> pd.DataFrame:
    """Wall seconds of every recorded run (from the records' metadata)."""
    from thomas.experiments.records import read_record_metadata

    rows = []
    for path in sorted(runs.glob("runs/*/seed-*.parquet")):
        meta = read_record_metadata(path)
        rows.append({"config_id": meta["config_id"], "strategy": meta["config"]["strategy"],
                     "seed": meta["seed"], "elapsed_s": meta["elapsed_s"]})
    return pd.DataFrame(rows)


def plot_precedence(times: pd.DataFrame, strategies: dict, path: Path) -> Path:
    """Half-change time of each representation measure vs behaviour's, one panel per pair/config."""
    from matplotlib.figure import Figure

    from thomas.io.atomic import FIGURE_DPI, save_figure

    configs = list(strategies)
    pairs = PAIRS[:2]
    figure = Figure(figsize=(4.0 * len(pairs), 3.4 * len(configs)), dpi=FIGURE_DPI,
                    layout="constrained")
    axes = figure.subplots(len(configs), len(pairs), squeeze=False)
    for row, config in enumerate(configs):
        wide = times[times.config_id == config].pivot_table(index="seed", columns="metric",
                                                             values="half_change", aggfunc="first")
        for column, (first, second) in enumerate(pairs):
            ax = axes[row, column]
            both = wide[[first, second]].dropna()
            ax.scatter(both[first], both[second], s=10, alpha=0.6)
            ax.plot([0, PUSHES], [0, PUSHES], color="grey", lw=0.8, ls="--")
            ax.set_xlim(0, PUSHES)
            ax.set_ylim(0, PUSHES)
            ax.set_xlabel(f"half-change of {first} (push)")
            ax.set_ylabel(f"half-change of {second} (push)")
            ax.set_title(f"{strategies[config]}: {len(both)} runs", fontsize=9)
    return save_figure(figure, path)


def analyse(runs: Path, out: Path, seed: int = 0) -> None:
    from thomas.analysis.precedence import half_change_times, precedence
    from thomas.analysis.study import analyse_sweep, write_study
    from thomas.experiments.sweep import collect_results
    from thomas.io.atomic import write_csv_atomic

    started = time.perf_counter()
    results = collect_results(runs)
    strategies = dict(results.groupby("config_id", sort=False)["config.strategy"].first())
    counts = results.groupby("config_id", sort=False)["seed"].nunique()
    print("runs per config:", {strategies[c]: int(n) for c, n in counts.items()}, flush=True)
    metrics = [*REPRESENTATION, *BEHAVIOUR]
    study = analyse_sweep(results, metrics=metrics, step=STEP, seed=seed)
    write_study(study, out, title="H2 in the button domain: representation before behaviour")
    times = half_change_times(results, metrics={**REPRESENTATION, **BEHAVIOUR}, step=STEP)
    write_csv_atomic(times.assign(strategy=times.config_id.map(strategies)), out / "half_change.csv")
    table = pd.concat([precedence(times, first=a, second=b, seed=seed) for a, b in PAIRS],
                      ignore_index=True)
    table.insert(1, "strategy", table.config_id.map(strategies))
    write_csv_atomic(table, out / "precedence.csv")
    plot_precedence(times, strategies, out / "precedence.png")
    write_csv_atomic(cost(runs), out / "cost.csv")
    print(f"primary + secondary analysis: {time.perf_counter() - started:.0f} s", flush=True)
    with pd.option_context("display.width", 200, "display.max_columns", 30):
        print(study.summary[["config_id", "metric", "n_runs", "n_transitions", "median"]])
        print(study.coincidence)
        print(table)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=Path, default=ROOT / "runs" / "h2")
    parser.add_argument("--out", type=Path, default=STUDY)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--analyse-only", action="store_true")
    parser.add_argument("--controls", action="store_true", help="also (re)compute the matched controls")
    parser.add_argument("--controls-only-detector", action="store_true",
                        help="with --controls: only the detector's (seconds), not the lag null (~1 min)")
    args = parser.parse_args()
    if not args.analyse_only:
        run_sweep_from_spec(args.runs, args.workers)
    analyse(args.runs, args.out)
    if args.controls:
        from thomas.io.atomic import write_csv_atomic

        started = time.perf_counter()
        controls = detector_controls()
        write_csv_atomic(controls, args.out / "controls.csv")
        print(controls.to_string(), flush=True)
        if args.controls_only_detector:
            return
        null = lag_null()
        write_csv_atomic(null, args.out / "lag_null.csv")
        print(f"lag null: {len(null)} studies, CI excludes 0 in {null.excludes_zero.mean():.3f}; median "
              f"lag median {null.median_lag.median():.2f} pushes; controls {time.perf_counter() - started:.0f} s",
              flush=True)


if __name__ == "__main__":
    main()
