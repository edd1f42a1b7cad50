"""Paired comparison of exploration strategies on saved button runs (docs/buttons.md protocol).

Reads the runs that ``benchmarks/buttons_evaluation.py`` saved under ``OUT/runs/`` and keeps the
seeds on which every listed strategy has a run (the protocol's compute rule: an incomplete seed is
left out, and the number kept is printed). Then it writes to ``OUT/comparison.md``:

* per strategy and checkpoint: mean and 95 % bootstrap interval over seeds (clipped to the
  measure's range) of exploitation success, AP, look-alike AP, precision@k, log-loss and Brier
  over the novel panels' reachable patches, H(M|V) and I(M;V) over the training panel's S, and the
  prequential surprise;
* per strategy: the areas under the success and AP curves (10-150 pushes), Kaplan-Meier median
  pushes to success >= 90 % and to AP >= 0.5 with their intervals and the censored runs;
* the claimed comparisons: ``--reference`` minus every other strategy on each ``--measures`` at
  each ``--at`` checkpoint, paired by seed (:func:`thomas.analysis.paired.paired_difference`),
  Holm-adjusted across all of them together;
* the goal lines of the reference.

and ``OUT/curves.png`` (learning curves with the intervals).

Run: ``.venv/bin/python benchmarks/buttons_comparison.py --out runs/buttons-eval19``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd

from thomas.analysis.paired import paired_difference
from thomas.analysis.survival import kaplan_meier
from thomas.information.significance import holm

CONFIDENCE = 0.95
RESAMPLES = 10_000
CURVE_MEASURES = {
    "success_rate": ("exploitation success", (0.0, 1.0)),
    "ap_mean": ("AP over S", (0.0, 1.0)),
    "lookalike_ap_mean": ("look-alike AP", (0.0, 1.0)),
    "precision_at_k_mean": ("precision@k over S", (0.0, 1.0)),
    "log_loss_bits_mean": ("log-loss over S (bits)", (0.0, np.inf)),
    "brier_mean": ("Brier score over S", (0.0, 1.0)),
    "h_m_given_v_reachable_bits": ("H(M|V) over S (bits)", (0.0, 1.0)),
    "i_m_v_reachable_bits": ("I(M;V) over S (bits)", (0.0, 1.0)),
    "surprise_bits_mean": ("prequential surprise (bits/push)", (0.0, np.inf)),
    "h_m_given_v_image_bits": ("H(M|V) whole image (bits)", (0.0, 1.0)),
}
"""Evaluation column -> (title, range the interval is clipped to)."""
DESCRIPTIVE_MEASURES = ("success_rate", "precision_at_k_mean", "log_loss_bits_mean", "brier_mean",
                        "h_m_given_v_reachable_bits", "i_m_v_reachable_bits", "surprise_bits_mean")
"""Checkpoint measures also compared with the reference, outside the claimed family (no Holm)."""
RUN_MEASURES = ("aulc_success", "aulc_ap")
"""Per-run measures compared with the reference, outside the claimed family."""
FIGURE_MEASURES = ("success_rate", "ap_mean", "lookalike_ap_mean", "h_m_given_v_reachable_bits")
SUCCESS_TARGET = 0.95
SUCCESS_LOWER_TARGET = 0.90
MEDIAN_TARGET = 40


def load(out: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(checkpoints, runs): one row per (run, checkpoint) and one row per run (its summary)."""
    checkpoints, runs = [], []
    for folder in sorted((out / "runs").glob("*-seed*")):
        if not (folder / "summary.json").exists():
            continue
        summary = json.loads((folder / "summary.json").read_text())
        label = summary.get("label", summary["config_strategy"])
        evaluation = pd.read_parquet(folder / "evaluation.parquet")
        evaluation["strategy"], evaluation["seed"] = label, summary["config_seed"]
        checkpoints.append(evaluation)
        runs.append({"strategy": label, "seed": summary["config_seed"],
                     "last": int(evaluation.training_pushes.max()),
                     **{k: summary.get(k) for k in ("aulc_success", "aulc_ap", "pushes_to_success_90",
                                                    "pushes_to_ap_50", "mean_surprise_bits", "wall_s")}})
    if not runs:
        return pd.DataFrame(), pd.DataFrame()
    return pd.concat(checkpoints, ignore_index=True), pd.DataFrame(runs)


def complete_seeds(runs: pd.DataFrame, strategies) -> list[int]:
    """Seeds on which every strategy has a saved run."""
    present = runs.groupby("seed").strategy.agg(set)
    return sorted(int(seed) for seed, have in present.items() if set(strategies) <= have)


def bootstrap_mean(values, bounds=(-np.inf, np.inf), seed: int = 0) -> tuple[float, float, float, int]:
    """Mean and percentile bootstrap interval over seeds (NaN dropped), clipped to ``bounds``."""
    values = np.asarray(values, dtype=np.float64)
    values = values[np.isfinite(values)]
    if values.size == 0:
        return float("nan"), float("nan"), float("nan"), 0
    rng = np.random.default_rng(seed)
    means = values[rng.integers(0, values.size, (RESAMPLES, values.size))].mean(axis=1)
    low, high = np.clip(np.quantile(means, [(1 - CONFIDENCE) / 2, (1 + CONFIDENCE) / 2]), *bounds)
    return float(values.mean()), float(low), float(high), int(values.size)


def _cell(mean, low, high, n, digits=3) -> str:
    if n == 0:
        return "--"
    return f"{mean:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"


def curves(checkpoints: pd.DataFrame) -> pd.DataFrame:
    """Mean and interval of every curve measure per strategy and checkpoint."""
    rows = []
    for (strategy, pushes), group in checkpoints.groupby(["strategy", "training_pushes"]):
        for measure, (_, bounds) in CURVE_MEASURES.items():
            if measure in group:
                mean, low, high, n = bootstrap_mean(group[measure], bounds)
                rows.append({"measure": measure, "strategy": strategy, "training_pushes": int(pushes),
                             "mean": mean, "low": low, "high": high, "n": n})
    return pd.DataFrame(rows)


def _km_cell(values, last) -> str:
    times = np.array([last if v is None or not np.isfinite(v) else v for v in values], dtype=float)
    observed = np.array([v is not None and np.isfinite(v) for v in values])
    fit = kaplan_meier(times, observed)
    show = lambda v: "beyond" if v is None else f"{v:.0f}"  # noqa: E731
    return f"{show(fit.median)} [{show(fit.median_lower)}, {show(fit.median_upper)}]; censored {fit.n_censored}/{fit.n_runs}"


def comparisons(checkpoints: pd.DataFrame, reference: str, others, measures, at) -> pd.DataFrame:
    """Every claimed comparison, paired by seed, Holm-adjusted together."""
    rows = []
    for other in others:
        for measure in measures:
            for pushes in at:
                table = checkpoints[checkpoints.training_pushes == pushes].pivot_table(
                    index="seed", columns="strategy", values=measure)
                if not {reference, other} <= set(table.columns):
                    continue
                result = paired_difference(table[reference], table[other], n_resamples=RESAMPLES)
                rows.append({"comparison": f"{reference} - {other}", "measure": measure, "pushes": pushes,
                             "mean": result.mean, "low": result.low, "high": result.high,
                             "p": result.p_value, "n": result.n})
    frame = pd.DataFrame(rows)
    if not frame.empty:
        finite = frame.p.notna()
        frame["p_holm"] = np.nan
        frame.loc[finite, "p_holm"] = holm(frame.p[finite].to_numpy())[1]
        frame["claimed"] = (frame.p_holm < 0.05) & ((frame.low > 0) | (frame.high < 0))
    return frame


def report(out: Path, strategies, reference: str, measures, at) -> str:
    from thomas.buttons.figures import plot_learning_curves, save_figure

    checkpoints, runs = load(out)
    if runs.empty:
        return "no saved runs"
    strategies = [s for s in strategies if s in set(runs.strategy)]
    seeds = complete_seeds(runs, strategies)
    checkpoints = checkpoints[checkpoints.seed.isin(seeds) & checkpoints.strategy.isin(strategies)]
    runs = runs[runs.seed.isin(seeds) & runs.strategy.isin(strategies)]
    lines = [f"Seeds with every strategy complete: {len(seeds)} ({', '.join(map(str, seeds))}); "
             f"strategies: {', '.join(strategies)}.", ""]
    table = curves(checkpoints)
    pushes = sorted(table.training_pushes.unique())
    for measure, (title, _) in CURVE_MEASURES.items():
        part = table[table.measure == measure]
        if part.empty:
            continue
        lines += [f"**{title}** (mean [95 % bootstrap interval] over seeds)", "",
                  "| strategy | " + " | ".join(f"@{p}" for p in pushes) + " |", "|---|" + "---|" * len(pushes)]
        for strategy in strategies:
            rows = part[part.strategy == strategy].set_index("training_pushes")
            digits = 4 if measure.startswith(("h_", "i_")) else 3
            cells = [_cell(*rows.loc[p, ["mean", "low", "high", "n"]], digits=digits) if p in rows.index else "--"
                     for p in pushes]
            lines.append(f"| {strategy} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += ["| strategy | AULC success 10-150 | AULC AP 10-150 | KM median pushes to success >= 90 % "
              "[95 %] | KM median pushes to AP >= 0.5 [95 %] |", "|---|---|---|---|---|"]
    for strategy in strategies:
        group = runs[runs.strategy == strategy]
        last = float(group["last"].max())
        lines.append(f"| {strategy} | {_cell(*bootstrap_mean(group.aulc_success.astype(float), (0, 1)))} | "
                     f"{_cell(*bootstrap_mean(group.aulc_ap.astype(float), (0, 1)))} | "
                     f"{_km_cell(group.pushes_to_success_90.tolist(), last)} | "
                     f"{_km_cell(group.pushes_to_ap_50.tolist(), last)} |")
    lines.append("")
    frame = comparisons(checkpoints, reference, [s for s in strategies if s != reference], measures, at)
    if not frame.empty:
        lines += [f"Claimed comparisons ({len(frame)}, one Holm family): paired by seed, mean difference "
                  "[95 % bootstrap interval], sign-flip p, Holm-adjusted p", "",
                  "| comparison | measure | pushes | difference | p | Holm p | claimed |", "|---|---|---|---|---|---|---|"]
        for row in frame.itertuples():
            lines.append(f"| {row.comparison} | {row.measure} | {row.pushes} | "
                         f"{row.mean:+.3f} [{row.low:+.3f}, {row.high:+.3f}] | {row.p:.2g} | {row.p_holm:.2g} | "
                         f"{'yes' if row.claimed else 'no'} |")
        lines.append("")
    others = [s for s in strategies if s != reference]
    lines += ["Descriptive paired differences (reference minus each other strategy, same seeds; not in the "
              "claimed family, no multiplicity correction): mean [95 % bootstrap interval], sign-flip p", "",
              "| comparison | measure | pushes | difference | p |", "|---|---|---|---|---|"]
    descriptive = comparisons(checkpoints, reference, others, DESCRIPTIVE_MEASURES, at)
    for row in descriptive.itertuples():
        lines.append(f"| {row.comparison} | {row.measure} | {row.pushes} | "
                     f"{row.mean:+.4f} [{row.low:+.4f}, {row.high:+.4f}] | {row.p:.2g} |")
    for other in others:
        for measure in RUN_MEASURES:
            per_run = runs.pivot_table(index="seed", columns="strategy", values=measure)
            if {reference, other} <= set(per_run.columns):
                d = paired_difference(per_run[reference], per_run[other], n_resamples=RESAMPLES)
                lines.append(f"| {reference} - {other} | {measure} | 10-150 | "
                             f"{d.mean:+.4f} [{d.low:+.4f}, {d.high:+.4f}] | {d.p_value:.2g} |")
    lines.append("")
    final = checkpoints[(checkpoints.strategy == reference) & (checkpoints.training_pushes == max(pushes))]
    mean, low, high, n = bootstrap_mean(final.success_rate, (0, 1))
    group = runs[runs.strategy == reference]
    times = group.pushes_to_success_90.tolist()
    fit = kaplan_meier([float(group["last"].max()) if v is None or not np.isfinite(v) else v for v in times],
                       [v is not None and np.isfinite(v) for v in times])
    lines += [f"Goal lines ({reference}): success at {max(pushes)} pushes {mean:.3f} [{low:.3f}, {high:.3f}] "
              f"(target >= {SUCCESS_TARGET}, lower bound >= {SUCCESS_LOWER_TARGET}: "
              f"{'met' if mean >= SUCCESS_TARGET and low >= SUCCESS_LOWER_TARGET else 'not met'}); "
              f"KM median pushes to success >= 90 %: {fit.median} (target <= {MEDIAN_TARGET}: "
              f"{'met' if fit.median is not None and fit.median <= MEDIAN_TARGET else 'not met'}).", ""]
    wall = runs.wall_s.dropna()
    if len(wall):
        lines.append(f"Wall time per run: median {wall.median():.0f} s ({len(wall)} runs).")
    figure = plot_learning_curves(table, {m: CURVE_MEASURES[m][0] for m in FIGURE_MEASURES})
    save_figure(figure, out / "curves.png")
    table.to_csv(out / "curves.csv", index=False)
    if not frame.empty:
        frame.to_csv(out / "comparisons.csv", index=False)
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True, help="folder with runs/ from buttons_evaluation.py")
    parser.add_argument("--strategies", nargs="+",
                        default=["uncertainty_reduction", "random", "thompson_sampling", "bayes_ucb",
                                 "epsilon_greedy", "learning_progress"])
    parser.add_argument("--reference", default="uncertainty_reduction")
    parser.add_argument("--measures", nargs="+", default=["lookalike_ap_mean", "ap_mean"])
    parser.add_argument("--at", type=int, nargs="+", default=[50, 150])
    args = parser.parse_args()
    text = report(args.out, args.strategies, args.reference, args.measures, args.at)
    (args.out / "comparison.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
