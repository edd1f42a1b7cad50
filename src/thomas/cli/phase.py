"""``thomas phase detect`` and ``thomas phase study``: phase transitions in learning
trajectories."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.text import Text

from thomas.cli import app, console, err_console, reports_input_errors
from thomas.cli.options import (_check_number, _check_output_file, _check_output_folder, _check_seed,
                                _output_folder, json_option, out_folder, seed_option)
from thomas.cli.tables import print_table
from thomas.errors import InputError
from thomas.params import Integer, check

CONTROL_STUDY_COLUMNS = ("seed", "t_s", "mi_bits", "decision")
"""Columns every sweep of the self-detection control study has (``phase control-study``)."""

phase_app = typer.Typer(help="Phase transitions in learning trajectories.", no_args_is_help=True)
app.add_typer(phase_app, name="phase")


@phase_app.command("detect")
@reports_input_errors
def phase_detect(
    curves: str = typer.Argument(..., help="CSV with columns run,step,<metric>."),
    metric: str = typer.Option("value", "--metric", "-m", help="Metric column to analyse."),
    as_json: bool = json_option(),
    plot: str = typer.Option(None, "--plot", help="Write a figure of the runs and onsets here."),
    bic_margin: float = typer.Option(None, "--bic-margin", help="Evidence required (BIC units)."),
    max_width: float = typer.Option(
        None, "--max-width", help="Largest abrupt logistic scale, as a fraction of the run."
    ),
    bootstrap: int = typer.Option(
        0, "--bootstrap", help="Parametric-bootstrap replicates for p_smooth (0: BIC margin)."
    ),
    seed: int = seed_option("the bootstrap"),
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
    print_table(view, console)
    if plot:
        console.print(f"figure: {plot}", markup=False, highlight=False)


@phase_app.command("study")
@reports_input_errors
def phase_study(
    source: str = typer.Argument(..., help="Sweep folder, or its results .parquet/.csv."),
    metric: list[str] = typer.Option(..., "--metric", "-m", help="Metric column (repeatable)."),
    step: str = typer.Option("step", "--step", help="Time column."),
    out: str = out_folder(holds="report.md, tables, figures"),
    flags: bool = typer.Option(True, "--flags/--no-flags", help="Compute catastrophe flags."),
    seed: int = seed_option("the bootstraps, jitter and surrogates"),
    as_json: bool = json_option("the summary, flags and coincidence tables as JSON"),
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
    if as_json:
        import json

        tables = {name: json.loads(getattr(study, name).to_json(orient="records"))
                  for name in ("summary", "flags", "coincidence")}
        print(json.dumps({"report": str(report), **tables}))
        return
    console.print(f"report: {report}", markup=False, highlight=False)


@phase_app.command("control-study")
@reports_input_errors
def phase_control_study(
    sweep: str = typer.Argument(..., help="The selfdetect_coupling_sweep sweep: folder or results "
                                "file (.parquet/.csv)."),
    move: str = typer.Argument(..., help="The selfdetect_move sweep with perturbation=move."),
    delay: str = typer.Argument(..., help="The selfdetect_move sweep with perturbation=delay."),
    out: str = out_folder(holds="flags.csv, the tables, figures and report.md"),
    seed: int = seed_option("the dip-test jitter, surrogates and bootstrap"),
    as_json: bool = json_option("the flags as JSON instead of a table"),
) -> None:
    """Gilmore's flags of the self-detection control experiment (docs/research-question.md)."""
    from thomas.analysis.control_study import write_control_study
    from thomas.analysis.study import load_sweep_results
    from thomas.experiments.control_flags import analyse_selfdetect_control_study

    _check_seed("--seed", seed)
    _check_output_folder("--out", out)
    tables = {}
    for name, source in (("SWEEP", sweep), ("MOVE", move), ("DELAY", delay)):
        if not Path(source).exists():
            raise FileNotFoundError(2, "no such file", source)
        tables[name] = load_sweep_results(source)
        missing = [c for c in CONTROL_STUDY_COLUMNS if c not in tables[name].columns]
        if missing:
            raise InputError(f"not the results of a selfdetect sweep: no column {missing[0]!r}",
                             path=source)
    with err_console.status("analysing the control study"):
        study = analyse_selfdetect_control_study(tables["SWEEP"], tables["MOVE"], tables["DELAY"],
                                                 seed=seed)
    with _output_folder(out) as folder:
        written = write_control_study(study, folder)
    flags = study.flags
    if as_json:
        import json

        print(json.dumps({"flags": json.loads(flags.to_json(orient="records")),
                          "files": {name: str(path) for name, path in written.items()}}))
        return
    from rich.table import Table

    from thomas.io.markdown import markdown_cell

    table = Table(title=Text(f"control study: {len(flags)} flag rows"))
    for name in ("flag", "experiment", "memory", "measure", "value", "p", "evidence", "as predicted"):
        table.add_column(name, overflow="fold")
    for row in flags[flags["primary"]].itertuples(index=False):
        table.add_row(*(Text(markdown_cell(value)) for value in (
            row.flag, row.experiment, row.memory, row.measure, row.value, row.p_value,
            row.evidence, row.as_predicted)))
    print_table(table, console)
    console.print(f"primary flags shown; all {len(flags)} rows: {written['flags']}; report: "
                  f"{written['report']}", markup=False, highlight=False)
