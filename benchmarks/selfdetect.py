"""Self-detection on synthetic recordings: calibration, accuracy, and the speed of the FFT null.

1. Calibration: recordings with **no** self features (other robots babbling on their own
   schedules with the same delay law, a bursty agent, static and drifting markers; jitter up to
   1 px, dropouts up to 25%, 15-60 fps, 60-150 s). Reports the per-feature false-positive rate
   P(p <= alpha) of the circular-shift and G-tests, the per-recording rate of any false "self"
   after BH (batch) and of any false "self" ever declared by the stream monitor.
2. Accuracy on recordings *with* self features (arm markers, hand), per feature kind.
3. Speed: MI at all N circular shifts by FFT vs a plain loop of np.roll + contingency table.

Run:  .venv/bin/python benchmarks/selfdetect.py --null 200 --mixed 50
Timings are wall-clock on whatever machine runs it (noisy on a shared machine).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import pandas as pd

from thomas.information.mutual_information import contingency_table, mutual_information_table
from thomas.information.significance import circular_shift_mi
from thomas.selfdetect.estimator import SelfDetector
from thomas.selfdetect.synthetic import synthetic_recording

ALPHA = 0.05


def calibration(n_recordings: int, first_seed: int) -> None:
    per_feature = {"circular-shift": [], "g-test": []}
    any_batch, any_stream = [], []
    started = time.perf_counter()
    for i in range(n_recordings):
        recording = synthetic_recording(first_seed + i, n_arm=0, n_hand=0, n_other_robot=4, n_other_agent=2)
        for test in per_feature:
            detector = SelfDetector(test=test, alpha=ALPHA, estimate_delay=False)
            detector.fit(recording.commands, recording.tracks)
            tested = [r for r in detector.results_ if r.decision != "undecided"]
            per_feature[test].extend(r.p_value for r in tested)
            if test == "circular-shift":
                any_batch.append(any(r.decision == "self" for r in tested))
                any_stream.append(bool(detector.decided_at))
    seconds = time.perf_counter() - started
    n = len(per_feature["circular-shift"])
    print(f"\n## Calibration: {n_recordings} recordings without self features ({n} features), alpha = {ALPHA}")
    for test, p in per_feature.items():
        p = np.asarray(p)
        rate = float(np.mean(p <= ALPHA))
        half = 1.96 * np.sqrt(rate * (1 - rate) / p.size)
        print(f"per-feature P(p <= alpha), {test:15s}: {rate:.3f}  (95% CI +- {half:.3f})")
    for name, hits in (("batch, BH across features", any_batch), ("stream, any look", any_stream)):
        rate = float(np.mean(hits))
        half = 1.96 * np.sqrt(max(rate * (1 - rate), 1e-12) / len(hits))
        print(f"recordings with any false self, {name:26s}: {rate:.3f}  (95% CI +- {half:.3f})")
    print(f"({seconds:.1f} s)")


def accuracy(n_recordings: int, first_seed: int) -> None:
    rows = []
    started = time.perf_counter()
    for i in range(n_recordings):
        recording = synthetic_recording(first_seed + i)
        for correction in ("bh", "holm"):
            detector = SelfDetector(test="circular-shift", alpha=ALPHA, correction=correction, estimate_delay=False)
            detector.fit(recording.commands, recording.tracks)
            rows.extend(
                {
                    "correction": correction,
                    "seed": first_seed + i,
                    "kind": recording.truth[r.feature],
                    "called self": r.decision == "self",
                    "undecided": r.decision == "undecided",
                    "correct": r.decision == ("self" if recording.is_self[r.feature] else "not self"),
                    "decided_at_s": r.decided_at_s,
                }
                for r in detector.results_
            )
    frame = pd.DataFrame(rows)
    seconds = time.perf_counter() - started
    print(f"\n## Accuracy: {n_recordings} synthetic recordings with self features (circular shift, alpha {ALPHA})")
    for correction, part in frame.groupby("correction"):
        print(f"\n### correction = {correction}")
        print(f"feature accuracy {part['correct'].mean():.4f}; "
              f"recordings all right {part.groupby('seed')['correct'].all().mean():.3f}")
        table = part.groupby("kind").agg(
            features=("correct", "size"), called_self=("called self", "mean"), undecided=("undecided", "mean")
        )
        print(table.to_string(float_format=lambda v: f"{v:.3f}"))
        times = part.loc[part["kind"].isin(["arm", "hand"]), "decided_at_s"].dropna()
        print(f"stream decision time of self features: median {times.median():.1f} s, 90% {times.quantile(0.9):.1f} s "
              f"({len(times)}/{int(part['kind'].isin(['arm', 'hand']).sum())} declared)")
    print(f"({seconds:.1f} s)")


def speed(n: int = 4000, n_bins: int = 21, repeats: int = 3) -> None:
    rng = np.random.default_rng(0)
    moved = rng.integers(0, 2, size=n)
    delay = rng.integers(0, n_bins, size=n)
    circular_shift_mi(moved[:50], delay[:50])  # compile the numba kernels outside the timing
    contingency_table(moved[:50], delay[:50], 2, n_bins)
    started = time.perf_counter()
    for _ in range(repeats):
        fast = circular_shift_mi(moved, delay)
    fft_s = (time.perf_counter() - started) / repeats
    defined = np.ones(n, dtype=bool)
    started = time.perf_counter()
    for _ in range(repeats):  # the masked path of the engine, as the detector calls it
        masked = circular_shift_mi(moved, delay, n_x=2, n_y=n_bins, x_mask=defined, y_mask=defined)
    masked_s = (time.perf_counter() - started) / repeats
    assert np.allclose(masked, fast, atol=1e-9)
    started = time.perf_counter()
    tables = np.stack([contingency_table(moved, np.roll(delay, -s), 2, n_bins) for s in range(n)])
    plain = mutual_information_table(tables)
    loop_s = time.perf_counter() - started
    assert np.allclose(fast, plain, atol=1e-9)
    print(f"\n## Speed: MI at all {n} circular shifts ({n_bins} delay bins)")
    print(f"FFT (information core) {fft_s * 1e3:.1f} ms, masked FFT (information core, as selfdetect calls it) {masked_s * 1e3:.1f} ms, "
          f"plain loop {loop_s * 1e3:.1f} ms; ratio loop/FFT {loop_s / fft_s:.0f}x, loop/masked {loop_s / masked_s:.0f}x")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--null", type=int, default=200, help="recordings without self features")
    parser.add_argument("--mixed", type=int, default=50, help="recordings with self features")
    parser.add_argument("--first-seed", type=int, default=10_000)
    parser.add_argument("--speed-only", action="store_true")
    args = parser.parse_args()
    speed()
    if args.speed_only:
        return
    if args.null:
        calibration(args.null, args.first_seed)
    accuracy(args.mixed, args.first_seed + 100_000)


if __name__ == "__main__":
    main()
