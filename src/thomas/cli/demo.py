"""``thomas demo``: self-detection, button learning and phase analysis in one run."""

from __future__ import annotations

import typer
from rich.text import Text

from thomas.cli import app, console, reports_input_errors
from thomas.cli.options import _check_number, _check_output_folder, _check_seed, _output_folder
from thomas.errors import InputError, require_extra
from thomas.params import BUDGET, Choice, Integer, check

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
