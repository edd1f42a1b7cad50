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

One module per part: :mod:`.registry` (experiments by name), :mod:`.synthetic` (the built-in
``synthetic_curve``), :mod:`.spec` (:class:`SweepSpec`, the folder layout), :mod:`.engine` (what
an engine is), :mod:`.local` and :mod:`.ray_engine` (the engines), :mod:`.reaper` (the process
that cleans up after a killed local Ray), :mod:`.runner` (:func:`run_sweep`) and :mod:`.collect`
(:func:`collect_results`).
"""

from thomas.experiments.sweep.collect import collect_results
from thomas.experiments.sweep.engine import DEFAULT_MAX_ATTEMPTS, PARENT_POLL_S, Outcome, SweepEngine
from thomas.experiments.sweep.local import LocalEngine
from thomas.experiments.sweep.ray_engine import RayEngine
from thomas.experiments.sweep.registry import (
    SELF_REGISTERING_MODULES,
    ExperimentFn,
    available_experiments,
    check_configs,
    get_experiment,
    register_experiment,
)
from thomas.experiments.sweep.runner import (
    ENGINES,
    SweepResult,
    check_engine_options,
    make_engine,
    run_sweep,
)
from thomas.experiments.sweep.spec import (MAX_RUNS, RESULTS_FILE, RUNS_FOLDER, SPEC_FILE,
                                            SUMMARY_FILE, RunTask, SweepSpec)
from thomas.experiments.sweep.synthetic import MAX_DELAY_S, SYNTHETIC_DEFAULTS, synthetic_curve

__all__ = [
    "ExperimentFn",
    "register_experiment",
    "get_experiment",
    "available_experiments",
    "check_configs",
    "SweepSpec",
    "RunTask",
    "SweepResult",
    "SweepEngine",
    "Outcome",
    "LocalEngine",
    "RayEngine",
    "ENGINES",
    "make_engine",
    "check_engine_options",
    "run_sweep",
    "collect_results",
    "synthetic_curve",
    "MAX_RUNS",
    "MAX_DELAY_S",
]
