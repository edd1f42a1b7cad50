"""Self-detection decision times: the anytime-valid schedule-redraw test against the look-based stream.

1. Varied synthetic recordings with self features (3-6 joints, 15-60 fps, 60-150 s, dropouts up
   to 25%, jitter up to 1 px), two schedule families: ``uniform`` (gaps 0.8-2.5 s, the simulated
   world's law) and ``exponential`` (0.5 s + Exp(1 s), the synthetic default). Per test: decision
   time of the self features (median and quartiles over features; a self feature never declared
   counts as missed), accuracy of the final decisions, false self, and (feature, joint) pairs right.
2. Null benchmark: recordings without self features; the rate of recordings with any false self
   (two-sided 95% Clopper-Pearson interval).
3. Speed: a 10-minute, 30 fps, 20-feature recording fitted with the sequential test, against the
   circular-shift fit in the same process.

Tests compared: ``betting`` (schedule-redraw with the true law), ``betting-empirical`` (the
recording's own gaps resampled: the law assumed, not known), ``looks`` (circular shift, declustered
p-values, at the 3 default looks 20, 40, 80 s), ``transfer-entropy`` (T(D -> M), circular-shift
null, same looks); and the versions before this round: ``betting-per-frame`` (M from consecutive
frames, ``window_s=0``) and ``looks-plain-8`` (plain ``(k+1)/(n+1)`` circular-shift p-values, 8 looks
10 s x 1.5^k, per-frame M).

Run:  flock /tmp/thomas-heavy.lock .venv/bin/python benchmarks/selfdetect_sequential.py --mixed 60 --null 200
(``--methods betting,looks`` runs a subset.)
Timings are wall-clock on whatever machine runs it (noisy on a shared machine).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pandas as pd
from scipy.stats import binomtest

from thomas.selfdetect import LookSchedule, MovementThreshold, SelfDetector, UniformGaps, synthetic_recording
from thomas.selfdetect.estimator import frames_from_tables
from thomas.selfdetect.tests import CircularShiftTest

ALPHA = 0.05
FAMILIES = ("uniform", "exponential")
METHODS = ("betting", "betting-empirical", "looks", "transfer-entropy", "betting-per-frame", "looks-plain-8")
PER_FRAME = MovementThreshold(window_s=0.0)
OLD_LOOKS = LookSchedule(first_s=10.0, ratio=1.5, n_looks=8)
JOINT_METHODS = ("betting", "betting-per-frame")


def recording_for(seed: int, family: str, *, with_self: bool = True):
    rng = np.random.default_rng(seed)
    n_joints = int(rng.integers(3, 7))
    schedule = UniformGaps(0.8, 2.5) if family == "uniform" else None
    if with_self:
        return synthetic_recording(seed, n_arm=n_joints, law=schedule)
    return synthetic_recording(seed, n_arm=0, n_hand=0, n_other_robot=4, n_other_agent=2, law=schedule)


def detector_for(method: str, recording, *, joints: bool) -> SelfDetector:
    if method == "betting":
        return SelfDetector(test="schedule-redraw", law=recording.law, estimate_delay=joints, joints=joints)
    if method == "betting-per-frame":
        return SelfDetector(test="schedule-redraw", law=recording.law, estimate_delay=joints, joints=joints,
                            threshold=PER_FRAME)
    if method == "looks-plain-8":
        return SelfDetector(test=CircularShiftTest(cluster_quantile=None), looks=OLD_LOOKS, threshold=PER_FRAME,
                            estimate_delay=False, joints=False)
    if method == "betting-empirical":
        return SelfDetector(test="schedule-redraw", estimate_delay=False, joints=False)
    if method == "transfer-entropy":
        return SelfDetector(test="transfer-entropy", estimate_delay=False, joints=False)
    return SelfDetector(test="circular-shift", estimate_delay=False, joints=False)


def mixed(n: int, first_seed: int, methods=METHODS) -> pd.DataFrame:
    rows = []
    for i in range(n):
        family = FAMILIES[i % 2]
        seed = first_seed + i
        recording = recording_for(seed, family)
        joint_names = sorted(set(recording.commands["joint"]))
        for method in methods:
            started = time.perf_counter()
            detector = detector_for(method, recording, joints=method in JOINT_METHODS)
            detector.fit(recording.commands, recording.tracks)
            seconds = time.perf_counter() - started
            for r in detector.results_:
                is_self = recording.is_self[r.feature]
                truth = set(recording.joints[r.feature])
                rows.append({
                    "seed": seed, "family": family, "method": method, "feature": r.feature,
                    "kind": recording.truth[r.feature], "self": is_self, "decision": r.decision,
                    "correct": r.decision == ("self" if is_self else "not self"),
                    "decided_at_s": r.decided_at_s, "n_commands": r.n_commands_at_decision,
                    "joints_right": sum((j in truth) == (j in r.joints) for j in joint_names)
                    if method in JOINT_METHODS else np.nan,
                    "joints_total": len(joint_names) if method in JOINT_METHODS else np.nan,
                    "fit_s": seconds,
                })
    return pd.DataFrame(rows)


def report_mixed(frame: pd.DataFrame) -> None:
    print(f"\n## Decision times: {frame['seed'].nunique()} synthetic recordings with self features, alpha {ALPHA}")
    print("| test | schedule | self features | median s | quartiles s | missed | commands at decision (median) "
          "| accuracy | false self | s per recording |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for method in [m for m in METHODS if m in set(frame['method'])]:
        for family in (*FAMILIES, "all"):
            part = frame[(frame["method"] == method) & ((frame["family"] == family) | (family == "all"))]
            selves = part[part["self"]]
            times = selves["decided_at_s"].dropna().to_numpy(dtype=float)
            missed = int(selves["decided_at_s"].isna().sum())
            q1, q2, q3 = (np.quantile(times, [0.25, 0.5, 0.75]) if times.size else (np.nan,) * 3)
            false_self = float((part.loc[~part["self"], "decision"] == "self").mean())
            per_run = part.groupby("seed")["fit_s"].first().mean()
            n_commands = np.nanmedian(selves["n_commands"].to_numpy(dtype=float)) if times.size else np.nan
            print(f"| {method} | {family} | {len(selves)} | {q2:.1f} | {q1:.1f}-{q3:.1f} | {missed} | {n_commands:.0f} "
                  f"| {part['correct'].mean():.3f} | {false_self:.3f} | {per_run:.2f} |")
    for method in JOINT_METHODS:
        betting = frame[frame["method"] == method]
        if betting.empty:
            continue
        selves = betting[betting["self"]]
        print(f"\n{method}: (feature, joint) pairs right, self features: "
              f"{selves['joints_right'].sum() / selves['joints_total'].sum():.3f} "
              f"({int(selves['joints_total'].sum())} pairs); all features: "
              f"{betting['joints_right'].sum() / betting['joints_total'].sum():.3f}")


def null(n: int, first_seed: int, methods=METHODS) -> None:
    rows = []
    started = time.perf_counter()
    for i in range(n):
        family = FAMILIES[i % 2]
        recording = recording_for(first_seed + i, family, with_self=False)
        for method in methods:
            detector = detector_for(method, recording, joints=False).fit(recording.commands, recording.tracks)
            final = any(r.decision == "self" for r in detector.results_)
            rows.append({"family": family, "method": method, "final": final, "stream": bool(detector.decided_at),
                         "any": final or bool(detector.decided_at)})
    frame = pd.DataFrame(rows)
    print(f"\n## Null benchmark: {n} recordings without self features (4 other-robot markers, 2 agents, 2 static, "
          f"2 drifting; both schedule families), alpha {ALPHA}")
    print("| test | schedule | recordings | any false self | 95% interval | by the final test | by the stream |")
    print("|---|---|---|---|---|---|---|")
    for method in methods:
        for family in (*FAMILIES, "all"):
            part = frame[(frame["method"] == method) & ((frame["family"] == family) | (family == "all"))]
            count = int(part["any"].sum())
            interval = binomtest(count, len(part)).proportion_ci(confidence_level=0.95)
            print(f"| {method} | {family} | {len(part)} | {count} = {count / len(part):.3f} | "
                  f"[{interval.low:.3f}, {interval.high:.3f}] | {int(part['final'].sum())} | {int(part['stream'].sum())} |")
    print(f"({time.perf_counter() - started:.0f} s)")


def _resident_mib() -> float:
    """Current resident memory of this process, MiB (Linux ``/proc/self/statm``)."""
    import os

    with open("/proc/self/statm") as handle:
        pages = int(handle.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def stream_speed(minutes: float, n_features: int = 100, fps: float = 30.0) -> None:
    """Stream a long recording frame by frame through ``SelfDetector.update`` (gap-permutation):
    wall and CPU time per simulated minute, the real-time factors, the frames the stream keeps and the
    resident memory at the end of each minute (the input is converted to frames one minute at a
    time, so the memory is the detector's plus the generated tables, which stay constant)."""
    n_other = max(n_features - 12, 0)
    recording = synthetic_recording(
        5, duration_s=60.0 * minutes + 1.0, fps=fps, n_arm=5, n_hand=1, n_other_robot=n_other // 2,
        n_other_agent=2, n_static=n_other - n_other // 2, n_drift=4, babbling="single",
    )
    commands, tracks = recording.commands[["t"]], recording.tracks
    detector = SelfDetector(test="gap-permutation", joints=False, estimate_delay=False)
    track_t = tracks["t"].to_numpy()
    command_t = commands["t"].to_numpy()
    per_minute = []
    previous_last = -np.inf
    for k in range(int(np.ceil(recording.duration_s / 60.0))):
        part = tracks.iloc[np.searchsorted(track_t, 60.0 * k): np.searchsorted(track_t, 60.0 * (k + 1))]
        if not len(part):
            continue
        # a command belongs to the first frame at or after it: those after the previous part's
        # last frame, up to this part's last frame
        last = float(part["t"].iloc[-1])
        issued = commands.iloc[np.searchsorted(command_t, previous_last, side="right"):
                               np.searchsorted(command_t, last, side="right")]
        previous_last = last
        frames = frames_from_tables(issued, part)
        started, cpu = time.perf_counter(), time.process_time()
        for frame in frames:
            detector.update(frame)
        seconds, cpu = time.perf_counter() - started, time.process_time() - cpu
        if len(frames) >= 0.9 * 60.0 * fps:  # whole minutes only
            per_minute.append((seconds, cpu, detector._stream.grid.frames.size, _resident_mib()))
    n = tracks["feature"].nunique()
    print(f"\n## Streaming: {minutes:g} min, {fps:g} fps, {n} features, gap-permutation, update() per frame")
    for k, (seconds, cpu, kept, mib) in enumerate(per_minute, 1):
        print(f"minute {k}: {seconds:.2f} s wall ({60.0 / seconds:.0f}x real time), {cpu:.2f} s CPU "
              f"({60.0 / cpu:.0f}x), {kept} frames kept, resident {mib:.0f} MiB")


def speed(repeats: int = 3) -> None:
    recording = synthetic_recording(
        3, duration_s=600.0, fps=30.0, n_arm=5, n_hand=1, n_other_robot=6, n_other_agent=2, n_static=3, n_drift=3
    )
    n_features = recording.tracks["feature"].nunique()
    timings = {}
    for name, make in (
        ("sequential (decisions only)", lambda: SelfDetector(test="schedule-redraw", law=recording.law,
                                                              estimate_delay=False, joints=False)),
        ("sequential + joints + delays", lambda: SelfDetector(test="schedule-redraw", law=recording.law)),
        ("circular shift, looks (baseline)", lambda: SelfDetector(test="circular-shift", estimate_delay=False, joints=False)),
    ):
        best = np.inf
        for _ in range(repeats):
            started = time.perf_counter()
            detector = make().fit(recording.commands, recording.tracks)
            best = min(best, time.perf_counter() - started)
        timings[name] = best
        declared = sum(r.decision == "self" for r in detector.results_)
    print(f"\n## Speed: 600 s, 30 fps, {n_features} features (best of {repeats})")
    base = timings["circular shift, looks (baseline)"]
    for name, seconds in timings.items():
        print(f"{name}: {seconds:.2f} s ({seconds / base:.2f} x the circular-shift fit)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mixed", type=int, default=60)
    parser.add_argument("--null", type=int, default=200)
    parser.add_argument("--first-seed", type=int, default=40_000)
    parser.add_argument("--speed-only", action="store_true")
    parser.add_argument("--stream-speed", type=float, default=0.0,
                        help="stream this many minutes of a 30 fps recording through update() and stop")
    parser.add_argument("--stream-features", type=int, default=100, help="features of the --stream-speed recording")
    parser.add_argument("--csv", default=None, help="write the per-feature rows of the mixed benchmark here")
    parser.add_argument("--methods", default=",".join(METHODS), help="comma-separated subset of " + ", ".join(METHODS))
    parser.add_argument("--no-speed", action="store_true", help="skip the 10-minute speed recording")
    args = parser.parse_args()
    if args.stream_speed:
        stream_speed(args.stream_speed, n_features=args.stream_features)
        return
    methods = tuple(m for m in args.methods.split(",") if m)
    unknown = sorted(set(methods) - set(METHODS))
    if unknown:
        parser.error(f"unknown --methods {unknown}; choose from {', '.join(METHODS)}")
    if args.speed_only or (args.mixed and not args.no_speed):
        speed()
    if args.speed_only:
        return
    if args.mixed:
        frame = mixed(args.mixed, args.first_seed, methods)
        if args.csv:
            frame.to_csv(args.csv, index=False)
        report_mixed(frame)
    if args.null:
        null(args.null, args.first_seed + 100_000, methods)


if __name__ == "__main__":
    main()
