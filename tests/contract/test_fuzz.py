"""The error contract under random malformed input (issue 13): readers raise InputError only, and
every command exits 2 with one ``error:`` line and no traceback, writing nothing.

Each property runs a few examples in the default suite and many more under ``-m slow``
(``FAST`` / ``SLOW`` examples). Commands run in-process through typer's ``CliRunner``.
"""

from __future__ import annotations

import json
import string
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from tests.cli_contract import error_line
from tests.recordings import write_recording
from thomas.cli import app
from thomas.errors import EXIT_BAD_INPUT, InputError
from thomas.io.tables import read_commands, read_tracks

FAST = 15
"""Examples per property in the default suite."""
SLOW = 300
"""Examples per property under ``-m slow``."""
FUZZ = dict(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                   HealthCheck.too_slow])

runner = CliRunner()

# -- strategies -------------------------------------------------------------------------------

NASTY_TEXT = ["", " ", "nan", "NaN", "-nan", "inf", "-inf", "1e400", "-1", "-0.0", "abc", "[bold]",
              "[/]", "0x10", "1,5", '"', "\u00e9", "\u2212" "1", "True", "null", "None", "1e-400",
              "9" * 40]


def _cell():
    return st.one_of(
        st.floats(allow_nan=True, allow_infinity=True).map(repr),
        st.integers(-(10**20), 10**20).map(str),
        st.sampled_from(NASTY_TEXT),
        st.text(string.printable.replace("\n", "").replace("\r", ""), max_size=6),
    )


@st.composite
def csv_bytes(draw, header: tuple[str, ...]):
    """CSV files around ``header``: dropped/duplicated columns, ragged rows, odd cells, blank
    lines, quoted newlines, a BOM, or undecodable bytes."""
    columns = list(header)
    if draw(st.booleans()):
        columns = draw(st.lists(st.sampled_from([*header, "extra", ""]), max_size=6))
    rows = draw(st.lists(st.lists(_cell(), min_size=0, max_size=len(columns) + 2), max_size=8))
    lines = [",".join(columns)]
    for row in rows:
        if draw(st.integers(0, 5)) == 0:
            lines.append("")
        if draw(st.integers(0, 7)) == 0 and row:
            row = [f'"{row[0]}\n"', *row[1:]]
        lines.append(",".join(row))
    data = "\n".join(lines).encode()
    mangle = draw(st.integers(0, 9))
    if mangle == 0:
        data = b"\xef\xbb\xbf" + data
    elif mangle == 1:
        data = data + draw(st.binary(min_size=1, max_size=8))
    elif mangle == 2:
        data = data[: draw(st.integers(0, len(data)))]
    return data


json_values = st.recursive(
    st.none() | st.booleans() | st.floats(allow_nan=True) | st.integers() | st.text(max_size=5),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner,
                                                                max_size=3),
    max_leaves=8,
)


# -- helpers ----------------------------------------------------------------------------------


def _assert_contract(result, *, written: list[Path] = ()) -> None:
    """Exit 0, or exit 2 with exactly one ``error:`` line on stderr; no traceback; on failure
    none of ``written`` exists."""
    assert result.exception is None or isinstance(result.exception, SystemExit), (
        f"uncaught {type(result.exception).__name__}: {result.exception}")
    assert "Traceback" not in result.output
    assert result.exit_code in (0, EXIT_BAD_INPUT), result.output
    if result.exit_code == EXIT_BAD_INPUT:
        error_line(result)
        for path in written:
            assert not path.exists(), f"{path} written although the command failed"


def _reads_or_refuses(reader, path: Path) -> None:
    try:
        reader(path)
    except InputError:
        pass


@pytest.fixture(scope="module")
def good_recording(tmp_path_factory):
    folder = tmp_path_factory.mktemp("good")
    write_recording(folder, 0, duration_s=20.0, fps=10.0)
    return folder


# -- readers ----------------------------------------------------------------------------------


def _csv_readers(data: bytes, folder: Path) -> None:
    from thomas.analysis.curves import read_curves

    path = folder / "fuzz.csv"
    path.write_bytes(data)
    for reader in (read_commands, read_tracks, read_curves):
        _reads_or_refuses(reader, path)


@pytest.mark.parametrize("examples", [
    FAST, pytest.param(SLOW, marks=pytest.mark.slow)], ids=["fast", "slow"])
def test_csv_readers_raise_input_error_only(examples, tmp_path):
    header = st.sampled_from([("t", "joint", "target"), ("t", "feature", "x", "y"),
                              ("run", "step", "value")])
    run = settings(max_examples=examples, **FUZZ)(
        given(data=header.flatmap(csv_bytes))(lambda data: _csv_readers(data, tmp_path)))
    run()


@st.composite
def table_with_one_bad_cell(draw):
    n_rows = draw(st.integers(1, 6))
    rows = [[f"{0.1 * i:.1f}", "a", f"{i}.5", "2"] for i in range(n_rows)]
    row = draw(st.integers(0, n_rows - 1))
    column = draw(st.sampled_from(["t", "x", "y"]))
    bad = draw(st.sampled_from(["", "nan", "inf", "abc", "[red]", "-inf", "1e999"]))
    if column == "t" and draw(st.booleans()):
        bad = "-3"
    rows[row][("t", "feature", "x", "y").index(column)] = bad
    blank_before = draw(st.lists(st.booleans(), min_size=n_rows, max_size=n_rows))
    lines, line_of_row = ["t,feature,x,y"], []
    for i, values in enumerate(rows):
        if blank_before[i]:
            lines.append("")
        lines.append(",".join(values))
        line_of_row.append(len(lines))
    return "\n".join(lines) + "\n", row + 1, column, line_of_row[row]


def _names_the_cell(case, folder: Path) -> None:
    text, row, column, line = case
    path = folder / "tracks.csv"
    path.write_text(text)
    with pytest.raises(InputError) as caught:
        read_tracks(path)
    assert (caught.value.row, caught.value.column) == (row, column), str(caught.value)
    assert caught.value.line in (None, line) and str(caught.value).startswith(str(path))
    if line != row + 1:
        assert f"row {row} (line {line})" in str(caught.value)


@pytest.mark.parametrize("examples", [
    FAST, pytest.param(SLOW, marks=pytest.mark.slow)], ids=["fast", "slow"])
def test_one_bad_cell_is_named_by_row_line_and_column(examples, tmp_path):
    run = settings(max_examples=examples, **FUZZ)(
        given(case=table_with_one_bad_cell())(lambda case: _names_the_cell(case, tmp_path)))
    run()


def _good_mcap(path: Path, extra: list[tuple[str, bytes]] = ()) -> None:
    from mcap.writer import Writer

    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start()
        schema = writer.register_schema(name="any", encoding="jsonschema", data=b"{}")
        channels = {topic: writer.register_channel(topic=topic, message_encoding="json",
                                                   schema_id=schema)
                    for topic in ("/thomas/commands", "/thomas/tracks")}
        messages = [("/thomas/commands", {"t": 0.1 * i, "joint": "j", "target": 0.2})
                    for i in range(3)]
        messages += [("/thomas/tracks", {"t": 0.1 * i, "feature": "a", "x": 1.0, "y": 2.0})
                     for i in range(3)]
        for i, (topic, message) in enumerate([(t, json.dumps(m).encode()) for t, m in messages]
                                             + list(extra)):
            writer.add_message(channels[topic], log_time=i, publish_time=i, data=message)
        writer.finish()


@st.composite
def damaged_mcap(draw):
    kind = draw(st.sampled_from(["message", "truncate", "flip", "random"]))
    if kind == "message":
        topic = draw(st.sampled_from(["/thomas/commands", "/thomas/tracks"]))
        names = ("t", "joint", "target") if topic == "/thomas/commands" else ("t", "feature", "x", "y")
        payload = draw(st.one_of(
            st.fixed_dictionaries({n: json_values for n in names}),
            json_values,
            st.binary(max_size=12),
        ))
        data = payload if isinstance(payload, bytes) else json.dumps(payload).encode()
        return kind, [(topic, data)], None
    return kind, [], draw(st.integers(0, 2**31))


def _mcap_reader(case, folder: Path) -> None:
    pytest.importorskip("mcap")
    from thomas.io.mcap import read_commands_tracks

    kind, extra, number = case
    path = folder / "fuzz.mcap"
    _good_mcap(path, extra)
    if kind != "message":
        data = bytearray(path.read_bytes())
        rng = np.random.default_rng(number)
        if kind == "truncate":
            data = data[: int(rng.integers(0, len(data)))]
        elif kind == "flip":
            for position in rng.integers(0, len(data), size=4):
                data[position] ^= int(rng.integers(1, 256))
        else:
            data = bytearray(rng.bytes(int(rng.integers(0, 200))))
        path.write_bytes(bytes(data))
    _reads_or_refuses(read_commands_tracks, path)


@pytest.mark.parametrize("examples", [
    FAST, pytest.param(SLOW, marks=pytest.mark.slow)], ids=["fast", "slow"])
def test_mcap_reader_raises_input_error_only(examples, tmp_path):
    run = settings(max_examples=examples, **FUZZ)(
        given(case=damaged_mcap())(lambda case: _mcap_reader(case, tmp_path)))
    run()


def _bag_and_record_readers(data: bytes, folder: Path) -> None:
    from thomas.experiments.records import read_record
    from thomas.experiments.sweep import SweepSpec

    record = folder / "seed-0.parquet"
    record.write_bytes(data)
    _reads_or_refuses(read_record, record)
    spec = folder / "sweep.json"
    spec.write_bytes(data)
    _reads_or_refuses(SweepSpec.read, spec)
    try:
        import rosbags  # noqa: F401
    except ImportError:
        return
    from thomas.io.rosbag import read_bag

    bag = folder / "fuzz.db3"
    bag.write_bytes(data)
    try:
        read_bag(bag, commands_topic="/c", tracks_topic="/t")
    except InputError:
        pass


@pytest.mark.parametrize("examples", [
    FAST, pytest.param(SLOW, marks=pytest.mark.slow)], ids=["fast", "slow"])
def test_record_spec_and_bag_readers_raise_input_error_only(examples, tmp_path):
    payload = st.one_of(
        st.binary(max_size=64),
        st.just(b"PAR1"), st.just(b"PAR1" + b"\0" * 20 + b"PAR1"),
        st.builds(lambda v: json.dumps(v).encode(), json_values),
        st.builds(lambda v: json.dumps({"experiment": "synthetic_curve", "seeds": v}).encode(),
                  json_values),
        st.just(b"SQLite format 3\0" + b"\0" * 80),
    )
    run = settings(max_examples=examples, **FUZZ)(
        given(data=payload)(lambda data: _bag_and_record_readers(data, tmp_path)))
    run()


# -- commands ---------------------------------------------------------------------------------

NOT_FINITE = ["nan", "inf", "-inf"]
INVALID_VALUES = {
    "--alpha": [*NOT_FINITE, "-1", "0", "1", "1e300", "abc"],
    "--bin-width": [*NOT_FINITE, "-1", "0", "1e300", "1e-300"],
    "--cap": [*NOT_FINITE, "-1", "0", "1e300", "1e-300"],
    "--duration": [*NOT_FINITE, "-1", "0", "1e300"],
    "--fps": [*NOT_FINITE, "-1", "0", "1e300"],
    "--smoothing": [*NOT_FINITE, "-1", "-1e-300"],
    "--babbling-s": [*NOT_FINITE, "-1", "0", "1e300"],
    "--bic-margin": NOT_FINITE,
    "--max-width": [*NOT_FINITE, "-1", "0", "1.5"],
    "--seed": ["-1", "-100", "9223372036854775808", "99999999999999999999", "abc", "1.5"],
    "--panel-seed": ["-1", "99999999999999999999"],
    "--pushes": ["0", "-1", "abc"],
    "--candidates": ["0", "-1"],
    "--bootstrap": ["-1", "-100", "1000000000"],
}
"""Values each option must refuse (every one of them, before any work)."""


def _selfdetect_with_files(commands: bytes, tracks: bytes, folder: Path, good: Path) -> None:
    commands_path, tracks_path = folder / "c[1].csv", folder / "t [x].csv"
    commands_path.write_bytes(commands)
    tracks_path.write_bytes(tracks)
    plot = folder / "plot.png"
    plot.unlink(missing_ok=True)
    for pair in ((commands_path, good / "tracks.csv"), (good / "commands.csv", tracks_path)):
        result = runner.invoke(app, ["selfdetect", str(pair[0]), str(pair[1]), "--plot", str(plot),
                                     "--json"])
        _assert_contract(result, written=[plot])
        if result.exit_code == 0:
            json.loads(result.stdout)
        plot.unlink(missing_ok=True)


@pytest.mark.parametrize("examples", [
    FAST, pytest.param(SLOW, marks=pytest.mark.slow)], ids=["fast", "slow"])
def test_selfdetect_on_malformed_files(examples, tmp_path, good_recording):
    run = settings(max_examples=examples, **FUZZ)(given(
        commands=csv_bytes(("t", "joint", "target")), tracks=csv_bytes(("t", "feature", "x", "y")),
    )(lambda commands, tracks: _selfdetect_with_files(commands, tracks, tmp_path, good_recording)))
    run()


OPTION_CASES = {
    "selfdetect": ["--alpha", "--bin-width", "--cap", "--seed"],
    "babble": ["--duration", "--fps", "--alpha", "--seed"],
    "buttons": ["--smoothing", "--seed", "--panel-seed", "--pushes", "--candidates"],
    "demo": ["--duration", "--babbling-s", "--seed", "--pushes"],
    "phase detect": ["--bic-margin", "--max-width", "--seed", "--bootstrap"],
}


def _bad_option(command: str, option: str, value: str, folder: Path, good: Path) -> None:
    out = folder / "out [new]"
    words = command.split()
    if command == "selfdetect":
        args = [str(good / "commands.csv"), str(good / "tracks.csv")]
    elif command == "phase detect":
        args = [str(folder / "never-read.csv")]
    else:
        args = ["--out", str(out)]
    result = runner.invoke(app, [*words, *args, option, value])
    assert result.exit_code == EXIT_BAD_INPUT, (command, option, value, result.output)
    _assert_contract(result, written=[out])
    line = error_line(result)  # names the option (or the one it is checked against)
    assert line.startswith(f"error: {option}") or option in line, result.stderr


@pytest.mark.parametrize("examples", [
    FAST, pytest.param(SLOW, marks=pytest.mark.slow)], ids=["fast", "slow"])
def test_bad_numeric_options_exit_2_before_any_work(examples, tmp_path, good_recording):
    cases = st.sampled_from(sorted(OPTION_CASES)).flatmap(
        lambda c: st.sampled_from(OPTION_CASES[c]).flatmap(
            lambda o: st.tuples(st.just(c), st.just(o), st.sampled_from(INVALID_VALUES[o]))))
    run = settings(max_examples=examples, **FUZZ)(given(case=cases)(
        lambda case: _bad_option(*case, tmp_path, good_recording)))
    run()


def _phase_detect_file(data: bytes, folder: Path) -> None:
    path = folder / "curves [1].csv"
    path.write_bytes(data)
    plot = folder / "phase.png"
    plot.unlink(missing_ok=True)
    result = runner.invoke(app, ["phase", "detect", str(path), "--json", "--plot", str(plot)])
    _assert_contract(result, written=[plot])
    if result.exit_code == 0:
        json.loads(result.stdout)


@pytest.mark.parametrize("examples", [
    FAST, pytest.param(SLOW, marks=pytest.mark.slow)], ids=["fast", "slow"])
def test_phase_detect_on_malformed_curves(examples, tmp_path):
    run = settings(max_examples=examples, **FUZZ)(
        given(data=csv_bytes(("run", "step", "value")))(lambda data: _phase_detect_file(data, tmp_path)))
    run()


def _sweep_with_spec(data: bytes, folder: Path) -> None:
    spec = folder / "spec.json"
    spec.write_bytes(data)
    out = folder / "sweep [x]"
    result = runner.invoke(app, ["sweep", "run", "--spec", str(spec), "--out", str(out), "--json"])
    if result.exit_code == 0:  # a valid spec by chance: a real (small) sweep ran
        return
    _assert_contract(result, written=[out])


@pytest.mark.parametrize("examples", [
    FAST, pytest.param(SLOW, marks=pytest.mark.slow)], ids=["fast", "slow"])
def test_sweep_run_on_malformed_spec_files(examples, tmp_path):
    document = st.one_of(
        json_values,
        st.fixed_dictionaries({"experiment": st.one_of(st.just("nope"), json_values)},
                              optional={"seeds": json_values, "configs": json_values,
                                        "grid": json_values, "base": json_values}),
        st.fixed_dictionaries({"experiment": st.just("synthetic_curve"),
                               "seeds": st.one_of(json_values, st.just([-1]), st.just([0, 0]))},
                              optional={"configs": json_values}),
    )
    payload = st.one_of(document.map(lambda d: json.dumps(d).encode()), st.binary(max_size=30))
    run = settings(max_examples=examples, **FUZZ)(
        given(data=payload.filter(_not_a_valid_small_spec))(
            lambda data: _sweep_with_spec(data, tmp_path)))
    run()


def _not_a_valid_small_spec(data: bytes) -> bool:
    """Keep only specs that cannot start real work (a valid one would run a sweep)."""
    from thomas.experiments.sweep import SweepSpec

    try:
        SweepSpec.from_dict(json.loads(data))
    except Exception:  # noqa: BLE001 - anything invalid is what this test wants
        return True
    return False


def _collect_folder(files: dict[str, bytes], folder: Path) -> None:
    import shutil

    target = folder / "sweep"
    shutil.rmtree(target, ignore_errors=True)
    (target / "runs" / "abc").mkdir(parents=True)
    (target / "sweep.json").write_text(json.dumps(
        {"experiment": "synthetic_curve", "configs": [{}], "seeds": [0, 1]}))
    for name, data in files.items():
        (target / name).parent.mkdir(parents=True, exist_ok=True)
        (target / name).write_bytes(data)
    result = runner.invoke(app, ["sweep", "collect", str(target)])
    _assert_contract(result)


@pytest.mark.parametrize("examples", [
    FAST, pytest.param(SLOW, marks=pytest.mark.slow)], ids=["fast", "slow"])
def test_sweep_collect_on_damaged_folders(examples, tmp_path):
    from thomas.experiments.sweep import SweepSpec

    task_paths = [str(t.record_path(Path("."))) for t in SweepSpec("synthetic_curve").tasks()]
    names = st.sampled_from(["sweep.json", *task_paths])
    run = settings(max_examples=examples, **FUZZ)(
        given(files=st.dictionaries(names, st.binary(max_size=40), max_size=3))(
            lambda files: _collect_folder(files, tmp_path)))
    run()


def _buttons_figures_folder(files: dict[str, bytes], folder: Path) -> None:
    import shutil

    target = folder / "run [1]"
    shutil.rmtree(target, ignore_errors=True)
    target.mkdir()
    for name, data in files.items():
        (target / name).write_bytes(data)
    before = sorted(p.name for p in target.iterdir())
    result = runner.invoke(app, ["buttons-figures", str(target)])
    _assert_contract(result)
    if result.exit_code != 0:
        assert sorted(p.name for p in target.iterdir()) == before  # no half-written figures


@pytest.mark.parametrize("examples", [
    FAST, pytest.param(SLOW, marks=pytest.mark.slow)], ids=["fast", "slow"])
def test_buttons_figures_on_damaged_folders(examples, tmp_path):
    names = ["pushes.parquet", "evaluation.parquet", "summary.json", "images.npz"]
    contents = st.one_of(st.binary(max_size=40), st.just(b"PAR1"),
                         st.builds(lambda v: json.dumps(v).encode(), json_values))
    run = settings(max_examples=examples, **FUZZ)(
        given(files=st.fixed_dictionaries({n: contents for n in names}))(
            lambda files: _buttons_figures_folder(files, tmp_path)))
    run()
