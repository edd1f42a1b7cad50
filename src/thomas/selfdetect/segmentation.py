"""Self/other segmentation of a recording: motor commands + camera frames -> self mask per region.

:func:`segment_recording` reads the commands (``commands.csv``, :mod:`thomas.io.tables`) and
streams the frames (:mod:`thomas.io.video`: a video file, an MCAP or ROS 2 bag image topic)
through :class:`thomas.selfdetect.regions.RegionSelfDetector`; :func:`write_mask_png` and
:func:`segmentation_document` write what it found (the figure is
:func:`thomas.selfdetect.region_figure.draw_segmentation`).  Checks that need no decoding --
commands readable, frames openable, the two clocks overlapping -- come before the stream.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from thomas.errors import InputError
from thomas.io.video import FrameInfo, open_frames
from thomas.selfdetect.motion import RegionMotion
from thomas.selfdetect.regions import RegionResults, RegionSelfDetector
from thomas.selfdetect.variables import DelayBinning

#: Default region side in the video's own pixels, and the block averaging before the analysis.
DEFAULT_PATCH_PX = 10
DEFAULT_DOWNSCALE = 2


@dataclass
class Segmentation:
    """What :func:`segment_recording` found.

    Attributes
    ----------
    results : RegionResults
        Per region (grid of the analysed, downscaled frames).
    info : FrameInfo
        The frame source (rate, analysed frame size, downscale).
    frame : ndarray, shape (height, width), uint8
        The last analysed grey frame (for the overlay figure).
    n_commands : int
        Distinct command times.
    processing_s : float
        Wall-clock seconds of the stream (decoding and detection).
    """

    results: RegionResults
    info: FrameInfo
    frame: np.ndarray
    n_commands: int
    processing_s: float

    @property
    def source_shape(self) -> tuple[int, int]:
        """(height, width) of the source frames (pixels)."""
        return self.info.height * self.info.downscale, self.info.width * self.info.downscale

    def pixel_mask(self) -> np.ndarray:
        """(height, width) bool self mask at the source resolution."""
        return self.results.pixel_mask(*self.source_shape, scale=self.info.downscale)


def command_times(commands) -> np.ndarray:
    """Distinct command times (s), sorted, of a validated commands table."""
    return np.unique(np.asarray(commands["t"], dtype=np.float64))


def check_clocks(commands_s: np.ndarray, first_frame_s: float, last_frame_s: float | None, *, source: str) -> None:
    """InputError when the commands cannot overlap the frames: all after the last frame or all before the first.

    ``last_frame_s`` None: unknown before decoding (MCAP, bags; the stream checks it at the end).
    """
    if commands_s.size == 0:
        raise InputError("no commands", path=source)
    after = last_frame_s is not None and commands_s[0] > last_frame_s
    if after or commands_s[-1] < first_frame_s:
        shown = "?" if last_frame_s is None else f"{last_frame_s:.6g}"
        raise InputError(f"commands ({commands_s[0]:.6g} to {commands_s[-1]:.6g} s) and frames ({first_frame_s:.6g} "
                         f"to {shown} s) do not overlap in time: different clocks?", path=source)


def segment_recording(commands, frames_path, *, image_topic: str | None = None,
                      patch_px: int = DEFAULT_PATCH_PX, downscale: int = DEFAULT_DOWNSCALE,
                      alpha: float = 0.05, binning: DelayBinning | None = None, cleanup: bool = True,
                      motion: RegionMotion | None = None) -> Segmentation:
    """Segment a recording into self and not-self regions.

    Parameters
    ----------
    commands : DataFrame
        Validated commands (``t`` in s on the frames' clock: a video's first frame is t = 0).
    frames_path : path
        Video file, ``.mcap`` file or ROS 2 bag folder.
    image_topic : str, optional
        MCAP / bag topic with the images.
    patch_px : int
        Region side in the source's pixels (a multiple of ``downscale``).
    downscale : int
        Block averaging before the analysis.
    alpha : float
        FDR level across regions.
    binning : DelayBinning, optional
    cleanup : bool
        See :class:`~thomas.selfdetect.regions.RegionSelfDetector`.
    motion : RegionMotion, optional
        Overrides the motion measure (its ``patch_px`` must be ``patch_px / downscale``).

    Returns
    -------
    Segmentation
    """
    if isinstance(patch_px, bool) or int(patch_px) != patch_px or patch_px < 1:
        raise InputError(f"must be a positive integer, got {patch_px!r}", option="--patch")
    if isinstance(downscale, bool) or int(downscale) != downscale or downscale < 1:
        raise InputError(f"must be a positive integer, got {downscale!r}", option="--downscale")
    if patch_px % downscale:
        raise InputError(f"--patch {patch_px} is not a multiple of --downscale {downscale}", option="--patch")
    times = command_times(commands)
    source = open_frames(frames_path, image_topic, downscale)
    info = source.info
    check_clocks(times, source.first_time_s, source.last_time_s, source=str(frames_path))
    motion = motion or RegionMotion(patch_px=patch_px // downscale)
    detector = RegionSelfDetector(motion=motion, binning=binning or DelayBinning(), alpha=alpha, cleanup=cleanup)
    last_frame = {}

    def frames():
        for t_s, frame in source:
            last_frame["frame"] = frame
            yield t_s, frame

    started = time.perf_counter()
    detector.fit(frames(), times, info.fps)
    elapsed = time.perf_counter() - started
    if detector.results_.n_pairs == 0:
        raise InputError("no frame comes after a command: commands and frames do not overlap in time "
                         "(different clocks?)", path=str(frames_path))
    return Segmentation(detector.results_, info, last_frame["frame"], int(times.size), elapsed)


def write_mask_png(segmentation: Segmentation, path) -> Path:
    """Write the self mask as an 8-bit PNG at the source resolution (255 = self) atomically."""
    from PIL import Image

    from thomas.io.atomic import atomic_path

    path = Path(path)
    with atomic_path(path, keep_suffix=True) as temporary:
        Image.fromarray(segmentation.pixel_mask().astype(np.uint8) * 255).save(temporary, format="PNG")
    return path


def segmentation_document(segmentation: Segmentation, source: dict) -> dict:
    """The ``--json`` document: per-region results, grid, looks, the source and the timing."""
    document = segmentation.results.to_dict()
    info = segmentation.info
    height, width = segmentation.source_shape
    document["grid"]["patch_px"] = segmentation.results.patch_px * info.downscale  # in source pixels
    for region in document["regions"]:
        region["x_px"] *= info.downscale
        region["y_px"] *= info.downscale
    document.update({
        "source": source, "fps": info.fps, "width": width, "height": height, "downscale": info.downscale,
        "n_commands": segmentation.n_commands, "processing_s": segmentation.processing_s,
        "duration_s": (segmentation.results.n_frames - 1) / info.fps,
    })
    return document


def read_command_source(path, commands_topic: str):
    """Validated commands from ``commands.csv``, or the command topic of an MCAP file or ROS 2 bag."""
    from thomas.io.tables import read_commands, validate_commands

    path = Path(path)
    if not path.exists():
        raise InputError("no such file", path=path)
    if path.is_dir():
        from thomas.io.rosbag import DEFAULT_COMMAND_FIELDS, read_topic

        return validate_commands(read_topic(path, commands_topic, DEFAULT_COMMAND_FIELDS),
                                 path=f"{path} (topic {commands_topic})")
    if path.suffix.lower() == ".mcap":
        from thomas.io.mcap import read_commands as read_mcap_commands

        return read_mcap_commands(path, commands_topic)
    return read_commands(path)


def run_segmentation_command(commands, frames, *, image_topic, mask, plot, as_json, alpha, bin_width, cap,
                             patch, downscale, commands_topic, console) -> Segmentation:
    """``thomas selfdetect COMMANDS FRAMES [--image-topic T] [--mask M] [--plot P] [--json]``.

    ``FRAMES`` defaults to ``COMMANDS`` (a bag holding both topics).  Every input is checked
    before the frames are decoded; the outputs are written only after the whole stream.
    """
    import json

    from thomas.io.atomic import save_figure
    from thomas.selfdetect.region_figure import draw_segmentation

    frames = frames if frames is not None else commands
    try:
        binning = DelayBinning(bin_width_s=bin_width, cap_s=cap)
    except ValueError as error:
        raise InputError(f"bad delay binning: {error}", option="--bin-width") from None
    table = read_command_source(commands, commands_topic)
    segmentation = segment_recording(table, frames, image_topic=image_topic, patch_px=patch, downscale=downscale,
                                     alpha=alpha, binning=binning)
    if mask is not None:
        write_mask_png(segmentation, mask)
    if plot is not None:
        save_figure(draw_segmentation(segmentation, title=str(frames)), plot)
    source = {"commands": str(commands), "frames": str(frames), "image_topic": image_topic}
    if as_json:
        print(json.dumps(segmentation_document(segmentation, source), allow_nan=False))
    else:
        results = segmentation.results
        duration = (results.n_frames - 1) / segmentation.info.fps
        console.print(f"{int(results.mask.sum())} of {results.mask.size} regions self "
                      f"({int(results.bh_mask.sum())} declared by BH at alpha {alpha} among "
                      f"{int(results.tested.sum())} moving regions; {results.n_frames} frames, {duration:.1f} s, "
                      f"{segmentation.n_commands} commands; processed in {segmentation.processing_s:.1f} s)")
        if mask is not None:
            console.print(f"mask: {mask}")
    return segmentation
