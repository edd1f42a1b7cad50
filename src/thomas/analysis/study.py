"""A phase study of a sweep: transitions per configuration and metric, and whether they coincide.

This is the analysis of ``docs/research-question.md``: given a sweep's results (one table with
``config_id``, ``seed``, a step column and metric columns, as :func:`thomas.experiments.sweep.
collect_results` writes to ``results.parquet``), it

1. turns every (config, seed) into a run and every metric into a curves table;
2. runs the phase detector on each (:mod:`.phase`);
3. summarises per (config, metric): fraction of runs with a transition, onset distribution, and
   the catastrophe flags (:mod:`.catastrophe`);
4. for pairs of metrics, tests whether their transitions **coincide** within runs: the onset
   difference per seed (median, bootstrap CI, Wilcoxon signed-rank test) and the Spearman
   correlation of the onsets across seeds;
5. writes ``report.md`` with the tables and a figure per (config, metric) (:func:`write_study`).

Run it with ``thomas phase study SWEEP_FOLDER --metric A --metric B --out DIR``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import spearmanr, wilcoxon

from thomas.analysis.catastrophe import catastrophe_flags, onset_distribution
from thomas.analysis.curves import RUN_COLUMN, STEP_COLUMN, validate_curves
from thomas.analysis.phase import PhaseDetector, results_frame
from thomas.io.atomic import write_csv_atomic, write_parquet_atomic, write_text_atomic
from thomas.io.markdown import markdown_table

__all__ = ["PhaseStudy", "load_sweep_results", "sweep_curves", "rows_without_value",
           "analyse_sweep", "coincidence", "paired_lag", "write_study"]

RESULTS_FILE = "results.parquet"
"""A sweep's records in spec order (written by :mod:`thomas.experiments.sweep` when every run is recorded)."""
BOOTSTRAP_REPLICATES = 2000
MIN_PAIRS = 5
"""Seeds with a transition in both metrics needed for a coincidence test."""
STUDY_PANELS = 7
"""Runs drawn per figure of a study (plus the onset histogram)."""


@dataclass
class PhaseStudy:
    """Everything :func:`analyse_sweep` computed.

    Attributes
    ----------
    runs : DataFrame
        One row per (config, seed, metric): the :class:`~thomas.analysis.phase.RunPhase` fields.
    summary : DataFrame
        One row per (config, metric): runs, transitions, onset median, CI and quartiles.
    flags : DataFrame
        One row per (config, metric, flag).
    coincidence : DataFrame
        One row per (config, metric pair).
    curves : dict
        ``(config_id, metric) -> curves table`` (for figures).
    results : dict
        ``(config_id, metric) -> list of RunPhase``.
    """

    runs: pd.DataFrame
    summary: pd.DataFrame
    flags: pd.DataFrame
    coincidence: pd.DataFrame
    curves: dict = field(default_factory=dict)
    results: dict = field(default_factory=dict)


def load_sweep_results(source) -> pd.DataFrame:
    """A sweep's results: a DataFrame, a ``.parquet``/``.csv`` file, or a sweep folder."""
    if isinstance(source, pd.DataFrame):
        return source
    path = Path(source)
    if path.is_dir():
        path = path / RESULTS_FILE
    if path.suffix == ".csv":
        return pd.read_csv(path)
    return pd.read_parquet(path)


def sweep_curves(results: pd.DataFrame, *, metric: str, step: str = STEP_COLUMN,
                 config_id: str | None = None) -> pd.DataFrame:
    """One config's runs as a curves table (``run`` = ``"seed-<seed>"``, ``step``, ``value``).

    Parameters
    ----------
    results : DataFrame
        Sweep results with ``config_id``, ``seed``, ``step`` and ``metric`` columns.
    metric, step : str
    config_id : str, optional
        Keep only this config (default: all rows; then runs are ``"<config_id>/seed-<seed>"``).

    Rows where ``metric`` is NaN are steps at which it was not measured (e.g. checkpoint measures
    of ``buttons_curve``, recorded every ``checkpoint_every`` pushes) and are left out (counted by
    :func:`rows_without_value`); a run without any value of ``metric`` is an error, and so are
    infinite values.
    """
    missing = [c for c in ("seed", step, metric) if c not in results.columns]
    if missing:
        raise ValueError(f"sweep results lack column(s) {', '.join(missing)}")
    rows = results if config_id is None else results[results["config_id"] == config_id]
    measured = ~pd.isna(rows[metric])
    empty = sorted(set(rows["seed"]) - set(rows["seed"][measured]))
    if empty:
        raise ValueError(f"metric {metric!r} has no value at all in seed {empty[0]}"
                         + ("" if config_id is None else f" of config {config_id}"))
    rows = rows[measured]
    if config_id is None and "config_id" in rows:
        names = rows["config_id"].astype(str) + "/seed-" + rows["seed"].astype(str)
    else:
        names = "seed-" + rows["seed"].astype(str)
    curves = pd.DataFrame({RUN_COLUMN: names.to_numpy(), STEP_COLUMN: rows[step].to_numpy(),
                           "value": rows[metric].to_numpy()})
    return validate_curves(curves)


def rows_without_value(results: pd.DataFrame, *, metric: str) -> int:
    """Rows of a sweep's results where ``metric`` is NaN (left out by :func:`sweep_curves`)."""
    return int(pd.isna(results[metric]).sum()) if metric in results else 0


def coincidence(first: list, second: list, *, seed=None) -> dict:
    """Do two metrics' transitions coincide within runs?

    Parameters
    ----------
    first, second : list of RunPhase
        The same runs (matched by ``run``) analysed on two metrics.
    seed : int, Generator or None
        For the bootstrap.

    Returns
    -------
    dict
        ``n_both`` (runs with a transition in both), ``median_lag`` (second - first, steps),
        ``lag_ci`` (bootstrap 95 %), ``wilcoxon_p`` (median lag = 0), ``spearman_rho`` and
        ``spearman_p`` (onsets across runs), ``n_first_only``, ``n_second_only``.
    """
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    by_run = {r.run: r for r in second}
    pairs = [(a.onset, by_run[a.run].onset) for a in first
             if a.transition and a.run in by_run and by_run[a.run].transition]
    n_first = sum(a.transition for a in first)
    n_second = sum(b.transition for b in second)
    a, b = np.array(pairs, dtype=np.float64).reshape(-1, 2).T
    statistics = paired_lag(a, b, rng)
    return {"n_both": statistics.pop("n_both"), "n_first_only": n_first - len(pairs),
            "n_second_only": n_second - len(pairs), **statistics}


def paired_lag(first, second, rng: np.random.Generator) -> dict:
    """Median of ``second - first`` over runs, with its bootstrap CI and two tests.

    Parameters
    ----------
    first, second : array_like, shape (n,)
        Times of two events in the same ``n`` runs (steps).
    rng : numpy.random.Generator
        For the bootstrap (:data:`BOOTSTRAP_REPLICATES` resamples of the runs).

    Returns
    -------
    dict
        ``n_both`` (= n), ``median_lag``, ``lag_ci`` (percentile 95 %), ``wilcoxon_p`` (two-sided
        signed-rank test of a zero median lag; 1.0 if every lag is 0), ``spearman_rho`` and
        ``spearman_p`` (association of the two times across runs); all but ``n_both`` are None
        with fewer than :data:`MIN_PAIRS` runs.
    """
    a = np.asarray(first, dtype=np.float64)
    b = np.asarray(second, dtype=np.float64)
    out = {"n_both": len(a), "median_lag": None, "lag_ci": None, "wilcoxon_p": None,
           "spearman_rho": None, "spearman_p": None}
    if len(a) < MIN_PAIRS:
        return out
    lag = b - a
    boot = np.median(rng.choice(lag, (BOOTSTRAP_REPLICATES, len(lag))), axis=1)
    rho, p_rho = spearmanr(a, b)
    out.update(median_lag=float(np.median(lag)),
               lag_ci=[float(np.percentile(boot, 2.5)), float(np.percentile(boot, 97.5))],
               wilcoxon_p=float(wilcoxon(lag).pvalue) if np.any(lag != 0) else 1.0,
               spearman_rho=float(rho), spearman_p=float(p_rho))
    return out


def analyse_sweep(
    source,
    *,
    metrics: list[str],
    step: str = STEP_COLUMN,
    detector: PhaseDetector | None = None,
    flags: bool = True,
    seed=0,
) -> PhaseStudy:
    """Phase study of a sweep (see the module docstring).

    Parameters
    ----------
    source : DataFrame or path
        Sweep results or a sweep folder.
    metrics : list of str
        Metric columns to analyse (each a learning curve per run).
    step : str
        Time column.
    detector : PhaseDetector, optional
    flags : bool
        Also compute the catastrophe flags (early-warning surrogates take a few seconds per
        config and metric).
    seed : int
    """
    results_table = load_sweep_results(source)
    if "config_id" not in results_table:
        results_table = results_table.assign(config_id="all")
    detector = detector or PhaseDetector()
    rng = np.random.default_rng(seed)
    run_rows, summary_rows, flag_rows, pair_rows = [], [], [], []
    curves_by, results_by = {}, {}
    for config, rows in results_table.groupby("config_id", sort=False):
        config_columns = {c: rows[c].iloc[0] for c in rows.columns if c.startswith("config.")}
        for metric in metrics:
            curves = sweep_curves(rows, metric=metric, step=step, config_id=config)
            found = detector.detect(curves, validated=True)
            curves_by[(config, metric)] = curves
            results_by[(config, metric)] = found
            frame = results_frame(found).assign(config_id=config, metric=metric)
            run_rows.append(frame)
            distribution = onset_distribution(found, seed=rng)
            distribution.pop("onsets")
            summary_rows.append({"config_id": config, **config_columns, "metric": metric,
                                 **distribution,
                                 "rows_without_value": rows_without_value(rows, metric=metric)})
            if flags:
                for flag in catastrophe_flags(curves, found, seed=rng):
                    flag_rows.append({"config_id": config, "metric": metric, **flag.as_dict()})
        for first, second in itertools.combinations(metrics, 2):
            pair = coincidence(results_by[(config, first)], results_by[(config, second)], seed=rng)
            pair_rows.append({"config_id": config, "first": first, "second": second, **pair})
    return PhaseStudy(runs=pd.concat(run_rows, ignore_index=True), summary=pd.DataFrame(summary_rows),
                      flags=pd.DataFrame(flag_rows), coincidence=pd.DataFrame(pair_rows),
                      curves=curves_by, results=results_by)


def write_study(study: PhaseStudy, out: str | PathLike, *, title: str = "Phase study") -> Path:
    """Write ``report.md``, ``runs.parquet``, ``summary.csv``, ``flags.csv``, ``coincidence.csv``
    and one figure per (config, metric) under ``out``; returns the report's path."""
    from thomas.analysis.figures import plot_phase_runs

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_parquet_atomic(study.runs.astype({"ci_low": float, "ci_high": float}), out / "runs.parquet")
    for name, frame in (("summary", study.summary), ("flags", study.flags),
                        ("coincidence", study.coincidence)):
        write_csv_atomic(frame, out / f"{name}.csv")
    lines = [f"# {title}", "", "## Transitions per configuration and metric", "",
             markdown_table(study.summary, ["config_id", *[c for c in study.summary
                                                           if c.startswith("config.")],
                                             "metric", "n_runs", "n_transitions", "fraction",
                                             "median", "median_ci", "quartiles"]), ""]
    if len(study.coincidence):
        lines += ["## Do the transitions coincide?", "",
                  "Lag = onset(second) - onset(first) within a run (steps); Wilcoxon tests a "
                  "zero median lag, Spearman the association of onsets across runs.", "",
                  markdown_table(study.coincidence), ""]
    if len(study.flags):
        lines += ["## Catastrophe flags (Gilmore 1981)", "",
                  markdown_table(study.flags, ["config_id", "metric", "flag", "tested",
                                               "statistic", "value", "p_value", "evidence",
                                               "note"]), ""]
    lines += ["## Figures", ""]
    for index, ((config, metric), curves) in enumerate(study.curves.items()):
        name = f"phase-{index:02d}-{config}-{metric}.png".replace("/", "_")
        plot_phase_runs(curves, study.results[(config, metric)], out / name,
                        max_panels=STUDY_PANELS)
        lines += [f"![{config} {metric}]({name})", ""]
    report = out / "report.md"
    write_text_atomic("\n".join(lines), report)
    return report

