"""Active against random single-joint babbling in the MuJoCo world: how soon the robot knows its body.

For every seed the robot babbles twice with the same schedule (command times), the same world
(second arm, distractors, tracking jitter) and the same length: once picking each command's joint
uniformly (``babbling="single"``), once from its own evidence (``babbling="active"``,
:mod:`thomas.sim.active_babbling`). Each recording is analysed by the default test of
``thomas selfdetect`` (gap-permutation: no law, anytime-valid; it stays exact on active
recordings, docs/selfdetect.md, Active babbling). Per recording:

* ``all_self_s_all``: the time by which every one of the robot's seven markers is declared self
  (the latest ``decided_at_s``); a marker never declared (never seen, or seen too little) makes it
  infinite: censored, never dropped;
* ``joints_right_s_all``: the first checkpoint (every ``--checkpoint`` seconds) at which, fitted
  on the recording up to then, every self marker is declared and every (marker, joint) pair is
  right against :data:`JOINT_TRUTH` (35 pairs), and they are still right on the whole recording;
  infinite if never;
* ``pairs_right_all``: the share of the 35 pairs right on the whole recording;
* the same over the six markers other than the turret (``_six``, :data:`MARKER_SETS`).

The summary gives the medians per policy, the paired ratio of medians (active / random) with a
percentile bootstrap interval over seeds (censored runs count as infinitely late), and how often
active was sooner.

Run:  MUJOCO_GL=egl .venv/bin/python benchmarks/selfdetect_active.py --seeds 20 --first-seed 9100
      --duration 120 --out active.csv
      (``--summarise active.csv [more.csv ...]`` reprints the summary of saved rows.)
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
#: Marker sets the times are measured over: all seven self markers (the goal), and the six
#: other than the turret (it hides behind the arm unless the waist is near one end of its range,
#: and neither policy declared it within 120 s on most development seeds).
MARKER_SETS = {"all": tuple(JOINT_TRUTH), "six": tuple(m for m in JOINT_TRUTH if m != "turret")}
#: Bootstrap resamples of the seeds.
N_BOOTSTRAP = 2000
#: Interval level of the bootstrap.
LEVEL = 0.95


def _truncate(run, t_s: float) -> tuple[pd.DataFrame, pd.DataFrame]:
    return run.commands[run.commands["t"] <= t_s], run.tracks[run.tracks["t"] <= t_s]


def _pairs_right(detector: SelfDetector, markers: tuple[str, ...], joints: list[str]) -> int:
    found = {r.feature: set(r.joints) for r in detector.results_ if r.decision == "self"}
    return sum((j in JOINT_TRUTH[feature]) == (j in found.get(feature, set())) and (feature in found)
               for feature in markers for j in joints)


def _fit(commands, tracks, seed: int) -> SelfDetector:
    detector = SelfDetector(test="gap-permutation", joints=True, estimate_delay=True, seed=seed)
    return detector.fit(commands, tracks)


def evaluate(run, seed: int, policy: str, checkpoint_s: float) -> dict:
    """One recording's times, for every marker set of :data:`MARKER_SETS` (module docstring)."""
    joints = sorted(set(run.commands["joint"]))
    detector = _fit(run.commands, run.tracks, seed)
    decided = {r.feature: r.decided_at_s for r in detector.results_ if r.decision == "self"}
    row = {"seed": seed, "policy": policy,
           "false_self": sum(run.truth.get(r.feature) != "self" for r in detector.results_ if r.decision == "self"),
           "self_declared": sum(feature in decided for feature in JOINT_TRUTH)}
    pending = {}
    for name, markers in MARKER_SETS.items():
        times = [decided.get(feature) for feature in markers]
        row[f"all_self_s_{name}"] = max(times) if all(t is not None for t in times) else math.inf
        n_pairs = len(markers) * len(joints)
        row[f"pairs_right_{name}"] = _pairs_right(detector, markers, joints) / n_pairs
        row[f"joints_right_s_{name}"] = math.inf
        if math.isfinite(row[f"all_self_s_{name}"]) and row[f"pairs_right_{name}"] == 1.0:
            pending[name] = checkpoint_s * math.ceil(row[f"all_self_s_{name}"] / checkpoint_s)
    t = min(pending.values(), default=math.inf)
    while pending and t < run.duration_s:
        prefix = _fit(*_truncate(run, t), seed)
        for name in [n for n, start in pending.items() if start <= t]:
            markers = MARKER_SETS[name]
            if _pairs_right(prefix, markers, joints) == len(markers) * len(joints):
                row[f"joints_right_s_{name}"] = t
                del pending[name]
        t += checkpoint_s
    for name in pending:  # right on the whole recording only
        row[f"joints_right_s_{name}"] = run.duration_s
    counts = run.commands["joint"].value_counts()
    row.update({f"n_{j}": int(counts.get(j, 0)) for j in joints})
    return row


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
    for measure in [f"{m}_{name}" for name in MARKER_SETS for m in ("all_self_s", "joints_right_s")]:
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


def summarise_shares(frame: pd.DataFrame) -> pd.DataFrame:
    """Pairs right and markers declared on the whole recordings: means per policy, the paired mean
    difference (active - random) with a percentile bootstrap interval over seeds."""
    wide = frame.pivot(index="seed", columns="policy")
    rng = np.random.default_rng(1)
    rows = []
    for measure in ["self_declared"] + [f"pairs_right_{name}" for name in MARKER_SETS]:
        random, active = wide[measure]["single"].to_numpy(float), wide[measure]["active"].to_numpy(float)
        difference = active - random
        draws = difference[rng.integers(difference.size, size=(N_BOOTSTRAP, difference.size))].mean(axis=1)
        tail = 100 * (1 - LEVEL) / 2
        low, high = np.percentile(draws, [tail, 100 - tail])
        rows.append({"measure": measure, "random mean": random.mean(), "active mean": active.mean(),
                     "difference": difference.mean(), f"{LEVEL:.0%} bootstrap": f"[{low:.3f}, {high:.3f}]",
                     "active higher": int((difference > 0).sum()), "ties": int((difference == 0).sum())})
    return pd.DataFrame(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--first-seed", type=int, default=9000)
    parser.add_argument("--duration", type=float, default=120.0)
    parser.add_argument("--checkpoint", type=float, default=10.0, help="seconds between joint checks")
    parser.add_argument("--out", default=None, help="CSV of per-recording rows")
    parser.add_argument("--summarise", nargs="+", default=None, help="reprint the summary of saved CSVs")
    args = parser.parse_args()
    if args.summarise:
        frame = pd.concat([pd.read_csv(path) for path in args.summarise], ignore_index=True)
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
    print(f"false selves: random {frame.loc[frame.policy == 'single', 'false_self'].sum()}, "
          f"active {frame.loc[frame.policy == 'active', 'false_self'].sum()}")
    print(summarise_shares(frame).to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    print(summarise(frame).to_string(index=False, float_format=lambda v: f"{v:.2f}"))


if __name__ == "__main__":
    main()
