"""Self-detection in the simulated MuJoCo world over many seeds: accuracy and time to decision.

Methods: the gap-permutation test (no law; also finds the joints), MI + circular shift, the sequential schedule-redraw test (the world's own schedule law,
uniform gaps; it also finds which joints move each marker, scored against :data:`JOINT_TRUTH`), G-test, the
proposal's p* bound (all four with BH across features, alpha = 0.05; circular shift also with Holm's
family-wise correction), and Stoytchev's
efferent-afferent delay classifier. Ground truth comes from the world (``self`` / ``other`` /
``static``). Time to decision = the stream look (10 s x 1.5^k, Bonferroni split) at which a
self feature was declared, median over the self features that were declared.

Run:  MUJOCO_GL=egl .venv/bin/python benchmarks/selfdetect_evaluation.py --seeds 20 --duration 60
(``--tracking projected`` by default: image tracking renders every frame and is ~100x slower;
``--babbling subset`` lets every command set a random subset of the joints, each with
probability 0.6, ``--babbling single`` one joint; default ``all``, all five;
``--window-s 0`` the per-frame movement variable M.)
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pandas as pd

from thomas.experiments.babbling import record_babbling
from thomas.selfdetect.delay import StoytchevClassifier
from thomas.selfdetect.estimator import SelfDetector
from thomas.selfdetect.variables import DEFAULT_FALSE_MOVE_RATE, DEFAULT_WINDOW_S, MovementThreshold
from thomas.sim.babbling import BABBLING_DESIGNS

#: Which of the robot's joints move each of its markers (assets/arm.xml): a marker on a link moves
#: with the joints between the base and that link, except a joint whose axis passes through the
#: marker (the fingertip sits on the wrist_roll axis, so rolling does not move it).
JOINT_TRUTH = {
    "turret": ("waist",),
    "upper_arm_low": ("waist", "shoulder"),
    "upper_arm_high": ("waist", "shoulder"),
    "forearm_near": ("waist", "shoulder", "elbow"),
    "forearm_far": ("waist", "shoulder", "elbow"),
    "wrist": ("waist", "shoulder", "elbow", "wrist_pitch", "wrist_roll"),
    "fingertip": ("waist", "shoulder", "elbow", "wrist_pitch"),
}

METHODS = ("gap-permutation", "circular-shift", "circular-shift+holm", "schedule-redraw", "g-test", "p-star", "stoytchev")
#: Methods that also report which joints move each self marker.
JOINT_METHODS = ("gap-permutation", "schedule-redraw")


def evaluate_run(run, seed: int, false_move_rate: float = DEFAULT_FALSE_MOVE_RATE,
                 window_s: float = DEFAULT_WINDOW_S) -> list[dict]:
    rows = []
    threshold = MovementThreshold(false_move_rate=false_move_rate, window_s=window_s)
    truth = run.truth
    for method in METHODS:
        started = time.perf_counter()
        if method == "stoytchev":
            variables = SelfDetector(test="circular-shift", estimate_delay=False, threshold=threshold).fit(run.commands, run.tracks).variables_
            baseline = StoytchevClassifier().fit(variables)
            decisions = baseline.decisions_
            decided_at = {}
            found_joints = {}
        else:
            options = {}
            if method == "schedule-redraw":  # the robot knows its babbling law
                options = {"law": run.law}
            test, _, correction = method.partition("+")
            detector = SelfDetector(
                test=test, correction=correction or "bh", estimate_delay=method in JOINT_METHODS, seed=seed,
                threshold=threshold, joints=method in JOINT_METHODS, **options
            )
            detector.fit(run.commands, run.tracks)
            decisions = {r.feature: r.decision for r in detector.results_}
            found_joints = {r.feature: set(r.joints) for r in detector.results_}
            decided_at = {r.feature: r.decided_at_s for r in detector.results_ if r.decided_at_s is not None}
        seconds = time.perf_counter() - started
        for feature, kind in truth.items():
            decision = decisions.get(feature, "unseen")
            rows.append(
                {
                    "seed": seed,
                    "method": method,
                    "feature": feature,
                    "kind": kind,
                    "decision": decision,
                    "correct": decision != "unseen" and (decision == "self") == (kind == "self"),
                    "decided_at_s": decided_at.get(feature, np.nan),
                    "joints_right": (
                        sum((j in JOINT_TRUTH.get(feature, ())) == (j in found_joints.get(feature, set()))
                            for j in sorted(set(run.commands["joint"])))
                        if method in JOINT_METHODS and kind == "self" and decision == "self" else np.nan
                    ),
                    "joints_total": (
                        run.commands["joint"].nunique()
                        if method in JOINT_METHODS and kind == "self" and decision == "self" else np.nan
                    ),
                    "method_seconds": seconds,
                }
            )
    return rows


def summarise(frame: pd.DataFrame) -> pd.DataFrame:
    seen = frame[frame["decision"] != "unseen"]
    out = []
    for method, rows in seen.groupby("method", sort=False):
        self_rows = rows[rows["kind"] == "self"]
        other_rows = rows[rows["kind"] == "other"]
        static_rows = rows[rows["kind"] == "static"]
        per_run = rows.groupby("seed")["correct"].all()
        times = self_rows["decided_at_s"].dropna()
        out.append(
            {
                "method": method,
                "accuracy": rows["correct"].mean(),
                "runs all right": per_run.mean(),
                "self called self": (self_rows["decision"] == "self").mean(),
                "other called self": (other_rows["decision"] == "self").mean(),
                "static called self": (static_rows["decision"] == "self").mean(),
                "undecided": (rows["decision"] == "undecided").mean(),
                "self declared by stream": self_rows["decided_at_s"].notna().mean(),
                "median decision time s": times.median() if len(times) else np.nan,
                "joint pairs right": rows["joints_right"].sum() / rows["joints_total"].sum()
                if rows["joints_total"].sum() > 0 else np.nan,
                "s per run": rows.groupby("seed")["method_seconds"].first().mean(),
            }
        )
    return pd.DataFrame(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--tracking", default="projected", choices=["projected", "image"])
    parser.add_argument("--false-move-rate", type=float, default=DEFAULT_FALSE_MOVE_RATE)
    parser.add_argument("--babbling", default="all", choices=BABBLING_DESIGNS)
    parser.add_argument("--window-s", type=float, default=DEFAULT_WINDOW_S)
    parser.add_argument("--out", default=None, help="CSV of per-feature rows")
    args = parser.parse_args()
    rows = []
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        started = time.perf_counter()
        run = record_babbling(args.duration, args.fps, seed, tracking=args.tracking,
                              babbling=args.babbling)
        recorded = time.perf_counter() - started
        rows.extend(evaluate_run(run, seed, args.false_move_rate, args.window_s))
        print(f"seed {seed}: recorded in {recorded:.1f} s, evaluated in {time.perf_counter() - started - recorded:.1f} s", flush=True)
    frame = pd.DataFrame(rows)
    if args.out:
        frame.to_csv(args.out, index=False)
    print(f"\n{args.seeds} seeds, {args.duration:g} s at {args.fps:g} fps, tracking={args.tracking}, alpha=0.05, "
          f"false-move rate {args.false_move_rate:g}, babbling {args.babbling}, "
          f"M window {args.window_s:g} s")
    print(summarise(frame).to_string(index=False, float_format=lambda v: f"{v:.3f}"))


if __name__ == "__main__":
    main()
