"""Active against random single-joint babbling in the MuJoCo world: how soon the robot knows its body.

For every seed the robot babbles twice with the same schedule (command times), the same world
(second arm, distractors, tracking jitter) and the same length: once picking each command's joint
uniformly (``babbling="single"``), once from its own evidence (``babbling="active"``,
:mod:`thomas.sim.active_babbling`). Each recording is analysed by the default test of
``thomas selfdetect`` (gap-permutation: no law, anytime-valid; it stays exact on active
recordings, docs/selfdetect.md, Active babbling). Per recording:

* ``all_self_s``: the time by which every one of the robot's seven markers is declared self
  (the latest ``decided_at_s``); a marker never declared (never seen, or seen too little) makes it
  infinite: censored at the recording's length, never dropped;
* ``joints_right_s``: the first checkpoint (every ``--checkpoint`` seconds) at which, fitted on the
  recording up to then, every self marker is declared and every (marker, joint) pair is right
  against :data:`JOINT_TRUTH` (35 pairs); infinite if never;
* ``pairs_right``: the share of the 35 pairs right on the whole recording.

The summary gives the medians per policy, the paired ratio of medians (active / random) with a
percentile bootstrap interval over seeds (censored runs count as infinitely late), and how often
active was sooner.

Run:  MUJOCO_GL=egl .venv/bin/python benchmarks/selfdetect_active.py --seeds 20 --first-seed 9100
      --duration 120 --out active.csv
      (``--summarise active.csv`` reprints the summary of saved rows.)
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
import pandas as pd

from selfdetect_evaluation import JOINT_TRUTH
from thomas.experiments.babbling import record_babbling
from thomas.selfdetect import SelfDetector

#: Policies compared, as ``record_babbling(babbling=...)``.
POLICIES = ("single", "active")
#: Bootstrap resamples of the seeds.
N_BOOTSTRAP = 2000
#: Interval level of the bootstrap.
LEVEL = 0.95


def _truncate(run, t_s: float) -> tuple[pd.DataFrame, pd.DataFrame]:
    return run.commands[run.commands["t"] <= t_s], run.tracks[run.tracks["t"] <= t_s]


def _pairs_right(detector: SelfDetector, joints: list[str]) -> int:
    found = {r.feature: set(r.joints) for r in detector.results_ if r.decision == "self"}
    return sum((j in truth) == (j in found.get(feature, set())) and (feature in found)
               for feature, truth in JOINT_TRUTH.items() for j in joints)


def evaluate(run, seed: int, policy: str, checkpoint_s: float) -> dict:
    """One recording's times (module docstring)."""
    joints = sorted(set(run.commands["joint"]))
    detector = SelfDetector(test="gap-permutation", joints=True, estimate_delay=True, seed=seed)
    detector.fit(run.commands, run.tracks)
    decided = {r.feature: r.decided_at_s for r in detector.results_ if r.decision == "self"}
    times = [decided.get(feature) for feature in JOINT_TRUTH]
    all_self_s = max(times) if all(t is not None for t in times) else math.inf
    false_self = sum(run.truth.get(r.feature) != "self" for r in detector.results_ if r.decision == "self")
    n_pairs = len(JOINT_TRUTH) * len(joints)
    pairs_right = _pairs_right(detector, joints)
    joints_right_s = math.inf
    if math.isfinite(all_self_s) and pairs_right == n_pairs:
        t = checkpoint_s * math.ceil(all_self_s / checkpoint_s)
        while t < run.duration_s:
            prefix = SelfDetector(test="gap-permutation", joints=True, estimate_delay=True, seed=seed)
            if _pairs_right(prefix.fit(*_truncate(run, t)), joints) == n_pairs:
                joints_right_s = t
                break
            t += checkpoint_s
        else:
            joints_right_s = run.duration_s
    counts = run.commands["joint"].value_counts()
    return {"seed": seed, "policy": policy, "all_self_s": all_self_s, "joints_right_s": joints_right_s,
            "pairs_right": pairs_right / n_pairs, "self_declared": sum(t is not None for t in times),
            "false_self": false_self, **{f"n_{j}": int(counts.get(j, 0)) for j in joints}}


def _median(values: np.ndarray) -> float:
    return float(np.median(values))  # inf sorts last: the median of censored runs is inf when half are


def paired_ratio(active: np.ndarray, random: np.ndarray, rng: np.random.Generator) -> tuple[float, float, float]:
    """Ratio of medians active / random and its percentile bootstrap interval over paired seeds."""
    def ratio(a, b):
        ma, mb = _median(a), _median(b)
        return ma / mb if math.isfinite(mb) else (0.0 if math.isfinite(ma) else math.nan)

    n = active.size
    draws = rng.integers(n, size=(N_BOOTSTRAP, n))
    ratios = np.array([ratio(active[d], random[d]) for d in draws])
    ratios = ratios[~np.isnan(ratios)]
    tail = 100 * (1 - LEVEL) / 2
    low, high = (np.percentile(ratios, [tail, 100 - tail]) if ratios.size else (math.nan, math.nan))
    return ratio(active, random), float(low), float(high)


def summarise(frame: pd.DataFrame) -> pd.DataFrame:
    """Medians per policy and the paired ratios (module docstring)."""
    wide = frame.pivot(index="seed", columns="policy")
    rng = np.random.default_rng(0)
    rows = []
    for measure in ("all_self_s", "joints_right_s"):
        random, active = wide[measure]["single"].to_numpy(float), wide[measure]["active"].to_numpy(float)
        estimate, low, high = paired_ratio(active, random, rng)
        rows.append({
            "measure": measure, "seeds": active.size,
            "random median s": _median(random), "active median s": _median(active),
            "random never": int(np.isinf(random).sum()), "active never": int(np.isinf(active).sum()),
            "ratio active/random": estimate, f"{LEVEL:.0%} bootstrap": f"[{low:.2f}, {high:.2f}]",
            "active sooner": int((active < random).sum()), "ties": int((active == random).sum()),
        })
    return pd.DataFrame(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--first-seed", type=int, default=9000)
    parser.add_argument("--duration", type=float, default=120.0)
    parser.add_argument("--checkpoint", type=float, default=10.0, help="seconds between joint checks")
    parser.add_argument("--out", default=None, help="CSV of per-recording rows")
    parser.add_argument("--summarise", default=None, help="reprint the summary of a saved CSV")
    args = parser.parse_args()
    if args.summarise:
        frame = pd.read_csv(args.summarise)
    else:
        rows = []
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            for policy in POLICIES:
                started = time.perf_counter()
                run = record_babbling(args.duration, 30.0, seed, tracking="projected", babbling=policy)
                rows.append(evaluate(run, seed, policy, args.checkpoint))
                print({k: v for k, v in rows[-1].items() if not k.startswith("n_")},
                      f"{time.perf_counter() - started:.1f} s", flush=True)
        frame = pd.DataFrame(rows)
        if args.out:
            frame.to_csv(args.out, index=False)
    print(frame.groupby("policy")[["pairs_right", "self_declared", "false_self"]].mean().to_string())
    print(summarise(frame).to_string(index=False, float_format=lambda v: f"{v:.2f}"))


if __name__ == "__main__":
    main()
