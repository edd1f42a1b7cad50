"""Benchmarks of the information core's hot paths, each against a plain baseline in the same run.

Run: ``.venv/bin/python benchmarks/information.py`` (about a minute). Prints a table of best-of-k
wall-clock times. Targets: MI of 10^7 samples (binary × 50 bins) <= 30 ms and >= 100×
faster than ``sklearn.metrics.mutual_info_score``; the circular-shift null over all N shifts at
N = 10^5 < 1 s; the iid null with 1000 draws at N = 10^5 < 50 ms; the same MI on int64
codes <= 20 ms, >= 100x sklearn, within 2x of the uint8 time. On a shared machine the figures
are noisy: rerun when it is idle.
"""

from __future__ import annotations

import os
import time
from typing import Callable

import numpy as np
from sklearn.metrics import mutual_info_score

from thomas.information.entropy import ESTIMATORS, entropy
from thomas.information.mutual_information import contingency_table, mutual_information
from thomas.information.significance import circular_shift_mi, iid_permutation_test

SEED = 0
MI_SAMPLES = 10**7
DELAY_BINS = 50
NULL_SAMPLES = 10**5
NULL_DRAWS = 1000
BASELINE_SHIFTS = 200  # explicit np.roll shifts timed, then scaled to all N shifts
BASELINE_PERMUTATIONS = 50  # explicit shuffles timed, then scaled to NULL_DRAWS
HISTOGRAMS = (10_000, 50)  # rows × bins for the estimator table


CPU_TIMES: list[float] = []  # best CPU time of the latest best_time call, for the cpu column


def best_time(function: Callable[[], object], repeats: int) -> float:
    """Smallest wall-clock time of ``repeats`` calls, in seconds (after one warm-up call).

    Also records the smallest process CPU time in :data:`CPU_TIMES`: on a loaded machine the CPU
    time of this single-threaded code is close to what the wall time would be when idle.
    """
    function()
    times, cpu = [], []
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        function()
        times.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    CPU_TIMES.append(min(cpu))
    return min(times)


def row(name: str, seconds: float, baseline_name: str, baseline_seconds: float, target: str, cpu: float) -> None:
    ratio = baseline_seconds / seconds
    print(
        f"{name:<44} {seconds * 1e3:>10.2f} ms {cpu * 1e3:>9.2f} ms   {baseline_name:<34} "
        f"{baseline_seconds * 1e3:>10.1f} ms  {ratio:>8.1f}x   {target}"
    )


def main() -> None:
    rng = np.random.default_rng(SEED)
    print(f"machine: {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f} (1 min)")
    print(f"{'case':<44} {'thomas wall':>13} {'(cpu)':>12}   {'baseline (wall)':<34} {'':>13}  {'speed-up':>9}   target")

    x = rng.integers(0, 2, MI_SAMPLES).astype(np.uint8)
    y = rng.integers(0, DELAY_BINS, MI_SAMPLES).astype(np.uint8)
    ours = best_time(lambda: mutual_information(x, y), repeats=15)
    ours_cpu = CPU_TIMES[-1]
    sklearn_time = best_time(lambda: mutual_info_score(x, y), repeats=2)
    assert abs(mutual_information(x, y, base=np.e) - mutual_info_score(x, y)) < 1e-9
    row("MI, N=1e7, 2x50 bins (uint8)", ours, "sklearn mutual_info_score", sklearn_time, "<= 30 ms, >= 100x", ours_cpu)
    x64, y64 = x.astype(np.int64), y.astype(np.int64)
    ours64 = best_time(lambda: mutual_information(x64, y64), repeats=15)
    ours64_cpu = CPU_TIMES[-1]
    sklearn64 = best_time(lambda: mutual_info_score(x64, y64), repeats=2)
    row("MI, N=1e7, 2x50 bins (int64)", ours64, "sklearn mutual_info_score", sklearn64, "<= 20 ms, >= 100x", ours64_cpu)
    print(f"{'  int64 / uint8 (wall, cpu)':<44} {ours64 / ours:>10.2f} x  {ours64_cpu / ours_cpu:>8.2f} x   target <= 2x")
    bincount = best_time(lambda: np.bincount(x.astype(np.intp) * DELAY_BINS + y, minlength=2 * DELAY_BINS), 5)
    table_time = best_time(lambda: contingency_table(x, y), 15)
    row("  contingency table only", table_time, "np.bincount(x*50+y)", bincount, "", CPU_TIMES[-1])

    x_null, y_null = x[:NULL_SAMPLES], y[:NULL_SAMPLES]
    ours = best_time(lambda: circular_shift_mi(x_null, y_null), repeats=5)
    ours_cpu = CPU_TIMES[-1]
    start = time.perf_counter()
    for shift in range(BASELINE_SHIFTS):
        mutual_information(x_null, np.roll(y_null, -shift))
    explicit = (time.perf_counter() - start) / BASELINE_SHIFTS * NULL_SAMPLES
    row("circular-shift MI, all 1e5 shifts, 2x50", ours, "np.roll + MI per shift (scaled)", explicit, "< 1 s", ours_cpu)

    ours = best_time(lambda: iid_permutation_test(x_null, y_null, NULL_DRAWS, seed=1), repeats=9)
    ours_cpu = CPU_TIMES[-1]
    start = time.perf_counter()
    for _ in range(BASELINE_PERMUTATIONS):
        mutual_information(x_null, rng.permutation(y_null))
    shuffles = (time.perf_counter() - start) / BASELINE_PERMUTATIONS * NULL_DRAWS
    row("iid null, 1000 draws, N=1e5, 2x50", ours, "1000 shuffles + MI (scaled)", shuffles, "< 50 ms", ours_cpu)

    counts = rng.poisson(3.0, size=HISTOGRAMS)
    loop_time = best_time(lambda: [entropy(r) for r in counts[:1000]], repeats=3) * HISTOGRAMS[0] / 1000
    for name in ESTIMATORS:
        ours = best_time(lambda: entropy(counts, name), repeats=3 if name != "nsb" else 1)
        row(f"entropy '{name}', {HISTOGRAMS[0]} rows x {HISTOGRAMS[1]} bins", ours, "plug-in, Python loop over rows", loop_time, "", CPU_TIMES[-1])


if __name__ == "__main__":
    main()
