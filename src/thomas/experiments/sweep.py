"""Sweeps: every (configuration, seed) of an experiment, resumable, on a process pool or on Ray.

An **experiment** is a function ``fn(config: dict, seed: int) -> pandas.DataFrame`` that depends
on nothing but its arguments. Experiments are looked up by name in a registry
(:func:`register_experiment`; the babbling and button experiments register themselves when their
modules are imported) or given as ``"package.module:function"``.

A **sweep** (:class:`SweepSpec`) is an experiment, a list of configurations and a list of seeds.
:func:`run_sweep` writes, under its output folder::

    sweep.json                         the spec (a resumed sweep must match it)
    runs/<config_id>/seed-<seed>.parquet    one record per run (thomas.experiments.records):
                                       results + config + seed + version, written atomically
    runs/<config_id>/seed-<seed>.error.json a run that raised (retried on resume)
    results.parquet                    all records, in spec order (written at the end)
    summary.json                       counts and failures

Runs whose record exists are skipped, so a sweep killed at any point (main process or a worker)
resumes where it stopped, and because a run depends only on ``(config, seed)`` the final
``results.parquet`` equals that of an uninterrupted sweep. A record that cannot be read back
(empty, truncated, or naming another config or seed) is deleted and run again. A worker that dies
(killed, out of memory) breaks the process pool: the pool is rebuilt and the runs in flight are
retried, up to ``max_attempts`` times each; when the sweep process itself dies, its workers exit
within :data:`PARENT_POLL_S` instead of finishing their runs as orphans.

One sweep at a time per folder: :func:`run_sweep` holds a :class:`thomas.io.lock.FolderLock`
(``<out>/.lock``) while it runs. A second sweep into the folder refuses with a message naming the
first one's process (or waits, ``wait=True``); the lock of a killed sweep is released by the
operating system and taken over (reported in :attr:`SweepResult.took_over`). Everything is
validated before the folder is created, and a folder this call created is removed again if it
fails before any run is recorded.

Engines (:data:`ENGINES`): ``"local"`` -- a :class:`concurrent.futures.ProcessPoolExecutor`
(spawned processes), the embedded default; ``"ray"`` -- Ray tasks, on a local Ray started with its
session, logs, object spill and auth token all under ``<out>/.ray`` (nothing outside the run folder),
or on an existing cluster with ``address=``. Ray is imported only by that engine.
"""

from __future__ import annotations

import contextlib
import importlib
import itertools
import json
import os
import secrets
import shutil
import signal
import threading
import time
import traceback
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from multiprocessing import get_context
from os import PathLike
from pathlib import Path

import numpy as np
import pandas as pd

from thomas import __version__
from thomas.errors import InputError
from thomas.experiments.records import (
    RunRecord,
    config_id,
    read_record,
    read_record_metadata,
    remove_partial_files,
    write_record,
)
from thomas.io.atomic import write_json_atomic, write_parquet_atomic
from thomas.io.lock import FolderLock
from thomas.params import Real, Seed, check

__all__ = [
    "ExperimentFn",
    "register_experiment",
    "get_experiment",
    "available_experiments",
    "SweepSpec",
    "RunTask",
    "SweepResult",
    "SweepEngine",
    "LocalEngine",
    "RayEngine",
    "ENGINES",
    "run_sweep",
    "collect_results",
]

ExperimentFn = Callable[[dict, int], pd.DataFrame]

SPEC_FILE = "sweep.json"
RUNS_FOLDER = "runs"
RESULTS_FILE = "results.parquet"
SUMMARY_FILE = "summary.json"
RAY_FOLDER = ".ray"
DEFAULT_MAX_ATTEMPTS = 3
MAX_RUNS = 1_000_000
"""Most runs (configs x seeds) one sweep may hold; each is a file in ``runs/``."""
"""Times a run is tried when its worker dies before the run counts as failed."""
RAY_OBJECT_STORE_BYTES = 100 * 2**20
"""Object store of a local Ray (results are small tables)."""
RAY_TOKEN_VARIABLE = "RAY_AUTH_TOKEN_PATH"
"""Ray >= 2.5x token authentication: a local Ray reads (and we write) its token there, not in
``~/.ray/auth_token``."""
UNIX_SOCKET_PATH_BYTES = 107
RAY_SESSION_SOCKET_BYTES = 64
"""Length Ray appends to its temp folder for a socket (``/session_<date>_<pid>/sockets/...``)."""
RAY_MAX_FOLDER_BYTES = UNIX_SOCKET_PATH_BYTES - RAY_SESSION_SOCKET_BYTES
SELF_REGISTERING_MODULES = ("thomas.experiments.babbling", "thomas.buttons",
                            "thomas.experiments.studies")
"""Modules imported on a registry miss: they register their experiments when imported."""

_REGISTRY: dict[str, ExperimentFn] = {}
_CHECKS: dict[str, Callable[[dict], None]] = {}


def register_experiment(name: str, fn: ExperimentFn | None = None, *, check: Callable[[dict], None] | None = None):
    """Register ``fn`` under ``name`` (usable as a decorator: ``@register_experiment("x")``).

    The function must be importable at module level (workers find it by module and name).
    ``check(config)``, if given, is called on every config of a sweep before any run starts and
    raises ``ValueError`` (or :class:`InputError`) for a config the experiment cannot run, so a
    bad ``--grid`` / ``--set`` value is exit 2 before work, not a sweep of failed runs.

    Raises
    ------
    ValueError
        If another function is already registered under ``name``.
    """

    def decorate(function: ExperimentFn) -> ExperimentFn:
        existing = _REGISTRY.get(name)
        same = existing is not None and (
            (existing.__module__, existing.__qualname__)
            == (function.__module__, function.__qualname__))
        if existing is not None and not same:
            raise ValueError(f"experiment {name!r} is already registered ({existing.__module__})")
        _REGISTRY[name] = function
        if check is not None:
            _CHECKS[name] = check
        return function

    return decorate if fn is None else decorate(fn)


def available_experiments() -> list[str]:
    """Registered experiment names (after importing the self-registering modules that import)."""
    _import_self_registering()
    return sorted(_REGISTRY)


def _import_self_registering() -> None:
    for module in SELF_REGISTERING_MODULES:
        try:
            importlib.import_module(module)
        except ImportError:  # an optional extra (e.g. mujoco) is missing
            continue


def check_configs(experiment: str, configs: Sequence[dict]) -> None:
    """Run the experiment's registered config check (if any) on every config.

    Raises
    ------
    InputError
        Naming the first config the experiment cannot run and its key (option
        ``--set/--grid KEY``).
    """
    check = _CHECKS.get(experiment)
    if check is None:
        return
    for config in configs:
        try:
            check(dict(config))
        except (ValueError, TypeError) as error:
            known = isinstance(error, InputError)
            message = error.message if known else str(error)
            key = f" {error.option}" if known and error.option else ""
            shown = json.dumps(config, sort_keys=True, default=repr)
            raise InputError(f"{message} (config {shown})", option=f"--set/--grid{key}") from None


def get_experiment(name: str) -> ExperimentFn:
    """The experiment registered as ``name``, or the function ``"package.module:function"``.

    Raises
    ------
    ValueError
        For an unknown name (the message lists the registered ones).
    """
    if ":" in name:
        module, _, attribute = name.partition(":")
        try:
            function = importlib.import_module(module)
            for part in attribute.split("."):
                function = getattr(function, part)
        except (ImportError, AttributeError) as error:
            raise ValueError(f"cannot import experiment {name!r}: {error}") from None
        if not callable(function):
            raise ValueError(f"experiment {name!r} is not callable")
        return function
    if name not in _REGISTRY:
        _import_self_registering()
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ValueError(
            f"unknown experiment {name!r}; registered: {', '.join(sorted(_REGISTRY))} "
            "(or give 'package.module:function')"
        ) from None


def _experiment_name(experiment: str | ExperimentFn) -> str:
    if isinstance(experiment, str):
        get_experiment(experiment)  # fail early on unknown names
        return experiment
    for name, function in _REGISTRY.items():
        if function is experiment:
            return name
    return f"{experiment.__module__}:{experiment.__qualname__}"


# -- the built-in synthetic experiment -----------------------------------------------------------


SYNTHETIC_DEFAULTS = {"kind": "logistic_jump", "n_steps": 300, "delay_s": 0.0}
"""Config of ``synthetic_curve`` besides the generator's own options."""
MAX_DELAY_S = 3600.0
"""Longest emulated run of ``synthetic_curve`` (``delay_s``), seconds."""


def _synthetic_settings(config: dict) -> tuple[str, int, float, dict]:
    """``(kind, n_steps, delay_s, generator options)`` of a ``synthetic_curve`` config, checked
    completely (:func:`thomas.analysis.generators.check_curve`) without drawing anything."""
    from thomas.analysis.generators import check_curve

    if not isinstance(config, dict):
        raise InputError(f"must be an object, got {config!r}", option="config")
    options = dict(config)
    kind = options.pop("kind", SYNTHETIC_DEFAULTS["kind"])
    delay_s = check("delay_s", options.pop("delay_s", SYNTHETIC_DEFAULTS["delay_s"]),
                    Real(0.0, MAX_DELAY_S))
    checked = check_curve(kind, options.pop("n_steps", SYNTHETIC_DEFAULTS["n_steps"]), **options)
    n_steps = checked.pop("n_steps")
    return kind, n_steps, delay_s, checked


def _check_synthetic_curve(config: dict) -> None:
    _synthetic_settings(config)


@register_experiment("synthetic_curve", check=_check_synthetic_curve)
def synthetic_curve(config: dict, seed: int) -> pd.DataFrame:
    """A learning curve from :mod:`thomas.analysis.generators`, with its ground truth.

    Config keys: ``kind`` (a generator name, default ``"logistic_jump"``), ``n_steps`` (300), the
    generator's options and its noise model's (``noise``, ``sd``, ``phi``, ``trials``, ``width``,
    ``onset``, ``direction``, ...: :data:`thomas.analysis.generators.CURVE_PARAMETERS`), and
    ``delay_s`` (seconds to sleep, to emulate a slow experiment; default 0, at most
    :data:`MAX_DELAY_S`). Unknown keys are refused.

    Returns
    -------
    DataFrame
        Columns ``step``, ``value``, ``true_transition``, ``true_onset`` (NaN without a jump).
    """
    from thomas.analysis.generators import CURVE_GENERATORS

    kind, n_steps, delay_s, options = _synthetic_settings(config)
    values, truth = CURVE_GENERATORS[kind](n_steps, seed=np.random.default_rng(seed), **options)
    if delay_s > 0:
        time.sleep(delay_s)
    return pd.DataFrame({
        "step": np.arange(n_steps),
        "value": values,
        "true_transition": truth.transition,
        "true_onset": np.nan if truth.onset is None else truth.onset,
    })


# -- the sweep specification ---------------------------------------------------------------------


@dataclass(frozen=True)
class RunTask:
    """One run of a sweep: the ``index``-th config (``config_id``) with ``seed``."""

    config_index: int
    config: dict
    seed: int

    @property
    def config_id(self) -> str:
        return config_id(self.config)

    def record_path(self, out: Path) -> Path:
        return out / RUNS_FOLDER / self.config_id / f"seed-{self.seed}.parquet"

    def error_path(self, out: Path) -> Path:
        return out / RUNS_FOLDER / self.config_id / f"seed-{self.seed}.error.json"


@dataclass
class SweepSpec:
    """An experiment, its configurations and seeds.

    Parameters
    ----------
    experiment : str
        Registered name or ``"package.module:function"``.
    configs : list of dict
        JSON-serialisable configurations (distinct).
    seeds : list of int
    """

    experiment: str
    configs: list[dict] = field(default_factory=lambda: [{}])
    seeds: list[int] = field(default_factory=lambda: [0])

    def __post_init__(self):
        if not isinstance(self.experiment, str) or not self.experiment:
            raise InputError(f"must be an experiment name, got {self.experiment!r}",
                             option="experiment")
        if isinstance(self.configs, (str, dict)) or not isinstance(self.configs, Iterable):
            raise InputError(f"must be a list of objects, got {self.configs!r}", option="configs")
        if isinstance(self.seeds, (str, dict)) or not isinstance(self.seeds, Iterable):
            raise InputError(f"must be a list of integers, got {self.seeds!r}", option="seeds")
        self.configs, self.seeds = list(self.configs), list(self.seeds)
        for i, c in enumerate(self.configs):
            if not isinstance(c, dict):
                raise InputError(f"config {i} must be an object, got {c!r}", option="configs")
        self.seeds = [check("seeds", s, Seed()) for s in self.seeds]
        self.configs = [dict(c) for c in self.configs]
        if not self.configs or not self.seeds:
            raise InputError("a sweep needs at least one config and one seed")
        try:
            ids = [config_id(c) for c in self.configs]
        except (TypeError, ValueError) as error:
            raise InputError(f"configs must be JSON (finite numbers, strings, lists, objects): "
                             f"{error}", option="configs") from None
        if len(set(ids)) != len(ids):
            raise InputError("configs must be distinct", option="configs")
        if len(set(self.seeds)) != len(self.seeds):
            raise InputError("seeds must be distinct", option="seeds")
        if len(self.configs) * len(self.seeds) > MAX_RUNS:
            raise InputError(f"{len(self.configs)} configs x {len(self.seeds)} seeds is more than "
                             f"{MAX_RUNS} runs", option="seeds")

    @classmethod
    def grid(cls, experiment: str, *, base: dict | None = None, grid: dict | None = None,
             seeds: Iterable[int] = (0,)) -> SweepSpec:
        """Cartesian product of ``grid`` values (key -> list) over ``base``."""
        base = dict(base or {})
        grid = dict(grid or {})
        keys = list(grid)
        size = int(np.prod([len(grid[k]) for k in keys], dtype=np.float64)) if keys else 1
        if size > MAX_RUNS:
            raise InputError(f"the grid has {size:.3g} configurations; at most {MAX_RUNS}",
                             option="grid")
        configs = [{**base, **dict(zip(keys, values))}
                   for values in itertools.product(*(grid[k] for k in keys))]
        return cls(experiment, configs, list(seeds))

    def tasks(self) -> list[RunTask]:
        """All runs, config-major."""
        return [RunTask(i, c, s) for i, c in enumerate(self.configs) for s in self.seeds]

    def as_dict(self) -> dict:
        return {"experiment": self.experiment, "configs": self.configs, "seeds": self.seeds}

    @classmethod
    def from_dict(cls, document: dict) -> SweepSpec:
        """From ``{"experiment", "configs" | ("base", "grid"), "seeds"}``.

        Raises
        ------
        InputError
            A document that is not such an object (names the key at fault).
        """
        if not isinstance(document, dict):
            raise InputError(f"a sweep spec must be a JSON object, got {type(document).__name__}")
        unknown = sorted(set(document) - {"experiment", "configs", "base", "grid", "seeds"})
        if unknown:
            raise InputError(f"unknown key(s) {', '.join(unknown)}; expected experiment, configs | "
                             "base + grid, seeds")
        if "experiment" not in document:
            raise InputError("missing key 'experiment'")
        if "grid" in document or "base" in document:
            if "configs" in document:
                raise InputError("give either configs or base + grid, not both")
            for key in ("base", "grid"):
                if not isinstance(document.get(key) or {}, dict):
                    raise InputError(f"must be an object, got {document[key]!r}", option=key)
            for key, values in (document.get("grid") or {}).items():
                if isinstance(values, (str, dict)) or not isinstance(values, list) or not values:
                    raise InputError(f"grid values must be a non-empty list, got {values!r}",
                                     option=f"grid.{key}")
            return cls.grid(document["experiment"], base=document.get("base"),
                            grid=document.get("grid"), seeds=document.get("seeds", [0]))
        return cls(document["experiment"], document.get("configs", [{}]),
                   document.get("seeds", [0]))

    @classmethod
    def read(cls, path: str | PathLike) -> SweepSpec:
        """A spec from a JSON file (``--spec``, a sweep folder's ``sweep.json``).

        Raises
        ------
        InputError
            Not UTF-8 JSON, or not a valid spec (names the file and, for JSON, line and column).
        """
        path = Path(path)
        if path.is_dir():
            raise InputError("is a folder, expected a JSON file", path=path)
        try:
            document = json.loads(path.read_bytes().decode("utf-8"))
        except UnicodeDecodeError as error:
            raise InputError(f"not UTF-8 text ({error.reason} at byte {error.start})",
                             path=path) from None
        except json.JSONDecodeError as error:
            raise InputError(f"not JSON: {error.msg} (column {error.colno})", path=path,
                             line=error.lineno) from None
        try:
            return cls.from_dict(document)
        except InputError as error:
            raise error.located(path=path) from None


# -- engines -------------------------------------------------------------------------------------


@dataclass
class Outcome:
    """What one attempt at a run produced: a results table or an error message."""

    task: RunTask
    frame: pd.DataFrame | None = None
    elapsed_s: float = 0.0
    error: str | None = None


def _execute(function: ExperimentFn, config: dict, seed: int) -> tuple[pd.DataFrame, float]:
    start = time.perf_counter()
    frame = function(dict(config), int(seed))
    if not isinstance(frame, pd.DataFrame):
        raise TypeError(f"experiment returned {type(frame).__name__}, not a pandas DataFrame")
    return frame, time.perf_counter() - start


PARENT_POLL_S = 0.5
"""How often a worker checks that the sweep process that started it is still alive, seconds."""


def _die_with_parent(parent_pid: int) -> None:
    """Worker initializer: exit as soon as the sweep process is gone (killed, even by SIGKILL),
    instead of finishing its run as an orphan. A daemon thread polls the parent pid."""

    def watch() -> None:
        while True:
            if os.getppid() != parent_pid:
                os._exit(1)
            time.sleep(PARENT_POLL_S)

    threading.Thread(target=watch, name="thomas-parent-watch", daemon=True).start()


def _format_error(error: BaseException) -> str:
    return "".join(traceback.format_exception(type(error), error, error.__traceback__))


class SweepEngine(ABC):
    """Runs tasks and yields their :class:`Outcome` as they finish (in any order)."""

    @abstractmethod
    def run(self, function: ExperimentFn, tasks: list[RunTask]) -> Iterator[Outcome]:
        """Execute ``function(task.config, task.seed)`` for every task."""

    def close(self) -> None:
        """Release resources (processes, a local Ray)."""


class LocalEngine(SweepEngine):
    """A pool of spawned worker processes, rebuilt when a worker dies.

    Parameters
    ----------
    workers : int, optional
        Processes (default: CPU count).
    max_attempts : int
        Tries per run when workers die under it.
    """

    def __init__(self, *, workers: int | None = None, max_attempts: int = DEFAULT_MAX_ATTEMPTS):
        self.workers = workers or os.cpu_count() or 1
        self.max_attempts = max_attempts

    def run(self, function, tasks):
        queue = list(reversed(tasks))  # pop() from the end keeps spec order
        attempts: dict[int, int] = {}
        context = get_context("spawn")
        while queue:
            in_flight: dict = {}
            with ProcessPoolExecutor(max_workers=self.workers, mp_context=context,
                                     initializer=_die_with_parent,
                                     initargs=(os.getpid(),)) as pool, _stopped_on_exit(pool):
                broken = False
                while (queue or in_flight) and not broken:
                    # At most `workers` runs in flight, so a dead worker costs only those runs.
                    while queue and len(in_flight) < self.workers:
                        task = queue.pop()
                        try:
                            future = pool.submit(_execute, function, task.config, task.seed)
                        except BrokenProcessPool:  # a worker died since the last wait()
                            queue.append(task)
                            broken = True
                            break
                        in_flight[future] = task
                    if broken or not in_flight:
                        break
                    done, _ = wait(in_flight, return_when=FIRST_COMPLETED)
                    for future in done:
                        try:
                            frame, elapsed = future.result()
                        except BrokenProcessPool:
                            broken = True
                            continue
                        except Exception as error:  # the experiment raised: a failed run
                            yield Outcome(in_flight.pop(future), error=_format_error(error))
                        else:
                            yield Outcome(in_flight.pop(future), frame=frame, elapsed_s=elapsed)
                for future in list(in_flight):  # finished before the pool broke: keep them
                    if future.done() and not isinstance(future.exception(), BrokenProcessPool):
                        task = in_flight.pop(future)
                        if future.exception() is None:
                            frame, elapsed = future.result()
                            yield Outcome(task, frame=frame, elapsed_s=elapsed)
                        else:
                            yield Outcome(task, error=_format_error(future.exception()))
            for task in in_flight.values():  # the pool broke under these runs
                attempts[id(task)] = attempts.get(id(task), 0) + 1
                if attempts[id(task)] >= self.max_attempts:
                    yield Outcome(task, error=f"worker process died {attempts[id(task)]} times")
                else:
                    queue.append(task)


@contextlib.contextmanager
def _stopped_on_exit(pool: ProcessPoolExecutor):
    """Kill the pool's workers when the sweep stops early (SIGTERM, Ctrl-C, an error): their runs
    are not recorded anyway, and waiting for them would delay the exit by a whole run."""
    try:
        yield
    except BaseException:
        for process in list((getattr(pool, "_processes", None) or {}).values()):
            process.kill()
        pool.shutdown(wait=False, cancel_futures=True)
        raise


class RayEngine(SweepEngine):
    """Ray tasks, one CPU each; a local Ray keeps every file under ``<out>/.ray``.

    Parameters
    ----------
    out : path
        Sweep folder (a local Ray's session, logs, spill and auth token go to ``out/.ray``).
    address : str, optional
        An existing cluster (``"ray://host:10001"`` or ``"host:6379"``); ``None`` starts a local one.
    workers : int, optional
        CPUs of a local Ray.
    max_attempts : int
        Tries per run (Ray retries tasks whose worker died).
    """

    def __init__(self, *, out: str | PathLike, address: str | None = None,
                 workers: int | None = None, max_attempts: int = DEFAULT_MAX_ATTEMPTS):
        self.out = Path(out)
        self.address = address
        self.workers = workers
        self.max_attempts = max_attempts
        self._started = False
        self._saved_token_path: str | None = None
        self._reaper = None

    def _start(self):
        import ray  # lazily: the core works without ray

        if ray.is_initialized():
            return ray
        options = {"include_dashboard": False, "log_to_driver": False,
                   "configure_logging": False}
        if self.address is None:
            folder = (self.out / RAY_FOLDER).resolve()
            if len(str(folder).encode()) > RAY_MAX_FOLDER_BYTES:
                raise ValueError(
                    f"Ray's socket paths under {folder} would exceed the {UNIX_SOCKET_PATH_BYTES}-"
                    "byte limit of Unix sockets; use a shorter sweep folder path")
            folder.mkdir(parents=True, exist_ok=True)
            token = folder / "auth_token"
            if not token.exists():
                token.write_text(secrets.token_hex(32))
                token.chmod(0o600)
            self._saved_token_path = os.environ.get(RAY_TOKEN_VARIABLE)
            os.environ[RAY_TOKEN_VARIABLE] = str(token)  # restored by close()
            options.update(num_cpus=self.workers or os.cpu_count() or 1,
                           _temp_dir=str(folder), _plasma_directory=str(folder),
                           object_store_memory=RAY_OBJECT_STORE_BYTES)
        else:
            options["address"] = self.address
        if self.address is None:
            self._reaper = _start_reaper(folder)
        ray.init(**options)
        self._started = True
        return ray

    def run(self, function, tasks):
        ray = self._start()
        remote = ray.remote(num_cpus=1, max_retries=self.max_attempts - 1)(_execute)
        refs = {remote.remote(function, t.config, t.seed): t for t in tasks}
        while refs:
            done, _ = ray.wait(list(refs), num_returns=1)
            for ref in done:
                task = refs.pop(ref)
                try:
                    frame, elapsed = ray.get(ref)
                except Exception as error:  # RayTaskError (the experiment raised) or a crash
                    yield Outcome(task, error=_format_error(error))
                else:
                    yield Outcome(task, frame=frame, elapsed_s=elapsed)

    def close(self):
        if self._reaper is not None:  # a clean shutdown needs no reaping
            self._reaper.kill()
            self._reaper.wait()
            self._reaper = None
        if self._started:
            import ray

            ray.shutdown()
            self._started = False
            if self.address is None:
                if self._saved_token_path is None:
                    os.environ.pop(RAY_TOKEN_VARIABLE, None)
                else:
                    os.environ[RAY_TOKEN_VARIABLE] = self._saved_token_path


REAPER_GRACE_S = 10.0
"""How long the reaper of a local Ray keeps killing its leftovers after the sweep died, seconds."""
_REAPER = r"""
import os, signal, sys, time
parent, folder = int(sys.argv[1]), sys.argv[2]
while os.getppid() == parent:
    time.sleep(float(sys.argv[3]))
def holders():
    for pid in filter(str.isdigit, os.listdir("/proc")):
        if int(pid) == os.getpid():
            continue
        try:
            links = [os.readlink(f"/proc/{pid}/fd/{fd}") for fd in os.listdir(f"/proc/{pid}/fd")]
        except OSError:
            continue
        # only the dead sweep's session (session_<date>_<driver pid>), not a newer sweep's Ray
        if any(link.startswith(folder) and f"_{parent}/" in link for link in links):
            yield int(pid)
deadline = time.monotonic() + float(sys.argv[4])
while time.monotonic() < deadline:
    for pid in holders():
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    time.sleep(0.5)
"""
"""Source of the reaper process (plain Python, imports nothing of thomas: it starts in ms)."""


def _start_reaper(folder: Path):
    """A small process that outlives a killed sweep and kills what its local Ray left running.

    Ray's agents (``ray::DashboardAgent``, ``ray::RuntimeEnvAgent``) survive a ``SIGKILL`` of the
    driver for minutes. The reaper waits for the sweep process to die (its parent pid changes),
    then for :data:`REAPER_GRACE_S` kills every process that holds a file open in that sweep's
    Ray session folder (``<out>/.ray/session_<date>_<sweep pid>``; a sweep that took the folder
    over since has its own session). Linux only (it reads ``/proc``); elsewhere no reaper is
    started.
    """
    import subprocess
    import sys

    if not Path("/proc/self/fd").is_dir():
        return None
    return subprocess.Popen(
        [sys.executable, "-c", _REAPER, str(os.getpid()), str(folder), str(PARENT_POLL_S),
         str(REAPER_GRACE_S)],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True)


ENGINES = {"local": LocalEngine, "ray": RayEngine}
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
    if name not in ENGINES:
        raise InputError(f"unknown engine {name!r}; valid: {', '.join(sorted(ENGINES))}",
                         option="--engine")
    if name == "local" and address is not None:
        raise InputError("--address needs --engine ray", option="--address")
    if workers is not None and (isinstance(workers, bool) or workers < 1):
        raise InputError(f"must be at least 1, got {workers}", option="--workers")
    if isinstance(max_attempts, bool) or max_attempts < 1:
        raise InputError(f"must be at least 1, got {max_attempts}", option="--max-attempts")
    if name == "ray":
        from thomas.errors import require_extra

        require_extra("ray", "the ray sweep engine")


# -- running and collecting ----------------------------------------------------------------------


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


def _config_value(value):
    return value if isinstance(value, str | int | float | bool) or value is None else json.dumps(
        value, sort_keys=True)


def collect_results(out: str | PathLike, *, missing_ok: bool = True,
                    unreadable: list | None = None) -> pd.DataFrame:
    """All recorded runs of a sweep, in spec order (config, then seed), as one table.

    Columns: ``config_id``, ``config_index``, ``seed``, ``config.<key>`` for every config key
    (non-scalar values as JSON), then the experiment's own columns.

    Parameters
    ----------
    out : path
        Sweep folder.
    missing_ok : bool
        Skip runs without a record (else raise ``FileNotFoundError``).
    unreadable : list, optional
        If given, records that cannot be read are skipped and their :class:`InputError` appended
        here (a resumed sweep runs them again); otherwise the first one raises.

    Raises
    ------
    InputError
        Not a sweep folder, an unreadable ``sweep.json``, or (without ``unreadable``) an
        unreadable record.
    """
    out = Path(out)
    if not (out / SPEC_FILE).is_file():
        raise InputError(f"not a sweep folder (no {SPEC_FILE})", path=out)
    spec = SweepSpec.read(out / SPEC_FILE)
    keys = sorted({k for c in spec.configs for k in c})
    frames = []
    for task in spec.tasks():
        path = task.record_path(out)
        if not path.exists():
            if missing_ok:
                continue
            raise FileNotFoundError(path)
        try:
            frame, _ = read_record(path)
        except InputError as error:
            if unreadable is None:
                raise
            unreadable.append(error)
            continue
        header = {"config_id": task.config_id, "config_index": task.config_index,
                  "seed": task.seed}
        header.update({f"config.{k}": _config_value(task.config.get(k)) for k in keys})
        frames.append(frame.assign(**header)[[*header, *frame.columns]])
    if not frames:
        return pd.DataFrame(columns=["config_id", "config_index", "seed"])
    table = pd.concat(frames, ignore_index=True)
    for key in keys:  # one type per column, as Parquet needs: text where configs mix text and numbers
        column = table[f"config.{key}"]
        kinds = {type(v) for v in column if v is not None and not (isinstance(v, float) and np.isnan(v))}
        if str in kinds and len(kinds) > 1:
            table[f"config.{key}"] = [v if v is None or isinstance(v, str) else json.dumps(v) for v in column]
    return table
