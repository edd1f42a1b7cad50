"""``thomas sweep run``, ``collect`` and ``list``: seeds x configurations of an experiment."""

from __future__ import annotations

from pathlib import Path

import typer

from thomas.cli import app, console, err_console, reports_input_errors
from thomas.cli.options import (_check_output_file, _check_output_folder, _check_seed, json_option, out_file,
                                out_folder)
from thomas.errors import InputError
from thomas.params import Integer, check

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
    out: str = out_folder(holds="the sweep (resumed if it exists)"),
    seeds: int = typer.Option(None, "--seeds", help="Seeds 0 .. N-1."),
    seed_list: str = typer.Option(None, "--seed-list", help="Comma-separated seeds."),
    set_: list[str] = typer.Option([], "--set", help="KEY=VALUE in every config (repeatable)."),
    grid: list[str] = typer.Option([], "--grid", help="KEY=V1,V2,... swept (repeatable)."),
    spec_file: str = typer.Option(None, "--spec", help="JSON {experiment, configs|grid, seeds}."),
    workers: int = typer.Option(None, "--workers", "-j", help="Worker processes / CPUs."),
    engine: str = typer.Option("local", "--engine", help="local (process pool) or ray."),
    address: str = typer.Option(None, "--address", help="Ray cluster address (--engine ray)."),
    max_attempts: int = typer.Option(3, "--max-attempts", help="Tries per run if a worker dies."),
    as_json: bool = json_option("the outcome as JSON"),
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
    out: str = out_file(None, holds="the runs as Parquet (default FOLDER/partial.parquet)"),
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
