"""The shared option types: --out, --seed, --alpha and --json declared once, the same on every
command that has them; registered choices typed with either - or _."""

from __future__ import annotations

import json

import pytest
import typer
from typer.testing import CliRunner

from tests.recordings import write_recording
from thomas.cli import app
from thomas.cli.options import registered_spelling

runner = CliRunner()


def _commands() -> dict[str, object]:
    """Every command by its full name (``phase study``)."""
    found = {}
    for name, command in typer.main.get_command(app).commands.items():
        if hasattr(command, "commands"):
            found.update({f"{name} {sub}": c for sub, c in command.commands.items()})
        else:
            found[name] = command
    return found


def _option(command, flag: str):
    return next((p for p in command.params if flag in p.opts), None)


# What each command offered before the options were declared once (read off `--help`).
SEED_COMMANDS = {"selfdetect", "babble", "buttons", "demo", "phase detect", "phase study",
                 "phase control-study"}
ALPHA_COMMANDS = {"selfdetect", "babble"}
JSON_COMMANDS = SEED_COMMANDS | {"sweep run"}
OUT_FOLDERS = {"babble": None, "buttons": None, "demo": "runs/demo", "phase study": None,
               "phase control-study": None, "sweep run": None}
OUT_FILES = {"panels": None, "sweep collect": None}


def test_each_shared_option_is_on_the_commands_that_had_it_with_the_same_default():
    commands = _commands()
    assert {n for n, c in commands.items() if _option(c, "--seed")} == SEED_COMMANDS
    assert {n for n, c in commands.items() if _option(c, "--alpha")} == ALPHA_COMMANDS
    assert {n for n, c in commands.items() if _option(c, "--json")} == JSON_COMMANDS
    assert {n for n, c in commands.items() if _option(c, "--out")} == set(OUT_FOLDERS) | set(OUT_FILES)
    for name in SEED_COMMANDS:
        seed = _option(commands[name], "--seed")
        assert seed.default == 0 and seed.type_descriptor.annotation is int
        assert seed.help.startswith("Random seed of ")
    for name in ALPHA_COMMANDS:
        alpha = _option(commands[name], "--alpha")
        assert alpha.default == 0.05 and alpha.type_descriptor.annotation is float
        assert alpha.help.startswith("Error level in (0, 1). ")
    for name in JSON_COMMANDS:
        flag = _option(commands[name], "--json")
        assert flag.is_flag and flag.default is False and flag.help.startswith("Print ")
    for outs, metavar, noun in ((OUT_FOLDERS, "<folder>", "Folder for "), (OUT_FILES, "<file>", "File for ")):
        for name, default in outs.items():
            out = _option(commands[name], "--out")
            assert out.opts == ["--out", "-o"] and out.metavar == metavar and out.help.startswith(noun)
            assert out.required is (name not in ("demo", "sweep collect"))
            assert out.default == default


@pytest.mark.parametrize("value, names, expected", [
    ("gap-permutation", ("gap-permutation", "g-test"), "gap-permutation"),
    ("gap_permutation", ("gap-permutation", "g-test"), "gap-permutation"),
    ("uncertainty-reduction", ("random", "uncertainty_reduction"), "uncertainty_reduction"),
    ("uncertainty reduction", ("random", "uncertainty_reduction"), "uncertainty reduction"),
    ("nope", ("random",), "nope"),
    ("a_b", ("a-b", "a_b"), "a_b"),          # the exact name wins
    ("a-b", ("a_b", "a__b"), "a_b"),         # one character for one: a__b is another name
    ("a_b_c", ("a_b-c", "a-b_c"), "a_b_c"),  # two names read alike: left for the check to refuse
])
def test_registered_spelling_reads_dash_and_underscore_alike(value, names, expected):
    assert registered_spelling(value, names) == expected


@pytest.fixture(scope="module")
def recording_files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("recording")
    write_recording(folder, 3, duration_s=60.0, fps=20.0)
    return folder


def test_selfdetect_test_with_underscores_is_the_registered_test(recording_files):
    files = [str(recording_files / "commands.csv"), str(recording_files / "tracks.csv")]
    registered = runner.invoke(app, ["selfdetect", *files, "--test", "circular-shift", "--json"])
    underscored = runner.invoke(app, ["selfdetect", *files, "--test", "circular_shift", "--json"])
    assert registered.exit_code == 0 and underscored.exit_code == 0, underscored.output
    assert json.loads(underscored.stdout) == json.loads(registered.stdout)
    refused = runner.invoke(app, ["selfdetect", *files, "--test", "circular_shiftx"])
    assert refused.exit_code == 2 and "unknown --test 'circular_shiftx'; choose one of" in refused.output


@pytest.mark.parametrize("command, later_error", [
    (["buttons", "--candidates", "0"], "--candidates:"),  # checked after --strategy
    (["demo", "--seed", "-1"], "--seed:"),                # checked after --strategy
])
def test_strategy_with_dashes_passes_the_strategy_check(tmp_path, command, later_error):
    out = ["--out", str(tmp_path / "out")]
    dashed = runner.invoke(app, [*command, "--strategy", "uncertainty-reduction", *out])
    assert dashed.exit_code == 2 and later_error in dashed.output and "--strategy" not in dashed.output
    unknown = runner.invoke(app, [*command, "--strategy", "uncertainty-reductio", *out])
    assert unknown.exit_code == 2 and "--strategy:" in unknown.output
    assert "uncertainty_reduction" in unknown.output
    assert not (tmp_path / "out").exists()
