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

    MUJOCO_GL=egl .venv/bin/python benchmarks/h2_study.py --workers 2
    .venv/bin/python benchmarks/h2_study.py --analyse-only      # recorded runs only (partial ok)

The sweep alone is ``thomas sweep run --spec docs/study/buttons-h2/spec.json --out runs/h2``.
Results go to ``docs/study/buttons-h2/`` (``report.md`` and tables of the primary analysis,
``half_change.csv``, ``precedence.csv``, ``controls.csv``, ``lag_null.csv``, ``cost.csv``,
``precedence.png``).

``--over-s`` runs and analyses the second registered study instead ("H2 revisited with the
measures over S" in ``docs/research-question.md``): realistic panels, run i on training seed and
panel ``6000 + i``, novel panels 6100-6104, 100 training pushes with a checkpoint every 10 (10
exploitation pushes each), uncertainty reduction and random on every seed (seeds in order, both
strategies on a seed before the next). Representation: H(M|V) and I(M;V) over the training panel's S
(after every push), the prequential surprise (mean over the pushes since the previous checkpoint),
look-alike AP and AP on the novel panels; behaviour: exploitation success. Half-change times and
lags as in the first study (:mod:`thomas.analysis.precedence`); runs are saved one file per run
under ``runs/h2-s/`` (resumable), results in ``docs/study/buttons-h2-s/``::

    MUJOCO_GL=egl .venv/bin/python benchmarks/h2_study.py --over-s --max-minutes 20 [--part 1/2]
    .venv/bin/python benchmarks/h2_study.py --over-s --analyse-only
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


STUDY_S = ROOT / "docs" / "study" / "buttons-h2-s"
S_SEEDS = range(6000, 6100)
"""Training seed = training panel seed of run i (evaluation seeds, fixed before any run)."""
S_NOVEL_PANELS = (6100, 6101, 6102, 6103, 6104)
S_STRATEGIES = ("uncertainty_reduction", "random")
S_PUSHES = 100
S_CHECKPOINT_EVERY = 10
S_EVAL_PUSHES = 10
S_FAMILY = "realistic"
S_REPRESENTATION = {"h_m_given_v_reachable_bits": "fall", "i_m_v_reachable_bits": "rise",
                    "surprise_bits_mean": "fall", "lookalike_ap_mean": "rise", "ap_mean": "rise"}
S_PAIRS = [(measure, "success_rate") for measure in S_REPRESENTATION]
"""(representation, behaviour): lag = half-change(behaviour) - half-change(representation)."""
S_PER_PUSH = ("h_m_given_v_reachable_bits", "i_m_v_reachable_bits", "h_m_given_v_image_bits",
              "surprise_bits", "buzzer_detected")
"""Per-push columns of the training rows kept in a run's record."""
S_PER_CHECKPOINT = ("success_rate", "surprise_bits_mean", "lookalike_ap_mean", "ap_mean",
                    "precision_at_k_mean", "log_loss_bits_mean", "brier_mean")


def reproduce_over_s(runs: Path, seed: int) -> bool:
    """Rerun both strategies of one saved seed of the second study on the current code and say
    whether every recorded value is the same (the runs were made in chunks, on changing code)."""
    import tempfile

    same = True
    with tempfile.TemporaryDirectory() as scratch:
        global S_SEEDS
        saved_seeds, S_SEEDS = S_SEEDS, [seed]
        try:
            run_over_s(Path(scratch), max_minutes=60.0)
        finally:
            S_SEEDS = saved_seeds
        for strategy in S_STRATEGIES:
            name = f"{strategy}-seed{seed}.parquet"
            old, new = (pd.read_parquet(folder / name).drop(columns="wall_s") for folder in (runs, Path(scratch)))
            equal = old.equals(new)
            same &= equal
            print(f"{name}: {'identical' if equal else 'DIFFERENT'}", flush=True)
    return same


def run_over_s(runs: Path, max_minutes: float, part: int = 0, parts: int = 1) -> None:
    """Run the second study's runs in the registered order until done or ``max_minutes`` have
    passed (a run in progress is finished; saved runs are skipped). With ``parts`` > 1 this
    process takes the seeds ``part``, ``part + parts``, ... of :data:`S_SEEDS` (processes that
    run at once share the seeds without racing for a run)."""
    import functools

    from thomas.buttons import run_buttons
    from thomas.buttons.config import ButtonsConfig, make_doorbell_env
    from thomas.buttons.evaluation import load_novel_panels

    runs.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    novel = None
    for seed in list(S_SEEDS)[part::parts]:
        for strategy in S_STRATEGIES:
            path = runs / f"{strategy}-seed{seed}.parquet"
            if path.exists():
                continue
            if time.perf_counter() - started > 60 * max_minutes:
                print(f"stopped after {max_minutes} minutes; rerun to continue", flush=True)
                return
            if novel is None:
                novel = load_novel_panels(S_NOVEL_PANELS, env_factory=functools.partial(
                    make_doorbell_env, panel_family=S_FAMILY))
            config = ButtonsConfig(strategy=strategy, n_pushes=S_PUSHES, seed=seed, panel_seed=seed,
                                   checkpoints=tuple(range(S_CHECKPOINT_EVERY, S_PUSHES + 1, S_CHECKPOINT_EVERY)),
                                   n_eval_pushes=S_EVAL_PUSHES, novel_panel_seeds=S_NOVEL_PANELS,
                                   panel_family=S_FAMILY)
            run_started = time.perf_counter()
            result = run_buttons(config, novel_panels=novel)
            train = result.pushes.loc[result.pushes.phase == "train", [STEP, *S_PER_PUSH]]
            checkpoints = result.evaluation[[STEP, *S_PER_CHECKPOINT]]
            record = train.merge(checkpoints, on=STEP, how="left").assign(
                strategy=strategy, seed=seed, wall_s=time.perf_counter() - run_started)
            partial = path.with_suffix(".partial")
            record.to_parquet(partial)
            partial.replace(path)
            print(f"{strategy} seed {seed}: {time.perf_counter() - run_started:.0f} s", flush=True)


def analyse_over_s(runs: Path, out: Path, seed: int = 0) -> pd.DataFrame:
    """Half-change times and lags of the second study (every saved run; seeds with both
    strategies are reported)."""
    from thomas.analysis.precedence import half_change_times, precedence
    from thomas.io.atomic import write_csv_atomic

    files = sorted(runs.glob("*-seed*.parquet"))
    if not files:
        raise SystemExit(f"no runs under {runs}")
    results = pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)
    complete = results.groupby("seed").strategy.nunique() == len(S_STRATEGIES)
    prefix = []
    for seed in S_SEEDS:  # the registered compute rule: the first n seeds with both strategies
        if not complete.get(seed, False):
            break
        prefix.append(seed)
    print(f"seeds with both strategies, in order from {S_SEEDS[0]}: {len(prefix)}; runs left out: "
          f"{int((~results.seed.isin(prefix)).sum() and results[~results.seed.isin(prefix)].groupby(['strategy', 'seed']).ngroups)}",
          flush=True)
    results = results[results.seed.isin(prefix)].copy()
    results["config_id"] = results["strategy"]
    results["buzzer_detected"] = results["buzzer_detected"].astype(float)
    metrics = {**S_REPRESENTATION, "success_rate": "rise"}
    times = half_change_times(results, metrics=metrics, step=STEP)
    out.mkdir(parents=True, exist_ok=True)
    write_csv_atomic(times.rename(columns={"config_id": "strategy"}), out / "half_change.csv")
    table = pd.concat([precedence(times, first=a, second=b, seed=seed) for a, b in S_PAIRS],
                      ignore_index=True).rename(columns={"config_id": "strategy"})
    write_csv_atomic(table, out / "precedence.csv")
    summary = (times.groupby(["config_id", "metric"]).half_change
               .agg(runs="size", with_change="count", median="median",
                    q25=lambda v: v.quantile(0.25), q75=lambda v: v.quantile(0.75))
               .reset_index().rename(columns={"config_id": "strategy"}))
    write_csv_atomic(summary, out / "half_change_summary.csv")
    curves = (results.groupby(["strategy", STEP])[[*S_PER_CHECKPOINT, "h_m_given_v_reachable_bits",
                                                   "i_m_v_reachable_bits"]].median().reset_index())
    write_csv_atomic(curves, out / "median_curves.csv")
    wall = results.groupby(["strategy", "seed"]).wall_s.first()
    (out / "report.md").write_text(report_over_s(results, summary, table, wall) + "\n")
    with pd.option_context("display.width", 220, "display.max_columns", 30):
        print("runs per strategy:", results.groupby("strategy").seed.nunique().to_dict(),
              f"median wall {wall.median():.0f} s")
        print(summary.to_string())
        print(table.to_string())
    return table


def report_over_s(results: pd.DataFrame, summary: pd.DataFrame, table: pd.DataFrame, wall) -> str:
    """Markdown tables of the second study: half-change times and lags per strategy."""
    seeds = results.groupby("strategy").seed.agg(lambda v: sorted(set(v)))
    lines = ["# H2 revisited with the measures over S", "",
             *(f"- {strategy}: {len(v)} runs (seeds {v[0]}-{v[-1]})" for strategy, v in seeds.items()),
             f"- median wall time per run {wall.median():.0f} s", "",
             "Half-change time (push) per measure: runs with a change, median [IQR]", "",
             "| strategy | measure | runs with a change | median | IQR |", "|---|---|---|---|---|"]
    for row in summary.itertuples():
        lines.append(f"| {row.strategy} | {row.metric} | {row.with_change}/{row.runs} | {row.median:.1f} | "
                     f"{row.q25:.1f}-{row.q75:.1f} |")
    lines += ["", "Lag = t50(success) - t50(representation) (pushes; > 0: the representation changes "
              "first): median [bootstrap 95 % CI], Wilcoxon p, Spearman rho (p)", "",
              "| strategy | representation | runs with both | median lag | 95 % CI | Wilcoxon p | Spearman rho (p) |",
              "|---|---|---|---|---|---|---|"]
    for row in table.itertuples():
        if row.median_lag is None or not np.isfinite(row.median_lag):
            lines.append(f"| {row.strategy} | {row.first} | {row.n_both} | -- | -- | -- | -- |")
            continue
        low, high = row.lag_ci
        lines.append(f"| {row.strategy} | {row.first} | {row.n_both} | {row.median_lag:+.1f} | "
                     f"[{low:+.1f}, {high:+.1f}] | {row.wilcoxon_p:.2g} | {row.spearman_rho:+.2f} "
                     f"({row.spearman_p:.2g}) |")
    return "\n".join(lines)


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


def lag_null(seed: int = 0, checkpoint_every: int = CHECKPOINT_EVERY) -> pd.DataFrame:
    """Half-change lags of simulated studies in which both measures change at the same onset
    (representation every push, behaviour every ``checkpoint_every`` pushes)."""
    from thomas.analysis.generators import add_noise
    from thomas.analysis.precedence import half_change_step
    from thomas.analysis.study import paired_lag

    rng = np.random.default_rng(seed)
    every = np.arange(1.0, PUSHES + 1)
    checkpoints = np.arange(checkpoint_every, PUSHES + 1, checkpoint_every, dtype=float)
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
    parser.add_argument("--over-s", action="store_true",
                        help="the second study: H2 with the measures over S (module docstring)")
    parser.add_argument("--max-minutes", type=float, default=20.0,
                        help="with --over-s: start no new run after this many minutes")
    parser.add_argument("--part", default="1/1",
                        help="with --over-s: K/N runs every N-th seed from the K-th (two processes: 1/2 and 2/2)")
    parser.add_argument("--reproduce", type=int, default=None, metavar="SEED",
                        help="with --over-s: rerun this saved seed and compare it with its record")
    args = parser.parse_args()
    if args.over_s:
        part, parts = (int(v) for v in args.part.split("/"))
        if args.reproduce is not None:
            raise SystemExit(0 if reproduce_over_s(ROOT / "runs" / "h2-s", args.reproduce) else 1)
        runs = ROOT / "runs" / "h2-s" if args.runs == ROOT / "runs" / "h2" else args.runs
        out = STUDY_S if args.out == STUDY else args.out
        if not args.analyse_only:
            run_over_s(runs, args.max_minutes, part - 1, parts)
        analyse_over_s(runs, out)
        if args.controls:
            from thomas.io.atomic import write_csv_atomic

            null = lag_null(checkpoint_every=S_CHECKPOINT_EVERY)
            write_csv_atomic(null, out / "lag_null.csv")
            print(f"lag null: CI excludes 0 in {null.excludes_zero.mean():.3f} of {len(null)} studies")
        return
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
