"""Parameters declared once (thomas.params) and the classes of defect they close, as properties.

Each class of defect gets a property that would have caught it, checked against an independent
oracle (a plain predicate, the float itself, the affine map):

* a constraint accepts exactly the values its predicate allows, and refuses in one message shape;
* every registered experiment's config is validated completely before work (unknown keys,
  types, ranges, the budget), and ``synthetic_curve``'s ground truth agrees with its curve;
* seeds are bounded where they are parsed (64-bit) and a sweep with the largest seed collects;
* every number of ``phase detect --json`` reads back as the same float;
* ``phase detect`` is invariant under affine changes of steps and values over the range it
  accepts (magnitudes up to ``MAX_MAGNITUDE``, ranges down to ``MIN_RANGE``) and refuses outside it.

A few examples per property run in the default suite, many more under ``-m slow``.
"""

from __future__ import annotations

import json
import math
import re
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from tests.cli_contract import error_line
from thomas.analysis.curves import MAX_MAGNITUDE
from thomas.analysis.generators import (
    CURVE_GENERATORS,
    CURVE_PARAMETERS,
    check_curve,
    logistic_jump,
)
from thomas.analysis.phase import MIN_RANGE, PhaseDetector, RunPhase, phase_report
from thomas.cli import app
from thomas.errors import EXIT_BAD_INPUT, InputError
from thomas.experiments import sweep
from thomas.params import (
    BUDGET,
    MAX_SEED,
    Choice,
    Integer,
    ListOf,
    Optional,
    Real,
    Seed,
    check,
    validate,
)

FAST = 10
"""Examples per property in the default suite."""
SLOW = 200
"""Examples per property under ``-m slow``."""
PROPERTY = dict(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                      HealthCheck.too_slow])
EXAMPLES = pytest.mark.parametrize("examples", [
    FAST, pytest.param(SLOW, marks=pytest.mark.slow)], ids=["fast", "slow"])

runner = CliRunner()

anything = st.one_of(
    st.none(), st.booleans(), st.integers(-(2**70), 2**70), st.text(max_size=4),
    st.floats(allow_nan=True, allow_infinity=True), st.lists(st.integers(-3, 3), max_size=3),
    st.sampled_from([0, 1, -1, 2, 0.5, 1.5, 1e9, 1e300, -1e-300, 2**63, 2**63 - 1, "1", "abc"]),
)
"""Values a user may type into a config or an option (JSON scalars, lists, the edges)."""


def _refused(name, value, constraint) -> str | None:
    """The message of ``check``'s InputError, or None when it accepts."""
    try:
        check(name, value, constraint)
    except InputError as error:
        return str(error)
    return None


# -- the layer ----------------------------------------------------------------------------------


def _is_real(value) -> bool:
    return (isinstance(value, int | float) and not isinstance(value, bool)
            and math.isfinite(float(value)))


def _is_integer(value) -> bool:
    return _is_real(value) and float(value) == math.floor(float(value))


CASES = [  # constraint, plain predicate (the oracle)
    (Integer(1, 10), lambda v: _is_integer(v) and 1 <= v <= 10),
    (Integer(0, None, strict=True), lambda v: isinstance(v, int) and not isinstance(v, bool)
     and v >= 0),
    (Real(0.0, 1.0, closed="neither"), lambda v: _is_real(v) and 0 < v < 1),
    (Real(0.0, None), lambda v: _is_real(v) and v >= 0),
    (Real(-1.0, 1.0, closed="right"), lambda v: _is_real(v) and -1 < v <= 1),
    (Seed(), lambda v: isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= 2**63 - 1),
    (Choice(("a", "b")), lambda v: isinstance(v, str) and v in ("a", "b")),
    (Optional(Real(0.0, 1.0)), lambda v: v is None or (_is_real(v) and 0 <= v <= 1)),
    (ListOf(Seed(), max_length=2), lambda v: isinstance(v, list) and len(v) <= 2 and all(
        isinstance(s, int) and not isinstance(s, bool) and 0 <= s < 2**63 for s in v)),
]


@EXAMPLES
def test_a_constraint_accepts_exactly_what_its_predicate_allows_and_refuses_in_one_shape(examples):
    @settings(max_examples=examples * 10, **PROPERTY)
    @given(case=st.integers(0, len(CASES) - 1), value=anything)
    def run(case, value):
        constraint, allowed = CASES[case]
        message = _refused("--opt", value, constraint)
        assert (message is None) == bool(allowed(value)), (constraint, value, message)
        if message is not None:
            assert message.startswith(f"--opt: must be {constraint.describe()}, got ")
            assert "\n" not in message

    run()


def test_the_message_shape_names_the_option_the_bound_and_the_value():
    assert _refused("--pushes", 0, Integer(1, None)) == "--pushes: must be an integer >= 1, got 0"
    assert _refused("alpha", 1.5, Real(0, 1, closed="neither")) == (
        "alpha: must be a finite number in (0, 1), got 1.5")
    assert check("n", 1e3, Integer(1, 10**6)) == 1000 and isinstance(check("n", 1e3, Integer()), int)
    with pytest.raises(InputError, match=r"^noise_sd: unknown key of curve; valid: sd$"):
        validate({"noise_sd": 0.1}, {"sd": Real()}, {"sd": 1.0}, where="curve")
    assert validate({}, {"sd": Real()}, {"sd": 1.0}) == {"sd": 1.0}


# -- every registered experiment: the whole config before any work -------------------------------


def _config_keys(experiment: str) -> list[str]:
    if experiment == "synthetic_curve":
        keys = {"kind", "n_steps", "delay_s", "sd", "phi", "trials"}
        for declared in CURVE_PARAMETERS.values():
            keys |= set(declared)
        return sorted(keys)
    from thomas.experiments import perturbation, studies

    return sorted({
        "selfdetect_evidence": studies.SELFDETECT_DEFAULTS,
        "buttons_curve": {**studies.BUTTONS_DEFAULTS, **dict.fromkeys(studies.BUTTONS_CONFIG_FIELDS)},
        "selfdetect_coupling_sweep": perturbation.SWEEP_DEFAULTS,
        "selfdetect_move": perturbation.MOVE_DEFAULTS,
    }[experiment])


def _within_budget(experiment: str, config: dict) -> None:
    """The oracle: what an accepted config asks for, computed here from its own numbers."""
    from thomas.experiments import perturbation, studies

    if experiment == "synthetic_curve":
        assert 2 <= config.get("n_steps", 300) <= BUDGET.steps
        assert 0 <= config.get("delay_s", 0.0) <= sweep.MAX_DELAY_S
    elif experiment == "selfdetect_evidence":
        full = {**studies.SELFDETECT_DEFAULTS, **config}
        assert full["duration_s"] * full["fps"] <= BUDGET.frames
        assert 1 <= full["n_points"] <= BUDGET.evaluations and full["fps"] <= BUDGET.fps
        assert full["tracking"] in ("image", "projected")
    elif experiment == "buttons_curve":
        full = {**studies.BUTTONS_DEFAULTS, **config}
        assert 1 <= full["window"] <= full["n_pushes"] <= BUDGET.pushes
        assert 0 <= full["checkpoint_every"] <= full["n_pushes"]
        assert all(isinstance(s, int) and 0 <= s <= MAX_SEED for s in full["novel_panel_seeds"])
        assert 0 <= full["panel_seed"] <= MAX_SEED
        assert full.get("push_depth") is None or -1 <= full["push_depth"] <= 1
        assert config.get("n_candidates", 1) <= BUDGET.candidates
    else:
        defaults = (perturbation.SWEEP_DEFAULTS if experiment == "selfdetect_coupling_sweep"
                    else perturbation.MOVE_DEFAULTS)
        full = {**defaults, **config}
        if experiment == "selfdetect_coupling_sweep":
            lead = (perturbation.CUMULATIVE_LEAD_S if full["memory"] == "cumulative"
                    else full["window_s"])
            duration = 2 * lead + 2 * full["ramp_s"]
        else:
            duration = full["duration_s"]
        assert duration <= BUDGET.simulated_s
        assert duration / full["step_s"] <= BUDGET.evaluations + 1


EXPERIMENTS = ["synthetic_curve", "selfdetect_evidence", "buttons_curve",
               "selfdetect_coupling_sweep", "selfdetect_move"]


@EXAMPLES
def test_every_registered_experiment_validates_its_whole_config_before_work(examples):
    """A config is refused with one InputError naming a key of it (or an unknown one), or it is
    within the budget -- never accepted to fail inside a worker or to run without end."""
    sweep.available_experiments()

    @settings(max_examples=examples * 5, **PROPERTY)
    @given(data=st.data(), experiment=st.sampled_from(EXPERIMENTS))
    def run(data, experiment):
        keys = [*_config_keys(experiment), "unknown_key"]
        config = data.draw(st.dictionaries(st.sampled_from(keys), anything, max_size=3))
        try:
            sweep.check_configs(experiment, [config])
        except InputError as error:
            assert error.option.startswith("--set/--grid"), error
            named = error.option.removeprefix("--set/--grid").strip()
            assert named in config or named in keys, (named, config)
            assert "\n" not in str(error)
            return
        _within_budget(experiment, config)

    run()


@pytest.mark.parametrize("config, key", [
    ({"n_steps": 1e9}, "n_steps"), ({"n_steps": -1}, "n_steps"), ({"n_steps": 0}, "n_steps"),
    ({"n_steps": 1}, "n_steps"), ({"n_steps": 1.5}, "n_steps"), ({"n_steps": True}, "n_steps"),
    ({"onset": 1e9}, "onset"), ({"onset": -10}, "onset"), ({"width": -5}, "width"),
    ({"noise": "ar1", "phi": 2}, "phi"), ({"noise": "binomial", "trials": 0}, "trials"),
    ({"noise_sd": 0.01}, "noise_sd"), ({"delay_s": 1e12}, "delay_s"),
    ({"noise": "binomial", "high": 2.0}, "high"), ({"low": 0.5, "high": 0.5}, "high"),
])
def test_synthetic_curve_configs_from_the_fuzz_campaign_are_refused_by_key(config, key):
    with pytest.raises(InputError) as raised:
        sweep.check_configs("synthetic_curve", [config])
    assert raised.value.option == f"--set/--grid {key}"


@pytest.mark.parametrize("experiment, config, key", [
    ("selfdetect_evidence", {"tracking": "foo"}, "tracking"),
    ("selfdetect_evidence", {"n_points": 1e9}, "n_points"),
    ("selfdetect_evidence", {"fps": 1e9}, "fps"),
    ("selfdetect_evidence", {"duration_s": 1e12}, "duration_s"),
    ("buttons_curve", {"panel_seed": -1}, "panel_seed"),
    ("buttons_curve", {"novel_panel_seeds": [-1]}, "novel_panel_seeds"),
    ("buttons_curve", {"novel_panel_seeds": [1.5]}, "novel_panel_seeds"),
    ("buttons_curve", {"push_depth": 5}, "push_depth"),
    ("buttons_curve", {"n_candidates": 1e9}, "n_candidates"),
    ("buttons_curve", {"checkpoint_every": 1e9}, "checkpoint_every"),
    ("selfdetect_move", {"duration_s": 1e12}, "duration_s"),
    ("selfdetect_coupling_sweep", {"ramp_s": 1e12}, "ramp_s"),
    ("selfdetect_coupling_sweep", {"step_s": 1e-9}, "step_s"),
    ("selfdetect_move", {"step_s": 1e-9}, "step_s"),
])
def test_late_failures_from_the_fuzz_campaign_are_refused_before_work(experiment, config, key):
    sweep.available_experiments()
    with pytest.raises(InputError) as raised:
        sweep.check_configs(experiment, [config])
    assert raised.value.option == f"--set/--grid {key}"


def _generator_options(draw, kind: str) -> dict:
    """Options inside the declared box (edges included)."""
    n_steps = draw(st.integers(10, 400))
    options = {"n_steps": n_steps}
    bounded = {"sd": st.floats(0, 0.3), "phi": st.floats(-0.99, 0.99),
               "trials": st.integers(1, 100),
               "splitting": st.floats(0.25, 2.0), "fold_fraction": st.floats(0.01, 0.99),
               "dynamic_sd": st.floats(0, 0.2), "relaxation": st.floats(1e-3, 0.3),
               "onset": st.floats(0, n_steps - 1), "width": st.floats(0.05, n_steps - 1),
               "tau": st.floats(0.1, 1e6), "exponent": st.floats(0.01, 5), "offset": st.floats(0.01, 1e3)}
    for key in CURVE_PARAMETERS[kind]:
        if key in bounded and draw(st.booleans()):
            options[key] = draw(bounded[key])
    options["direction"] = draw(st.sampled_from(["rise", "fall"]))
    noise = draw(st.sampled_from(["gaussian", "ar1", "binomial", "none"]))
    options["noise"] = noise
    for key in {"gaussian": ["sd"], "ar1": ["sd", "phi"], "binomial": ["trials"], "none": []}[noise]:
        if draw(st.booleans()):
            options[key] = draw(bounded[key])
    return options


@EXAMPLES
def test_synthetic_ground_truth_agrees_with_its_curve(examples):
    """For every accepted config: n_steps finite values (rates in [0, 1] under binomial noise),
    and a transition's onset inside the run with the curve on the far side of the midpoint level
    after it (in the truth's direction) -- checked on the clean curve (noise "none")."""

    @settings(max_examples=examples * 3, **PROPERTY)
    @given(data=st.data(), kind=st.sampled_from(sorted(CURVE_GENERATORS)), seed=st.integers(0, 2**32))
    def run(data, kind, seed):
        options = _generator_options(data.draw, kind)
        n_steps = options.pop("n_steps")
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no RuntimeWarning on an accepted config
            values, truth = CURVE_GENERATORS[kind](n_steps, seed=seed, **options)
            clean, _ = CURVE_GENERATORS[kind](n_steps, seed=seed, **{
                k: v for k, v in options.items() if k not in ("noise", "sd", "phi", "trials")},
                noise="none")
        assert values.shape == (n_steps,) and np.isfinite(values).all()
        if options["noise"] == "binomial":
            assert ((values >= 0) & (values <= 1)).all()
        assert truth.direction == options["direction"]
        if not truth.transition:
            assert truth.onset is None
            return
        assert 0 <= truth.onset <= n_steps - 1
        before, after = clean[: int(np.floor(truth.onset)) + 1], clean[int(np.ceil(truth.onset)):]
        sign = 1.0 if truth.direction == "rise" else -1.0
        assert sign * (after.mean() - before.mean()) > 0, (kind, options, truth)

    run()


def test_unknown_generator_options_are_refused_not_swallowed():
    with pytest.raises(InputError, match="noise_sd: unknown key of logistic_jump"):
        logistic_jump(100, noise_sd=0.5)
    with pytest.raises(InputError, match="trials: unknown key of logistic_jump"):
        logistic_jump(100, noise="gaussian", trials=3)  # a binomial option on Gaussian noise
    assert check_curve("power", 1e2, exponent=1) == {"n_steps": 100, "exponent": 1.0}


# -- seeds --------------------------------------------------------------------------------------


@EXAMPLES
def test_seeds_are_bounded_where_they_are_parsed(examples, tmp_path):
    """--seed-list, a spec's seeds and every seed option: accepted iff 0 <= seed < 2**63."""

    @settings(max_examples=examples, **PROPERTY)
    @given(seed=st.one_of(st.integers(-(2**70), 2**70), st.sampled_from([2**63 - 1, 2**63, -1, 0])))
    def run(seed):
        fits = 0 <= seed <= MAX_SEED
        try:
            sweep.SweepSpec("synthetic_curve", [{}], [seed])
            assert fits
        except InputError as error:
            assert not fits and str(error).startswith("seeds: must be a seed")
        if not fits:
            out = tmp_path / "never"
            result = runner.invoke(app, ["sweep", "run", "synthetic_curve", "--out", str(out),
                                         "--seed-list", str(seed)])
            assert result.exit_code == EXIT_BAD_INPUT
            assert error_line(result).startswith("error: --seed-list: must be a seed")
            assert not out.exists()
            result = runner.invoke(app, ["phase", "detect", "never-read.csv", "--seed", str(seed)])
            assert error_line(result).startswith("error: --seed: must be a seed")

    run()


def test_a_sweep_with_the_largest_seed_records_and_collects(tmp_path):
    spec = sweep.SweepSpec("synthetic_curve", [{"n_steps": 20}], [MAX_SEED])
    result = sweep.run_sweep(spec, tmp_path / "sw", workers=1)
    assert result.complete
    table = sweep.collect_results(tmp_path / "sw")
    assert table["seed"].tolist() == [MAX_SEED] * 20
    again = sweep.run_sweep(spec, tmp_path / "sw", workers=1)  # resuming collects again
    assert again.n_skipped == 1


def test_buttons_seed_beyond_64_bits_fails_before_any_work(tmp_path):
    out = tmp_path / "run"
    result = runner.invoke(app, ["buttons", "--seed", "99999999999999999999", "--out", str(out)])
    assert result.exit_code == EXIT_BAD_INPUT
    assert error_line(result).startswith("error: --seed: must be a seed")
    assert not out.exists()


# -- phase detect: JSON precision ---------------------------------------------------------------

finite = st.floats(allow_nan=False, allow_infinity=False)


@EXAMPLES
def test_every_number_of_the_phase_json_reads_back_as_the_same_float(examples):
    @settings(max_examples=examples * 10, **PROPERTY)
    @given(onset=finite, low=finite, high=finite, delta=finite, width=finite,
           bic=st.dictionaries(st.sampled_from(["linear", "logistic"]), finite, max_size=2))
    def run(onset, low, high, delta, width, bic):
        result = RunPhase(run="r", transition=True, onset=onset, ci=[low, high], width=width,
                          p_smooth=None, best_smooth_model="linear", delta_bic=delta,
                          level_before=np.float64(low), logistic_onset=onset, bic=bic, n_points=30)
        document = json.loads(json.dumps(phase_report([result], source="x.csv")))
        run_ = document["runs"][0]
        assert run_["onset"] == onset and run_["ci"] == [low, high] and run_["width"] == width
        assert run_["delta_bic"] == delta and run_["level_before"] == low
        assert run_["bic"] == bic and document["summary"]["onset_median"] == onset

    run()


def test_epoch_second_onsets_keep_their_digits_in_the_json_and_the_table(tmp_path):
    values, _ = logistic_jump(300, onset=100.135, width=2.0, sd=0.02, seed=0)
    steps = 1.7e9 + np.arange(300.0)
    path = tmp_path / "epoch.csv"
    pd.DataFrame({"run": "a", "step": steps, "value": values}).to_csv(path, index=False)
    library = PhaseDetector().detect_curve(steps, values, run="a")
    result = runner.invoke(app, ["phase", "detect", str(path), "--json"])
    printed = json.loads(result.stdout)["runs"][0]
    assert printed["onset"] == library.onset and printed["ci"] == library.ci
    assert printed["ci"][0] <= printed["onset"] <= printed["ci"][1]
    table = runner.invoke(app, ["phase", "detect", str(path)])
    assert f"{library.onset:.11g}" in table.stdout  # 1700000100.x, not 1.7e+09


# -- phase detect: affine invariance over the accepted range ------------------------------------

BASE_STEPS = np.arange(120.0)
BASE_VALUES, _ = logistic_jump(120, onset=61.3, width=1.5, sd=0.05, seed=7)
DETECTOR = PhaseDetector(n_onsets=60, n_widths=8)
BASE = DETECTOR.detect_curve(BASE_STEPS, BASE_VALUES)
VALUE_RANGE = float(np.ptp(BASE_VALUES))


@st.composite
def affine_maps(draw):
    """``y -> a + b y``, ``t -> c + d t`` (d > 0) keeping every number within MAX_MAGNITUDE and
    every range at least MIN_RANGE; offsets up to 1e4 value ranges and 1e7 step spans (epoch
    seconds over a 300-s run)."""
    b_exponent = draw(st.floats(math.log10(MIN_RANGE) + 1, math.log10(MAX_MAGNITUDE) - 6))
    b = draw(st.sampled_from([1.0, -1.0])) * 10.0**b_exponent
    a = draw(st.floats(-1e4, 1e4)) * abs(b) * VALUE_RANGE
    d = 10.0 ** draw(st.floats(math.log10(MIN_RANGE) + 3, math.log10(MAX_MAGNITUDE) - 10))
    c = draw(st.floats(-1e7, 1e7)) * d * BASE_STEPS[-1]
    return a, b, c, d


@EXAMPLES
def test_phase_detect_is_invariant_under_affine_changes_of_steps_and_values(examples):
    @settings(max_examples=examples, **PROPERTY)
    @given(mapping=affine_maps())
    def run(mapping):
        a, b, c, d = mapping
        steps, values = c + d * BASE_STEPS, a + b * BASE_VALUES
        assume(np.all(np.diff(steps) > 0))
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no RuntimeWarning at any accepted scale
            mapped = DETECTOR.detect_curve(steps, values)
        span = d * BASE_STEPS[-1]
        assert mapped.transition == BASE.transition and mapped.note == BASE.note
        assert mapped.delta_bic == pytest.approx(BASE.delta_bic, rel=1e-6, abs=1e-6)
        assert mapped.onset == pytest.approx(c + d * BASE.onset, abs=1e-6 * span)
        assert mapped.ci == pytest.approx([c + d * x for x in BASE.ci], abs=1e-6 * span)
        assert mapped.width == pytest.approx(d * BASE.width, rel=1e-6)
        before, after = (BASE.level_before, BASE.level_after)
        scale = abs(b) * VALUE_RANGE
        assert mapped.level_before == pytest.approx(a + b * before, abs=1e-6 * scale)
        assert mapped.level_after == pytest.approx(a + b * after, abs=1e-6 * scale)
        assert mapped.direction == (BASE.direction if b > 0 else
                                    {"rise": "fall", "fall": "rise"}[BASE.direction])

    run()


def test_the_scales_of_the_fuzz_campaign_give_the_same_answer():
    for factor in (1e-15, 1e200):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            scaled = DETECTOR.detect_curve(BASE_STEPS, factor * BASE_VALUES)
        assert scaled.transition and scaled.note == ""  # not a "constant series"
        assert scaled.onset == pytest.approx(BASE.onset, abs=1e-9)


@pytest.mark.parametrize("steps, values, words", [
    (BASE_STEPS, 1e305 * BASE_VALUES, "at most 1e+300 in magnitude"),
    (BASE_STEPS * 1e301, BASE_VALUES, "at most 1e+300 in magnitude"),
    (BASE_STEPS, 1e-305 * BASE_VALUES, "subnormal"),
    (BASE_STEPS * 1e-305, BASE_VALUES, "subnormal"),
])
def test_outside_the_accepted_range_phase_detect_refuses(steps, values, words):
    with pytest.raises(InputError, match=re.escape(words)):
        DETECTOR.detect_curve(steps, values)


def test_outside_the_accepted_range_the_cli_names_file_row_and_column(tmp_path):
    path = tmp_path / "huge.csv"
    pd.DataFrame({"run": "a", "step": BASE_STEPS, "value": 1e305 * BASE_VALUES}).to_csv(path,
                                                                                        index=False)
    result = runner.invoke(app, ["phase", "detect", str(path)])
    assert result.exit_code == EXIT_BAD_INPUT
    assert error_line(result).startswith(f"error: {path}, row 1, column 'value': value is 1")


def test_transfer_entropy_refuses_a_source_mask_that_defines_nothing():
    from thomas.information.conditional import transfer_entropy

    source, target = np.tile([0, 1], 20), np.tile([1, 0], 20)
    with pytest.raises(InputError, match="source_mask is False everywhere"):
        transfer_entropy(source, target, source_mask=np.zeros(40, dtype=bool))
    assert transfer_entropy(source, target, source_mask=np.ones(40, dtype=bool)) == pytest.approx(
        transfer_entropy(source, target))


def test_a_numerical_warning_is_one_warning_line_not_a_python_warning(monkeypatch):
    import contextlib
    import io

    from thomas import cli

    @cli.reports_input_errors
    def command():
        with np.errstate(all="warn"):
            np.log(np.zeros(3))  # divide by zero
            np.sqrt(-np.ones(2))  # invalid value

    shown = io.StringIO()
    monkeypatch.setattr(cli, "err_console", cli.Console(file=shown, width=200))
    with warnings.catch_warnings(), contextlib.redirect_stderr(io.StringIO()) as python_stderr:
        warnings.simplefilter("default")
        command()
    lines = [line for line in shown.getvalue().splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("warning: 2 numerical warning(s)"), lines
    assert python_stderr.getvalue() == ""


@pytest.mark.parametrize("args, start", [
    (["selfdetect", "c.csv", "t.csv", "--alpha", "abc"], "error: --alpha: "),
    (["sweep", "run", "synthetic_curve", "--out", "never", "--seeds", "abc"], "error: --seeds: "),
    (["phase", "detect", "--bootstrap", "x", "c.csv"], "error: --bootstrap: "),
    (["sweep", "run", "synthetic_curve", "--bogus"], "error: No such option: --bogus"),
    (["phase", "detect"], "error: Missing argument 'curves'"),
])
def test_a_usage_error_is_one_error_line_naming_the_option(args, start):
    result = runner.invoke(app, args)
    assert result.exit_code == EXIT_BAD_INPUT
    line = error_line(result)
    assert line.startswith(start) and line.endswith("--help)"), line


def test_a_bare_group_still_shows_its_help():
    result = runner.invoke(app, ["sweep"])
    assert "Usage: thomas sweep" in result.output and "error:" not in result.output


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux /proc and /sys")
@pytest.mark.parametrize("args", [
    ["buttons", "--out", "/proc/thomas-out"],
    ["sweep", "run", "synthetic_curve", "--out", "/sys/thomas-out"],
    ["phase", "detect", "never-read.csv", "--plot", "/proc/thomas.png"],
])
def test_outputs_under_proc_or_sys_are_refused_up_front_even_as_root(args):
    result = runner.invoke(app, args)
    assert result.exit_code == EXIT_BAD_INPUT
    assert "a kernel interface where no output can be written" in error_line(result)
