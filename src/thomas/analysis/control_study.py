"""Gilmore's catastrophe flags from a manipulated control parameter: the control study.

:mod:`thomas.analysis.catastrophe` tests the flags that learning curves allow (sudden jumps,
modality, anomalous variance, the autocorrelation proxy of critical slowing down) and marks the
other three untestable. With a control parameter that is swept up and down and perturbed
(the self-detection experiments of :mod:`thomas.experiments.perturbation`) they become testable:

=================================  ==========================================================
flag                               statistic here (per run, then across runs)
=================================  ==========================================================
hysteresis                         :func:`loop_area`: mean of (down branch - up branch) of a
                                   response over a grid of the control; Wilcoxon signed-rank
divergence                         the loop areas across levels of the splitting factor
                                   (Kruskal-Wallis), and the decision threshold per level
divergence of linear response      susceptibility ``chi = (response before - response moved) / q0``
                                   per run; paired one-sided Wilcoxon of ``chi`` at the level
                                   nearest the threshold against the next level up; Spearman
critical slowing down              :func:`half_recovery_time` after a perturbation ends, Spearman
                                   against the control; the decision's :func:`settle_time`
inaccessibility                    dip test across runs at the control value where half of the
                                   runs are detected
anomalous variance                 :func:`thomas.analysis.early_warning.early_warning` of each
                                   run's response up to its own decision switch, Fisher-combined
sudden jumps, modality             :func:`thomas.analysis.catastrophe.catastrophe_flags` on the
                                   up branch indexed by the control
=================================  ==========================================================

Computing, drawing and writing are three functions: :func:`analyse_control_study` applies all of
them to the three sweeps of the registered experiment (``docs/research-question.md``) and returns
a :class:`ControlStudy` whose ``flags`` table is ``docs/study/selfdetect-control/flags.csv``;
:func:`thomas.analysis.figures.plot_control_study` draws its figures; :func:`write_control_study` writes the tables, the
figures and ``report.md``. From the command line::

    thomas phase control-study runs/perturbation/sweep runs/perturbation/move \\
        runs/perturbation/delay --out docs/study/selfdetect-control
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import chi2, kruskal, spearmanr, wilcoxon

from thomas.analysis.control_response import (fall_time, half_recovery_time, loop_area,
                                               settle_time, switch_index)
from thomas.io.atomic import save_figure, write_csv_atomic, write_text_atomic
from thomas.io.markdown import markdown_table

__all__ = [
    "MoveProtocol",
    "memory_label",
    "ControlStudy",
    "analyse_control_study",
    "control_study_report",
    "write_control_study",
]

ALPHA = 0.05
"""Level of every test of the study."""
MEASURES = ("mi_bits", "log10p", "detected")
"""Responses analysed as curves (the windowed or cumulative detector's)."""
CSD_MIN_COUPLING = 0.3
"""Recovery times are compared over couplings at least this large (registered)."""
N_BOOTSTRAP = 99
"""Parametric-bootstrap replicates of the matched smooth control (registered)."""
TABLES = ("flags", "loops", "switches", "recovery", "delay", "phase", "controls")
"""The tables of a :class:`ControlStudy`, each written as ``<name>.csv``."""


@dataclass(frozen=True)
class MoveProtocol:
    """When the perturbation of a move run starts and ends (the ``selfdetect_move`` config).

    Attributes
    ----------
    t0_s, t1_s : float
        The perturbation lasts ``[t0_s, t1_s)``, seconds.
    duration_s : float
        Length of a run, seconds.
    window_s : float
        Memory of the windowed detector, seconds (also the label of runs that did not set it).
    """

    t0_s: float
    t1_s: float
    duration_s: float
    window_s: float

    @classmethod
    def from_config(cls, config: Mapping) -> MoveProtocol:
        """The protocol of an experiment config (extra keys are ignored)."""
        return cls(**{name: float(config[name]) for name in ("t0_s", "t1_s", "duration_s",
                                                                "window_s")})


def memory_label(table: pd.DataFrame, default_window_s: float) -> pd.Series:
    """``"W=40"``-style labels of a collected sweep's memory (``"cumulative"`` for that one).

    Parameters
    ----------
    table : DataFrame
        A collected sweep, with ``config.memory`` and ``config.window_s`` where they were set.
    default_window_s : float
        The window of the runs that did not set ``window_s``, seconds.
    """
    index = table.index
    memory = table["config.memory"] if "config.memory" in table else pd.Series(None, index=index)
    window = (table["config.window_s"] if "config.window_s" in table
              else pd.Series(np.nan, index=index))
    window = window.astype(float).fillna(float(default_window_s))
    labels = "W=" + window.map(lambda w: f"{w:g}")
    return labels.where(memory.astype(object).ne("cumulative"), "cumulative")


# ---------------------------------------------------------------------------- the study


@dataclass
class ControlStudy:
    """Everything :func:`analyse_control_study` computed.

    Attributes
    ----------
    flags : DataFrame
        One row per (flag, experiment, memory, measure, statistic): ``value``, ``p_value``,
        ``n``, ``evidence`` (p <= 0.05, or None when descriptive), ``predicted`` (registered
        outcome), ``as_predicted``, ``note``.
    loops : DataFrame
        Per sweep run: ``memory, seed, measure, x, area``.
    switches : DataFrame
        Per sweep run: ``memory, seed, q_up, q_down`` (control at the decision switches, in
        ``q_window``), ``q_up_protocol``.
    recovery : DataFrame
        Per move run: ``memory, coupling, seed, tau_off_s, tau_on_s, half_recovery_s, fall_s,
        mi_before, mi_moved, chi``.
    delay : DataFrame
        Per delay-change run: the same columns.
    phase : DataFrame
        PhaseDetector results per (experiment, memory, measure, coupling, run).
    controls : DataFrame
        Matched smooth controls: false-positive rates.
    curves : dict of str to DataFrame
        The medians drawn in the figures.
    protocol : MoveProtocol
        The move runs' protocol the study was computed with.
    """

    flags: pd.DataFrame
    loops: pd.DataFrame
    switches: pd.DataFrame
    recovery: pd.DataFrame
    delay: pd.DataFrame
    phase: pd.DataFrame
    controls: pd.DataFrame
    curves: dict
    protocol: MoveProtocol

    @property
    def window_label(self) -> str:
        """The memory label of the move runs with the protocol's window (``"W=40"``)."""
        return f"W={self.protocol.window_s:g}"


def _wilcoxon(values, alternative="two-sided") -> tuple[float | None, int]:
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if values.size < 5 or np.all(values == 0):
        return None, int(values.size)
    return float(wilcoxon(values, alternative=alternative).pvalue), int(values.size)


def _spearman(x, y) -> tuple[float | None, float | None]:
    """Spearman's rho and its two-sided p-value; (None, None) if undefined (n < 5, constant)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if x.size < 5 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return None, None
    result = spearmanr(x, y)
    return float(result.statistic), float(result.pvalue)


def _fisher(p_values) -> float | None:
    p = np.asarray([x for x in p_values if x is not None and np.isfinite(x)], dtype=float)
    if p.size == 0:
        return None
    return float(chi2.sf(-2.0 * np.log(p).sum(), 2 * p.size))


def _row(flag, experiment, memory, measure, statistic, value, p_value, n, predicted,
         present_predicted, note="", descriptive=False, primary=False):
    tested = not descriptive and p_value is not None
    evidence = bool(p_value <= ALPHA) if tested else None
    as_predicted = None if evidence is None or present_predicted is None else (
        evidence == present_predicted)
    return {"flag": flag, "primary": bool(primary), "tested": tested, "experiment": experiment,
            "memory": memory, "measure": measure, "statistic": statistic,
            "value": None if value is None else float(value), "p_value": p_value, "n": n,
            "evidence": evidence, "predicted": predicted, "as_predicted": as_predicted,
            "note": note}


def _up_curves(sweep: pd.DataFrame, memory: str) -> pd.DataFrame:
    up = sweep[(sweep["memory"] == memory) & (sweep["branch"] == "up")]
    return up.assign(run=up["seed"].astype(str), step=up["q"].round(6))


def analyse_control_study(sweep: pd.DataFrame, move: pd.DataFrame, delay: pd.DataFrame, *,
                          protocol: MoveProtocol, seed: int = 0) -> ControlStudy:
    """All registered statistics of the self-detection control-parameter experiment.

    Parameters
    ----------
    sweep, move, delay : DataFrame
        :func:`thomas.experiments.sweep.collect_results` of the ``selfdetect_coupling_sweep``
        sweep and of the two ``selfdetect_move`` sweeps (move, delay change).
    protocol : MoveProtocol
        When the move runs' perturbation starts and ends, and their default window.
    seed : int
        Seeds the dip-test jitter, surrogates and bootstrap.

    Returns
    -------
    ControlStudy
    """
    rng = np.random.default_rng(seed)
    sweep, move, delay = (table.assign(memory=memory_label(table, protocol.window_s))
                          for table in (sweep, move, delay))
    present = set(sweep["memory"])
    windowed = sorted((m for m in present if m.startswith("W=")), key=lambda m: float(m[2:]))
    memories = windowed + (["cumulative"] if "cumulative" in present else [])
    loops, switches = _loops_and_switches(sweep)
    rows: list[dict] = []
    phase_rows: list[pd.DataFrame] = []
    for memory in memories:
        rows += _sweep_flags(sweep, loops, memory, rng, phase_rows)
    rows += _ratchet(sweep)
    q_star = {m: float(np.nanmedian(switches[switches["memory"] == m]["q_up"])) for m in memories}
    rows += _divergence(loops, switches, windowed, q_star)
    recovery = _recovery_table(move, protocol)
    delay_table = _recovery_table(delay, protocol)
    label = f"W={protocol.window_s:g}"
    rows += _move_flags(recovery, q_star, label, protocol.window_s)
    phase_rows += _fall_segment_phase(move, recovery, protocol, rng)
    phase = pd.concat(phase_rows, ignore_index=True) if phase_rows else pd.DataFrame()
    controls = _matched_controls(sweep, move, recovery, phase, memories, label, protocol, rng)
    rows += _delay_flags(delay_table)
    curves = {
        "sweep": sweep.groupby(["memory", "branch", "q"], sort=True)[
            ["q_window", "mi_bits", "log10p", "detected", "decision"]].median().reset_index(),
        "move": move.groupby(["memory", "config.coupling", "t_s"], sort=True)[
            ["q_window", "mi_bits", "detected", "decision"]].mean().reset_index(),
        "delay": delay.groupby(["memory", "config.coupling", "t_s"], sort=True)[
            ["mi_bits", "detected", "decision"]].mean().reset_index(),
    }
    return ControlStudy(flags=pd.DataFrame(rows), loops=loops, switches=switches,
                        recovery=recovery, delay=delay_table, phase=phase, controls=controls,
                        curves=curves, protocol=protocol)


def _loops_and_switches(sweep: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Experiment A per run: the loop area of every response, the decision switches."""
    loop_rows, switch_rows = [], []
    for (memory, run_seed), run in sweep.groupby(["memory", "seed"], sort=True):
        run = run.sort_values("t_s")
        up, down = run[run["branch"] == "up"], run[run["branch"] == "down"]
        for measure in ("mi_bits", "log10p", "detected", "decision"):
            for x in ("q_window", "q"):
                loop_rows.append({"memory": memory, "seed": run_seed, "measure": measure,
                                  "x": x, "area": loop_area(up[x], up[measure], down[x],
                                                            down[measure])})
        lead_up = run[run["branch"].isin(["lead", "up"])]
        i_up = switch_index(lead_up["decision"])
        down_tail = run[run["branch"].isin(["down", "tail"])]
        i_down = switch_index(1.0 - down_tail["decision"].to_numpy())
        switch_rows.append({
            "memory": memory, "seed": run_seed,
            "q_up": float(lead_up["q_window"].iloc[i_up]) if i_up is not None else np.nan,
            "q_up_protocol": float(lead_up["q"].iloc[i_up]) if i_up is not None else np.nan,
            "i_up": i_up if i_up is not None else -1,
            "q_down": float(down_tail["q_window"].iloc[i_down]) if i_down is not None else np.nan})
    return pd.DataFrame(loop_rows), pd.DataFrame(switch_rows)


def _sweep_flags(sweep, loops, memory, rng, phase_rows) -> list[dict]:
    """Experiment A, one memory: sudden jumps and modality on the up branch, inaccessibility,
    anomalous variance and slowing before each run's switch, hysteresis. Appends the
    PhaseDetector results to ``phase_rows``."""
    rows = _up_branch_flags(sweep, memory, rng, phase_rows)
    rows.append(_inaccessibility(sweep, memory, rng))
    rows += _before_switch_warnings(sweep, memory, rng)
    rows += _hysteresis(loops, memory)
    return rows


def _up_branch_flags(sweep, memory, rng, phase_rows) -> list[dict]:
    """Sudden jumps, modality and the curve proxies: the learning-curve analysis on the up
    branch, indexed by the control."""
    from thomas.analysis.catastrophe import catastrophe_flags
    from thomas.analysis.phase import PhaseDetector, results_frame

    rows = []
    curves_by = _up_curves(sweep, memory)
    for measure in MEASURES:
        detector = PhaseDetector(seed=int(rng.integers(2**31)))
        results = detector.detect(curves_by[["run", "step", measure]], metric=measure)
        phase_rows.append(results_frame(results).assign(experiment="A", memory=memory,
                                                        measure=measure, coupling=np.nan))
        flags = {f.flag: f for f in catastrophe_flags(curves_by[["run", "step", measure]],
                                                      results, metric=measure,
                                                      seed=int(rng.integers(2**31)))}
        predicted = {"mi_bits": ("absent", False), "log10p": ("possible (floor)", None),
                     "detected": ("present (threshold)", True)}[measure]
        jump = flags["sudden jumps"]
        rows.append(_row("sudden jumps", "A", memory, measure,
                         "runs with a PhaseDetector transition on the up branch vs q; "
                         "binomial vs 5 %", jump.value, jump.p_value, len(results),
                         predicted[0], predicted[1], jump.note, primary=measure == "mi_bits"))
        modality = flags["modality"]
        mod_predicted = ("absent", False) if measure != "detected" else (
            "present (0/1 values)", True)
        rows.append(_row("modality", "A", memory, measure, modality.statistic,
                         modality.value, modality.p_value, len(results),
                         mod_predicted[0] if measure != "log10p" else "-",
                         mod_predicted[1] if measure != "log10p" else None, modality.note,
                         descriptive=not modality.tested, primary=measure == "mi_bits"))
        for name in ("anomalous variance", "critical slowing down"):
            flag = flags[name]
            if flag.tested:  # only where PhaseDetector found onsets with a long prefix
                rows.append(_row(name, "A", memory, measure,
                                 flag.statistic + " (before PhaseDetector onsets)",
                                 flag.value, flag.p_value, None, "-", None, flag.note))
    return rows


def _inaccessibility(sweep, memory, rng) -> dict:
    """Dip test across runs at the control value where half of the runs are detected."""
    from thomas.analysis.bimodality import bimodality_by_step

    curves_by = _up_curves(sweep, memory)
    wide = curves_by.pivot_table(index="step", columns="run", values="detected")
    half = wide.mean(axis=1)
    reached = half.index[half.to_numpy() >= 0.5]
    if not len(reached):
        return _row("inaccessibility", "A", memory, "mi_bits", "dip test at half detected", None,
                    None, 0, "absent", False, "fewer than half of the runs are ever detected",
                    descriptive=True)
    q_half = float(reached[0])
    dip = bimodality_by_step(curves_by[["run", "step", "mi_bits"]], metric="mi_bits",
                             steps=[q_half], seed=int(rng.integers(2**31)))
    return _row("inaccessibility", "A", memory, "mi_bits",
                f"dip test across runs at q = {q_half:.3f} (half detected)",
                dip["dip"].iloc[0], float(dip["p_value"].iloc[0]), int(dip["n_runs"].iloc[0]),
                "absent", False, primary=True)


def _before_switch_warnings(sweep, memory, rng) -> list[dict]:
    """Anomalous variance and the slowing-down proxy of each run's MI before its own decision
    switch, Fisher-combined over runs."""
    from thomas.analysis.early_warning import MIN_SERIES, early_warning

    warnings = []
    for _, run in sweep[sweep["memory"] == memory].groupby("seed"):
        run = run.sort_values("t_s")
        lead_up = run[run["branch"].isin(["lead", "up"])]
        end = switch_index(lead_up["decision"])
        if end is None or end < MIN_SERIES:
            continue
        warning = early_warning(lead_up["mi_bits"].to_numpy()[:end], seed=int(rng.integers(2**31)))
        warnings.append(warning.as_dict())
    warnings = pd.DataFrame(warnings)
    rows = []
    for name, column, present in (("anomalous variance", "variance", True),
                                  ("critical slowing down", "autocorrelation", False)):
        if len(warnings):
            rows.append(_row(name, "A", memory, "mi_bits",
                             f"Kendall tau of rolling {column} of mi_bits before the run's "
                             "decision switch (median); AR(1) surrogates, Fisher-combined",
                             float(warnings[f"{column}_tau"].median()),
                             _fisher(warnings[f"{column}_p"]), len(warnings),
                             "present" if present else "absent (proxy)", present,
                             primary=present))
        else:
            rows.append(_row(name, "A", memory, "mi_bits", f"rolling {column}", None, None,
                             0, "present" if present else "absent (proxy)", present,
                             f"no run has >= {MIN_SERIES} steps before its switch",
                             descriptive=True))
    return rows


def _hysteresis(loops, memory) -> list[dict]:
    """The loop areas of one memory, Wilcoxon over runs."""
    rows = []
    for measure, x in (("mi_bits", "q_window"), ("detected", "q_window"), ("mi_bits", "q"),
                       ("decision", "q")):
        if memory == "cumulative" and x == "q_window":
            continue  # its memory's q never returns: the branches do not overlap
        areas = loops[(loops["memory"] == memory) & (loops["measure"] == measure)
                      & (loops["x"] == x)]["area"]
        p, n = _wilcoxon(areas)
        if memory == "cumulative":
            expected = ("present (memory / absorbing stream)", True)
        elif x == "q_window":
            expected = ("absent (lag-corrected)", False)
        elif measure == "mi_bits":
            expected = ("present (window lag)", True)
        else:
            expected = ("-", None)
        rows.append(_row("hysteresis", "A", memory, measure,
                         f"loop area (down - up) vs {x}, median over runs; Wilcoxon",
                         float(np.nanmedian(areas)) if len(areas) else None, p, n,
                         expected[0], expected[1], primary=(measure, x) == ("mi_bits", "q_window")))
    return rows


def _ratchet(sweep) -> list[dict]:
    """The stream's ratchet: declared self on the way up and still self at the end (q = 0)."""
    cumulative = sweep[sweep["memory"] == "cumulative"]
    if not len(cumulative):
        return []
    last = cumulative.sort_values("t_s").groupby("seed").tail(1)
    declared = cumulative.groupby("seed")["decision"].max()
    kept = float(last.set_index("seed")["decision"].loc[declared.index[declared > 0]].mean()) \
        if (declared > 0).any() else float("nan")
    return [_row("hysteresis", "A", "cumulative", "decision",
                 "fraction of runs declared self on the way up that are still self at "
                 "q = 0 at the end", kept, None, int((declared > 0).sum()),
                 "present (1.0: absorbing)", None, descriptive=True)]


def _divergence(loops, switches, windowed, q_star) -> list[dict]:
    """The loop areas across the splitting factor W, and the switch threshold against W."""
    rows = []
    groups = [loops[(loops["memory"] == m) & (loops["measure"] == "mi_bits")
                    & (loops["x"] == "q_window")]["area"].dropna().to_numpy() for m in windowed]
    if len(groups) >= 2 and all(len(g) >= 2 for g in groups):
        test = kruskal(*groups)
        rows.append(_row("divergence", "A", ",".join(windowed), "mi_bits",
                         "Kruskal-Wallis of the lag-corrected loop area across W (H statistic)",
                         float(test.statistic), float(test.pvalue),
                         int(sum(len(g) for g in groups)), "absent", False, primary=True, note=
                         "median area per W: " + ", ".join(f"{m} {np.median(g):.4f}"
                                                           for m, g in zip(windowed, groups))))
    w_values = [float(m[2:]) for m in windowed for _ in range(int((switches["memory"] == m).sum()))]
    q_values = np.concatenate([switches[switches["memory"] == m]["q_up"].to_numpy()
                               for m in windowed]) if windowed else np.array([])
    ok = np.isfinite(q_values)
    if ok.sum() >= 5:
        rho, p = _spearman(np.asarray(w_values)[ok], q_values[ok])
        rows.append(_row("divergence", "A", ",".join(windowed), "decision",
                         "Spearman of the up-switch q_window vs W (threshold falls with W)",
                         rho, p, int(ok.sum()), "threshold falls with W", None,
                         "median q* per memory: " + ", ".join(f"{m} {v:.3f}"
                                                              for m, v in q_star.items()),
                         descriptive=True))
    return rows


def _move_flags(recovery, q_star, label, window_s) -> list[dict]:
    """Experiment B (a move of the probe): linear response, slowing down, the fall, the time to
    let go of a decision."""
    rows = []
    b = recovery[recovery["memory"] == label]
    levels = sorted(c for c in b["coupling"].unique() if c > 0)
    # divergence of linear response: chi at the level nearest q* vs the next level up
    if label in q_star and np.isfinite(q_star[label]) and levels:
        nearest = min(levels, key=lambda c: abs(c - q_star[label]))
        above = [c for c in levels if c > nearest]
        if above:
            chi_near = b[b["coupling"] == nearest].set_index("seed")["chi"]
            chi_next = b[b["coupling"] == above[0]].set_index("seed")["chi"]
            paired = (chi_near - chi_next).dropna()
            p, n = _wilcoxon(paired, alternative="greater")
            rows.append(_row("divergence of linear response", "B", label, "mi_bits",
                             f"chi(q0={nearest:g}, nearest q*={q_star[label]:.3f}) - "
                             f"chi(q0={above[0]:g}), median; paired one-sided Wilcoxon",
                             float(paired.median()), p, n, "absent", False, primary=True))
        ok = b["coupling"].isin(levels) & np.isfinite(b["chi"])
        rho, p = _spearman(b.loc[ok, "coupling"], b.loc[ok, "chi"])
        rows.append(_row("divergence of linear response", "B", label, "mi_bits",
                         "Spearman of chi vs q0 (chi rises with q0)", rho, p,
                         int(ok.sum()), "chi rises with q0", None,
                         "median chi per q0: " + ", ".join(
                             f"{c:g} {b[b['coupling'] == c]['chi'].median():.3f}" for c in levels),
                         descriptive=True))
    # critical slowing down: recovery of the evidence after the marker returns
    ok = (b["coupling"] >= CSD_MIN_COUPLING) & np.isfinite(b["half_recovery_s"])
    if ok.sum() >= 5:
        rho, p = _spearman(b.loc[ok, "coupling"], b.loc[ok, "half_recovery_s"])
        rows.append(_row("critical slowing down", "B", label, "mi_bits",
                         "Spearman of the half-recovery time after t1 vs q0 (q0 >= 0.3); "
                         "slowing near q* would make it negative", rho, p,
                         int(ok.sum()), "absent", False, primary=True, note=
                         "median s per q0: " + ", ".join(
                             f"{c:g} {b[b['coupling'] == c]['half_recovery_s'].median():.0f}"
                             for c in levels if c >= CSD_MIN_COUPLING)))
    on = b[b["coupling"].isin(levels)]
    if len(on):
        never = on.groupby("coupling")["tau_on_s"].apply(lambda s: float(s.isna().mean()))
        median_on = on.groupby("coupling")["tau_on_s"].median()
        ok = np.isfinite(on["tau_on_s"])
        rho, p = _spearman(on.loc[ok, "coupling"], on.loc[ok, "tau_on_s"])
        rows.append(_row("critical slowing down", "B", label, "decision",
                         "Spearman of the decision's return time after t1 vs q0 (censored runs "
                         "left out)", rho, p, int(ok.sum()),
                         "slower as q0 falls to q* (thresholding)", None,
                         "median s / fraction never, per q0: " + ", ".join(
                             f"{c:g} {median_on[c]:.0f}/{never[c]:.2f}" for c in never.index),
                         descriptive=True))
    # the move itself: how abrupt, how fast
    strong = b[b["coupling"] == 1.0]
    if len(strong):
        falls = strong["fall_s"].dropna()
        rows.append(_row("sudden jumps", "B", label, "mi_bits",
                         "10-90 % fall time of the windowed MI after the move at q0 = 1, median "
                         "/ W", float(falls.median() / window_s) if len(falls) else None, None,
                         int(len(falls)), "0.5-1.0 W", None,
                         f"IQR {falls.quantile(0.25):.0f}-{falls.quantile(0.75):.0f} s; "
                         "the truth flips within one frame", descriptive=True))
    for memory, part in recovery.groupby("memory"):
        detected_before = part[part["coupling"] > 0]
        if not len(detected_before):
            continue
        off = detected_before.groupby("coupling")["tau_off_s"]
        rows.append(_row("divergence of linear response", "B", memory, "decision",
                         "time from the move until the decision is 'not self' for good "
                         "(median s / fraction never, per q0)", None, None,
                         int(len(detected_before)), "W (1 - q*/q0) windowed; never cumulative",
                         None, ", ".join(f"{c:g} {s.median():.0f}/{s.isna().mean():.2f}"
                                         for c, s in off), descriptive=True))
    return rows


def _fall_segment_phase(move, recovery, protocol, rng) -> list[pd.DataFrame]:
    """PhaseDetector on the fall segment of every move run, a window before the move until its
    end (q0 = 0 is the matched control)."""
    from thomas.analysis.phase import PhaseDetector, results_frame

    frames = []
    for memory in sorted(recovery["memory"].unique()):
        part = move[move["memory"] == memory]
        segment = part[(part["t_s"] >= protocol.t0_s - protocol.window_s)
                       & (part["t_s"] < protocol.t1_s)]
        for coupling, chunk in segment.groupby("config.coupling"):
            curves = chunk.assign(run=chunk["seed"].astype(str), step=chunk["t_s"].round(3))
            for measure in ("mi_bits", "log10p"):
                results = PhaseDetector(seed=int(rng.integers(2**31))).detect(
                    curves[["run", "step", measure]], metric=measure)
                frames.append(results_frame(results).assign(
                    experiment="B", memory=memory, measure=measure, coupling=float(coupling)))
    return frames


def _matched_controls(sweep, move, recovery, phase, memories, label, protocol, rng) -> pd.DataFrame:
    """False-positive rates of the matched smooth controls (no change at all in the truth)."""
    from thomas.analysis.phase import PhaseDetector, results_frame

    rows = []
    control = move[(move["memory"] == label) & (move["config.coupling"] == 0.0)]
    if len(control):
        rows.append({"control": f"B, q0 = 0 (never ours), W = {protocol.window_s:g} s",
                     "quantity": "windows detected (decision false-positive rate)",
                     "rate": float(control["detected"].mean()),
                     "n": int(len(control)), "note": "overlapping windows of 30 runs"})
    for memory in sorted(recovery["memory"].unique()):
        for measure in ("mi_bits", "log10p"):
            part = phase[(phase["experiment"] == "B") & (phase["memory"] == memory)
                         & (phase["measure"] == measure) & (phase["coupling"] == 0.0)]
            if len(part):
                rows.append({"control": f"B, q0 = 0, {memory}, t in "
                                        f"[{protocol.t0_s - protocol.window_s:g}, "
                                        f"{protocol.t1_s:g}) s",
                             "quantity": f"PhaseDetector transitions in {measure}",
                             "rate": float(part["transition"].mean()), "n": int(len(part)),
                             "note": "no change at all in the truth"})
    stream_control = move[(move["memory"] == "cumulative") & (move["config.coupling"] == 0.0)]
    if len(stream_control):
        ever = stream_control.groupby("seed")["decision"].max()
        rows.append({"control": "B, q0 = 0, cumulative", "quantity":
                     "runs ever declared self by the stream (bound: alpha = 0.05)",
                     "rate": float(ever.mean()), "n": int(len(ever)), "note": ""})
    for memory in memories:
        curves_by = _up_curves(sweep, memory)
        boot = PhaseDetector(n_bootstrap=N_BOOTSTRAP, seed=int(rng.integers(2**31))).detect(
            curves_by[["run", "step", "mi_bits"]], metric="mi_bits")
        frame = results_frame(boot)
        rows.append({"control": f"A up branch, {memory}",
                     "quantity": f"mi_bits transitions with the parametric bootstrap "
                                 f"(B = {N_BOOTSTRAP}, matched smooth null) at 0.05",
                     "rate": float(frame["transition"].mean()), "n": int(len(frame)),
                     "note": "p_smooth <= 0.05: "
                             f"{float((frame['p_smooth'] <= ALPHA).mean()):.2f}"})
    return pd.DataFrame(rows)


def _delay_flags(delay_table) -> list[dict]:
    """The delay change: how often a decision let go of 'self' while our delay was changed."""
    rows = []
    for memory, part in delay_table.groupby("memory"):
        for coupling, chunk in part.groupby("coupling"):
            flipped = chunk["flipped_during"].mean()
            rows.append(_row("divergence of linear response", "B-delay", memory, "decision",
                             f"delay 0.3 -> 0.9 s at q0 = {coupling:g}: fraction of runs whose "
                             "decision left 'self' during the change", float(flipped), None,
                             int(len(chunk)), "0 at q0 = 1", None,
                             f"MI before {chunk['mi_before'].median():.3f}, during "
                             f"{chunk['mi_moved'].median():.3f} bits (medians)",
                             descriptive=True))
    return rows


def _recovery_table(move: pd.DataFrame, protocol: MoveProtocol) -> pd.DataFrame:
    """Per run of a ``selfdetect_move`` sweep: flip times, recovery, fall, susceptibility."""
    t0, t1 = protocol.t0_s, protocol.t1_s
    end = protocol.duration_s + 1.0
    half = protocol.window_s / 2
    rows = []
    for (memory, coupling, run_seed), run in move.groupby(["memory", "config.coupling", "seed"]):
        run = run.sort_values("t_s")
        t, mi, decision = (run[c].to_numpy(float) for c in ("t_s", "mi_bits", "decision"))
        before = float(mi[(t >= t0 - half) & (t < t0)].mean())
        moved = float(mi[(t >= t1 - half) & (t < t1)].mean())
        self_before = bool(decision[t < t0][-1] > 0.5)
        rows.append({
            "memory": memory, "coupling": float(coupling), "seed": int(run_seed),
            "self_before": self_before,
            "tau_off_s": settle_time(t, decision, t0, t1, False) if self_before else np.nan,
            "tau_on_s": settle_time(t, decision, t1, end, True),
            "flipped_during": bool(self_before and (decision[(t >= t0) & (t < t1)] < 0.5).any()),
            "half_recovery_s": half_recovery_time(t, mi, t1, end, moved, before),
            "fall_s": fall_time(t, mi, t0, t1, before, moved),
            "mi_before": before, "mi_moved": moved,
            "chi": (before - moved) / coupling if coupling > 0 else np.nan})
    return pd.DataFrame(rows)


def control_study_report(study: ControlStudy) -> str:
    """``report.md``: the flags, the matched controls and the recovery medians as Markdown."""
    summary = study.recovery.groupby(["memory", "coupling"]).agg(
        runs=("seed", "size"), self_before=("self_before", "mean"),
        tau_off_s=("tau_off_s", "median"), tau_on_s=("tau_on_s", "median"),
        never_on=("tau_on_s", lambda s: float(s.isna().mean())),
        half_recovery_s=("half_recovery_s", "median"), fall_s=("fall_s", "median"),
        chi=("chi", "median")).reset_index()
    return "\n".join([
        "# Self-detection: a control parameter and perturbations", "",
        "Registered in `docs/research-question.md` before running; produced by "
        "`benchmarks/perturbation_study.py` (the analysis alone: `thomas phase control-study`). "
        "Figures: `hysteresis.png`, `move.png`, `recovery.png`.", "",
        "## Flags", "", markdown_table(study.flags), "",
        "## Matched smooth controls", "", markdown_table(study.controls), "",
        "## Recovery after the move (medians per memory and q0)", "", markdown_table(summary),
        ""])


def write_control_study(study: ControlStudy, out: str | PathLike) -> dict:
    """Write the tables (``<name>.csv``, ``curves-<name>.csv``), the figures (PNG) and
    ``report.md`` into ``out`` (created).

    Returns
    -------
    dict of str to Path
        Every file written, by name.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = {}
    for name in TABLES:
        written[name] = write_csv_atomic(getattr(study, name), out / f"{name}.csv")
    for name, frame in study.curves.items():
        written[f"curves-{name}"] = write_csv_atomic(frame, out / f"curves-{name}.csv")
    from thomas.analysis.figures import plot_control_study

    for name, figure in plot_control_study(study).items():
        written[name] = save_figure(figure, out / f"{name}.png")
    written["report"] = write_text_atomic(control_study_report(study), out / "report.md")
    return written
