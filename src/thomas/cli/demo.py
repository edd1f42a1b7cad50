"""``thomas demo``: self-detection, button learning and phase analysis in one run."""

from __future__ import annotations

import typer
from rich.text import Text

from thomas.cli import app, console, err_console, reports_input_errors
from thomas.cli.options import (STRATEGY_HELP, _check_number, _check_output_folder, _check_seed, _output_folder,
                                json_option, out_folder, registered_spelling, seed_option)
from thomas.errors import InputError, require_extra
from thomas.params import BUDGET, Choice, Integer, check

DEFAULT_DURATION_S = 60.0
"""Seconds of motor babbling of the demo's self-detection stage (``--duration``)."""


@app.command("demo")
@reports_input_errors
def demo(
    out: str = out_folder("runs/demo", holds="the report and runs"),
    duration: float = typer.Option(DEFAULT_DURATION_S, "--duration",
                                   help="Seconds of motor babbling (the self-detection stage), as in "
                                   "`thomas babble`."),
    babbling_s: float = typer.Option(None, "--babbling-s", hidden=True,
                                     help="Old name of --duration."),
    pushes: int = typer.Option(150, "--pushes", help="Training pushes of the button run."),
    strategy: str = typer.Option("uncertainty_reduction", "--strategy", help=STRATEGY_HELP),
    seed: int = seed_option("every stage"),
    panel_family: str = typer.Option("classic", "--panel-family",
                                     help="Panel family of the button run: classic or realistic."),
    as_json: bool = json_option("the report's path and the files written as JSON (no progress bars)"),
) -> None:
    """Self-detection, button learning and phase analysis in one run; writes OUT/report.md."""
    from thomas.experiments.demo import DemoSettings, run_demo
    from thomas.exploration import available_strategies

    duration_option = "--duration"
    if babbling_s is not None:  # the old name: still accepted
        if duration != DEFAULT_DURATION_S:
            raise InputError("the old name of --duration; give one of them",
                             option="--babbling-s")
        duration, duration_option = babbling_s, "--babbling-s"
    _check_number(duration_option, duration, above=0.0, at_most=BUDGET.simulated_s)
    check("--pushes", pushes, Integer(1, BUDGET.pushes))
    strategy = registered_spelling(strategy, available_strategies())
    check("--strategy", strategy, Choice(available_strategies()))
    _check_seed("--seed", seed)
    from thomas.sim.panel import available_panel_families

    if panel_family not in available_panel_families():
        raise InputError(f"--panel-family: unknown panel family {panel_family!r}; valid: "
                         f"{', '.join(available_panel_families())}")
    _check_output_folder("--out", out)
    require_extra("sim", "thomas demo")
    require_extra("io", "thomas demo (it records MCAP)")
    settings = DemoSettings(babbling_s=duration, pushes=pushes, strategy=strategy, seed=seed,
                            panel_family=panel_family)
    if duration_option == "--babbling-s":
        err_console.print("note: --babbling-s is now --duration", markup=False, highlight=False)
    with _output_folder(out) as folder:
        report = run_demo(folder, settings, progress=not as_json)
    if as_json:
        import json

        files = sorted(str(path.relative_to(folder)) for path in folder.rglob("*") if path.is_file())
        print(json.dumps({"out": str(folder), "report": str(report), "files": files}))
        return
    console.print(Text.assemble("demo report: ", (str(report), "bold")))
