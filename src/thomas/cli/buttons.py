"""``thomas buttons``, ``thomas panels`` and ``thomas buttons-figures``: learning to press
doorbell buttons, and the panels it is learned on."""

from __future__ import annotations

import typer

from thomas.cli import app, console, err_console, reports_input_errors
from thomas.cli.options import (STRATEGY_HELP, _check_number, _check_output_file, _check_output_folder,
                                _check_seed, json_option, out_file, out_folder, registered_spelling, seed_option)
from thomas.cli.tables import print_table
from thomas.errors import InputError, require_extra
from thomas.params import BUDGET, Integer, check

MAX_CANDIDATES = BUDGET.candidates
"""Most candidate behaviours per push (each is an LWPR prediction and a landing distribution)."""
MAX_EVAL_PUSHES = BUDGET.eval_pushes
MAX_PUSHES = BUDGET.pushes


@app.command("buttons")
@reports_input_errors
def buttons(
    strategy: str = typer.Option("uncertainty_reduction", "--strategy", help=STRATEGY_HELP),
    pushes: int = typer.Option(200, "--pushes", help="Training pushes (>= 1)."),
    seed: int = seed_option("the run"),
    out: str = out_folder(holds="Parquet results and figures"),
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
    exploit_criterion: str = typer.Option(
        "seed", "--exploit-criterion",
        help="Exploitation criterion: seed (the proposal's) or ring (expected Pr(ring))."),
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
    contacts: str = typer.Option(
        "tip", "--contacts",
        help="tip: the level finger presses with its tip; any: a tilted approach, so its pad, side or "
             "knuckle may press too."),
    labels: str = typer.Option(
        "press", "--labels",
        help="Visual-model labels: press (outcomes per pressed patch) or audio-density (the prior work's "
             "thresholded density of auditory events along the fingertip's track)."),
    as_json: bool = json_option("the evaluation and summary as JSON instead of a table"),
) -> None:
    """Learn to detect and press doorbell buttons (the proposal's Figs. 5-8); writes Parquet + figures."""
    from pathlib import Path

    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    from thomas.exploration import available_strategies

    strategy = registered_spelling(strategy, available_strategies())
    if strategy not in available_strategies():
        raise InputError(f"--strategy: unknown strategy {strategy!r}; valid: "
                         f"{', '.join(available_strategies())}")
    check("--pushes", pushes, Integer(1, MAX_PUSHES))
    _check_number("--smoothing", smoothing, at_least=0.0)
    check("--candidates", candidates, Integer(1, MAX_CANDIDATES))
    check("--eval-pushes", eval_pushes, Integer(0, MAX_EVAL_PUSHES))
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
    if switch_patience is not None:
        check("--switch-patience", switch_patience, Integer(1))
    if refine is not None:
        check("--refine", refine, Integer(0, MAX_CANDIDATES))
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
    from thomas.buttons.labels import LABEL_SOURCES
    from thomas.sim.push import CONTACT_MODES

    if contacts not in CONTACT_MODES:
        raise InputError(f"--contacts: unknown contacts mode {contacts!r}; valid: {', '.join(CONTACT_MODES)}")
    if labels not in LABEL_SOURCES:
        raise InputError(f"--labels: unknown label source {labels!r}; valid: {', '.join(LABEL_SOURCES)}")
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
            raise InputError(f"must be comma-separated integers, got {checkpoints_option!r}",
                             option="--checkpoints") from None
        if not chosen_checkpoints:
            raise InputError(f"must be comma-separated integers, got {checkpoints_option!r}",
                             option="--checkpoints")
        for value in sorted(chosen_checkpoints):
            check("--checkpoints", value, Integer(0, pushes))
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
                               n_refined_candidates=refine, panel_family=panel_family, contacts=contacts,
                               labels=labels)
    except ValueError as error:
        raise InputError(str(error)) from None
    from functools import partial

    from thomas.buttons import make_doorbell_env
    with Progress("[progress.description]{task.description}", BarColumn(), MofNCompleteColumn(),
                  TimeRemainingColumn(), console=err_console) as bar:
        task = bar.add_task(f"{strategy}, seed {seed}", total=None)
        result = run_buttons(config, env_factory=partial(make_doorbell_env, panel_family=panel_family,
                                                         contacts=contacts),
                             progress=lambda done, total: bar.update(task, completed=done, total=total),
                             changes=changes, robot=robot)
    folder = Path(out)
    paths = save_result(result, folder)
    figures = write_figures(folder)
    if as_json:
        import json

        from thomas.buttons.storage import SUMMARY_FILE

        print(json.dumps({"out": str(folder), "summary": json.loads((folder / SUMMARY_FILE).read_text()),
                          "evaluation": json.loads(result.evaluation.to_json(orient="records")),
                          "files": [str(path) for path in [*paths.values(), *figures.values()]]}))
        return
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
    print_table(table, console)
    reliable = result.summary["pushes_to_first_reliable"]
    console.print(f"first reliable press after {reliable if reliable is not None else '(never)'} pushes")
    if result.summary.get("switch_push") is not None:
        console.print(f"switched from exploration to exploitation at push {result.summary['switch_push']}")
    for path in [*paths.values(), *figures.values()]:
        console.print(f"wrote {path}", highlight=False, markup=False)


@app.command("panels")
@reports_input_errors
def panels(
    out: str = out_file(holds="the gallery image (.png, .pdf, ...)"),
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
    """Regenerate Figs. 6, 7, 8a and 8b and the novel-panel heat map from a saved run."""
    from pathlib import Path

    from thomas.buttons.figures import write_figures

    folder = Path(run_dir)
    for name in ("pushes.parquet", "evaluation.parquet", "summary.json", "images.npz"):
        if not (folder / name).exists():
            raise InputError(f"not a `thomas buttons` result folder: {name} is missing", path=folder)
    for path in write_figures(folder).values():
        console.print(f"wrote {path}", highlight=False, markup=False)
