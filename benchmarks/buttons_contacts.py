"""Off-tip contacts and the prior work's audio-density labels, measured (docs/buttons.md).

Per seed i (training seed and panel i), three runs of ``--pushes`` training pushes, one
checkpoint at the end with 25 exploitation pushes, the novel panels given:

* ``tip``: the default world (``contacts="tip"``, ``labels="press"``);
* ``any``: pushes that may touch with any part of the finger (``contacts="any"``);
* ``audio``: the default world, the visual model trained on audio-density labels.

Per run: exploitation success and mean novel-panel AP at the end; over the training presses that
really rang, the share made with a part other than the tip and the median distance (px) from the
tracked fingertip to the contact point. On the ``tip`` run's own presses both label sources are
also replayed (:mod:`thomas.buttons.labels`), so the two are compared on the same pushes: label
precision (the share of patches labelled buzzer whose centre is live in the physics truth,
:func:`thomas.buttons.truth.patch_truth`), AP of each source's score over the reachable patches S,
patches labelled buzzer, and the cost of updating the labels per push (time, in-process, and
patches changed).

Results go to ``OUT/runs.csv``, one row per run, appended as runs finish (a seed already there is
skipped, so an evaluation can be run in chunks). ``--report`` prints the comparisons: paired
differences with 95 % bootstrap intervals and sign-flip p-values (:mod:`thomas.analysis.paired`),
and the share of off-tip presses pooled with its exact (Clopper-Pearson) interval.

    MUJOCO_GL=egl .venv/bin/python benchmarks/buttons_contacts.py --first-seed 7000 --seeds 20 \
        --novel-seeds 7100 7101 7102 7103 7104 --out runs/contacts
    .venv/bin/python benchmarks/buttons_contacts.py --report --out runs/contacts
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

ARMS = {"tip": {"contacts": "tip", "labels": "press"},
        "any": {"contacts": "any", "labels": "press"},
        "audio": {"contacts": "tip", "labels": "audio-density"}}
N_EVAL_PUSHES = 25


def _replay(pushes: pd.DataFrame, cloud: dict, truth, rows: int, cols: int) -> dict:
    """Both label sources replayed on one run's training presses, measured against the truth."""
    from thomas.buttons.labels import AudioDensityLabels, PressLabels
    from thomas.buttons.measures import average_precision
    from thomas.learning.memory import OUTCOME_BUZZER, OUTCOME_SILENT, VisuospatialMemory

    train = pushes[pushes.phase == "train"]
    points, owner = cloud["audio_track_px"], cloud["audio_track_push"]
    memory, press = VisuospatialMemory(rows * cols, n_outcomes=2), PressLabels()
    audio = AudioDensityLabels(rows, cols)
    cost = {"press": 0.0, "audio-density": 0.0}
    changed = {"press": [], "audio-density": []}
    for row in train.itertuples():
        if not np.isfinite(row.observed_x):
            continue
        patch = None if row.observed_patch < 0 else int(row.observed_patch)
        track = points[owner == row.training_pushes]
        started = time.perf_counter()
        if patch is not None:
            memory.record(patch, OUTCOME_BUZZER if row.buzzer_detected else OUTCOME_SILENT)
        press.update(patch, row.buzzer_detected, track)
        press.labels(memory)
        cost["press"] += time.perf_counter() - started
        changed["press"].append(int(patch is not None))
        started = time.perf_counter()
        audio.update(patch, row.buzzer_detected, track)
        audio.labels()
        cost["audio-density"] += time.perf_counter() - started
        changed["audio-density"].append(audio.changed_)
    live, reachable = np.asarray(truth.live, bool), np.asarray(truth.reachable, bool)
    n = max(len(changed["press"]), 1)
    result = {}
    for name, source, key in (("press", press, "press"), ("audio", audio, "audio-density")):
        patches, labels = source.labels(memory)
        buzzer = patches[labels == OUTCOME_BUZZER]
        result[f"{name}_precision"] = float(live[buzzer].mean()) if buzzer.size else np.nan
        result[f"{name}_n_buzzer"] = int(buzzer.size)
        result[f"{name}_ap"] = average_precision(source.scores(memory)[reachable], live[reachable])
        result[f"{name}_update_us"] = 1e6 * cost[key] / n
        result[f"{name}_changed_patches"] = float(np.mean(changed[key])) if changed[key] else np.nan
    return result


def run_one(seed: int, arm: str, pushes: int, novel, save_to: Path | None = None) -> dict:
    from thomas.buttons import ButtonsConfig, make_doorbell_env, run_buttons, save_result
    from thomas.buttons.evaluation import env_truth

    config = ButtonsConfig(n_pushes=pushes, seed=seed, panel_seed=seed, checkpoints=(pushes,),
                           n_eval_pushes=N_EVAL_PUSHES, novel_panel_seeds=tuple(novel), **ARMS[arm])
    started = time.perf_counter()
    result = run_buttons(config)
    wall = time.perf_counter() - started
    if save_to is not None:
        save_result(result, save_to / f"{arm}-{seed}")
    train = result.pushes[result.pushes.phase == "train"]
    rang = train[train.buzzer_true]
    final = result.evaluation.iloc[-1]
    row = {"seed": seed, "arm": arm, "pushes": pushes, "wall_s": wall,
           "success": float(final.success_rate), "ap_mean": float(final.get("ap_mean", np.nan)),
           "n_rang": int(len(rang)), "n_rang_off_tip": int(rang.contact_part.isin(["pad", "side", "knuckle"]).sum()),
           **{f"n_rang_{part}": int((rang.contact_part == part).sum()) for part in ("tip", "pad", "side", "knuckle")},
           "contact_distance_px_median": float(np.nanmedian(np.hypot(rang.contact_x - rang.observed_x,
                                                                       rang.contact_y - rang.observed_y)))
           if len(rang) else np.nan}
    if arm == "tip":
        env = make_doorbell_env(seed)
        env.reset(seed=0)
        truth = env_truth(env)
        rows, cols = truth.grid_shape
        row.update(_replay(result.pushes, result.figure_arrays, truth, rows, cols))
        env.close()
    return row


def report(out: Path) -> None:
    from thomas.analysis.paired import paired_difference

    runs = pd.read_csv(out / "runs.csv")
    wide = runs.pivot(index="seed", columns="arm")
    seeds = wide.index.to_numpy()
    print(f"seeds {seeds.min()}-{seeds.max()} ({len(seeds)}); arms: {sorted(runs.arm.unique())}")
    for arm in sorted(runs.arm.unique()):
        part = runs[runs.arm == arm]
        print(f"{arm:6s} success {part.success.mean():.3f}  AP {part.ap_mean.mean():.3f}  "
              f"wall {part.wall_s.mean():.1f} s/run  (n={len(part)})")

    def line(name, a, b):
        d = paired_difference(a, b)
        print(f"{name:42s} mean diff {d.mean:+.3f}  95% CI [{d.low:+.3f}, {d.high:+.3f}]  p={d.p_value:.3g}  n={d.n}")

    if {"tip", "any"} <= set(runs.arm):
        anyrun = runs[runs.arm == "any"]
        k, n = int(anyrun.n_rang_off_tip.sum()), int(anyrun.n_rang.sum())
        ci = stats.binomtest(k, n).proportion_ci(method="exact") if n else None
        print(f"any: ringing presses off the tip {k}/{n} = {k / max(n, 1):.3f}"
              + (f"  exact 95% CI [{ci.low:.3f}, {ci.high:.3f}]" if ci else ""))
        share = anyrun.n_rang_off_tip / anyrun.n_rang.replace(0, np.nan)
        print(f"any: per-run off-tip share min {share.min():.3f}  median {share.median():.3f}; by part: "
              + ", ".join(f"{p} {int(anyrun[f'n_rang_{p}'].sum())}" for p in ("tip", "pad", "side", "knuckle")))
        print(f"any: median tracked-to-contact distance {anyrun.contact_distance_px_median.median():.1f} px; "
              f"tip: {runs[runs.arm == 'tip'].contact_distance_px_median.median():.1f} px")
        line("success any - tip", wide["success"]["any"], wide["success"]["tip"])
        line("novel AP any - tip", wide["ap_mean"]["any"], wide["ap_mean"]["tip"])
    if "tip" in set(runs.arm) and "press_precision" in runs:
        tip = runs[runs.arm == "tip"]
        for key in ("precision", "ap", "n_buzzer", "update_us", "changed_patches"):
            print(f"labels on the tip runs' presses: {key:16s} press {tip[f'press_{key}'].mean():9.3f}  "
                  f"audio-density {tip[f'audio_{key}'].mean():9.3f}")
        line("label precision press - audio", tip.press_precision, tip.audio_precision)
        line("label AP (over S) press - audio", tip.press_ap, tip.audio_ap)
        print(f"update cost per push audio / press: {tip.audio_update_us.sum() / tip.press_update_us.sum():.1f}x")
    if {"tip", "audio"} <= set(runs.arm):
        line("novel AP press - audio labels", wide["ap_mean"]["tip"], wide["ap_mean"]["audio"])
        line("success press - audio labels", wide["success"]["tip"], wide["success"]["audio"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--first-seed", type=int, default=2000)
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument("--pushes", type=int, default=150)
    parser.add_argument("--novel-seeds", type=int, nargs="+", default=[2100, 2101, 2102, 2103, 2104])
    parser.add_argument("--arms", nargs="+", default=list(ARMS), choices=list(ARMS))
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--report", action="store_true", help="print the comparisons of OUT/runs.csv")
    parser.add_argument("--save-runs", action="store_true",
                        help="also save every run's results under OUT/ARM-SEED (thomas buttons-figures reads them)")
    args = parser.parse_args()
    if args.report:
        report(args.out)
        return
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "runs.csv"
    done = set()
    if path.exists():
        previous = pd.read_csv(path)
        done = set(zip(previous.seed, previous.arm))
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        for arm in args.arms:
            if (seed, arm) in done:
                continue
            row = run_one(seed, arm, args.pushes, args.novel_seeds, args.out if args.save_runs else None)
            frame = pd.DataFrame([row])
            if path.exists():
                frame = pd.concat([pd.read_csv(path), frame], ignore_index=True)
            frame.to_csv(path, index=False)
            print(f"seed {seed} {arm}: success {row['success']:.2f} off-tip {row['n_rang_off_tip']}/{row['n_rang']} "
                  f"{row['wall_s']:.0f} s", flush=True)


if __name__ == "__main__":
    main()
