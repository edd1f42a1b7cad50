"""Running a sweep: lock the folder, skip what is recorded, run the rest, record each run."""

from __future__ import annotations

import contextlib
import json
import shutil
import signal
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path

from thomas import __version__
from thomas.errors import InputError
from thomas.experiments.records import (
    RunRecord,
    read_record_metadata,
    remove_partial_files,
    write_record,
)
from thomas.experiments.sweep.collect import collect_results
from thomas.experiments.sweep.engine import DEFAULT_MAX_ATTEMPTS, Outcome, SweepEngine
from thomas.experiments.sweep.local import LocalEngine
from thomas.experiments.sweep.ray_engine import RayEngine
from thomas.experiments.sweep.registry import check_configs, get_experiment
from thomas.experiments.sweep.spec import (RESULTS_FILE, RUNS_FOLDER, SPEC_FILE, SUMMARY_FILE,
                                            RunTask, SweepSpec)
from thomas.io.atomic import write_json_atomic, write_parquet_atomic
from thomas.io.lock import FolderLock
from thomas.params import Integer, check
from thomas.registry import Registry

ENGINES: Registry[type[SweepEngine]] = Registry("engine", {"local": LocalEngine, "ray": RayEngine})
"""Sweep engines by name."""


def make_engine(name: str, *, out, workers=None, address=None,
                max_attempts=DEFAULT_MAX_ATTEMPTS) -> SweepEngine:
    """Build an engine by name.

    Raises
    ------
    ValueError
        For an unknown name (listing the valid ones), or ``address`` with the local engine.
    """
    check_engine_options(name, workers=workers, address=address, max_attempts=max_attempts)
    if name == "local":
        return LocalEngine(workers=workers, max_attempts=max_attempts)
    return RayEngine(out=out, address=address, workers=workers, max_attempts=max_attempts)


def check_engine_options(name: str, *, workers=None, address=None,
                         max_attempts=DEFAULT_MAX_ATTEMPTS) -> None:
    """Check an engine name and its options without starting anything.

    Raises
    ------
    InputError
        Unknown engine, ``address`` without Ray, ``workers`` or ``max_attempts`` below 1.
    MissingExtraError
        ``"ray"`` without the ``ray`` extra installed.
    """
    ENGINES.get(name, option="--engine")
    if name == "local" and address is not None:
        raise InputError("--address needs --engine ray", option="--address")
    if workers is not None:
        check("--workers", workers, Integer(1))
    check("--max-attempts", max_attempts, Integer(1))
    if name == "ray":
        from thomas.errors import require_extra

        require_extra("ray", "the ray sweep engine")


@dataclass
class SweepResult:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    out : Path
    n_runs : int
        Runs in the spec.
    n_skipped : int
        Runs already recorded before this call.
    n_completed : int
        Runs recorded by this call.
    rerun : list of str
        Records found unreadable (empty, truncated, not this run's) and run again by this call.
    took_over : dict or None
        The note of an earlier sweep process that died holding the folder's lock.
    failures : list of dict
        ``{"config_id", "seed", "error"}`` of runs that failed in this call.
    results_path : Path or None
        ``results.parquet`` (written when every run is recorded).
    """

    out: Path
    n_runs: int
    n_skipped: int
    n_completed: int
    failures: list = field(default_factory=list)
    results_path: Path | None = None
    rerun: list = field(default_factory=list)
    took_over: dict | None = None

    @property
    def complete(self) -> bool:
        return self.n_skipped + self.n_completed == self.n_runs


def _check_spec(out: Path, spec: SweepSpec) -> None:
    path = out / SPEC_FILE
    if path.exists():
        saved = SweepSpec.read(path)
        if saved.as_dict() != json.loads(json.dumps(spec.as_dict())):
            raise InputError("holds a different sweep; resume it with the same spec or use a new "
                             "folder", path=path)
    else:
        write_json_atomic(spec.as_dict(), path)


def _record_is_sound(task: RunTask, out: Path) -> bool:
    """The task's record exists, is readable Parquet, and says it is this config and seed."""
    try:
        metadata = read_record_metadata(task.record_path(out))
    except InputError:
        return False
    return metadata.get("config_id") == task.config_id and metadata.get("seed") == task.seed


def run_sweep(
    spec: SweepSpec,
    out: str | PathLike,
    *,
    engine: str | SweepEngine = "local",
    workers: int | None = None,
    address: str | None = None,
    max_attempts: int = DEFAULT_MAX_ATTEMPTS,
    progress: bool = False,
    on_outcome: Callable[[Outcome], None] | None = None,
    wait: bool = False,
) -> SweepResult:
    """Run (or resume) a sweep; every finished run is recorded at once, atomically.

    Everything is checked before the folder is touched (experiment, engine, options). The folder
    is then locked (:class:`thomas.io.lock.FolderLock`): a second sweep into it refuses (or waits,
    with ``wait``), and the lock of a sweep process that was killed is taken over. A record that
    is unreadable (empty, truncated) is run again. If this call created the folder and fails
    before recording any run, the folder is removed again.

    Parameters
    ----------
    spec : SweepSpec
    out : path
        Sweep folder (created).
    engine : {"local", "ray"} or SweepEngine
    workers : int, optional
        Worker processes / CPUs.
    address : str, optional
        Ray cluster address (``engine="ray"``).
    max_attempts : int
        Tries per run whose worker dies.
    progress : bool
        Show a rich progress bar (on stderr).
    on_outcome : callable, optional
        Called with each :class:`Outcome` after it is recorded.
    wait : bool
        If another sweep holds the folder, wait for it instead of raising.

    Returns
    -------
    SweepResult

    Raises
    ------
    InputError
        Bad spec or options, a folder holding a different sweep, or a folder in use
        (:class:`thomas.io.lock.FolderLockedError`).
    """
    out = Path(out)
    experiment = spec.experiment
    try:
        function = get_experiment(experiment)
    except ValueError as error:
        raise InputError(str(error), option="experiment") from None
    if not isinstance(engine, SweepEngine):
        check_engine_options(engine, workers=workers, address=address, max_attempts=max_attempts)
    check_configs(experiment, spec.configs)
    if out.exists() and not out.is_dir():
        raise InputError("exists and is not a folder", path=out)
    created = not out.exists()
    try:
        with _terminate_as_exit():
            out.mkdir(parents=True, exist_ok=True)
            with FolderLock(out, wait=wait) as lock:
                return _run_locked(spec, out, function, engine, workers, address, max_attempts,
                                   progress, on_outcome, took_over=lock.previous_holder)
    except BaseException:
        if created and not any((out / RUNS_FOLDER).rglob("*.parquet")):
            shutil.rmtree(out, ignore_errors=True)  # nothing finished: leave nothing behind
        raise


@contextlib.contextmanager
def _terminate_as_exit():
    """Turn SIGTERM into ``SystemExit(143)`` while a sweep runs (in the main thread), so that a
    terminated sweep cleans up as an interrupted one does (workers stopped, lock released, a
    folder with no finished run removed)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def terminate(signum, frame):
        raise SystemExit(128 + signum)

    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)


def _run_locked(spec, out, function, engine, workers, address, max_attempts, progress,
                on_outcome, *, took_over) -> SweepResult:
    experiment = spec.experiment
    _check_spec(out, spec)
    if (out / RUNS_FOLDER).exists():
        remove_partial_files(out / RUNS_FOLDER)  # safe: no other sweep writes here (locked)
    tasks = spec.tasks()
    todo, rerun = [], []
    for task in tasks:
        path = task.record_path(out)
        if not path.exists():
            todo.append(task)
        elif not _record_is_sound(task, out):
            path.unlink()
            rerun.append(str(path))
            todo.append(task)
    result = SweepResult(out=out, n_runs=len(tasks), n_skipped=len(tasks) - len(todo),
                         n_completed=0, rerun=rerun, took_over=took_over)
    runner = engine if isinstance(engine, SweepEngine) else make_engine(
        engine, out=out, workers=workers, address=address, max_attempts=max_attempts)
    bar = _progress_bar(progress)
    try:
        if bar is not None:
            bar.start()
            bar_task = bar.add_task(f"sweep {experiment}", total=len(tasks),
                                    completed=result.n_skipped)
        for outcome in runner.run(function, todo) if todo else ():
            task = outcome.task
            if outcome.error is None:
                record = RunRecord(experiment, task.config, task.seed, __version__,
                                   outcome.elapsed_s)
                write_record(outcome.frame, record, task.record_path(out))
                task.error_path(out).unlink(missing_ok=True)
                result.n_completed += 1
            else:
                write_json_atomic({"experiment": experiment, "config": task.config,
                                   "seed": task.seed, "version": __version__,
                                   "error": outcome.error}, task.error_path(out))
                result.failures.append({"config_id": task.config_id, "seed": task.seed,
                                        "error": outcome.error.strip().splitlines()[-1]})
            if bar is not None:
                bar.advance(bar_task)
            if on_outcome is not None:
                on_outcome(outcome)
    finally:
        if bar is not None:
            bar.stop()
        if not isinstance(engine, SweepEngine):
            runner.close()
    if result.complete:
        result.results_path = write_parquet_atomic(
            collect_results(out), out / RESULTS_FILE, {"sweep": spec.as_dict(),
                                                        "version": __version__})
    write_json_atomic({"n_runs": result.n_runs, "n_recorded": result.n_skipped
                       + result.n_completed, "failures": result.failures,
                       "version": __version__}, out / SUMMARY_FILE)
    return result


def _progress_bar(enabled: bool):
    if not enabled:
        return None
    from rich.console import Console
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                               TimeElapsedColumn, TimeRemainingColumn)

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TimeElapsedColumn(), TimeRemainingColumn(), console=Console(stderr=True))
