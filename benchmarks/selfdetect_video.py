"""Self/other segmentation from video: accuracy on MuJoCo babbling, speed, and memory on a long stream.

1. ``--runs DIR [DIR ...]``: folders written by ``thomas babble --record-video`` (``commands.csv``,
   ``video.mp4``, ``truth.npz``).  Per run, the mask of ``thomas selfdetect DIR/commands.csv
   DIR/video.mp4`` (defaults) scored against the truth: IoU with the pixels where
   ``self_share >= 0.1``, the share of the pixels where ``other_share >= 0.1`` in the mask, and of
   the never-moving pixels (no arm in any frame); the same for the BH set before the clean-up, and
   for the mask the stream had at each look (IoU over video time); and the self pixels outside
   the BH set, in regions with too few onsets to be tested (``self_untested``) or tested and not
   declared (``self_not_bh``).  ``--crf N`` re-encodes every video with x264 at CRF N first (the
   recorded videos are CRF 20; 35 shows strong blocking), for robustness to compression.  Goal per run: IoU >= 0.8, other
   < 5 %, never-moving < 1 %; the number of runs meeting it with a two-sided 95 % Clopper-Pearson
   interval.
   With ``--swap-commands``: each run's video against the *next* run's commands (an independent
   schedule of the same law): no region should be self; the number of runs with any region in
   the BH set and the regions and pixels declared.
2. Speed (the first run, :func:`speed`): ``thomas selfdetect``'s own path (decoding and detection
   interleaved) against real time, in wall-clock and in CPU seconds; decoding alone; and the
   detector against the plain reference in the same process: keep the whole (frames x regions) M
   matrix and test each moving region with the circular shift of the significance engine
   (:func:`thomas.information.significance.circular_shift_mi`, masked FFT) -- the batch version of
   the same question, whose memory grows with the video.
3. Calibration (``--null N``): N synthetic videos (``thomas.selfdetect.synthetic_video``, 120 x 90,
   4 blobs moving on their own schedules, no self blob) of ``--null-duration`` s: the share of
   tested regions with p <= 0.01, 0.05, 0.1, and the videos with any region in the BH set.
4. Memory (``--memory-minutes``, and ``--long-video K``: the runs' videos joined K times over into
   one file, through ``segment_recording`` like ``thomas selfdetect``): peak traced memory (tracemalloc) of the stream over synthetic
   640 x 480 video (analysed at 320 x 240) for 1 minute and for the given number of minutes.

Run:  .venv/bin/python benchmarks/selfdetect_video.py --runs runs/video/s100 runs/video/s101
Timings are wall-clock on whatever machine runs it.
"""

from __future__ import annotations

import argparse
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import binomtest

from thomas.information.significance import benjamini_hochberg, circular_shift_mi, declustered_p_values
from thomas.io.video import VideoFile
from thomas.selfdetect.motion import RegionMotion
from thomas.selfdetect.regions import RegionSelfDetector
from thomas.selfdetect.segmentation import DEFAULT_DOWNSCALE, DEFAULT_PATCH_PX, segment_recording
from thomas.selfdetect.synthetic_video import synthetic_video
from thomas.selfdetect.variables import DelayBinning

SHARE_LEVEL = 0.1
GOAL_IOU, GOAL_OTHER, GOAL_NEVER = 0.8, 0.05, 0.01


def scores(mask: np.ndarray, truth) -> tuple[float, float, float]:
    """IoU with self pixels, share of other pixels in the mask, share of never-moving pixels in it."""
    self_pixels = truth["self_share"] >= SHARE_LEVEL
    other_pixels = truth["other_share"] >= SHARE_LEVEL
    never = (truth["self_share"] == 0) & (truth["other_share"] == 0)
    iou = (mask & self_pixels).sum() / max((mask | self_pixels).sum(), 1)
    return float(iou), float((mask & other_pixels).sum() / max(other_pixels.sum(), 1)), \
        float((mask & never).sum() / max(never.sum(), 1))


def grid_pixels(grid: np.ndarray, side: int, shape: tuple[int, int]) -> np.ndarray:
    """A (rows, columns) region grid as (height, width) pixels, regions of ``side`` pixels."""
    blocks = np.kron(grid, np.ones((side, side), dtype=bool))
    full = np.zeros(shape, dtype=bool)
    rows, cols = min(shape[0], blocks.shape[0]), min(shape[1], blocks.shape[1])
    full[:rows, :cols] = blocks[:rows, :cols]
    return full


def reencoded(video: Path, crf: int, folder: Path) -> Path:
    """``video`` re-encoded with x264 at constant rate factor ``crf`` (stronger compression artefacts)."""
    import subprocess

    import imageio_ffmpeg

    target = folder / f"{video.parent.name}-crf{crf}.mp4"
    subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-loglevel", "error", "-i", str(video), "-c:v",
                    "libx264", "-crf", str(crf), "-preset", "veryfast", str(target)], check=True)
    return target


def accuracy(runs: list[Path], crf: int | None = None) -> pd.DataFrame:
    import tempfile

    rows = []
    scratch = tempfile.TemporaryDirectory()
    for run in runs:
        truth = np.load(run / "truth.npz")
        commands = pd.read_csv(run / "commands.csv")
        video = run / "video.mp4" if crf is None else reencoded(run / "video.mp4", crf, Path(scratch.name))
        segmentation = segment_recording(commands, video)
        results, info = segmentation.results, segmentation.info
        height, width = truth["self_share"].shape
        iou, other, never = scores(segmentation.pixel_mask(), truth)
        side = results.patch_px * info.downscale
        iou_bh, other_bh, never_bh = scores(grid_pixels(results.bh_mask, side, (height, width)), truth)
        by_look = {f"iou_{t:g}s": scores(grid_pixels(look, side, (height, width)), truth)[0]
                   for t, look in zip(results.look_times_s, results.look_masks)}
        self_pixels = truth["self_share"] >= SHARE_LEVEL
        tested = grid_pixels(results.tested, side, (height, width))
        bh = grid_pixels(results.bh_mask, side, (height, width))
        missed_untested = (self_pixels & ~tested).sum() / max(self_pixels.sum(), 1)
        missed_tested = (self_pixels & tested & ~bh).sum() / max(self_pixels.sum(), 1)
        duration = (results.n_frames - 1) / info.fps
        rows.append({"run": run.name, "duration_s": duration, "iou": iou, "other": other, "never": never,
                     "self_untested": missed_untested, "self_not_bh": missed_tested,
                     "iou_bh": iou_bh, "other_bh": other_bh, "never_bh": never_bh,
                     "self_regions": int(results.mask.sum()), "tested": int(results.tested.sum()),
                     "realtime_x": duration / segmentation.processing_s,
                     "goal": iou >= GOAL_IOU and other < GOAL_OTHER and never < GOAL_NEVER, **by_look})
    return pd.DataFrame(rows)


def swapped(runs: list[Path]) -> pd.DataFrame:
    """Each video against the next run's commands: a null on real rendered video."""
    rows = []
    for run, other in zip(runs, runs[1:] + runs[:1]):
        commands = pd.read_csv(other / "commands.csv")
        segmentation = segment_recording(commands, run / "video.mp4")
        results = segmentation.results
        rows.append({"video": run.name, "commands": other.name, "tested": int(results.tested.sum()),
                     "bh_regions": int(results.bh_mask.sum()), "mask_regions": int(results.mask.sum()),
                     "min_p": float(results.p_value[results.tested].min())})
    return pd.DataFrame(rows)


def plain_reference(frames, commands_s: np.ndarray, fps: float, motion: RegionMotion,
                    binning: DelayBinning, alpha: float = 0.05) -> tuple[np.ndarray, int]:
    """Batch reference: the whole M matrix, then the engine's masked circular shift per moving region.

    Returns the BH self flags per region and the bytes of the M matrix it had to keep.
    """
    stream = None
    moved_rows, times = [], []
    for t_s, frame in frames:
        if stream is None:
            stream = motion.stream(fps, *frame.shape)
        changed = stream.update(frame)
        row = np.zeros(stream.n_regions, dtype=np.int8) - 1
        if changed is not None:
            row[:] = 0
            row[changed] = 1
        moved_rows.append(row)
        times.append(t_s)
    moved = np.array(moved_rows).T  # (regions, frames)
    times = np.asarray(times)
    last = np.searchsorted(commands_s, times + 1e-9, side="right") - 1
    delay = np.where(last >= 0, times - commands_s[np.maximum(last, 0)], np.nan)
    codes = binning.bin(delay)
    defined = moved[0] >= 0
    onsets = ((moved[:, 1:] == 1) & (moved[:, :-1] == 0)).sum(axis=1)
    tested = np.flatnonzero(onsets >= 5)
    flags = np.zeros(moved.shape[0], dtype=bool)
    if tested.size:
        x = np.where(moved[tested] >= 0, moved[tested], 0)
        mi = circular_shift_mi(x, np.maximum(codes, 0), 2, binning.n_bins,
                               x_mask=np.broadcast_to(defined, x.shape), y_mask=codes >= 0)
        min_shift = int(round(4.0 * fps))
        observed, null = mi[:, 0], mi[:, min_shift : mi.shape[1] - min_shift + 1]
        reject, _ = benjamini_hochberg(declustered_p_values(observed, null), alpha)
        flags[tested] = reject
    return flags, moved.nbytes


def cpu_seconds() -> float:
    """CPU seconds (user + system) of this process and of its finished children (the ffmpeg decoder)."""
    import resource

    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def speed(video: Path, commands: pd.DataFrame, repeats: int = 3) -> dict:
    """Seconds of processing per second of video, four ways, each the best of ``repeats``.

    ``decode_s``: ffmpeg alone; ``stream_s``: the detector on frames decoded beforehand;
    ``reference_s``: the plain reference (:func:`plain_reference`) on the same frames;
    ``end_to_end_s``: :func:`segment_recording`, decoding and detection interleaved as in
    ``thomas selfdetect`` (its wall-clock time, and the CPU seconds of the process and of ffmpeg,
    which other jobs on the cores do not inflate as much).  The load average is the machine's at
    the start: the wall-clock times are on cores it shares with that many runnable jobs.
    """
    import os

    commands_s = np.unique(commands["t"].to_numpy(float))
    source = VideoFile(video, downscale=DEFAULT_DOWNSCALE)
    motion = RegionMotion(patch_px=DEFAULT_PATCH_PX // DEFAULT_DOWNSCALE)
    binning = DelayBinning()
    decoded = list(source)
    duration = (len(decoded) - 1) / source.info.fps
    load = os.getloadavg()[0]
    times = {"decode_s": [], "stream_s": [], "reference_s": [], "end_to_end_s": [], "end_to_end_cpu_s": []}
    for _ in range(repeats):
        started = time.perf_counter()
        for _ in VideoFile(video, downscale=DEFAULT_DOWNSCALE):
            pass
        times["decode_s"].append(time.perf_counter() - started)
        started = time.perf_counter()
        detector = RegionSelfDetector(motion=motion, binning=binning, cleanup=False).fit(
            decoded, commands_s, source.info.fps)
        times["stream_s"].append(time.perf_counter() - started)
        started = time.perf_counter()
        flags, matrix_bytes = plain_reference(decoded, commands_s, source.info.fps, motion, binning)
        times["reference_s"].append(time.perf_counter() - started)
        cpu_before = cpu_seconds()
        segmentation = segment_recording(commands, video)
        times["end_to_end_cpu_s"].append(cpu_seconds() - cpu_before)
        times["end_to_end_s"].append(segmentation.processing_s)
    best = {name: min(values) for name, values in times.items()}
    stream_flags = detector.results_.bh_mask.ravel()
    return {"video_s": duration, "load_average": round(load, 1), **{k: round(v, 3) for k, v in best.items()},
            "end_to_end_s_all": [round(v, 2) for v in times["end_to_end_s"]],
            "realtime_x": round(duration / best["end_to_end_s"], 1),
            "realtime_x_cpu": round(duration / best["end_to_end_cpu_s"], 1),
            "stream_vs_reference": round(best["reference_s"] / best["stream_s"], 2),
            "reference_matrix_mb": round(matrix_bytes / 1e6, 1),
            "same_decision_share": round(float((stream_flags == flags).mean()), 4),
            "stream_self": int(stream_flags.sum()), "reference_self": int(flags.sum())}


def calibration(n_videos: int, duration_s: float, first_seed: int = 1000) -> dict:
    p_values, any_false = [], 0
    for seed in range(first_seed, first_seed + n_videos):
        video = synthetic_video(seed, width=120, height=90, duration_s=duration_s, n_self=0, n_other=4,
                                blob_px=10, travel_px=6)
        results = RegionSelfDetector(motion=RegionMotion(patch_px=5), cleanup=False).fit(
            video.frames(), video.command_times_s, video.fps).results_
        p_values.append(results.p_value[results.tested])
        any_false += bool(results.bh_mask.any())
    p = np.concatenate(p_values)
    interval = binomtest(any_false, n_videos).proportion_ci()
    return {"regions": int(p.size), **{f"P(p<={a:g})": round(float(np.mean(p <= a)), 4) for a in (0.01, 0.05, 0.1)},
            "videos_with_any_false": f"{any_false}/{n_videos} [{interval.low:.3f}, {interval.high:.3f}]"}


def long_video(runs: list[Path], repeat: int) -> dict:
    """Peak traced memory of ``thomas selfdetect`` on the first run alone and on all runs concatenated.

    The videos are joined without re-encoding (ffmpeg concat), ``repeat`` times over, and every
    run's commands shifted by the frames before it (k / fps: the concatenated file's clock).
    """
    import subprocess
    import tempfile

    import imageio_ffmpeg

    out = {}
    with tempfile.TemporaryDirectory() as scratch:
        listing, commands, offset_s = Path(scratch) / "list.txt", [], 0.0
        parts = runs * repeat
        listing.write_text("".join(f"file '{(run / 'video.mp4').resolve()}'\n" for run in parts))
        for run in parts:
            table = pd.read_csv(run / "commands.csv")
            commands.append(table.assign(t=table["t"] + offset_s))
            offset_s += sum(1 for _ in VideoFile(run / "video.mp4", downscale=8)) / 30.0
        joined = Path(scratch) / "long.mp4"
        subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-loglevel", "error", "-f", "concat", "-safe", "0",
                        "-i", str(listing), "-c", "copy", str(joined)], check=True)
        for name, video, table in (("first run", runs[0] / "video.mp4", pd.read_csv(runs[0] / "commands.csv")),
                                   ("concatenated", joined, pd.concat(commands, ignore_index=True))):
            tracemalloc.start()
            segmentation = segment_recording(table, video)
            _, peak = tracemalloc.get_traced_memory()
            tracemalloc.stop()
            duration = (segmentation.results.n_frames - 1) / segmentation.info.fps
            out[name] = {"video_s": round(duration, 1), "peak_mb": round(peak / 1e6, 1),
                         "processing_s": round(segmentation.processing_s, 1),
                         "self_regions": int(segmentation.results.mask.sum())}
    return out


def memory(minutes: float) -> dict:
    out = {}
    for length in (1.0, minutes):
        video = synthetic_video(1, width=320, height=240, duration_s=60.0 * length, n_self=4, n_other=4,
                                blob_px=16, travel_px=10)
        detector = RegionSelfDetector(motion=RegionMotion(patch_px=DEFAULT_PATCH_PX // DEFAULT_DOWNSCALE))
        tracemalloc.start()
        started = time.perf_counter()
        detector.fit(video.frames(), video.command_times_s, video.fps)
        elapsed = time.perf_counter() - started
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        out[f"{length:g} min"] = {"peak_mb": peak / 1e6, "seconds": elapsed}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", nargs="*", default=[], help="folders of thomas babble --record-video")
    parser.add_argument("--no-speed", action="store_true")
    parser.add_argument("--swap-commands", action="store_true", help="the null on the runs' videos instead")
    parser.add_argument("--crf", type=int, default=None, help="re-encode the videos at this x264 CRF first")
    parser.add_argument("--long-video", type=int, default=0,
                        help="memory on the runs' videos joined this many times over (0: skip)")
    parser.add_argument("--memory-minutes", type=float, default=0.0, help="0: skip the memory benchmark")
    parser.add_argument("--null", type=int, default=0, help="synthetic null videos for the calibration")
    parser.add_argument("--null-duration", type=float, default=30.0)
    args = parser.parse_args()
    runs = [Path(r) for r in args.runs]
    if runs and args.swap_commands:
        table = swapped(runs)
        print(table.to_string(index=False))
        hit = int((table["bh_regions"] > 0).sum())
        interval = binomtest(hit, len(table)).proportion_ci()
        print(f"runs with any region in the BH set: {hit}/{len(table)} [{interval.low:.2f}, {interval.high:.2f}]")
    elif runs:
        table = accuracy(runs, args.crf)
        with pd.option_context("display.width", 200, "display.max_columns", 40):
            print(table.round(4).to_string(index=False))
        met = int(table["goal"].sum())
        interval = binomtest(met, len(table)).proportion_ci()
        print(f"\nmean IoU {table['iou'].mean():.3f} (min {table['iou'].min():.3f}), other {table['other'].mean():.4f} "
              f"(max {table['other'].max():.4f}), never-moving {table['never'].mean():.4f} "
              f"(max {table['never'].max():.4f}); BH set before clean-up: IoU {table['iou_bh'].mean():.3f}, "
              f"other {table['other_bh'].mean():.4f}, never {table['never_bh'].mean():.4f}")
        print(f"runs meeting the goal: {met}/{len(table)} [{interval.low:.2f}, {interval.high:.2f}]")
        if not args.no_speed:
            print("\nspeed:", speed(runs[0] / "video.mp4", pd.read_csv(runs[0] / "commands.csv")))
    if runs and args.long_video > 0:
        print("\nlong video:", long_video(runs, args.long_video))
    if args.null > 0:
        print("\ncalibration:", calibration(args.null, args.null_duration))
    if args.memory_minutes > 0:
        print("\nmemory:", memory(args.memory_minutes))


if __name__ == "__main__":
    main()
