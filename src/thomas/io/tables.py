"""Strict readers for the self-detection CSV formats (``commands.csv`` and ``tracks.csv``).

Formats (this docstring is their definition):

``commands.csv``
    ``t,joint,target`` -- one row per motor command; ``t`` in seconds (>= 0), ``joint`` a name or
    index (kept as a string), ``target`` a finite number (the commanded joint position).
``tracks.csv``
    ``t,feature,x,y`` -- one row per detection; ``t`` in seconds (>= 0), ``feature`` a name (kept as
    a string), ``x`` and ``y`` finite numbers in pixels. A frame where a feature is not seen has no
    row for it. Rows may come in any order.

Every problem is an :class:`thomas.errors.InputError` naming the file, the 1-based data row (the
header is row 0) and the column: a missing column, an empty cell, ``NaN``/``inf``, a non-numeric
value, a negative time, a duplicated key (``(t, joint)`` for commands, ``(t, feature)`` for
tracks), an empty file, or a table with no data rows.
"""

from __future__ import annotations

import contextlib
import csv
import io
import re
from os import PathLike
from pathlib import Path

import numpy as np
import pandas as pd

from thomas.errors import InputError

__all__ = [
    "COMMAND_COLUMNS",
    "TRACK_COLUMNS",
    "located_rows",
    "read_commands",
    "read_csv_text",
    "read_tracks",
    "row_lines",
    "validate_command_times",
    "validate_commands",
    "validate_tracks",
]

COMMAND_COLUMNS: tuple[str, ...] = ("t", "joint", "target")
"""Columns of ``commands.csv``, in order."""

TRACK_COLUMNS: tuple[str, ...] = ("t", "feature", "x", "y")
"""Columns of ``tracks.csv``, in order."""

_COMMAND_NUMERIC = ("t", "target")
_COMMAND_LABELS = ("joint",)
_COMMAND_KEY = ("t", "joint")
_TRACK_NUMERIC = ("t", "x", "y")
_TRACK_LABELS = ("feature",)
_TRACK_KEY = ("t", "feature")


def read_commands(path: str | PathLike, *, allow_empty: bool = False) -> pd.DataFrame:
    """Read and validate a ``commands.csv`` file.

    Parameters
    ----------
    path : str or PathLike
        The CSV file.
    allow_empty : bool, default False
        Accept a header-only file (zero commands). Self-detection needs commands, so the default
        is to refuse it.

    Returns
    -------
    pandas.DataFrame
        Columns ``t`` (float64, seconds), ``joint`` (str), ``target`` (float64), sorted by ``t``
        (stable), with a fresh index.

    Raises
    ------
    InputError
        On any malformed content (names file, row, column).
    FileNotFoundError
        If the file does not exist.
    """
    frame, text = read_csv_text(path)
    with located_rows(text):
        return validate_commands(frame, path=path, allow_empty=allow_empty)


def read_tracks(path: str | PathLike, *, allow_empty: bool = False) -> pd.DataFrame:
    """Read and validate a ``tracks.csv`` file.

    Parameters
    ----------
    path : str or PathLike
        The CSV file.
    allow_empty : bool, default False
        Accept a header-only file (zero detections).

    Returns
    -------
    pandas.DataFrame
        Columns ``t`` (float64, seconds), ``feature`` (str), ``x``, ``y`` (float64, pixels), sorted
        by ``(t, feature)``, with a fresh index.

    Raises
    ------
    InputError
        On any malformed content (names file, row, column).
    FileNotFoundError
        If the file does not exist.
    """
    frame, text = read_csv_text(path)
    with located_rows(text):
        return validate_tracks(frame, path=path, allow_empty=allow_empty)


def validate_commands(
    frame: pd.DataFrame, *, path: str | PathLike | None = None, allow_empty: bool = False
) -> pd.DataFrame:
    """Validate a commands table (from CSV text or another reader) and convert its types.

    Parameters
    ----------
    frame : pandas.DataFrame
        Must hold the columns ``t, joint, target`` (extra columns are dropped). Values may be
        strings (as read from CSV) or numbers. Row ``i`` of ``frame`` is reported as data row
        ``i + 1``.
    path : str or PathLike, optional
        Named in error messages.
    allow_empty : bool, default False
        Accept zero rows.

    Returns
    -------
    pandas.DataFrame
        See :func:`read_commands`.
    """
    table = _validate(
        frame,
        path=path,
        columns=COMMAND_COLUMNS,
        numeric=_COMMAND_NUMERIC,
        labels=_COMMAND_LABELS,
        key=_COMMAND_KEY,
        what="motor commands",
        allow_empty=allow_empty,
    )
    return table.sort_values("t", kind="stable").reset_index(drop=True)


def validate_command_times(frame: pd.DataFrame, *, path: str | PathLike | None = None) -> np.ndarray:
    """The ``t`` column of a commands table, checked as :func:`validate_commands` checks it.

    For commands given as times alone (a table with a ``t`` column and no ``joint``); rows may
    repeat a time (one row per joint of a command).

    Parameters
    ----------
    frame : pandas.DataFrame
        Must hold the column ``t`` (seconds); zero rows are accepted.
    path : str or PathLike, optional
        Named in error messages.

    Returns
    -------
    ndarray, shape (R,)
        The times, seconds, in the table's order.
    """
    present = [str(c).strip() for c in frame.columns]
    if "t" not in present:
        raise InputError(f"missing column 't' (found {','.join(present) or 'nothing'})", path=path, row=0)
    times = _numeric_column(frame.iloc[:, present.index("t")], column="t", path=path)
    negative = np.flatnonzero(times < 0)
    if negative.size:
        row = int(negative[0])
        raise InputError(
            f"negative time {_shown(times[row])} s (times must be >= 0)", path=path, row=row + 1, column="t"
        )
    return times


def validate_tracks(
    frame: pd.DataFrame, *, path: str | PathLike | None = None, allow_empty: bool = False
) -> pd.DataFrame:
    """Validate a tracks table (from CSV text or another reader) and convert its types.

    Parameters
    ----------
    frame : pandas.DataFrame
        Must hold the columns ``t, feature, x, y`` (extra columns are dropped).
    path : str or PathLike, optional
        Named in error messages.
    allow_empty : bool, default False
        Accept zero rows.

    Returns
    -------
    pandas.DataFrame
        See :func:`read_tracks`.
    """
    table = _validate(
        frame,
        path=path,
        columns=TRACK_COLUMNS,
        numeric=_TRACK_NUMERIC,
        labels=_TRACK_LABELS,
        key=_TRACK_KEY,
        what="track detections",
        allow_empty=allow_empty,
    )
    return table.sort_values(["t", "feature"], kind="stable").reset_index(drop=True)


def read_csv_text(path: str | PathLike) -> tuple[pd.DataFrame, str]:
    """Read a CSV file with every cell as a string, so that validation sees the raw text.

    Parameters
    ----------
    path : str or PathLike

    Returns
    -------
    frame : pandas.DataFrame
        One string column per header field; blank lines are skipped.
    text : str
        The decoded file (for :func:`located_rows`).

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    InputError
        A folder, unreadable, not UTF-8, empty, or rows of the wrong width (names the row).
    """
    file = Path(path)
    if not file.exists():
        raise FileNotFoundError(2, "No such file", str(file))
    if file.is_dir():
        raise InputError("is a directory, expected a CSV file", path=file)
    try:
        raw = file.read_bytes()
    except OSError as error:
        raise InputError(f"cannot read ({error.strerror or error})", path=file) from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        raise InputError(f"not UTF-8 text ({error.reason} at byte {error.start})", path=file) from None
    if "\x00" in text:
        raise InputError(f"binary data (NUL byte at character {text.index(chr(0))}), not CSV text",
                         path=file)
    if not text.strip():
        raise InputError("empty file (expected a header line)", path=file)
    try:
        frame = pd.read_csv(
            io.StringIO(text),
            dtype=str,
            keep_default_na=False,
            na_filter=False,
            skipinitialspace=True,
        )
    except pd.errors.ParserError as error:
        message = str(error).strip()
        match = re.search(r"Expected (\d+) fields in line (\d+), saw (\d+)", message)
        if match:
            expected, line, seen = (int(g) for g in match.groups())
            try:
                starts = row_lines(text)
            except csv.Error:
                starts = []
            row = starts.index(line) + 1 if line in starts else line - 1
            raise InputError(
                f"row has {seen} fields, the header has {expected}", path=file, row=row, line=line
            ) from None
        raise InputError(f"not a well-formed CSV table ({message})", path=file) from None
    except pd.errors.EmptyDataError:
        raise InputError("empty file (expected a header line)", path=file) from None
    return frame, text


def row_lines(text: str) -> list[int]:
    """The 1-based file line where each data row of a CSV text starts (header excluded).

    Blank lines are skipped and a quoted field may span lines, as :func:`read_csv_text` parses.
    """
    reader = csv.reader(io.StringIO(text), skipinitialspace=True)
    starts = []
    previous_end = 0
    for record in reader:
        start, previous_end = previous_end + 1, reader.line_num
        if any(field.strip() for field in record):
            starts.append(start)
    return starts[1:]


@contextlib.contextmanager
def located_rows(text: str):
    """Re-raise an :class:`InputError` about data row ``r`` with the file line it starts on."""
    try:
        yield
    except InputError as error:
        if error.row is None or error.row < 1 or error.line is not None:
            raise
        try:
            lines = row_lines(text)
        except csv.Error:
            raise error from None
        if error.row > len(lines):
            raise
        raise error.located(line=lines[error.row - 1]) from None


def _validate(
    frame: pd.DataFrame,
    *,
    path: str | PathLike | None,
    columns: tuple[str, ...],
    numeric: tuple[str, ...],
    labels: tuple[str, ...],
    key: tuple[str, ...],
    what: str,
    allow_empty: bool,
) -> pd.DataFrame:
    present = [str(c).strip() for c in frame.columns]
    frame = frame.copy()
    frame.columns = present
    missing = [c for c in columns if c not in present]
    if missing:
        raise InputError(
            f"missing column(s) {', '.join(repr(c) for c in missing)}; expected header "
            f"{','.join(columns)} (found {','.join(present) or 'nothing'})",
            path=path,
            row=0,
        )
    if len(frame) == 0:
        if allow_empty:
            return _empty(columns, numeric)
        raise InputError(f"no data rows: the file holds no {what}", path=path)

    out: dict[str, np.ndarray] = {}
    for column in columns:
        values = frame[column]
        if column in numeric:
            out[column] = _numeric_column(values, column=column, path=path)
        else:
            out[column] = _label_column(values, column=column, path=path)

    times = out["t"]
    negative = np.flatnonzero(times < 0)
    if negative.size:
        row = int(negative[0])
        raise InputError(
            f"negative time {_shown(times[row])} s (times must be >= 0)", path=path, row=row + 1, column="t"
        )

    table = pd.DataFrame({c: out[c] for c in columns})
    duplicated = table.duplicated(subset=list(key), keep="first").to_numpy()
    if duplicated.any():
        row = int(np.flatnonzero(duplicated)[0])
        first = int(
            np.flatnonzero(
                np.logical_and.reduce([table[k].to_numpy() == table[k].iloc[row] for k in key])
            )[0]
        )
        shown = ", ".join(f"{k}={_shown(table[k].iloc[row])}" for k in key)
        raise InputError(
            f"duplicate row: ({shown}) already given in row {first + 1}", path=path, row=row + 1
        )
    return table


def _shown(value) -> str:
    """A cell as a user wrote it: ``0.266667``, ``'left hand'`` (not ``np.float64(0.266667)``)."""
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    return repr(str(value))


def _numeric_column(values: pd.Series, *, column: str, path: str | PathLike | None) -> np.ndarray:
    if values.dtype.kind in "fiu":
        parsed = values.to_numpy(dtype=np.float64)
        text = np.array([str(v) for v in parsed], dtype=object) if not np.isfinite(parsed).all() else None
    else:
        _refuse_nulls_and_containers(values, column=column, path=path)
        text = _cells_as_text(values)
        parsed = pd.to_numeric(pd.Series(text), errors="coerce").to_numpy(dtype=np.float64,
                                                                           copy=True)
        booleans = np.flatnonzero([isinstance(v, (bool, np.bool_)) for v in values])
        if booleans.size:
            parsed[booleans] = np.nan
    bad = np.flatnonzero(~np.isfinite(parsed))
    if bad.size:
        row = int(bad[0])
        cell = text[row]
        if cell == "":
            reason = "empty cell (missing value)"
        elif np.isnan(parsed[row]) and cell.lower() not in {"nan", "-nan", "+nan"}:
            reason = f"not a number: {cell!r}"
        else:
            reason = f"value must be finite, got {cell!r}"
        raise InputError(reason, path=path, row=row + 1, column=column)
    return parsed


def _cells_as_text(values: pd.Series) -> np.ndarray:
    """Every cell as stripped text (object array); non-strings (numbers from JSON) via ``str``."""
    if pd.api.types.infer_dtype(values, skipna=False) == "string":  # CSV text: vectorised
        return values.str.strip().to_numpy(dtype=object)
    return np.array([(v if isinstance(v, str) else str(v)).strip() for v in values], dtype=object)


def _refuse_nulls_and_containers(values: pd.Series, *, column: str, path) -> None:
    """Cells from JSON-like sources (MCAP, bags) may be null, lists or objects: name the first."""
    if values.dtype != object:
        return
    for row, value in enumerate(values):
        if value is None:
            raise InputError("empty cell (missing value: null)", path=path, row=row + 1,
                             column=column)
        if isinstance(value, (list, tuple, dict, set, np.ndarray, bytes)):
            raise InputError(f"expected a single value, got {type(value).__name__} "
                             f"{str(value)[:40]}", path=path, row=row + 1, column=column)


def _label_column(values: pd.Series, *, column: str, path: str | PathLike | None) -> np.ndarray:
    _refuse_nulls_and_containers(values, column=column, path=path)
    missing = values.isna().to_numpy()
    if missing.any():  # NaN where a name belongs (a numeric source, or JSON NaN)
        raise InputError("empty cell (missing value)", path=path,
                         row=int(np.flatnonzero(missing)[0]) + 1, column=column)
    text = _cells_as_text(values)
    empty = np.flatnonzero(text == "")
    if empty.size:
        raise InputError("empty cell (missing value)", path=path, row=int(empty[0]) + 1, column=column)
    return text


def _empty(columns: tuple[str, ...], numeric: tuple[str, ...]) -> pd.DataFrame:
    return pd.DataFrame(
        {c: pd.Series([], dtype=np.float64 if c in numeric else object) for c in columns}
    )
