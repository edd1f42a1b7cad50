"""The robot's knowledge travels: in the dark, without its visual model, on a new and a moved panel.

For each evaluation seed s (training panel s, the unseen panel s + 100, classic family by
default), one robot is trained for 150 pushes of uncertainty reduction, and:

* dark: at 50, 100 and 150 pushes, 25 exploitation pushes with the lights on and, right after,
  25 with the lights off (``--change T:lights=off``, then ``T+1:lights=on``: the push after
  each dark checkpoint is made in the dark);
* vision lost: the robot after 150 pushes, 25 exploitation pushes, then ``forget=visual``, 25 more;
* new panel: the robot carried to panel s + 100 (all models; memory cells whose place now looks
  different are forgotten by the robot itself), against a fresh robot and against the forward
  model alone, each trained there for 50 pushes (checkpoints 0, 10, 25, 50, 10 exploitation
  pushes each; pushes to the first reliable press);
* moved panel (``--moves``): the trained robot, panel shifted by 20 / 40 / 80 px, trained on for
  15 pushes (checkpoints 0, 5, 10, 15).

Run (results appended to ``--out`` as JSON lines, one per seed; ``--report`` prints the tables)::

    python benchmarks/buttons_changes.py --seeds 4000-4019 --workers 2 --out changes.jsonl
    python benchmarks/buttons_changes.py --seeds 4000-4019 --workers 2 --robots robots --only-moves --moves \\
        --out moves.jsonl     # after a first run with --robots robots
    python benchmarks/buttons_changes.py --report changes.jsonl moves.jsonl
    python benchmarks/buttons_changes.py --live-reachable --seeds 4000-4009   # can a press ring the moved panel?
    python benchmarks/buttons_changes.py --diagnose-new-panel --robots robots --seeds 4000-4011
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

N_TRAIN = 150
DARK_AT = (50, 100, 150)
N_EVAL = 25
NEW_PANEL_OFFSET = 100
NEW_PUSHES = 50
NEW_CHECKPOINTS = (0, 10, 25, 50)
NEW_EVAL = 10
MOVES_PX = (20, 40, 80)
MOVE_PUSHES = 15
MOVE_CHECKPOINTS = (0, 5, 10, 15)


def _config(**kwargs):
    from thomas.buttons import ButtonsConfig

    return ButtonsConfig(novel_panel_seeds=(), **kwargs)


def _run(config, changes=(), robot=None):
    from thomas.buttons import run_buttons
    from thomas.buttons.changes import parse_change

    return run_buttons(config, novel_panels=[], changes=tuple(parse_change(c) for c in changes), robot=robot)


def one_seed(seed: int, family: str, moves: bool, robots=None, only_moves: bool = False) -> dict:
    """Every experiment of one evaluation seed (module docstring). With ``robots`` (a folder), the
    robot trained 150 pushes is saved to / with ``only_moves`` read from ``robots/<seed>``."""
    from thomas.buttons.robot import load_robot, save_robot

    os.environ.setdefault("MUJOCO_GL", "egl")
    started = time.time()
    out = {"seed": seed, "family": family}
    if only_moves:
        _moves(out, seed, family, load_robot(Path(robots) / str(seed)))
        out["seconds"] = time.time() - started
        return out
    changes = [f"{t}:lights=off" for t in DARK_AT] + [f"{t + 1}:lights=on" for t in DARK_AT if t < N_TRAIN]
    trained = _run(_config(seed=seed, panel_seed=seed, n_pushes=N_TRAIN, checkpoints=DARK_AT,
                           n_eval_pushes=N_EVAL, panel_family=family), changes)
    frame = trained.evaluation
    out["dark"] = {int(t): {"on": float(frame.loc[(frame.training_pushes == t) & (frame.after_change == ""),
                                                  "success_rate"].iloc[0]),
                            "off": float(frame.loc[(frame.training_pushes == t) & (frame.after_change != "")
                                                   & frame.after_change.str.contains("off"),
                                                   "success_rate"].iloc[0])}
                   for t in DARK_AT}
    out["false_alarm_cells"] = int(sum(c["forgotten_cells"] for c in trained.summary["changes"]))
    robot = trained.robot
    if robots is not None:
        (Path(robots) / str(seed)).mkdir(parents=True, exist_ok=True)
        save_robot(robot, Path(robots) / str(seed))
    lost = _run(_config(seed=seed + 1, panel_seed=seed, n_pushes=1, checkpoints=(0,), n_eval_pushes=N_EVAL,
                        panel_family=family), ["0:forget=visual"], robot=robot)
    out["vision_lost"] = {"before": float(lost.evaluation.success_rate.iloc[0]),
                          "after": float(lost.evaluation.success_rate.iloc[1])}
    new = seed + NEW_PANEL_OFFSET
    out["new_panel"] = {}
    for name, carried, forget in (("carried", True, ()), ("fresh", False, ()),
                                  ("forward_only", True, ("0:forget=visual", "0:forget=memory"))):
        result = _run(_config(seed=seed + 2, panel_seed=new, n_pushes=NEW_PUSHES, checkpoints=NEW_CHECKPOINTS,
                              n_eval_pushes=NEW_EVAL, panel_family=family), forget,
                      robot=robot if carried else None)
        frame = result.evaluation
        regular = frame if "after_change" not in frame else frame.loc[frame.after_change == ""]
        curve = dict(zip(regular.training_pushes.astype(int), regular.success_rate.astype(float)))
        if forget:  # the checkpoint at 0 right after the forgetting is the one that counts
            curve[0] = float(frame.loc[frame.after_change != "", "success_rate"].iloc[0])
        train = result.pushes.loc[result.pushes.phase == "train"]
        first = train.iloc[:25]
        seen = first.observed_patch.to_numpy()
        seen = seen[seen >= 0]
        old_pressed = np.flatnonzero(robot.memory_counts.sum(axis=1) > 0)
        out["new_panel"][name] = {
            "distinct_patches_first25": int(np.unique(seen).size),
            "old_pressed_share_first25": float(np.isin(seen, old_pressed).mean()) if seen.size else None,
            "forward_error_px_first25": float(np.nanmedian(first.forward_error_px)),
            "exploring_share_first25": float(first.exploring.mean()),
            "curve": {int(k): v for k, v in curve.items()},
            "first25_train_ring_rate": float(train.buzzer_true.iloc[:25].mean()),
            "pushes_to_first_reliable": result.summary["pushes_to_first_reliable"],
            "forgotten_cells": result.summary.get("carried_forgotten_cells"),
        }
    if moves:
        _moves(out, seed, family, robot)
    out["seconds"] = time.time() - started
    return out


def _moves(out: dict, seed: int, family: str, robot) -> None:
    """The moved-panel experiment of one seed's trained robot."""
    out["moved"] = {}
    for shift in MOVES_PX:
        result = _run(_config(seed=seed + 3, panel_seed=seed, n_pushes=MOVE_PUSHES, checkpoints=MOVE_CHECKPOINTS,
                              n_eval_pushes=NEW_EVAL, panel_family=family), [f"0:move={shift},0"], robot=robot)
        frame = result.evaluation
        record = result.summary["changes"][0]
        after = frame.iloc[list(frame.after_change != "").index(True):]
        out["moved"][shift] = {"pushes": after.training_pushes.astype(int).tolist(),
                               "success": after.success_rate.astype(float).tolist(),
                               "pushes_to_success_90_after": record["pushes_to_success_90_after"],
                               "noticed_push": record["noticed_push"],
                               "forgotten_cells": record["forgotten_cells"]}


def live_reachable(seed: int, family: str, shift_px: float) -> int:
    """Patches of panel ``seed`` shifted right by ``shift_px`` where a full-depth press rings
    (physics truth, :func:`thomas.buttons.evaluation.env_truth`): 0 means no press of the arm can
    ring that panel."""
    from thomas.buttons.changes import Scene, build_env
    from thomas.buttons.evaluation import env_truth

    os.environ.setdefault("MUJOCO_GL", "egl")
    env, _ = build_env(Scene(seed, family, shift_px=(float(shift_px), 0.0)), seed=0)
    truth = env_truth(env)
    env.close()
    return int(np.asarray(truth.live, bool).sum())


def new_panel_diagnosis(seed: int, family: str, robots) -> dict:
    """Why the carried robot misses on the unseen panel before any push there: does its visual
    model rank the ringing patches first (physics truth), and does exploitation choose them?

    Replays the carried robot's checkpoint at 0 pushes of :func:`one_seed` (same seeds, same
    exploitation pushes) from the robot saved in ``robots/<seed>``."""
    from thomas.buttons.evaluation import env_truth
    from thomas.buttons.robot import load_robot
    from thomas.buttons.changes import Scene, build_env
    from thomas.vision.features import patch_features

    os.environ.setdefault("MUJOCO_GL", "egl")
    robot = load_robot(Path(robots) / str(seed))
    panel = seed + NEW_PANEL_OFFSET
    env, frame = build_env(Scene(panel, family), seed=0)
    truth = env_truth(env)
    env.close()
    live, reachable = np.asarray(truth.live, bool), np.asarray(truth.reachable, bool)
    p_visual = robot.visual_model.predict_proba(patch_features(frame, dtype=np.float64))[:, 1]
    top = np.argsort(-np.where(reachable, p_visual, -1.0))[:5]
    result = _run(_config(seed=seed + 2, panel_seed=panel, n_pushes=1, checkpoints=(0,),
                          n_eval_pushes=NEW_EVAL, panel_family=family), robot=robot)
    chosen = result.pushes.loc[result.pushes.phase == "eval"]
    return {"seed": seed, "success_at_0": float(result.evaluation.success_rate.iloc[0]),
            "ringing_patches": int(live.sum()), "top5_reachable_ringing": int(live[top].sum()),
            "max_p_visual_ringing": float(p_visual[live].max()) if live.any() else None,
            "median_p_visual_chosen": float(chosen.visual_p_buzzer.median()),
            "median_forward_error_px": float(np.nanmedian(chosen.forward_error_px))}


def _seeds(text: str) -> list[int]:
    seeds = []
    for part in text.split(","):
        low, _, high = part.partition("-")
        seeds.extend(range(int(low), int(high or low) + 1))
    return seeds


def _mean_ci(values, rng=np.random.default_rng(0), n_boot=5000):
    values = np.asarray([v for v in values if v is not None and np.isfinite(v)], dtype=float)
    if values.size == 0:
        return "n/a"
    boot = rng.choice(values, (n_boot, values.size)).mean(axis=1)
    low, high = np.quantile(boot, [0.025, 0.975])
    return f"{values.mean():.1%} [{low:.1%}, {high:.1%}] (n={values.size})"


def _km(values, budget):
    from thomas.analysis.survival import kaplan_meier

    times = [budget if v is None else v for v in values]
    observed = [v is not None for v in values]
    km = kaplan_meier(times, observed)
    fmt = lambda v: ">" + str(budget) if v is None else f"{v:g}"  # noqa: E731
    return f"{fmt(km.median)} [{fmt(km.median_lower)}, {fmt(km.median_upper)}] ({sum(observed)}/{len(values)} reached)"


def report(paths) -> None:
    """Print the tables of the JSON-lines files ``paths`` (rows of one seed merged)."""
    merged: dict[int, dict] = {}
    for path in paths:
        for line in Path(path).read_text().splitlines():
            if line.strip():
                row = json.loads(line)
                merged.setdefault(row["seed"], {}).update(row)
    rows = [row for row in merged.values() if "dark" in row]
    print(f"{len(rows)} seeds: {sorted(r['seed'] for r in rows)}; family {rows[0]['family']}")
    print("\n| training pushes | lights on | lights off |\n|---|---|---|")
    for t in DARK_AT:
        print(f"| {t} | {_mean_ci([r['dark'][str(t)]['on'] for r in rows])} | "
              f"{_mean_ci([r['dark'][str(t)]['off'] for r in rows])} |")
    print(f"\nmemory cells forgotten in 150 pushes with lights off/on but no other change: "
          f"{sum(r['false_alarm_cells'] for r in rows)} over {len(rows)} runs")
    before = [r["vision_lost"]["before"] for r in rows]
    after = [r["vision_lost"]["after"] for r in rows]
    print(f"\nvision lost after 150: before {_mean_ci(before)}, after {_mean_ci(after)}, "
          f"paired difference {_mean_ci(np.subtract(after, before)).replace('%', ' pt')}")
    print("\n| robot on the unseen panel | success at 0 | at 10 | at 25 | at 50 | ring rate first 25 training pushes "
          "| pushes to first reliable (KM median) | pushes to success >= 90 % (KM median) |\n|---|---|---|---|---|---|---|---|")
    for name in ("carried", "fresh", "forward_only"):
        entries = [r["new_panel"][name] for r in rows]
        cells = [_mean_ci([e["curve"][str(t)] for e in entries]) for t in NEW_CHECKPOINTS]
        to90 = [next((t for t in NEW_CHECKPOINTS if e["curve"][str(t)] >= 0.9), None) for e in entries]
        print(f"| {name} | " + " | ".join(cells) + f" | {_mean_ci([e['first25_train_ring_rate'] for e in entries])} | "
              f"{_km([e['pushes_to_first_reliable'] for e in entries], NEW_PUSHES)} | {_km(to90, NEW_PUSHES)} |")
    print("\n| robot on the unseen panel, first 25 training pushes | distinct patches pressed | share on patches the "
          "trained robot had pressed | median forward error (px) |\n|---|---|---|---|")
    for name in ("carried", "fresh", "forward_only"):
        entries = [r["new_panel"][name] for r in rows]
        print(f"| {name} | {np.mean([e['distinct_patches_first25'] for e in entries]):.1f} | "
              f"{_mean_ci([e['old_pressed_share_first25'] for e in entries])} | "
              f"{np.nanmedian([e['forward_error_px_first25'] for e in entries]):.1f} |")
    carried = np.array([r["new_panel"]["carried"]["curve"]["0"] for r in rows])
    fresh = np.array([r["new_panel"]["fresh"]["curve"]["0"] for r in rows])
    print(f"\nsuccess at 0 pushes, carried / fresh: {carried.mean():.3f} / {fresh.mean():.3f} = "
          f"{carried.mean() / max(fresh.mean(), 1e-9):.1f}x")
    moved = [r for r in rows if "moved" in r]
    if moved:
        print(f"\nmoved panel: {len(moved)} seeds {sorted(r['seed'] for r in moved)}")
        print("\n| shift (px) | success right after | pushes to success >= 90 % (KM median) | noticed at the change "
              "| memory cells forgotten (median) |\n|---|---|---|---|---|")
        for shift in MOVES_PX:
            entries = [r["moved"][str(shift)] for r in moved]
            print(f"| {shift} | {_mean_ci([e['success'][0] for e in entries])} | "
                  f"{_km([e['pushes_to_success_90_after'] for e in entries], MOVE_PUSHES)} | "
                  f"{sum(e['noticed_push'] == 0 for e in entries)}/{len(entries)} | "
                  f"{np.median([e['forgotten_cells'] for e in entries]):g} |")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="4000-4019")
    parser.add_argument("--family", default="classic")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--moves", action="store_true", help="Also the moved-panel experiment.")
    parser.add_argument("--robots", help="Folder to save each seed's trained robot in (or read it from).")
    parser.add_argument("--only-moves", action="store_true",
                        help="Only the moved-panel experiment, on the robots saved in --robots.")
    parser.add_argument("--out", default="buttons_changes.jsonl")
    parser.add_argument("--report", metavar="JSONL", nargs="+")
    parser.add_argument("--live-reachable", action="store_true",
                        help="Print, per seed and shift, the patches of the moved panel where a press rings.")
    parser.add_argument("--diagnose-new-panel", action="store_true",
                        help="Replay the carried robot's first checkpoint on the unseen panel (needs --robots).")
    args = parser.parse_args(argv)
    if args.diagnose_new_panel:
        keys = ("seed", "success_at_0", "ringing_patches", "top5_reachable_ringing", "max_p_visual_ringing",
                "median_p_visual_chosen", "median_forward_error_px")
        print("| " + " | ".join(keys) + " |\n" + "|---" * len(keys) + "|")
        for seed in _seeds(args.seeds):
            row = new_panel_diagnosis(seed, args.family, args.robots)
            print("| " + " | ".join(f"{row[k]:.2f}" if isinstance(row[k], float) else str(row[k]) for k in keys)
                  + " |", flush=True)
        return
    if args.live_reachable:
        print("| seed | " + " | ".join(f"{shift} px" for shift in MOVES_PX) + " |")
        print("|---" * (len(MOVES_PX) + 1) + "|")
        for seed in _seeds(args.seeds):
            print(f"| {seed} | " + " | ".join(str(live_reachable(seed, args.family, shift))
                                              for shift in MOVES_PX) + " |", flush=True)
        return
    if args.report:
        report(args.report)
        return
    seeds = _seeds(args.seeds)
    out = Path(args.out)
    done = set()
    if out.exists():
        done = {json.loads(line)["seed"] for line in out.read_text().splitlines() if line.strip()}
    todo = [s for s in seeds if s not in done]
    if args.only_moves:  # the seeds whose trained robot was saved
        todo = [s for s in todo if (Path(args.robots) / str(s) / "robot.json").is_file()]
    if args.workers > 1:
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(args.workers) as pool:
            futures = [pool.submit(one_seed, s, args.family, args.moves, args.robots, args.only_moves)
                       for s in todo]
            for future in as_completed(futures):
                _append(out, future.result())
    else:
        for s in todo:
            _append(out, one_seed(s, args.family, args.moves, args.robots, args.only_moves))


def _append(path: Path, row: dict) -> None:
    with open(path, "a") as handle:
        handle.write(json.dumps(row) + "\n")
    print(f"seed {row['seed']}: {row['seconds']:.0f} s", file=sys.stderr, flush=True)


if __name__ == "__main__":
    main()
