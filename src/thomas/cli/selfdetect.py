"""``thomas selfdetect`` and ``thomas babble``: which tracked features are the robot itself."""

from __future__ import annotations

import contextlib
from pathlib import Path

import typer
from rich.text import Text

from thomas.cli import app, console, err_console, reports_input_errors
from thomas.cli.options import (_check_number, _check_output_file, _check_output_folder, _check_seed,
                                _output_folder, alpha_option, json_option, out_folder, registered_spelling,
                                seed_option)
from thomas.cli.tables import print_table
from thomas.errors import InputError, require_extra
from thomas.params import BUDGET, LEVEL, check

UNOFFERED_TESTS = ("transfer-entropy",)
"""Tests of :data:`thomas.selfdetect.TESTS` that ``selfdetect`` and ``babble`` do not offer: not
within alpha on the null benchmark of ``docs/selfdetect.md``."""
MAX_SIMULATED_S = BUDGET.simulated_s
"""Longest simulated babbling (``--duration``): one day of robot time."""
MAX_FPS = BUDGET.fps
"""Fastest simulated camera (``--fps``)."""


def _offered_tests() -> tuple[str, ...]:
    """``--test`` choices of ``selfdetect`` and ``babble``: the registry's tests, each within alpha on
    the null benchmark of ``docs/selfdetect.md`` except ``g-test`` (the iid baseline)."""
    from thomas.selfdetect import TESTS

    return tuple(name for name in TESTS if name not in UNOFFERED_TESTS)


def _check_choice(option: str, value: str, choices) -> None:
    """``unknown --test 'x'; choose one of a, b`` unless ``value`` is one of ``choices``."""
    if value not in choices:
        raise InputError(f"unknown {option} {value!r}; choose one of {', '.join(choices)}")


def _check_delay_binning(bin_width: float, cap: float) -> None:
    from thomas.selfdetect.variables import MAX_DELAY_BINS

    _check_number("--bin-width", bin_width, above=0.0)
    _check_number("--cap", cap, above=0.0)
    if cap < bin_width:
        raise InputError(f"must be >= --bin-width ({bin_width:g} s), got {cap:g}", option="--cap")
    if cap / bin_width > MAX_DELAY_BINS:
        raise InputError(f"{bin_width:g} s with --cap {cap:g} s asks for "
                         f"{cap / bin_width:.3g} delay bins; at most {MAX_DELAY_BINS}",
                         option="--bin-width")


def _check_recording_sources(commands: str, tracks: str | None) -> None:
    """An .mcap file or a ROS 2 bag holds both tables, so a tracks CSV beside it is a mistake;
    reading them needs the ``io`` extra."""
    source = Path(commands)
    if source.suffix.lower() in (".mcap", ".db3") or source.is_dir():
        if tracks is not None:
            raise InputError(f"{source} holds the tracks itself (topic option --tracks-topic); "
                             "drop the TRACKS argument, or give commands.csv with tracks.csv",
                             path=tracks)
        require_extra("io", "reading MCAP files and ROS 2 bags")
    elif tracks is None:
        raise InputError("a CSV commands file needs the tracks CSV as well (TRACKS argument)",
                         path=commands)


def _selfdetect_report(detector, *, as_json: bool, source: dict) -> None:
    """Print a fitted SelfDetector as a rich table or as JSON."""
    import json
    import math

    from rich.table import Table

    if as_json:
        payload = {
            "features": [r.to_dict() for r in detector.results_],
            "test": detector.test_.name,
            "alpha": detector.alpha,
            "correction": detector.correction,
            "n_commands": int(detector.variables_.command_times.size),
            "n_frames": int(detector.variables_.frame_times.size),
            "delay_bin_s": detector.binning_.bin_width_s,
            "delay_cap_s": detector.binning_.cap_s,
            "stream_looks_s": [look.t_s for look in detector.looks_],
            **source,
        }
        print(json.dumps(payload, indent=2, allow_nan=False))
        return
    sequential = getattr(detector.test_, "sequential", False)
    level = "FWER, anytime" if sequential else {"bh": "BH FDR", "by": "BY FDR"}.get(detector.correction, "FWER")
    table = Table(title=f"self-detection ({detector.test_.name}, {level} {detector.alpha:g})")
    for column in ("feature", "self", "I bits", "p", "frames", "moves", "decided s", "commands", "delay s [95% CI]",
                   "joints"):
        table.add_column(column, justify="left" if column == "feature" else "right", no_wrap=True)
    for r in detector.results_:
        delay = (
            f"{r.delay_s:.2f} [{r.delay_ci_s[0]:.2f}, {r.delay_ci_s[1]:.2f}]"
            if r.delay_s is not None and r.decision == "self"
            else ""
        )
        table.add_row(
            Text(r.feature),  # a feature name is data, not rich markup
            {"self": "[bold green]self[/]", "not self": "no", "undecided": "[yellow]?[/]"}[r.decision],
            "" if math.isnan(r.mi_bits) else f"{r.mi_bits:.4f}",
            f"{r.p_value:.2g}",
            str(r.n_frames),
            str(r.n_moved),
            "" if r.decided_at_s is None else f"{r.decided_at_s:.1f}",
            "" if r.n_commands_at_decision is None else str(r.n_commands_at_decision),
            delay,
            Text(",".join(r.joints)),
        )
    print_table(table, console)
    if sequential:
        console.print("self: declared by the anytime-valid test by the end (? = undecided: too few frames); "
                      "decided s: when it was declared, commands: commands issued by then", style="dim")
    else:
        console.print("self: decision on the whole recording (? = undecided: too few frames); decided s: "
                      "when the stream monitor (alpha split over looks) declared it", style="dim")


@app.command("selfdetect")
@reports_input_errors
def selfdetect(
    commands: str = typer.Argument(..., help="commands.csv (t,joint,target), or an .mcap file / ROS 2 bag."),
    tracks: str = typer.Argument(None, help="tracks.csv (t,feature,x,y); not needed for .mcap / bags."),
    test: str = typer.Option("gap-permutation", "--test",
                             help="gap-permutation (default: anytime-valid, needs no law) | schedule-redraw "
                             "(anytime-valid, with --law) | circular-shift | p-star | g-test (the iid "
                             "baseline: not within alpha on autocorrelated frames; see docs/selfdetect.md); _ is "
                             "read as -."),
    alpha: float = alpha_option("P(any false self) for gap-permutation and schedule-redraw; the false "
                                "discovery rate (bh) or family-wise error (holm) of the others."),
    correction: str = typer.Option("bh", "--correction", help="bh | by (false discovery rate; by under any "
                                   "dependence) | holm | bonferroni (family-wise error)."),
    as_json: bool = json_option(),
    plot: str = typer.Option(None, "--plot", help="Draw evidence over time (Fig. 4c) to this image file."),
    commands_topic: str = typer.Option("/thomas/commands", "--commands-topic", help="MCAP / bag topic."),
    tracks_topic: str = typer.Option("/thomas/tracks", "--tracks-topic", help="MCAP / bag topic."),
    bin_width: float = typer.Option(0.1, "--bin-width", help="Delay bin width, seconds."),
    cap: float = typer.Option(2.0, "--cap", help="Delays above this share the last bin, seconds."),
    seed: int = seed_option("the schedule redraws and the delay bootstrap"),
    law: str = typer.Option(None, "--law", help="schedule-redraw: the law the robot babbled by, "
                            "uniform:MIN,MAX or shifted-exponential:MIN,MEAN_WAIT (s); default: the "
                            "recording's own gaps resampled (approximate)."),
    image_topic: str = typer.Option(None, "--image-topic", help="Video input: the image topic of the "
                                    "MCAP file / ROS 2 bag given as the second argument."),
    mask: str = typer.Option(None, "--mask", help="Video input: write the self mask (PNG) here."),
    patch: int = typer.Option(10, "--patch", help="Video input: region side, pixels."),
    downscale: int = typer.Option(2, "--downscale", help="Video input: average k x k pixels first."),
) -> None:
    """Which tracked features are the robot itself? I(M;D) per feature, tested, FDR-controlled.

    With a video (.mp4, .mkv, .avi, ...) or an MCAP / bag image topic as the second argument:
    which image regions are the robot (docs/selfdetect.md, self/other segmentation from video)."""
    from thomas.selfdetect import SelfDetector, load_recording
    from thomas.selfdetect.variables import DelayBinning

    from thomas.information.significance import available_corrections

    test = registered_spelling(test, _offered_tests())
    _check_choice("--test", test, _offered_tests())
    check("--alpha", alpha, LEVEL)
    _check_choice("--correction", correction, available_corrections())
    _check_delay_binning(bin_width, cap)
    _check_seed("--seed", seed)
    _check_output_file("--plot", plot, figure=True)
    from thomas.io.video import VIDEO_SUFFIXES

    if image_topic is not None or Path(tracks or "").suffix.lower() in VIDEO_SUFFIXES:
        from thomas.selfdetect.segmentation import run_segmentation_command

        _check_output_file("--mask", mask)
        import inspect

        defaults = inspect.signature(selfdetect).parameters  # typer OptionInfo defaults
        chosen = {"test": test, "law": law, "correction": correction}
        given = [f"--{name}" for name, value in chosen.items() if value != defaults[name].default.default]
        if given:
            raise InputError("video input is tested by the region shift test with BH; --test, --law and "
                             "--correction are for tracks", option=given[0])
        run_segmentation_command(commands, tracks, image_topic=image_topic, mask=mask, plot=plot,
                                 as_json=as_json, alpha=alpha, bin_width=bin_width, cap=cap, patch=patch,
                                 downscale=downscale, commands_topic=commands_topic, console=console)
        return
    if mask is not None:
        raise InputError("--mask is for video input (a video file or --image-topic)", option="--mask")
    if (patch, downscale) != (10, 2):
        raise InputError("--patch and --downscale are for video input (a video file or --image-topic)",
                         option="--patch" if patch != 10 else "--downscale")
    _check_recording_sources(commands, tracks)
    if test == "g-test":
        err_console.print("warning: --test g-test assumes independent frames; on real recordings it calls "
                          "autocorrelated movers self (the iid baseline, for comparison)", markup=False,
                          highlight=False, soft_wrap=True)
    if law is not None and test != "schedule-redraw":
        raise InputError("--law is only used by --test schedule-redraw", option="--law")
    schedule_law = None
    if law is not None:
        from thomas.selfdetect.schedule import parse_law

        schedule_law = parse_law(law, option="--law")
    try:
        binning = DelayBinning(bin_width_s=bin_width, cap_s=cap)
    except ValueError as error:
        raise InputError(f"bad delay binning: {error}") from None
    recording = load_recording(commands, tracks, commands_topic=commands_topic, tracks_topic=tracks_topic)
    if schedule_law is not None:  # a law the recording contradicts would make everything "self"
        from thomas.selfdetect.schedule import clock_tolerance_s

        schedule_law.check_gaps(recording.commands["t"].to_numpy(dtype=float), option="--law",
                                tolerance_s=clock_tolerance_s(recording.tracks["t"].to_numpy(dtype=float)))
    detector = SelfDetector(test=test, law=schedule_law, alpha=alpha, correction=correction, binning=binning,
                            seed=seed)
    _warn_on_time_unit(recording.tracks["t"].to_numpy(dtype=float), binning, path=tracks or commands)
    try:
        detector.fit(recording)
    except InputError as error:  # a check of the whole recording names both of its files
        raise error.located(path=commands if tracks is None else f"{commands} + {tracks}") from None
    except ValueError as error:  # e.g. two detections of one feature in one frame
        raise InputError(str(error), path=tracks or commands) from None
    _selfdetect_report(detector, as_json=as_json, source={"commands": str(commands), "tracks": tracks})
    if plot:
        from thomas.selfdetect.figure import plot_evidence

        written = plot_evidence(detector, plot)
        err_console.print(f"evidence plot written to {written}", markup=False, highlight=False)


def _warn_on_time_unit(frame_times_s, binning, *, path) -> None:
    """One stderr line when the frame interval exceeds the delay cap: times in ms or ns?

    D (the delay since the last command) is binned up to ``binning.cap_s`` seconds; frames further
    apart than that put every frame in the last bin, so I(M;D) cannot be read.
    """
    import numpy as np

    times = np.unique(np.asarray(frame_times_s, dtype=float))
    if times.size < 2:
        return
    interval_s = float(np.median(np.diff(times)))
    if interval_s > binning.cap_s:
        err_console.print(
            f"warning: {path}: the median frame interval is {interval_s:g} s, longer than the delay cap "
            f"({binning.cap_s:g} s): are the times in seconds (not milliseconds or nanoseconds)?",
            markup=False, highlight=False, soft_wrap=True)


@app.command("babble")
@reports_input_errors
def babble(
    duration: float = typer.Option(60.0, "--duration", help="Seconds of motor babbling."),
    seed: int = seed_option("the world's babbling schedules and tracking"),
    out: str = out_folder(holds="commands.csv, tracks.csv and babbling.mcap"),
    fps: float = typer.Option(30.0, "--fps", help="Camera frame rate."),
    tracking: str = typer.Option("image", "--tracking", help="image (render + segment) | projected (fast)."),
    babbling: str = typer.Option("all", "--babbling", help="Which joints each command sets: all | subset "
                                 "(each with probability 0.6) | single (one, picked uniformly) | active (one, "
                                 "picked from the robot's evidence so far; docs/selfdetect.md, Active babbling)."),
    test: str = typer.Option(
        "schedule-redraw",
        "--test",
        help="Test used for the report. Default schedule-redraw: the robot knows the law it babbles by, "
        "so the test is exact and decides as soon as the evidence allows. Names as in thomas selfdetect "
        "--help; _ is read as -.",
    ),
    alpha: float = alpha_option("The default test (schedule-redraw) and gap-permutation control the "
                                "family-wise error, P(any false self), at every look; the others the "
                                "false discovery rate (BH)."),
    as_json: bool = json_option(),
    record_video: bool = typer.Option(False, "--record-video", help="Also write video.mp4 and truth.npz "
                                      "(per-pixel share of frames showing our arm / the other arm)."),
    robot: str = typer.Option(None, "--robot", help="Babble with this MJCF arm (hinge joints) in place of "
                              "the robot's own (docs/world.md, Another body)."),
) -> None:
    """Babble in the MuJoCo world, record it (MCAP + CSV), and report self-detection on it."""
    from pathlib import Path

    from thomas.experiments.babbling import record_babbling
    from thomas.selfdetect import SelfDetector

    if tracking not in ("image", "projected"):
        raise InputError(f"unknown --tracking {tracking!r}; choose image or projected")
    if babbling not in ("all", "subset", "single", "active"):
        raise InputError(f"unknown design {babbling!r}; choose all, subset, single or active", option="--babbling")
    test = registered_spelling(test, _offered_tests())
    _check_choice("--test", test, _offered_tests())
    _check_number("--duration", duration, above=0.0, at_most=MAX_SIMULATED_S)
    _check_number("--fps", fps, above=0.0, at_most=MAX_FPS)
    check("--alpha", alpha, LEVEL)
    _check_seed("--seed", seed)
    _check_output_folder("--out", out)
    require_extra("sim", "thomas babble")
    require_extra("io", "thomas babble (it records MCAP)")
    if record_video:
        if tracking != "image":
            raise InputError("--record-video films the rendered frames: needs --tracking image", option="--record-video")
        require_extra("video", "thomas babble --record-video")
    robot_model = None
    if robot is not None:
        from thomas.sim.robot_model import load_robot_model

        robot_model = load_robot_model(robot)
    with _output_folder(out) as folder, contextlib.ExitStack() as stack:
        hook = None
        if record_video:
            from thomas.experiments.babbling_video import VideoTruthRecorder

            hook = stack.enter_context(VideoTruthRecorder(folder, fps))
        run = record_babbling(duration, fps, seed, tracking=tracking, babbling=babbling,
                              mcap_path=folder / "babbling.mcap", progress=not as_json, frame_hook=hook,
                              robot=robot_model)
        commands_path, tracks_path = run.write_csv(folder)
    # the robot knows the law it babbles by: it is stored with the run
    detector = SelfDetector(test=test, law=run.law, alpha=alpha, seed=seed).fit(run)
    _selfdetect_report(
        detector,
        as_json=as_json,
        source={"commands": str(commands_path), "tracks": str(tracks_path), "truth": run.truth},
    )
    if not as_json:
        right = sum(bool(row["correct"]) for row in run.score(detector.results_))
        console.print(f"{right}/{len(detector.results_)} features classified as the ground truth says")
