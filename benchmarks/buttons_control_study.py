"""The research question in the button domain: a control parameter swept up and down, perturbations.

Registered in ``docs/research-question.md`` ("Registered experiment: a control parameter and
perturbations in the button domain") before any evaluation seed was run. For each seed s and
panel family F (the splitting factor), one robot is trained for :data:`N_TRAIN` pushes of
uncertainty reduction on panel s, and then:

* **A, the sweep** (hysteresis, sudden jumps, modality, inaccessibility, anomalous variance,
  divergence): the panel is moved at the start of every block, alternately to the right and to the
  left of the place it was trained at, so that block i's panel sits at ``(-1)**i * d_i / 2`` px and
  the move into block i is ``(d_{i-1} + d_i) / 2`` px. The amplitude ``d`` is swept up
  (:data:`SWEEP_UP_PX`) and then down again, the robot's learning carried through. Each block: the
  move, a checkpoint right after it (:data:`SWEEP_EVAL` exploitation pushes, before any push
  in the new place), then :data:`SWEEP_TRAIN` training pushes.
* **B, perturbation and recovery** (divergence of linear response, critical slowing down): the
  trained robot, the panel moved once by ``d0`` px (:data:`PERTURB_PX`; 0 is the matched control
  with no change), :data:`PERTURB_TRAIN` training pushes, checkpoints before the move, right after
  it and every :data:`PERTURB_EVERY` pushes (:data:`PERTURB_EVAL` exploitation pushes each).

Run (one JSON line per seed and family, resumable), then the analysis::

    MUJOCO_GL=egl .venv/bin/python benchmarks/buttons_control_study.py run --seeds 8000-8019 \\
        --families classic,realistic --out runs/buttons-control/runs.jsonl --workers 2
    .venv/bin/python benchmarks/buttons_control_study.py analyse runs/buttons-control/runs.jsonl \\
        --out docs/study/buttons-control
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

N_TRAIN = 150
"""Training pushes before A and B (uncertainty reduction, the default strategy)."""
SWEEP_UP_PX = tuple(range(0, 80, 4))
"""Amplitudes of the up branch, pixels (20 blocks: the per-run detector's minimum)."""
SWEEP_DOWN_PX = tuple(reversed(SWEEP_UP_PX[:-1]))
"""... and of the down branch (19 blocks, back to 0)."""
SWEEP_EVAL = 5
SWEEP_TRAIN = 3
PERTURB_PX = (0, 16, 32, 48, 64)
PERTURB_TRAIN = 12
PERTURB_EVERY = 3
PERTURB_EVAL = 5
SEED_OFFSET_SWEEP = 1
SEED_OFFSET_PERTURB = 2
"""Run seeds of A and B relative to the training seed (their own candidate and env streams)."""


def sweep_positions() -> list[tuple[str, int, float, float]]:
    """(branch, amplitude d, panel position x, move size) for every block of A, in order."""
    blocks = [("up", d) for d in SWEEP_UP_PX] + [("down", d) for d in SWEEP_DOWN_PX]
    out, previous = [], 0.0
    for i, (branch, d) in enumerate(blocks):
        x = (-1) ** i * d / 2.0
        out.append((branch, d, x, abs(x - previous)))
        previous = x
    return out


def _config(**kwargs):
    from thomas.buttons import ButtonsConfig

    return ButtonsConfig(novel_panel_seeds=(), **kwargs)


def _run(config, changes=(), robot=None):
    from thomas.buttons import run_buttons
    from thomas.buttons.changes import parse_change

    return run_buttons(config, novel_panels=[], changes=tuple(parse_change(c) for c in changes),
                       robot=robot)


def run_seed(seed: int, family: str) -> dict:
    """Train one robot, then A and B (module docstring); one record."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    started = time.time()
    trained = _run(_config(seed=seed, panel_seed=seed, n_pushes=N_TRAIN, checkpoints=(N_TRAIN,),
                           n_eval_pushes=SWEEP_EVAL, panel_family=family))
    robot = trained.robot
    record = {"seed": seed, "family": family,
              "trained_success": float(trained.evaluation.success_rate.iloc[-1])}

    blocks = sweep_positions()
    changes = [f"{i * SWEEP_TRAIN}:move={x - (blocks[i - 1][2] if i else 0.0):g},0"
               for i, (_, _, x, _) in enumerate(blocks)]
    n_pushes = SWEEP_TRAIN * len(blocks)
    sweep = _run(_config(seed=seed + SEED_OFFSET_SWEEP, panel_seed=seed, n_pushes=n_pushes,
                         checkpoints=(n_pushes,), n_eval_pushes=SWEEP_EVAL, panel_family=family),
                 changes, robot=robot)
    evals = sweep.pushes.loc[sweep.pushes.phase == "eval"]
    trains = sweep.pushes.loc[sweep.pushes.phase == "train"]
    rows = []
    for i, ((branch, d, x, move), change) in enumerate(zip(blocks, sweep.summary["changes"])):
        chosen = evals.iloc[i * SWEEP_EVAL:(i + 1) * SWEEP_EVAL]
        block_train = trains.iloc[i * SWEEP_TRAIN:(i + 1) * SWEEP_TRAIN]
        rows.append({"block": i, "branch": branch, "amplitude_px": d, "position_px": x,
                     "move_px": move, "success": change["success_rate_after"],
                     "forgotten_cells": change["forgotten_cells"],
                     "noticed": change["noticed_push"] is not None,
                     "visual_p_chosen": float(chosen.visual_p_buzzer.mean()),
                     "memory_p_chosen": float(chosen.memory_p_buzzer.mean()),
                     "train_ring_rate": float(block_train.buzzer_true.mean())})
    record["sweep"] = rows

    perturb = []
    checkpoints = tuple(range(0, PERTURB_TRAIN + 1, PERTURB_EVERY))
    for d0 in PERTURB_PX:
        result = _run(_config(seed=seed + SEED_OFFSET_PERTURB, panel_seed=seed,
                              n_pushes=PERTURB_TRAIN, checkpoints=checkpoints,
                              n_eval_pushes=PERTURB_EVAL, panel_family=family),
                      [f"0:move={d0},0"], robot=robot)
        frame = result.evaluation
        change = result.summary["changes"][0]
        regular = frame.loc[frame.after_change == ""]
        perturb.append({"move_px": d0,
                        "before": float(regular.success_rate.iloc[0]),
                        "after": float(change["success_rate_after"]),
                        "pushes": [int(p) for p in regular.training_pushes.iloc[1:]],
                        "success": [float(s) for s in regular.success_rate.iloc[1:]],
                        "forgotten_cells": change["forgotten_cells"]})
    record["perturb"] = perturb
    record["seconds"] = time.time() - started
    return record


def _seeds(text: str) -> list[int]:
    seeds = []
    for part in text.split(","):
        low, _, high = part.partition("-")
        seeds.extend(range(int(low), int(high or low) + 1))
    return seeds


def run(argv) -> None:
    parser = argparse.ArgumentParser(prog="buttons_control_study.py run")
    parser.add_argument("--seeds", required=True)
    parser.add_argument("--families", default="classic,realistic")
    parser.add_argument("--out", required=True)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--max-minutes", type=float, default=float("inf"),
                        help="Start no new seed after this many minutes (one worker).")
    args = parser.parse_args(argv)
    started = time.time()
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    done = set()
    if out.exists():
        done = {(r["seed"], r["family"]) for r in map(json.loads, out.read_text().splitlines()) if r}
    todo = [(s, f) for s in _seeds(args.seeds) for f in args.families.split(",") if (s, f) not in done]
    if args.workers > 1:
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(args.workers) as pool:
            for future in as_completed([pool.submit(run_seed, s, f) for s, f in todo]):
                _append(out, future.result())
    else:
        for s, f in todo:
            if time.time() - started > 60.0 * args.max_minutes:
                break
            _append(out, run_seed(s, f))


def _append(path: Path, record: dict) -> None:
    with open(path, "a") as handle:
        handle.write(json.dumps(record) + "\n")
    print(f"seed {record['seed']} {record['family']}: {record['seconds']:.0f} s", file=sys.stderr,
          flush=True)



# ------------------------------------------------------------------------------- the analysis

ALPHA = 0.05
MEASURES = ("success", "memory_p_chosen")
"""Responses of A analysed as curves: behaviour, and the memory's say in the choice (0.5 = the
prior: no remembered place among the chosen patches)."""
PRIMARY_MEASURE = "memory_p_chosen"
MEMORY_PRIOR = 0.5
LOOP_GRID_PX = np.arange(4.0, 73.0, 4.0)
"""Amplitudes at which the two branches of A are compared (inside both)."""
SWITCH_PERSISTENCE = 3
"""The robot has stopped using its memory at the first of this many consecutive blocks with
``memory_p_chosen <= MEMORY_PRIOR`` (registered)."""
N_BOOTSTRAP = 99


def load(paths) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """(sweep, perturb, runs) tables of the JSON-lines files ``paths``."""
    sweep, perturb, runs = [], [], []
    for path in paths:
        for line in Path(path).read_text().splitlines():
            if not line.strip():
                continue
            record = json.loads(line)
            key = {"seed": record["seed"], "family": record["family"],
                   "run": f"{record['family']}:{record['seed']}"}
            runs.append({**key, "trained_success": record["trained_success"],
                         "seconds": record["seconds"]})
            sweep += [{**key, **row} for row in record["sweep"]]
            for row in record["perturb"]:
                curve = dict(zip(row["pushes"], row["success"]))
                perturb.append({**key, "move_px": row["move_px"], "before": row["before"],
                                "after": row["after"], "forgotten_cells": row["forgotten_cells"],
                                **{f"success_{p}": v for p, v in curve.items()}})
    return pd.DataFrame(sweep), pd.DataFrame(perturb), pd.DataFrame(runs)


def _row(flag, family, measure, statistic, value, p_value, n, predicted, present_predicted,
         note="", experiment="A", descriptive=False, primary=False):
    tested = not descriptive and p_value is not None and np.isfinite(p_value)
    evidence = bool(p_value <= ALPHA) if tested else None
    as_predicted = None if evidence is None or present_predicted is None else (
        evidence == present_predicted)
    return {"flag": flag, "primary": bool(primary), "tested": tested, "experiment": experiment,
            "memory": family, "measure": measure, "statistic": statistic,
            "value": None if value is None or not np.isfinite(value) else float(value),
            "p_value": p_value if tested else None, "n": n, "evidence": evidence,
            "predicted": predicted, "as_predicted": as_predicted, "note": note}


def _wilcoxon(values, alternative="two-sided"):
    from scipy.stats import wilcoxon

    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if values.size < 5 or np.all(values == 0):
        return None, int(values.size)
    return float(wilcoxon(values, alternative=alternative).pvalue), int(values.size)


def _spearman(x, y):
    from scipy.stats import spearmanr

    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.size < 5 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return None, None
    result = spearmanr(x, y)
    return float(result.statistic), float(result.pvalue)


def _fisher(p_values):
    from scipy.stats import chi2

    p = np.asarray([x for x in p_values if x is not None and np.isfinite(x)], dtype=float)
    if p.size == 0:
        return None
    return float(chi2.sf(-2.0 * np.log(p).sum(), 2 * p.size))


def per_run_tables(sweep: pd.DataFrame, perturb: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(loops, recovery): per run of A the loop areas and memory switches, per run and level of B
    the drop, susceptibility and recovery times."""
    from thomas.experiments.control_flags import loop_area, switch_index

    loops = []
    for (family, seed), run in sweep.groupby(["family", "seed"], sort=True):
        run = run.sort_values("block")
        up, down = run[run.branch == "up"], run[run.branch == "down"]
        entry = {"family": family, "seed": seed, "run": f"{family}:{seed}"}
        for measure in MEASURES:
            entry[f"area_{measure}"] = loop_area(up.amplitude_px, up[measure], down.amplitude_px,
                                                 down[measure], grid=LOOP_GRID_PX)
        using = run[PRIMARY_MEASURE].to_numpy() > MEMORY_PRIOR
        i_off = switch_index(~using[:len(up)], SWITCH_PERSISTENCE)
        i_on = switch_index(using[len(up):], SWITCH_PERSISTENCE)
        entry["d_off_px"] = float(up.amplitude_px.iloc[i_off]) if i_off is not None else np.nan
        entry["d_on_px"] = float(down.amplitude_px.iloc[i_on]) if i_on is not None else np.nan
        entry["drift_success"] = float(down[down.amplitude_px == 0].success.iloc[0]
                                       - up[up.amplitude_px == 0].success.iloc[0])
        entry["drift_memory_p_chosen"] = float(down[down.amplitude_px == 0][PRIMARY_MEASURE].iloc[0]
                                               - up[up.amplitude_px == 0][PRIMARY_MEASURE].iloc[0])
        loops.append(entry)
    recovery = []
    pushes = sorted(int(c.split("_")[1]) for c in perturb.columns if c.startswith("success_"))
    for _, row in perturb.iterrows():
        drop = row.before - row.after
        curve = np.array([row[f"success_{p}"] for p in pushes], dtype=float)
        half = next((p for p, v in zip(pushes, curve) if v >= row.after + drop / 2), None)
        to90 = 0 if row.after >= 0.9 else next((p for p, v in zip(pushes, curve) if v >= 0.9), None)
        recovery.append({"family": row.family, "seed": row.seed, "run": row.run,
                         "move_px": row.move_px,
                         "before": row.before, "after": row.after, "drop_success": drop,
                         "chi_per_px": drop / row.move_px if row.move_px > 0 else np.nan,
                         "half_recovery_pushes": (half if drop > 0 else np.nan) if half is not None
                         else np.nan,
                         "half_recovery_censored": bool(drop > 0 and half is None),
                         "pushes_to_90": np.nan if to90 is None else to90,
                         "forgotten_cells": row.forgotten_cells})
    return pd.DataFrame(loops), pd.DataFrame(recovery)


MIN_RUNS_PER_GROUP = 5
POOLED = "pooled"
"""With fewer runs than ``MIN_RUNS_PER_GROUP`` in a family, the per-family statistics are also
computed over both families together (amendment, ``docs/research-question.md``)."""


def _group(frame: pd.DataFrame, family: str) -> pd.DataFrame:
    return frame if family == POOLED else frame[frame.family == family]


def analyse(sweep: pd.DataFrame, perturb: pd.DataFrame, *, seed: int = 0) -> dict:
    """Every registered statistic (``docs/research-question.md``); a dict of tables."""
    from scipy.stats import mannwhitneyu

    from thomas.analysis.bimodality import bimodality_by_step
    from thomas.analysis.catastrophe import catastrophe_flags
    from thomas.analysis.early_warning import early_warning
    from thomas.analysis.phase import PhaseDetector, results_frame

    rng = np.random.default_rng(seed)
    loops, recovery = per_run_tables(sweep, perturb)
    rows, phase_rows, controls = [], [], []
    families = sorted(sweep.family.unique())
    groups = families + ([POOLED] if min(loops.family.value_counts()) < MIN_RUNS_PER_GROUP else [])
    for family in groups:
        part = _group(sweep, family)
        up = part[part.branch == "up"]
        curves = up.assign(step=up.amplitude_px.astype(float))
        for measure in MEASURES:
            results = PhaseDetector(seed=int(rng.integers(2**31))).detect(
                curves[["run", "step", measure]], metric=measure)
            phase_rows.append(results_frame(results).assign(family=family, measure=measure))
            flags = {f.flag: f for f in catastrophe_flags(curves[["run", "step", measure]], results,
                                                          metric=measure,
                                                          seed=int(rng.integers(2**31)))}
            predicted = {"success": ("absent (ceiling)", False),
                         "memory_p_chosen": ("present (forgetting threshold)", True)}[measure]
            jump = flags["sudden jumps"]
            rows.append(_row("sudden jumps", family, measure, "runs with a PhaseDetector "
                             "transition on the up branch vs amplitude; binomial vs 5 %",
                             jump.value, jump.p_value, len(results), *predicted, jump.note,
                             primary=measure == PRIMARY_MEASURE))
            modality = flags["modality"]
            predicted = {"success": ("absent", False),
                         "memory_p_chosen": ("present near the switch", True)}[measure]
            rows.append(_row("modality", family, measure, modality.statistic, modality.value,
                             modality.p_value, len(results), *predicted, modality.note,
                             descriptive=not modality.tested, primary=measure == PRIMARY_MEASURE))
            # anomalous variance and the autocorrelation proxy along the whole up branch
            warnings = pd.DataFrame([early_warning(run.sort_values("step")[measure].to_numpy(float),
                                                   seed=int(rng.integers(2**31))).as_dict()
                                     for _, run in curves.groupby("run")
                                     if np.ptp(run[measure].to_numpy(float)) > 0])
            for name, column, predicted in (
                    ("anomalous variance", "variance",
                     {"success": ("present (binomial variance off the ceiling)", True),
                      "memory_p_chosen": ("absent", False)}[measure]),
                    ("critical slowing down", "autocorrelation", ("absent (proxy)", False))):
                if len(warnings):
                    rows.append(_row(name, family, measure,
                                     f"Kendall tau of rolling {column} along the up branch "
                                     "(median); AR(1) surrogates, Fisher-combined",
                                     float(warnings[f"{column}_tau"].median()),
                                     _fisher(warnings[f"{column}_p"]), len(warnings), *predicted,
                                     f"{len(warnings)} runs whose up branch is not constant",
                                     primary=measure == PRIMARY_MEASURE))
                else:
                    rows.append(_row(name, family, measure, f"rolling {column}", None, None, 0,
                                     *predicted, "every up branch is constant", descriptive=True))
        # inaccessibility: dip test at the amplitude where half of the runs have left the memory
        wide = curves.pivot_table(index="step", columns="run", values=PRIMARY_MEASURE)
        left = (wide <= MEMORY_PRIOR).mean(axis=1)
        reached = left.index[left.to_numpy() >= 0.5]
        if len(reached):
            d_half = float(reached[0])
            dip = bimodality_by_step(curves[["run", "step", PRIMARY_MEASURE]],
                                     metric=PRIMARY_MEASURE, steps=[d_half],
                                     seed=int(rng.integers(2**31)))
            rows.append(_row("inaccessibility", family, PRIMARY_MEASURE,
                             f"dip test across runs at d = {d_half:g} px (half the runs choose "
                             "no remembered patch)", dip["dip"].iloc[0],
                             float(dip["p_value"].iloc[0]), int(dip["n_runs"].iloc[0]),
                             "absent", False, primary=True))
        else:
            rows.append(_row("inaccessibility", family, PRIMARY_MEASURE, "dip test at the half "
                             "switch", None, None, 0, "absent", False,
                             "fewer than half of the runs ever leave the memory", descriptive=True))
        # hysteresis
        lf = _group(loops, family)
        for measure, predicted in (("memory_p_chosen", ("present, negative (forgetting)", True)),
                                   ("success", ("absent (ceiling)", False))):
            p, n = _wilcoxon(lf[f"area_{measure}"])
            rows.append(_row("hysteresis", family, measure, "loop area (down - up) vs amplitude "
                             f"over {LOOP_GRID_PX[0]:g}-{LOOP_GRID_PX[-1]:g} px, median over runs; "
                             "Wilcoxon", float(np.nanmedian(lf[f"area_{measure}"])), p, n,
                             *predicted, f"learning drift at d = 0 (down - up): median "
                             f"{np.nanmedian(lf[f'drift_{measure}']):.3g}",
                             primary=measure == PRIMARY_MEASURE))
        p, n = _wilcoxon(lf.d_off_px - lf.d_on_px)
        rows.append(_row("hysteresis", family, PRIMARY_MEASURE, "switch amplitudes: memory "
                         "dropped on the way up minus taken up again on the way down (median, px); "
                         "Wilcoxon", float(np.nanmedian(lf.d_off_px - lf.d_on_px)), p, n,
                         "-", None, f"never taken up again: {int(lf.d_on_px.isna().sum())} of "
                         f"{len(lf)} runs", descriptive=p is None))
        # the matched smooth control: the parametric bootstrap on the up branch
        boot = results_frame(PhaseDetector(n_bootstrap=N_BOOTSTRAP, seed=int(rng.integers(2**31))
                                           ).detect(curves[["run", "step", PRIMARY_MEASURE]],
                                                    metric=PRIMARY_MEASURE))
        controls.append({"control": f"A up branch, {family}", "quantity":
                         f"{PRIMARY_MEASURE} transitions with the parametric bootstrap "
                         f"(B = {N_BOOTSTRAP}, matched smooth null) at 0.05",
                         "rate": float(boot.transition.mean()), "n": len(boot),
                         "note": f"p_smooth <= 0.05: {float((boot.p_smooth <= ALPHA).mean()):.2f}"})
    # divergence: the splitting factor (panel family)
    if len(families) == 2:
        a, b = (loops[loops.family == f][f"area_{PRIMARY_MEASURE}"].dropna() for f in families)
        p = float(mannwhitneyu(a, b).pvalue) if len(a) >= 3 and len(b) >= 3 else None
        rows.append(_row("divergence", ",".join(families), PRIMARY_MEASURE, "loop area across the "
                         "splitting factor (panel family); Mann-Whitney (Kruskal-Wallis of two "
                         "groups)", float(np.median(a) - np.median(b)), p, len(a) + len(b),
                         "absent", False, primary=True))
        a, b = (loops[loops.family == f].d_off_px.dropna() for f in families)
        p = float(mannwhitneyu(a, b).pvalue) if len(a) >= 3 and len(b) >= 3 else None
        rows.append(_row("divergence", ",".join(families), PRIMARY_MEASURE, "amplitude at which "
                         "the memory is dropped on the way up, across families (difference of "
                         "medians, px); Mann-Whitney", float(np.median(a) - np.median(b)), p,
                         len(a) + len(b), "-", None, ", ".join(
                             f"{f} {loops[loops.family == f].d_off_px.median():g} px"
                             for f in families)))
    # B: linear response and recovery
    for family in groups:
        rf = _group(recovery, family)
        rf = rf[rf.move_px > 0]
        loop = _group(loops, family)
        d_star = float(np.nanmedian(loop.d_off_px))
        levels = sorted(rf.move_px.unique())
        if np.isfinite(d_star) and levels:
            nearest = min(levels[:-1] or levels, key=lambda d: abs(d - d_star))
            above = levels[levels.index(nearest) + 1] if nearest != levels[-1] else None
            if above is not None:
                wide = rf.pivot_table(index="run", columns="move_px", values="chi_per_px")
                p, n = _wilcoxon(wide[nearest] - wide[above], alternative="greater")
                rows.append(_row("divergence of linear response", family, "success",
                                 f"chi = (before - after) / d0 at d0 = {nearest:g} px (nearest "
                                 f"d* = {d_star:g}) vs {above:g} px; paired one-sided Wilcoxon",
                                 float(np.nanmedian(wide[nearest] - wide[above])), p, n,
                                 "absent", False, experiment="B", primary=True))
        rho, p = _spearman(rf.move_px, rf.chi_per_px)
        rows.append(_row("divergence of linear response", family, "success", "Spearman of chi vs d0",
                         rho, p, len(rf), "-", None, "median chi per d0: " + ", ".join(
                             f"{d:g} {rf[rf.move_px == d].chi_per_px.median():.4f}" for d in levels),
                         experiment="B"))
        ok = rf[np.isfinite(rf.half_recovery_pushes)]
        rho, p = _spearman(ok.move_px, ok.half_recovery_pushes)
        rows.append(_row("critical slowing down", family, "success", "Spearman of the pushes to "
                         "regain half of the drop vs d0 (runs with a drop; censored left out)",
                         rho, p, len(ok), "absent", False, experiment="B", primary=True,
                         note="median pushes / censored share per d0: " + ", ".join(
                             f"{d:g} {rf[rf.move_px == d].half_recovery_pushes.median():.0f}/"
                             f"{rf[(rf.move_px == d) & (rf.drop_success > 0)].half_recovery_censored.mean():.2f}"
                             for d in levels)))
        control = _group(recovery, family)
        control = control[control.move_px == 0]
        controls.append({"control": f"B, d0 = 0 (no move), {family}",
                         "quantity": "runs whose success right after the non-move is below 0.9, "
                                     "and memory cells forgotten (false alarms)",
                         "rate": float((control.after < 0.9).mean()), "n": len(control),
                         "note": f"cells forgotten: {int(control.forgotten_cells.sum())}"})
    return {"flags": pd.DataFrame(rows), "loops": loops, "recovery": recovery,
            "phase": pd.concat(phase_rows, ignore_index=True), "controls": pd.DataFrame(controls),
            "curves": sweep.groupby(["family", "branch", "amplitude_px"], sort=False)[
                ["success", "memory_p_chosen", "visual_p_chosen", "forgotten_cells",
                 "train_ring_rate"]].mean().reset_index()}


def figures(tables: dict, out: Path) -> None:
    """``hysteresis.png`` (A, medians per branch) and ``recovery.png`` (B)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from thomas.io.atomic import save_figure

    curves = tables["curves"]
    families = sorted(curves.family.unique())
    fig, axes = plt.subplots(2, len(families), figsize=(4.2 * len(families), 5.6), squeeze=False)
    for k, family in enumerate(families):
        for branch, style in (("up", "-o"), ("down", "--s")):
            part = curves[(curves.family == family) & (curves.branch == branch)]
            axes[0, k].plot(part.amplitude_px, part.success, style, ms=3, label=branch)
            axes[1, k].plot(part.amplitude_px, part.memory_p_chosen, style, ms=3, label=branch)
        axes[0, k].set_title(f"{family} (means over runs)")
        axes[1, k].set_xlabel("amplitude d of the alternating move (px)")
    axes[0, 0].set_ylabel("success right after")
    axes[1, 0].set_ylabel("memory Pr(buzzer), chosen")
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, out / "hysteresis.png")
    recovery = tables["recovery"]
    fig, ax = plt.subplots(figsize=(5, 3.6))
    for family in families:
        part = recovery[recovery.family == family].groupby("move_px")[["after"]].mean()
        ax.plot(part.index, part["after"], "-o", label=f"{family}: right after")
    ax.set_xlabel("single move d0 (px)")
    ax.set_ylabel("mean success")
    ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, out / "recovery.png")


def write(tables: dict, out: Path) -> None:
    """The tables as CSV, the figures and ``report.md`` into ``out``."""
    from thomas.io.atomic import write_csv_atomic, write_text_atomic

    out.mkdir(parents=True, exist_ok=True)
    for name, frame in tables.items():
        write_csv_atomic(frame, out / f"{name}.csv")
    figures(tables, out)
    lines = ["# Button domain: a control parameter and perturbations", "",
             "Registered in `docs/research-question.md` before running; produced by "
             "`benchmarks/buttons_control_study.py`. Column `memory` of the flags holds the level "
             "of the splitting factor (the panel family). Figures: `hysteresis.png`, "
             "`recovery.png`.", ""]
    for name in ("flags", "controls"):
        frame = tables[name]
        lines += [f"## {name}", "", "| " + " | ".join(frame.columns) + " |",
                  "|" + "---|" * len(frame.columns)]
        for _, row in frame.iterrows():
            lines.append("| " + " | ".join(_cell(row[c]).replace("|", "/") for c in frame.columns)
                         + " |")
        lines.append("")
    write_text_atomic("\n".join(lines), out / "report.md")


def _cell(value) -> str:
    if value is None or (isinstance(value, float) and not np.isfinite(value)):
        return "-"
    if isinstance(value, float):
        return f"{value:.3g}"
    return str(value)


def analyse_main(argv) -> None:
    parser = argparse.ArgumentParser(prog="buttons_control_study.py analyse")
    parser.add_argument("runs", nargs="+")
    parser.add_argument("--out", required=True)
    args = parser.parse_args(argv)
    sweep, perturb, runs = load(args.runs)
    tables = analyse(sweep, perturb)
    tables["runs"] = runs
    write(tables, Path(args.out))
    print(tables["flags"][["flag", "memory", "measure", "value", "p_value", "evidence",
                           "as_predicted"]].to_string())


def main(argv=None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] not in ("run", "analyse"):
        raise SystemExit("usage: buttons_control_study.py run|analyse ...")
    if argv[0] == "run":
        run(argv[1:])
    else:
        analyse_main(argv[1:])


if __name__ == "__main__":
    main()
