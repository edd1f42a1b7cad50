"""Strict CSV readers for commands.csv and tracks.csv: every malformation names file, row, column."""

import pytest

from thomas.errors import InputError
from thomas.io.tables import read_commands, read_tracks

GOOD_TRACKS = "t,feature,x,y\n0.1,b,3,4\n0.0,a,1,2\n0.0,b,3,4\n"
GOOD_COMMANDS = "t,joint,target\n0.5,j1,0.3\n0.0,j0,-1\n"


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_reads_and_sorts_tracks(tmp_path):
    table = read_tracks(write(tmp_path, "tracks.csv", GOOD_TRACKS))
    assert list(table.columns) == ["t", "feature", "x", "y"]
    assert table["t"].tolist() == [0.0, 0.0, 0.1]
    assert table["feature"].tolist() == ["a", "b", "b"]
    assert table["x"].dtype.kind == "f"


def test_reads_commands(tmp_path):
    table = read_commands(write(tmp_path, "commands.csv", GOOD_COMMANDS))
    assert table["t"].tolist() == [0.0, 0.5]
    assert table["joint"].tolist() == ["j0", "j1"]


@pytest.mark.parametrize(
    "text, row, column, words",
    [
        ("t,feature,x\n0,a,1\n", 0, None, "missing column"),
        ("t,feature,x,y\n0,a,1,\n", 1, "y", "empty cell"),
        ("t,feature,x,y\n0,a,1,2\n0.1,a,nan,2\n", 2, "x", "finite"),
        ("t,feature,x,y\n0,a,1,2\n0.1,a,abc,2\n", 2, "x", "not a number"),
        ("t,feature,x,y\n0,a,1,2\n-0.1,a,1,2\n", 2, "t", "negative"),
        ("t,feature,x,y\n0,a,1,2\n0,a,5,5\n", 2, None, "duplicate"),
        ("t,feature,x,y\n0,a,1,2\n0.1,a,1,2,9\n", 2, None, "fields"),
        ("t,feature,x,y\n0,a,inf,2\n", 1, "x", "finite"),
        ("t,feature,x,y\n0,,1,2\n", 1, "feature", "empty cell"),
    ],
)
def test_malformed_tracks_name_row_and_column(tmp_path, text, row, column, words):
    path = write(tmp_path, "tracks.csv", text)
    with pytest.raises(InputError) as caught:
        read_tracks(path)
    error = caught.value
    assert error.path == str(path)
    assert error.row == row
    assert error.column == column
    assert words in str(error)
    assert "tracks.csv" in str(error)


def test_empty_and_header_only_files(tmp_path):
    with pytest.raises(InputError, match="empty file"):
        read_tracks(write(tmp_path, "tracks.csv", ""))
    with pytest.raises(InputError, match="no motor commands|no data rows"):
        read_commands(write(tmp_path, "commands.csv", "t,joint,target\n"))
    assert len(read_commands(tmp_path / "commands.csv", allow_empty=True)) == 0


def test_duplicate_command_names_first_row(tmp_path):
    path = write(tmp_path, "commands.csv", "t,joint,target\n0,j0,1\n1,j0,2\n0,j0,3\n")
    with pytest.raises(InputError) as caught:
        read_commands(path)
    assert caught.value.row == 3
    assert "row 1" in str(caught.value)


def test_missing_file_raises_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError):
        read_tracks(tmp_path / "nope.csv")
