"""Frames per second of the 459-dim patch features: the fast numba path against the plain reference.

Usage::

    .venv/bin/python benchmarks/features.py                 # 640×480, float32, 1 and 2 threads
    .venv/bin/python benchmarks/features.py --rounds 9 --frames 50 --dtype float64

Prints, for each thread count, the best and median frames/s over ``--rounds`` rounds of
``--frames`` frames (the output buffer reused, as a camera loop would), the spread, the CPU time
per frame (all threads, including time spent spinning at barriers), and the ratio to the plain
reference of ``tests/vision/test_reference.py`` (float64, numpy/scipy, one thread) timed in the
same process. Also prints the load average, since on a shared machine the timings are only as
good as the idle cores: compare runs taken at similar load, and take the best round as the estimate
of what the code can do. On a loaded machine, OpenMP's spinning barriers make 2 threads slower
than 1; ``--threading-layer workqueue`` (or ``OMP_WAIT_POLICY=passive``) avoids that.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import statistics
import sys
import time
from pathlib import Path

import numba
import numpy as np

from thomas.vision.features import N_FEATURES, patch_features, patch_grid_shape

REFERENCE_PATH = Path(__file__).resolve().parents[1] / "tests" / "vision" / "test_reference.py"
TARGET_FPS = 150.0
"""The issue's target at 640×480 on 2 cores."""


def load_reference():
    """The plain reference implementation, imported from the tests by path."""
    sys.path.insert(0, str(REFERENCE_PATH.parent))
    spec = importlib.util.spec_from_file_location("test_reference", REFERENCE_PATH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.reference_patch_features


def time_rounds(function, frames: int, rounds: int) -> tuple[list[float], list[float]]:
    """Frames per second (wall clock) and CPU seconds per frame of each round of ``frames`` calls."""
    rates, cpu_per_frame = [], []
    for _ in range(rounds):
        start, start_cpu = time.perf_counter(), time.process_time()
        for _ in range(frames):
            function()
        rates.append(frames / (time.perf_counter() - start))
        cpu_per_frame.append((time.process_time() - start_cpu) / frames)
    return rates, cpu_per_frame


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--dtype", choices=["float32", "float64"], default="float32")
    parser.add_argument("--threads", default="1,2", help="comma-separated thread counts")
    parser.add_argument("--frames", type=int, default=30, help="frames per timing round")
    parser.add_argument("--rounds", type=int, default=7, help="timing rounds per thread count")
    parser.add_argument("--reference-frames", type=int, default=2)
    parser.add_argument(
        "--threading-layer",
        choices=["default", "omp", "workqueue", "tbb"],
        default="default",
        help="numba threading layer (set before the first parallel call)",
    )
    args = parser.parse_args(argv)
    numba.config.THREADING_LAYER = args.threading_layer

    rgb = np.random.default_rng(0).integers(0, 256, (args.height, args.width, 3), dtype=np.uint8)
    rows, cols = patch_grid_shape(args.height, args.width)
    out = np.empty((rows * cols, N_FEATURES), args.dtype)
    print(f"image {args.width}×{args.height}, {rows * cols} patches × {N_FEATURES} features, {args.dtype}")
    print(f"cores {os.cpu_count()}, numba {numba.__version__}, load average before {os.getloadavg()[0]:.2f}")

    start = time.perf_counter()
    patch_features(rgb, dtype=args.dtype, out=out)
    print(f"first call (loads or compiles the kernels): {time.perf_counter() - start:.2f} s; "
          f"threading layer {numba.threading_layer()}")

    reference = load_reference()
    reference(rgb)  # warm-up
    reference_fps = time_rounds(lambda: reference(rgb), args.reference_frames, 1)[0][0]
    print(f"plain reference (float64, 1 thread): {reference_fps:.2f} frames/s")

    header = (
        f"{'threads':>7} {'best fps':>9} {'median':>8} {'min':>7} {'max':>7} {'spread':>7} "
        f"{'cpu ms/frame':>13} {'best × ref':>11}"
    )
    print(header)
    default_threads = numba.get_num_threads()
    try:
        for n_threads in (int(t) for t in args.threads.split(",")):
            numba.set_num_threads(n_threads)
            patch_features(rgb, dtype=args.dtype, out=out)  # warm the thread pool
            rates, cpu = time_rounds(
                lambda: patch_features(rgb, dtype=args.dtype, out=out), args.frames, args.rounds
            )
            best, median = max(rates), statistics.median(rates)
            spread = (max(rates) - min(rates)) / median
            print(
                f"{n_threads:>7} {best:>9.1f} {median:>8.1f} {min(rates):>7.1f} {max(rates):>7.1f} "
                f"{spread:>6.0%} {1e3 * min(cpu):>13.2f} {best / reference_fps:>11.0f}"
            )
    finally:
        numba.set_num_threads(default_threads)
    print(f"target {TARGET_FPS:.0f} frames/s on 2 threads; load average after {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
