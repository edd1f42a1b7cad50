"""The ``thomas`` command line.

Each command is a thin layer over a library function: it parses options, calls the library, and
prints a table (rich) or JSON. Every command checks its options first, then its input files,
before any expensive work; malformed input raises :class:`thomas.errors.InputError`, printed as
one line on stderr with exit code 2, and a missing optional extra exits with code 3 and the
``pip install`` command that fixes it -- never a traceback (:func:`reports_input_errors`).

Commands are grouped by capability; each section is owned by the module it calls.
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
import sys
import warnings
from pathlib import Path
from typing import Callable

import typer
from rich.console import Console
from rich.text import Text
from typer.core import TyperGroup

try:  # typer vendors click since 0.26; its usage errors are that copy's classes
    from typer._click import exceptions as click_errors
except ImportError:  # pragma: no cover - older typer on the real click
    from click import exceptions as click_errors

from thomas import __version__
from thomas.params import BUDGET, Choice, Integer, Real, Seed, check
from thomas.errors import (
    EXIT_BAD_INPUT,
    EXIT_MISSING_EXTRA,
    InputError,
    MissingExtraError,
    extra_providing,
    one_line,
    require_extra,
)

class _OneLineErrors(TyperGroup):
    """The app's command group: a usage error -- a value of the wrong type (``--alpha abc``), an
    unknown option, a missing argument -- is one ``error:`` line naming the option and exit 2, as
    an :class:`InputError` is, instead of a usage box."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        try:
            code = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except click_errors.NoArgsIsHelpError:  # a bare group: show its help, as before
            return super().main(args, prog_name, complete_var, standalone_mode=True, **extra)
        except click_errors.UsageError as error:
            _print_error(_usage_line(error))
            sys.exit(EXIT_BAD_INPUT)
        except click_errors.ClickException as error:
            _print_error(error.format_message())
            sys.exit(error.exit_code)
        except typer.Abort:
            err_console.print("Aborted!", markup=False, highlight=False)
            sys.exit(1)
        sys.exit(code if isinstance(code, int) else 0)


def _usage_line(error) -> str:
    """``--alpha: 'abc' is not a valid float (see thomas selfdetect --help)``."""
    param = getattr(error, "param", None)
    if isinstance(error, click_errors.BadParameter) \
            and not isinstance(error, click_errors.MissingParameter) \
            and param is not None:
        name = max(param.opts, key=len) if param.opts else str(param.name)
        text = f"{name if param.param_type_name == 'option' else name.upper()}: {error.message}"
    else:
        text = error.format_message()
    command = error.ctx.command_path if error.ctx is not None else "thomas"
    return f"{text.rstrip('.')} (see {command} --help)"


app = typer.Typer(
    name="thomas",
    cls=_OneLineErrors,
    help="Robots that reduce uncertainty in their own representations: self-detection, "
    "button learning, phase transitions.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
phase_app = typer.Typer(help="Phase transitions in learning trajectories.", no_args_is_help=True)
app.add_typer(phase_app, name="phase")

console = Console()
err_console = Console(stderr=True)
MAX_CANDIDATES = BUDGET.candidates
"""Most candidate behaviours per push (each is an LWPR prediction and a landing distribution)."""
MAX_EVAL_PUSHES = BUDGET.eval_pushes
MAX_PUSHES = BUDGET.pushes


def _print_error(message: str) -> None:
    """One line on stderr; the message is plain text (a path like ``T[bold].csv`` is not markup)."""
    message = one_line(message)  # one line, whatever the data
    err_console.print(Text.assemble(("error: ", "bold red"), message), highlight=False, soft_wrap=True)


def _arrow_error(error: BaseException) -> bool:
    arrow = sys.modules.get("pyarrow.lib")
    return arrow is not None and isinstance(error, arrow.ArrowException)


def reports_input_errors(command: Callable) -> Callable:
    """Apply the error contract (README, "Errors and exit codes") to a command.

    :class:`InputError`, a missing or unreadable file, an unwritable output and an unreadable
    Parquet file print one line and exit with :data:`EXIT_BAD_INPUT` (2); a missing optional extra
    prints the ``pip install`` command that fixes it and exits with :data:`EXIT_MISSING_EXTRA` (3).
    Anything else is a bug and keeps its traceback.
    """

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            with _numerical_warnings_in_one_line():
                return command(*args, **kwargs)
        except InputError as error:
            _print_error(str(error))
        except MissingExtraError as error:
            _print_error(str(error))
            raise typer.Exit(EXIT_MISSING_EXTRA) from None
        except ImportError as error:  # e.g. mujoco installed but its shared libraries missing
            extra = extra_providing(error.name)
            if extra is None:
                raise
            _print_error(str(MissingExtraError(extra, f"thomas {command.__name__.replace('_', ' ')}",
                                               error.name)))
            raise typer.Exit(EXIT_MISSING_EXTRA) from None
        except FileNotFoundError as error:
            _print_error(f"no such file: {error.filename}" if error.filename else f"no such file ({error})")
        except OSError as error:  # a directory given as a file, a read-only output, a full disk
            if error.filename is None:
                raise
            _print_error(f"{error.filename}: {error.strerror or error}")
        except UnicodeDecodeError as error:
            _print_error(f"not UTF-8 text ({error.reason} at byte {error.start})")
        except Exception as error:
            if not _arrow_error(error):
                raise
            _print_error(f"not a readable Parquet/Arrow file ({error})")
        raise typer.Exit(EXIT_BAD_INPUT)

    return wrapper


@contextlib.contextmanager
def _numerical_warnings_in_one_line():
    """numpy's RuntimeWarnings (overflow, invalid value) of a command that completes become one
    ``warning:`` line on stderr instead of Python's multi-line warnings; other warnings pass."""
    with warnings.catch_warnings(record=True) as caught:  # the filters in force still apply
        yield
    numerical = [w for w in caught if issubclass(w.category, RuntimeWarning)]
    for w in caught:
        if not issubclass(w.category, RuntimeWarning):
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    if numerical:
        err_console.print(Text.assemble(
            ("warning: ", "bold yellow"),
            one_line(f"{len(numerical)} numerical warning(s) from numpy, first: {numerical[0].message}; "
                     "the input may be at the edge of what the analysis resolves")),
            highlight=False, soft_wrap=True)


# --- option checks: run first in every command, before any file is read or work is done -------


def _check_number(option: str, value: float | None, *, above: float | None = None,
                  at_least: float | None = None, below: float | None = None,
                  at_most: float | None = None) -> None:
    """Raise :class:`InputError` unless ``value`` is finite and inside the given bounds
    (:class:`thomas.params.Real`; ``None`` is not checked)."""
    if value is None:
        return
    low = above if above is not None else at_least
    high = below if below is not None else at_most
    closed = {(True, True): "both", (True, False): "left", (False, True): "right",
              (False, False): "neither"}[(above is None, below is None)]
    check(option, value, Real(low, high, closed=closed))


def _check_seed(option: str, value: int) -> None:
    """A seed option: an integer in ``[0, MAX_SEED]`` (seeds are stored as 64-bit integers)."""
    check(option, value, Seed())


def _check_output_file(option: str, path: str | None, *, figure: bool = False) -> None:
    """An output file: not a folder, in a folder that exists or can be created, writable."""
    if path is None:
        return
    target = Path(path)
    if target.is_dir():
        raise InputError("is a folder; give a file name", option=option, path=target)
    _check_creatable(option, target.parent)
    if target.exists() and not os.access(target, os.W_OK):
        raise InputError("exists and is read-only", option=option, path=target)
    if figure:
        from matplotlib.figure import Figure

        formats = Figure().canvas.get_supported_filetypes()
        suffix = target.suffix.lower().lstrip(".")
        if suffix not in formats:
            raise InputError(f"unknown image format {target.suffix or '(no suffix)'!r}; use one of "
                             f"{', '.join('.' + f for f in sorted(formats))}", option=option, path=target)


def _check_output_folder(option: str, path: str) -> None:
    """An output folder: not an existing file, creatable and writable."""
    target = Path(path)
    if target.exists() and not target.is_dir():
        raise InputError("exists and is not a folder", option=option, path=target)
    _check_creatable(option, target)


PSEUDO_FILESYSTEMS = (Path("/proc"), Path("/sys"))
"""Kernel interfaces, not storage: nothing can be created under them (even as root, whom
``os.access`` lets through)."""


def _check_creatable(option: str, folder: Path) -> None:
    existing = folder.absolute()
    resolved = folder.resolve()
    for root in PSEUDO_FILESYSTEMS:
        if resolved == root or root in resolved.parents:
            raise InputError(f"is under {root}, a kernel interface where no output can be written",
                             option=option, path=folder)
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise InputError(f"{existing} is a file, not a folder", option=option, path=folder)
    if not os.access(existing, os.W_OK | os.X_OK):
        raise InputError(f"cannot write in {existing} (permission denied)", option=option,
                         path=folder)


@contextlib.contextmanager
def _output_folder(path: str | Path):
    """Create ``path`` for a command's outputs; if the command fails, remove it again when this
    call created it and nothing was finished in it (no empty output folders are left behind)."""
    folder = Path(path)
    created = not folder.exists()
    folder.mkdir(parents=True, exist_ok=True)
    try:
        yield folder
    except BaseException:
        if created and folder.is_dir() and not any(folder.iterdir()):
            folder.rmdir()
        raise


def _version_callback(value: bool) -> None:
    if value:
        console.print(f"thomas {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: bool = typer.Option(
        False, "--version", callback=_version_callback, is_eager=True, help="Print the version."
    ),
) -> None:
    """thomas: verify by acting, believe what your own senses confirm."""


# --- information core (issue 2) ---------------------------------------------------------------

# --- self-detection (issue 4): selfdetect, babble ---------------------------------------------

_SELFDETECT_TESTS = ("gap-permutation", "circular-shift", "schedule-redraw", "g-test", "p-star")
"""``--test`` choices of ``selfdetect`` and ``babble``: each within alpha on the null benchmark of
``docs/selfdetect.md`` except ``g-test``, the iid baseline (transfer entropy was not: left out)."""
MAX_SIMULATED_S = BUDGET.simulated_s
"""Longest simulated babbling (``--duration``, ``--babbling-s``): one day of robot time."""
MAX_FPS = BUDGET.fps
"""Fastest simulated camera (``--fps``)."""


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
    wide = Console(width=max(console.width, 112))  # the table is unreadable folded into 80 columns
    wide.print(table)
    if sequential:
        wide.print("self: declared by the anytime-valid test by the end (? = undecided: too few frames); decided s: "
                   "when it was declared, commands: commands issued by then", style="dim")
    else:
        wide.print("self: decision on the whole recording (? = undecided: too few frames); decided s: when the "
                   "stream monitor (alpha split over looks) declared it", style="dim")


@app.command("selfdetect")
@reports_input_errors
def selfdetect(
    commands: str = typer.Argument(..., help="commands.csv (t,joint,target), or an .mcap file / ROS 2 bag."),
    tracks: str = typer.Argument(None, help="tracks.csv (t,feature,x,y); not needed for .mcap / bags."),
    test: str = typer.Option("gap-permutation", "--test",
                             help="gap-permutation (default: anytime-valid, needs no law) | schedule-redraw "
                             "(anytime-valid, with --law) | circular-shift | p-star | g-test (the iid "
                             "baseline: not within alpha on autocorrelated frames; see docs/selfdetect.md)."),
    alpha: float = typer.Option(0.05, "--alpha", help="Error level: P(any false self) for gap-permutation and "
                                "schedule-redraw; the false discovery rate (bh) or family-wise error (holm) "
                                "of the others."),
    correction: str = typer.Option("bh", "--correction", help="bh (FDR) | holm (family-wise error)."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON instead of a table."),
    plot: str = typer.Option(None, "--plot", help="Draw evidence over time (Fig. 4c) to this image file."),
    commands_topic: str = typer.Option("/thomas/commands", "--commands-topic", help="MCAP / bag topic."),
    tracks_topic: str = typer.Option("/thomas/tracks", "--tracks-topic", help="MCAP / bag topic."),
    bin_width: float = typer.Option(0.1, "--bin-width", help="Delay bin width, seconds."),
    cap: float = typer.Option(2.0, "--cap", help="Delays above this share the last bin, seconds."),
    seed: int = typer.Option(0, "--seed", help="Seeds the schedule redraws and the delay bootstrap."),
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
    from thomas.selfdetect.detector import SelfDetector, make_test
    from thomas.selfdetect.recording import load_recording
    from thomas.selfdetect.variables import DelayBinning

    if test not in _SELFDETECT_TESTS:
        raise InputError(f"unknown --test {test!r}; choose one of {', '.join(_SELFDETECT_TESTS)}")
    _check_number("--alpha", alpha, above=0.0, below=1.0)
    if correction not in ("bh", "holm"):
        raise InputError(f"unknown --correction {correction!r}; choose bh or holm")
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
    command_table, track_table = load_recording(
        commands, tracks, commands_topic=commands_topic, tracks_topic=tracks_topic
    )
    if schedule_law is not None:  # a law the recording contradicts would make everything "self"
        from thomas.selfdetect.schedule import clock_tolerance_s

        schedule_law.check_gaps(command_table["t"].to_numpy(dtype=float), option="--law",
                                tolerance_s=clock_tolerance_s(track_table["t"].to_numpy(dtype=float)))
    # The test gets its own seed: passing `seed` both to the detector and as a test option
    # collided (issue 13), so schedule redraws are seeded on an explicit test instance.
    test_instance = make_test(test, seed=seed, law=schedule_law) if test == "schedule-redraw" else test
    detector = SelfDetector(
        test=test_instance, alpha=alpha, correction=correction, binning=binning, seed=seed
    )
    _warn_on_time_unit(track_table["t"].to_numpy(dtype=float), binning, path=tracks or commands)
    try:
        detector.fit(command_table, track_table)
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
    seed: int = typer.Option(0, "--seed", help="Seeds the world's babbling schedules and tracking."),
    out: str = typer.Option(..., "--out", help="Output folder (commands.csv, tracks.csv, babbling.mcap)."),
    fps: float = typer.Option(30.0, "--fps", help="Camera frame rate."),
    tracking: str = typer.Option("image", "--tracking", help="image (render + segment) | projected (fast)."),
    babbling: str = typer.Option("all", "--babbling", help="Which joints each command sets: all | subset "
                                 "(each with probability 0.6) | single (one, picked uniformly)."),
    test: str = typer.Option(
        "schedule-redraw",
        "--test",
        help="Test used for the report. Default schedule-redraw: the robot knows the law it babbles by, "
        "so the test is exact and decides as soon as the evidence allows.",
    ),
    alpha: float = typer.Option(0.05, "--alpha", help="Error level: P(any false self) for schedule-redraw and "
                                "gap-permutation; the false discovery rate (bh) of the others."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON instead of a table."),
    record_video: bool = typer.Option(False, "--record-video", help="Also write video.mp4 and truth.npz "
                                      "(per-pixel share of frames showing our arm / the other arm)."),
    robot: str = typer.Option(None, "--robot", help="Babble with this MJCF arm (hinge joints) in place of "
                              "the robot's own (docs/world.md, Another body)."),
) -> None:
    """Babble in the MuJoCo world, record it (MCAP + CSV), and report self-detection on it."""
    from pathlib import Path

    from thomas.experiments.babbling import record_babbling
    from thomas.selfdetect.detector import SelfDetector, make_test

    if tracking not in ("image", "projected"):
        raise InputError(f"unknown --tracking {tracking!r}; choose image or projected")
    if babbling not in ("all", "subset", "single"):
        raise InputError(f"unknown design {babbling!r}; choose all, subset or single", option="--babbling")
    if test not in _SELFDETECT_TESTS:
        raise InputError(f"unknown --test {test!r}; choose one of {', '.join(_SELFDETECT_TESTS)}")
    _check_number("--duration", duration, above=0.0, at_most=MAX_SIMULATED_S)
    _check_number("--fps", fps, above=0.0, at_most=MAX_FPS)
    _check_number("--alpha", alpha, above=0.0, below=1.0)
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
    test_instance = test
    if test == "schedule-redraw":
        from thomas.selfdetect.schedule import UniformGaps
        from thomas.sim.babbling import MAX_GAP_S, MIN_GAP_S

        # the robot knows the law it babbles by: gaps uniform on [MIN_GAP_S, MAX_GAP_S]
        test_instance = make_test(
            test, law=UniformGaps(MIN_GAP_S, MAX_GAP_S), seed=seed
        )
    detector = SelfDetector(test=test_instance, alpha=alpha, seed=seed).fit(run.commands, run.tracks)
    _selfdetect_report(
        detector,
        as_json=as_json,
        source={"commands": str(commands_path), "tracks": str(tracks_path), "truth": run.truth},
    )
    if not as_json:
        right = sum(
            (r.decision == "self") == (run.truth.get(r.feature) == "self") for r in detector.results_
        )
        console.print(f"{right}/{len(detector.results_)} features classified as the ground truth says")


# --- button learning (issue 6): buttons -------------------------------------------------------


@app.command("buttons")
@reports_input_errors
def buttons(
    strategy: str = typer.Option("uncertainty_reduction", "--strategy", help="Exploration strategy."),
    pushes: int = typer.Option(200, "--pushes", help="Training pushes (>= 1)."),
    seed: int = typer.Option(0, "--seed", help="Seed of the run."),
    out: str = typer.Option(..., "--out", help="Folder for Parquet results and figures."),
    panel_seed: int = typer.Option(0, "--panel-seed", help="Training panel."),
    panel_family: str = typer.Option("classic", "--panel-family",
                                     help="Panel family of the training and novel panels: classic or realistic."),
    candidates: int = typer.Option(200, "--candidates", help="Candidate behaviours per push (K)."),
    smoothing: float = typer.Option(1.0, "--smoothing", help="Memory pseudo-count (>= 0)."),
    eval_pushes: int = typer.Option(
        25, "--eval-pushes", help="Exploitation pushes per checkpoint (25/50/100/150/200 and the last)."
    ),
    random_depth: bool = typer.Option(False, "--random-depth",
                                      help="Draw the push depth at random instead of pushing fully."),
    landing: str = typer.Option("distribution", "--landing",
                                help="point: the patch of the predicted press; distribution: Pr(q | b)."),
    exploit_criterion: str = typer.Option("seed", "--exploit-criterion",
                                          help="Exploitation criterion: seed or ring (expected Pr(ring))."),
    switch_threshold: float = typer.Option(
        None, "--switch-threshold",
        help="uncertainty_then_exploit: switch below this expected H(M|V) reduction (bits x |S|, >= 0)."),
    switch_patience: int = typer.Option(
        None, "--switch-patience", help="uncertainty_then_exploit: decisions below the threshold (>= 1)."),
    refine: int = typer.Option(
        None, "--refine",
        help="Candidates drawn around the best-scoring ones per decision (>= 0; default 100 with "
             "--landing distribution, 0 with point)."),
    change: list[str] = typer.Option(
        [], "--change",
        help="World change PUSH:WHAT after PUSH training pushes (repeatable): panel=SEED, move=DX,DY "
             "(pixels), lights=off|on|LEVEL, forget=visual|memory|forward."),
    robot_from: str = typer.Option(
        None, "--robot-from", help="Start from the robot (learned models) saved in this run folder."),
    checkpoints_option: str = typer.Option(
        None, "--checkpoints",
        help="Training pushes at which to evaluate, comma-separated (default 25,50,100,150,200 and the last)."),
) -> None:
    """Learn to detect and press doorbell buttons (seed Figs. 5-8); writes Parquet + figures."""
    from pathlib import Path

    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    from thomas.exploration import available_strategies

    if strategy not in available_strategies():
        raise InputError(f"--strategy: unknown strategy {strategy!r}; valid: "
                         f"{', '.join(available_strategies())}")
    if pushes < 1:
        raise InputError(f"--pushes must be at least 1 training push; got {pushes}")
    _check_number("--smoothing", smoothing, at_least=0.0)
    if candidates < 1 or candidates > MAX_CANDIDATES:
        raise InputError(f"--candidates must be in 1 .. {MAX_CANDIDATES}; got {candidates}")
    if eval_pushes < 0 or eval_pushes > MAX_EVAL_PUSHES:
        raise InputError(f"--eval-pushes must be in 0 .. {MAX_EVAL_PUSHES}; got {eval_pushes}")
    if pushes > MAX_PUSHES:
        raise InputError(f"--pushes must be at most {MAX_PUSHES} (each push is a simulated reach); got {pushes}")
    from thomas.exploration import EXPLOITATION_CRITERIA, LANDING_MODES
    from thomas.exploration.uncertainty_then_exploit import (
        DEFAULT_SWITCH_PATIENCE,
        DEFAULT_SWITCH_THRESHOLD_BITS,
    )

    if landing not in LANDING_MODES:
        raise InputError(f"--landing: unknown landing mode {landing!r}; valid: {', '.join(LANDING_MODES)}")
    if exploit_criterion not in EXPLOITATION_CRITERIA:
        raise InputError(f"--exploit-criterion: unknown criterion {exploit_criterion!r}; valid: "
                         f"{', '.join(EXPLOITATION_CRITERIA)}")
    _check_number("--switch-threshold", switch_threshold, at_least=0.0)
    if switch_patience is not None and switch_patience < 1:
        raise InputError(f"--switch-patience must be at least 1; got {switch_patience}")
    if refine is not None and (refine < 0 or refine > MAX_CANDIDATES):
        raise InputError(f"--refine must be in 0 .. {MAX_CANDIDATES}; got {refine}")
    if refine is not None and refine > 0 and landing != "distribution":
        raise InputError(f"--refine needs --landing distribution (it refines landing-aware decisions); "
                         f"got --landing {landing}")
    switch_threshold = DEFAULT_SWITCH_THRESHOLD_BITS if switch_threshold is None else switch_threshold
    switch_patience = DEFAULT_SWITCH_PATIENCE if switch_patience is None else switch_patience
    _check_seed("--seed", seed)
    _check_seed("--panel-seed", panel_seed)
    from thomas.sim.panel import available_panel_families

    if panel_family not in available_panel_families():
        raise InputError(f"--panel-family: unknown panel family {panel_family!r}; valid: "
                         f"{', '.join(available_panel_families())}")
    from thomas.buttons.changes import parse_change

    changes = tuple(parse_change(text) for text in change)
    late = [c.text for c in changes if c.push > pushes]
    if late:
        raise InputError(f"--change {late[0]}: the run has only {pushes} training pushes (--pushes)")
    chosen_checkpoints = None
    if checkpoints_option is not None:
        try:
            chosen_checkpoints = {int(v) for v in checkpoints_option.split(",") if v.strip()}
        except ValueError:
            raise InputError(f"--checkpoints: expected comma-separated integers; got {checkpoints_option!r}") \
                from None
        if not chosen_checkpoints or min(chosen_checkpoints) < 0 or max(chosen_checkpoints) > pushes:
            raise InputError(f"--checkpoints must be integers in 0 .. --pushes ({pushes}); got {checkpoints_option!r}")
    _check_output_folder("--out", out)
    require_extra("sim", "thomas buttons")
    from thomas.buttons.figures import write_figures
    from thomas.buttons import (
        DEFAULT_CHECKPOINTS,
        ButtonsConfig,
        run_buttons,
        save_result,
    )
    from thomas.buttons.robot import load_robot

    robot = None if robot_from is None else load_robot(robot_from)

    try:
        checkpoints = tuple(sorted({c for c in DEFAULT_CHECKPOINTS if c <= pushes} | {pushes}))
        if chosen_checkpoints is not None:
            checkpoints = tuple(sorted(chosen_checkpoints))
        config = ButtonsConfig(strategy=strategy, n_pushes=pushes, seed=seed, panel_seed=panel_seed,
                               n_candidates=candidates, smoothing=smoothing, checkpoints=checkpoints,
                               n_eval_pushes=eval_pushes, push_depth=None if random_depth else 1.0,
                               landing=landing, exploit_criterion=exploit_criterion,
                               switch_threshold_bits=switch_threshold, switch_patience=switch_patience,
                               n_refined_candidates=refine, panel_family=panel_family)
    except ValueError as error:
        raise InputError(str(error)) from None
    from functools import partial

    from thomas.buttons import make_doorbell_env
    with Progress("[progress.description]{task.description}", BarColumn(), MofNCompleteColumn(),
                  TimeRemainingColumn(), console=err_console) as bar:
        task = bar.add_task(f"{strategy}, seed {seed}", total=None)
        result = run_buttons(config, env_factory=partial(make_doorbell_env, panel_family=panel_family),
                             progress=lambda done, total: bar.update(task, completed=done, total=total),
                             changes=changes, robot=robot)
    folder = Path(out)
    paths = save_result(result, folder)
    figures = write_figures(folder)
    from rich.table import Table

    table = Table(title=f"buttons: {strategy}, {pushes} pushes, seed {seed}")
    for column in ("training pushes", "exploitation success", "landed in chosen patch", "novel AUC",
                   "novel AUC board", "novel AUC in buttons", "novel AP (S)", "look-alike AP",
                   "log-loss (S, bits)", "H(M|V) (S, bits)"):
        table.add_column(column, justify="right")
    for _, row in result.evaluation.iterrows():
        table.add_row(str(int(row.training_pushes)), f"{row.success_rate:.0%}",
                      f"{row.get('landing_in_chosen_rate', float('nan')):.0%}",
                      f"{row.get('auc_mean', float('nan')):.3f}",
                      f"{row.get('auc_board_mean', float('nan')):.3f}",
                      f"{row.get('auc_in_buttons_mean', float('nan')):.3f}",
                      f"{row.get('ap_mean', float('nan')):.3f}",
                      f"{row.get('lookalike_ap_mean', float('nan')):.3f}",
                      f"{row.get('log_loss_bits_mean', float('nan')):.3f}",
                      f"{row.get('h_m_given_v_reachable_bits', float('nan')):.4f}")
    console.print(table)
    reliable = result.summary["pushes_to_first_reliable"]
    console.print(f"first reliable press after {reliable if reliable is not None else '(never)'} pushes")
    if result.summary.get("switch_push") is not None:
        console.print(f"switched from exploration to exploitation at push {result.summary['switch_push']}")
    for path in [*paths.values(), *figures.values()]:
        console.print(f"wrote {path}", highlight=False, markup=False)


@app.command("panels")
@reports_input_errors
def panels(
    out: str = typer.Option(..., "--out", help="Image file of the gallery (.png, .pdf, ...)."),
    family: str = typer.Option("classic", "--family", help="Panel family: classic or realistic."),
    seeds: str = typer.Option("0-11", "--seeds", help="Panel seeds: a range 0-11, a list 3,5,8, or both."),
    columns: int = typer.Option(4, "--columns", help="Panels per row (1-8)."),
) -> None:
    """Render a gallery of a panel family's panels, as the robot's eye sees them."""
    from thomas.sim.gallery import parse_seed_range
    from thomas.sim.panel import available_panel_families

    if family not in available_panel_families():
        raise InputError(f"--family: unknown panel family {family!r}; valid: "
                         f"{', '.join(available_panel_families())}")
    seed_values = parse_seed_range(seeds, option="--seeds")
    if not 1 <= columns <= 8:
        raise InputError(f"--columns must be in 1 .. 8; got {columns}")
    _check_output_file("--out", out, figure=True)
    require_extra("sim", "thomas panels")
    from thomas.io.atomic import save_figure
    from thomas.sim.gallery import plot_panel_grid, render_panels

    rendered = render_panels(seed_values, family)
    figure = plot_panel_grid(rendered, title=f"{family} panels, seeds {seeds}", columns=columns)
    console.print(f"wrote {save_figure(figure, out)}", highlight=False, markup=False)


@app.command("buttons-figures")
@reports_input_errors
def buttons_figures(run_dir: str = typer.Argument(..., help="A folder written by `thomas buttons`.")) -> None:
    """Regenerate Figs. 6 and 8 and the novel-panel heat map from a saved run."""
    from pathlib import Path

    from thomas.buttons.figures import write_figures

    folder = Path(run_dir)
    for name in ("pushes.parquet", "evaluation.parquet", "summary.json", "images.npz"):
        if not (folder / name).exists():
            raise InputError(f"not a `thomas buttons` result folder: {name} is missing", path=folder)
    for path in write_figures(folder).values():
        console.print(f"wrote {path}", highlight=False, markup=False)


# --- phase transitions, sweeps, demo (issue 7): phase detect, sweep, demo -------------------


@phase_app.command("detect")
@reports_input_errors
def phase_detect(
    curves: str = typer.Argument(..., help="CSV with columns run,step,<metric>."),
    metric: str = typer.Option("value", "--metric", "-m", help="Metric column to analyse."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON instead of a table."),
    plot: str = typer.Option(None, "--plot", help="Write a figure of the runs and onsets here."),
    bic_margin: float = typer.Option(None, "--bic-margin", help="Evidence required (BIC units)."),
    max_width: float = typer.Option(
        None, "--max-width", help="Largest abrupt logistic scale, as a fraction of the run."
    ),
    bootstrap: int = typer.Option(
        0, "--bootstrap", help="Parametric-bootstrap replicates for p_smooth (0: BIC margin)."
    ),
    seed: int = typer.Option(0, "--seed", help="Seed of the bootstrap."),
) -> None:
    """Detect abrupt transitions (vs smooth exponential/power/linear learning) in each run."""
    import json

    from thomas.analysis.curves import read_curves
    from thomas.analysis.phase import MAX_BOOTSTRAP, PhaseDetector, format_step, phase_report

    _check_number("--bic-margin", bic_margin)
    _check_number("--max-width", max_width, above=0.0, at_most=1.0)
    check("--bootstrap", bootstrap, Integer(0, MAX_BOOTSTRAP))
    _check_seed("--seed", seed)
    _check_output_file("--plot", plot, figure=True)
    options = {"n_bootstrap": bootstrap, "seed": seed}
    if bic_margin is not None:
        options["bic_margin"] = bic_margin
    if max_width is not None:
        options["max_width_fraction"] = max_width
    PhaseDetector(**options).validate_params()
    table = read_curves(curves, metric=metric)
    with err_console.status(f"analysing {table['run'].nunique()} runs"):
        results = PhaseDetector(**options).detect(table, metric=metric, validated=True)
    if plot:
        from thomas.analysis.figures import plot_phase_runs

        plot_phase_runs(table, results, plot, metric=metric)
    if as_json:
        print(json.dumps(phase_report(results, metric=metric, source=str(curves))))
        return
    from rich.table import Table

    view = Table(title=Text(f"phase transitions in {curves} ({metric})"))
    for name in ("run", "transition", "onset", "95% CI", "width", "best smooth", "dBIC"):
        view.add_column(name)
    fmt = lambda x: "-" if x is None else f"{x:.4g}"  # noqa: E731
    spans = table.groupby("run")["step"].agg(lambda s: s.max() - s.min())
    for r in results:
        span = float(spans.get(r.run, 0.0))
        ci = "-" if r.ci is None else f"[{format_step(r.ci[0], span)}, {format_step(r.ci[1], span)}]"
        view.add_row(Text(r.run), "yes" if r.transition else "no", format_step(r.onset, span), ci,
                     fmt(r.width), str(r.best_smooth_model), fmt(r.delta_bic))
    Console(width=max(console.width, 120)).print(view)  # onsets at full width, not cut with "…"
    if plot:
        console.print(f"figure: {plot}", markup=False, highlight=False)


@phase_app.command("study")
@reports_input_errors
def phase_study(
    source: str = typer.Argument(..., help="Sweep folder, or its results .parquet/.csv."),
    metric: list[str] = typer.Option(..., "--metric", "-m", help="Metric column (repeatable)."),
    step: str = typer.Option("step", "--step", help="Time column."),
    out: str = typer.Option(..., "--out", "-o", help="Folder for report.md, tables, figures."),
    flags: bool = typer.Option(True, "--flags/--no-flags", help="Compute catastrophe flags."),
    seed: int = typer.Option(0, "--seed", help="Seed of bootstraps, jitter and surrogates."),
) -> None:
    """Transitions per config and metric of a sweep, their coincidence, flags; writes a report."""
    from pathlib import Path

    from thomas.analysis.study import (analyse_sweep, load_sweep_results, rows_without_value,
                                       write_study)

    _check_seed("--seed", seed)
    _check_output_folder("--out", out)
    path = Path(source)
    if not path.exists():
        raise FileNotFoundError(2, "no such file", source)
    try:
        table = load_sweep_results(path)
        with err_console.status("analysing the sweep"):
            study = analyse_sweep(table, metrics=metric, step=step, flags=flags, seed=seed)
        for name in metric:  # NaN rows are steps a metric was not measured at: say so, once
            left_out = rows_without_value(table, metric=name)
            if left_out:
                err_console.print(f"warning: --metric {name}: {left_out} of {len(table)} rows have "
                                  "no value (steps it was not measured at) and were left out",
                                  markup=False, highlight=False, soft_wrap=True)
        with _output_folder(out):
            report = write_study(study, out, title=f"Phase study of {source}")
    except ValueError as error:
        if isinstance(error, InputError):
            raise
        raise InputError(str(error), path=source) from None
    console.print(f"report: {report}", markup=False, highlight=False)


sweep_app = typer.Typer(help="Seeds x configurations of an experiment, resumable.",
                        no_args_is_help=True)
app.add_typer(sweep_app, name="sweep")


def _option_value(text: str):
    """A ``--set``/``--grid`` value: JSON if it parses (numbers, true, null, lists), else a string."""
    import json

    try:
        return json.loads(text)
    except ValueError:
        return text


def _key_value(item: str, option: str) -> tuple[str, str]:
    key, sep, value = item.partition("=")
    if not sep or not key:
        raise InputError(f"{option} expects KEY=VALUE, got {item!r}", column=option)
    return key.strip(), value


@sweep_app.command("run")
@reports_input_errors
def sweep_run(
    experiment: str = typer.Argument(
        None, help="Registered experiment name or package.module:function (or use --spec)."
    ),
    out: str = typer.Option(..., "--out", "-o", help="Sweep folder (resumed if it exists)."),
    seeds: int = typer.Option(None, "--seeds", help="Seeds 0 .. N-1."),
    seed_list: str = typer.Option(None, "--seed-list", help="Comma-separated seeds."),
    set_: list[str] = typer.Option([], "--set", help="KEY=VALUE in every config (repeatable)."),
    grid: list[str] = typer.Option([], "--grid", help="KEY=V1,V2,... swept (repeatable)."),
    spec_file: str = typer.Option(None, "--spec", help="JSON {experiment, configs|grid, seeds}."),
    workers: int = typer.Option(None, "--workers", "-j", help="Worker processes / CPUs."),
    engine: str = typer.Option("local", "--engine", help="local (process pool) or ray."),
    address: str = typer.Option(None, "--address", help="Ray cluster address (--engine ray)."),
    max_attempts: int = typer.Option(3, "--max-attempts", help="Tries per run if a worker dies."),
    as_json: bool = typer.Option(False, "--json", help="Print the outcome as JSON."),
    wait: bool = typer.Option(False, "--wait", help="If another sweep uses --out, wait for it."),
) -> None:
    """Run (or resume) every seed x configuration; each run is recorded atomically (Parquet).

    One sweep at a time per --out (a lock file; a second one refuses, or waits with --wait; the
    lock of a killed sweep is taken over). Unreadable records are run again.
    """
    import json

    from thomas.experiments.sweep import SweepSpec, run_sweep

    _check_output_folder("--out", out)
    from thomas.experiments.sweep import MAX_RUNS

    if seeds is not None:
        check("--seeds", seeds, Integer(1, MAX_RUNS))
    if spec_file is not None and (experiment is not None or seeds is not None or seed_list
                                  or set_ or grid):
        raise InputError("--spec FILE holds the whole sweep; drop EXPERIMENT, --seeds, "
                         "--seed-list, --set and --grid", option="--spec")
    try:
        if spec_file is not None:
            spec = SweepSpec.read(spec_file)
        else:
            if experiment is None:
                raise InputError("give an EXPERIMENT or --spec FILE")
            if seed_list:
                try:
                    seed_values = [int(s) for s in seed_list.split(",") if s.strip()]
                except ValueError:
                    raise InputError(f"expects comma-separated integers, got {seed_list!r}",
                                     option="--seed-list") from None
                for value in seed_values:
                    _check_seed("--seed-list", value)
            else:
                seed_values = list(range(seeds if seeds is not None else 1))
            base = dict(_key_value(item, "--set") for item in set_)
            axes = dict(_key_value(item, "--grid") for item in grid)
            spec = SweepSpec.grid(
                experiment,
                base={k: _option_value(v) for k, v in base.items()},
                grid={k: [_option_value(v) for v in values.split(",")] for k, values in axes.items()},
                seeds=seed_values,
            )
        result = run_sweep(spec, out, engine=engine, workers=workers, address=address,
                           max_attempts=max_attempts, progress=not as_json, wait=wait)
    except (ValueError, TypeError, KeyError) as error:
        if isinstance(error, InputError):
            raise
        raise InputError(str(error), path=spec_file) from None
    summary = {"out": str(result.out), "n_runs": result.n_runs, "n_skipped": result.n_skipped,
               "n_completed": result.n_completed, "failures": result.failures,
               "rerun_unreadable": result.rerun, "took_over": result.took_over,
               "results": None if result.results_path is None else str(result.results_path)}
    if as_json:
        print(json.dumps(summary))
    else:
        if result.took_over:
            err_console.print(f"took over the lock of sweep process {result.took_over.get('pid')}, "
                              "which is no longer running", markup=False, highlight=False)
        for path in result.rerun:
            err_console.print(f"ran again: unreadable record {path}", markup=False, highlight=False)
        console.print(f"{result.n_completed} runs recorded, {result.n_skipped} already done, "
                      f"{len(result.failures)} failed; results: {summary['results'] or 'incomplete'}",
                      markup=False, highlight=False)
        for failure in result.failures[:10]:
            err_console.print(f"failed {failure['config_id']} seed {failure['seed']}: "
                              f"{failure['error']}", highlight=False, markup=False)
    if result.failures:
        raise typer.Exit(1)


@sweep_app.command("collect")
@reports_input_errors
def sweep_collect(
    folder: str = typer.Argument(..., help="Sweep folder."),
    out: str = typer.Option(None, "--out", "-o", help="Parquet file (default FOLDER/partial.parquet)."),
) -> None:
    """Gather the runs recorded so far (e.g. of an unfinished sweep) into one Parquet file.

    Unreadable records are listed on stderr and left out (`sweep run` runs them again).
    """
    from thomas.experiments.sweep import collect_results
    from thomas.io.atomic import write_parquet_atomic

    _check_output_file("--out", out)
    unreadable: list = []
    table = collect_results(folder, unreadable=unreadable)
    for problem in unreadable:
        err_console.print(f"skipped: {problem}", markup=False, highlight=False, soft_wrap=True)
    target = write_parquet_atomic(table, out or Path(folder) / "partial.parquet")
    runs = table[["config_id", "seed"]].drop_duplicates().shape[0] if len(table) else 0
    skipped = f" ({len(unreadable)} unreadable records skipped)" if unreadable else ""
    console.print(f"{runs} runs, {len(table)} rows{skipped}: {target}", markup=False,
                  highlight=False)


@sweep_app.command("list")
def sweep_list() -> None:
    """List the registered experiments."""
    from thomas.experiments.sweep import available_experiments, get_experiment

    for name in available_experiments():
        doc = (get_experiment(name).__doc__ or "").strip().splitlines()
        console.print(f"{name}: {doc[0] if doc else ''}", highlight=False, markup=False)


# --- the full demo (lead) ---------------------------------------------------------------------


@app.command("demo")
@reports_input_errors
def demo(
    out: str = typer.Option("runs/demo", "--out", help="Output folder for the report and runs."),
    babbling_s: float = typer.Option(60.0, "--babbling-s", help="Motor-babbling duration, seconds."),
    pushes: int = typer.Option(150, "--pushes", help="Training pushes of the button run."),
    strategy: str = typer.Option("uncertainty_reduction", "--strategy", help="Exploration strategy."),
    seed: int = typer.Option(0, "--seed", help="Seeds every stage."),
    panel_family: str = typer.Option("classic", "--panel-family",
                                     help="Panel family of the button run: classic or realistic."),
) -> None:
    """Self-detection, button learning and phase analysis in one run; writes OUT/report.md."""
    from thomas.experiments.demo import DemoSettings, run_demo
    from thomas.exploration import available_strategies

    _check_number("--babbling-s", babbling_s, above=0.0, at_most=BUDGET.simulated_s)
    check("--pushes", pushes, Integer(1, BUDGET.pushes))
    check("--strategy", strategy, Choice(available_strategies()))
    _check_seed("--seed", seed)
    from thomas.sim.panel import available_panel_families

    if panel_family not in available_panel_families():
        raise InputError(f"--panel-family: unknown panel family {panel_family!r}; valid: "
                         f"{', '.join(available_panel_families())}")
    _check_output_folder("--out", out)
    require_extra("sim", "thomas demo")
    require_extra("io", "thomas demo (it records MCAP)")
    settings = DemoSettings(babbling_s=babbling_s, pushes=pushes, strategy=strategy, seed=seed,
                            panel_family=panel_family)
    with _output_folder(out):
        report = run_demo(out, settings)
    console.print(Text.assemble("demo report: ", (str(report), "bold")))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(app())
