"""Self-detection without the babbling law: the gap-permutation test on recordings like a user's.

1. ``--accuracy N``: N synthetic recordings of one babbling design (``--babbling single`` by
   default: each command moves one joint), 5-6 joint arms, a hand, two other robots (three
   markers) on their own schedules, an agent, static and drifting markers, dropouts up to 25%,
   jitter up to 1 px, 15-60 fps, 60-150 s, schedule law drawn per recording from
   :data:`ACCURACY_LAWS`. Per test: features right of all, self features missed, median ``decided_at_s``
   of the self features (a self feature never declared counts as infinitely late), and
   (feature, joint) pairs right over every self feature (a feature not declared counts all
   its pairs wrong; non-self features are not counted).
2. ``--null N``: N recordings with no self feature (bursty other robots and agents, static and
   drifting markers), laws cycling through :data:`LAWS`: the share of recordings with any false
   self, with its two-sided 95% Clopper-Pearson interval, per test.

Seeds: development seeds start at 0 (``--first-seed 0``, what the defaults were tuned on);
the evaluation seeds, fixed before any result was seen, start at 100000.

Run:  .venv/bin/python benchmarks/selfdetect_lawfree.py --accuracy 8 --first-seed 100000
      .venv/bin/python benchmarks/selfdetect_lawfree.py --null 200 --first-seed 100000 --tests gap-permutation
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
import pandas as pd
from scipy.stats import binomtest

from thomas.selfdetect import SelfDetector, ShiftedExponentialGaps, UniformGaps, synthetic_recording
from thomas.selfdetect.tests import GapPermutationTest

ALPHA = 0.05
LAWS = (
    ShiftedExponentialGaps(0.5, 1.0),
    UniformGaps(0.8, 2.5),
    UniformGaps(0.4, 1.2),
    ShiftedExponentialGaps(0.3, 2.5),
)
"""Schedule laws of the null recordings (the other robots'), cycled through."""
ACCURACY_LAWS = LAWS[:2]
"""Laws of the recordings with self features: the synthetic default and the simulated world's."""
N_PERMUTATIONS = 499
TESTS = ("gap-permutation", "schedule-redraw", "circular-shift", "p-star", "transfer-entropy", "g-test")


def recording_for(seed: int, babbling: str, *, with_self: bool = True):
    rng = np.random.default_rng([seed, 21])
    law = ACCURACY_LAWS[int(rng.integers(len(ACCURACY_LAWS)))] if with_self else LAWS[seed % len(LAWS)]
    if with_self:
        return synthetic_recording(seed, n_arm=int(rng.integers(5, 7)), n_hand=1, n_other_robot=3,
                                   n_other_agent=1, n_static=2, n_drift=2, law=law, babbling=babbling)
    return synthetic_recording(seed, n_arm=0, n_hand=0, n_other_robot=4, n_other_agent=2, n_static=2,
                               n_drift=2, law=law, babbling=babbling)


def detector_for(test: str, recording, *, joints: bool, block_gaps: int | None = None) -> SelfDetector:
    law = recording.law if test == "schedule-redraw" else None
    if test == "gap-permutation" and block_gaps is not None:
        test = GapPermutationTest(block_gaps=block_gaps, n_permutations=N_PERMUTATIONS)
    return SelfDetector(test=test, law=law, joints=joints, estimate_delay=joints)


def accuracy(seeds, babbling: str, tests, block_gaps: int | None = None) -> pd.DataFrame:
    rows = []
    for seed in seeds:
        recording = recording_for(seed, babbling)
        for test in tests:
            started = time.perf_counter()
            detector = detector_for(test, recording, joints=True, block_gaps=block_gaps)
            detector.fit(recording.commands, recording.tracks)
            elapsed = time.perf_counter() - started
            for r in detector.results_:
                truth = recording.is_self[r.feature]
                true_joints = set(recording.joints[r.feature])
                all_joints = sorted(set(recording.commands["joint"]))
                found = set(r.joints)
                pairs = sum((j in found) == (j in true_joints) for j in all_joints) if r.self else 0
                rows.append({
                    "seed": seed, "test": test, "feature": r.feature, "truth": truth,
                    "right": bool(r.self) == truth, "decided_at_s": r.decided_at_s if r.self else None,
                    "pairs_right": pairs if truth else None, "pairs": len(all_joints) if truth else None,
                    "fit_s": elapsed, "duration_s": recording.duration_s,
                })
        print(f"seed {seed} done", flush=True)
    return pd.DataFrame(rows)


def summarise_accuracy(frame: pd.DataFrame) -> pd.DataFrame:
    out = []
    for test, group in frame.groupby("test", sort=False):
        selves = group[group["truth"]]
        times = selves["decided_at_s"].astype(float).fillna(math.inf).to_numpy()
        out.append({
            "test": test,
            "right": f"{int(group['right'].sum())}/{len(group)}",
            "self missed": int((~selves["right"]).sum()),
            "false self": int((~group[~group["truth"]]["right"]).sum()),
            "median decided_at_s": float(np.median(times)),
            "joint pairs right": float(selves["pairs_right"].sum() / selves["pairs"].sum()),
            "fit s / recording": float(group.groupby("seed")["fit_s"].first().mean()),
        })
    return pd.DataFrame(out)


def null(seeds, babbling: str, tests, block_gaps: int | None = None) -> pd.DataFrame:
    rows = []
    for seed in seeds:
        recording = recording_for(seed, babbling, with_self=False)
        for test in tests:
            detector = detector_for(test, recording, joints=False, block_gaps=block_gaps)
            detector.fit(recording.commands, recording.tracks)
            rows.append({"seed": seed, "test": test, "law": recording.law.describe(),
                         "any_false_self": any(r.self for r in detector.results_)})
    return pd.DataFrame(rows)


def summarise_null(frame: pd.DataFrame) -> pd.DataFrame:
    out = []
    for test, group in frame.groupby("test", sort=False):
        k, n = int(group["any_false_self"].sum()), len(group)
        interval = binomtest(k, n).proportion_ci(0.95, method="exact")
        out.append({"test": test, "recordings with a false self": f"{k}/{n}", "rate": k / n,
                    "95% CI": f"[{interval.low:.3f}, {interval.high:.3f}]"})
    return pd.DataFrame(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--accuracy", type=int, default=0, help="recordings with self features")
    parser.add_argument("--null", type=int, default=0, help="recordings without self features")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--babbling", default="single", choices=("single", "all", "subset"))
    parser.add_argument("--tests", default="gap-permutation,schedule-redraw,circular-shift")
    parser.add_argument("--block-gaps", type=int, default=None, help="gap-permutation block size (tuning)")
    parser.add_argument("--out", default=None, help="CSV prefix for the per-feature / per-recording rows")
    args = parser.parse_args()
    tests = [t for t in args.tests.split(",") if t]
    unknown = set(tests) - set(TESTS)
    if unknown:
        parser.error(f"unknown tests {sorted(unknown)}; choose from {', '.join(TESTS)}")
    if args.accuracy:
        frame = accuracy(range(args.first_seed, args.first_seed + args.accuracy), args.babbling, tests, args.block_gaps)
        if args.out:
            frame.to_csv(f"{args.out}_accuracy.csv", index=False)
        print(f"\n{args.accuracy} recordings, babbling {args.babbling}, seeds {args.first_seed}..")
        print(summarise_accuracy(frame).to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    if args.null:
        frame = null(range(args.first_seed, args.first_seed + args.null), args.babbling, tests, args.block_gaps)
        if args.out:
            frame.to_csv(f"{args.out}_null.csv", index=False)
        print(f"\n{args.null} null recordings, babbling {args.babbling}, seeds {args.first_seed}..")
        print(summarise_null(frame).to_string(index=False))


if __name__ == "__main__":
    main()
