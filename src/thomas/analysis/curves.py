"""Learning-curve tables: the long format ``run, step, <metric>...`` and its strict validation.

A curves table has one row per (run, step) with a string ``run`` id, a numeric ``step`` and one or
more numeric metric columns (``value`` by default). Malformed input -- a missing column, an empty
cell, NaN, a non-numeric value, a repeated (run, step) -- raises :class:`thomas.errors.InputError`
naming the file, the 1-based data row and the column.
"""

from __future__ import annotations

from os import PathLike

import numpy as np
import pandas as pd

from thomas.errors import InputError

__all__ = ["RUN_COLUMN", "STEP_COLUMN", "DEFAULT_METRIC", "MAX_MAGNITUDE", "read_curves",
           "validate_curves"]

RUN_COLUMN = "run"
STEP_COLUMN = "step"
DEFAULT_METRIC = "value"
MAX_MAGNITUDE = 1e300
"""Largest magnitude of a step or a value: differences of two such numbers are still finite."""


def read_curves(path: str | PathLike, *, metric: str = DEFAULT_METRIC) -> pd.DataFrame:
    """Read and validate a curves CSV.

    Parameters
    ----------
    path : str or PathLike
        CSV with a header containing ``run``, ``step`` and ``metric``.
    metric : str
        The metric column to analyse.

    Returns
    -------
    DataFrame
        Columns ``run`` (str), ``step`` (float), ``metric`` (float) plus any other columns as read,
        in file order.

    Raises
    ------
    InputError
        Naming file, row and column of the first problem.
    FileNotFoundError
        If ``path`` does not exist.
    """
    from thomas.io.tables import located_rows, read_csv_text

    frame, text = read_csv_text(path)  # folders, non-UTF-8, empty, ragged rows: InputError
    with located_rows(text):  # rows reported with their file line after blank lines
        return validate_curves(frame, metric=metric, path=path)


def validate_curves(
    frame: pd.DataFrame, *, metric: str = DEFAULT_METRIC, path: str | PathLike | None = None
) -> pd.DataFrame:
    """Check a curves table and convert its columns (see :func:`read_curves`).

    Parameters
    ----------
    frame : DataFrame
        Raw table (columns may hold strings, as read with ``dtype=str``).
    metric : str
        Metric column.
    path : str or PathLike, optional
        Named in error messages.

    Returns
    -------
    DataFrame
        Validated copy, rows in input order (error messages count rows from 1 after the header).
    """
    missing = [c for c in (RUN_COLUMN, STEP_COLUMN, metric) if c not in frame.columns]
    if missing:
        raise InputError(
            f"missing column(s) {', '.join(missing)}; found {', '.join(map(str, frame.columns))}",
            path=path,
            column=missing[0],
        )
    if len(frame) == 0:
        raise InputError("no data rows", path=path)
    out = frame.copy()
    runs = out[RUN_COLUMN].astype(str).str.strip()
    blank = runs.eq("") | out[RUN_COLUMN].isna()
    if blank.any():
        raise InputError("empty run id", path=path, row=int(np.flatnonzero(blank)[0]) + 1,
                         column=RUN_COLUMN)
    out[RUN_COLUMN] = runs
    for column in (STEP_COLUMN, metric):
        out[column] = _numeric_column(out[column], column, path)
    duplicated = out.duplicated([RUN_COLUMN, STEP_COLUMN])
    if duplicated.any():
        row = int(np.flatnonzero(duplicated.to_numpy())[0])
        raise InputError(
            f"run {out[RUN_COLUMN].iloc[row]!r} has step {out[STEP_COLUMN].iloc[row]:g} twice",
            path=path, row=row + 1, column=STEP_COLUMN,
        )
    return out.reset_index(drop=True)


def _numeric_column(column: pd.Series, name: str, path) -> pd.Series:
    raw = column
    if not pd.api.types.is_numeric_dtype(raw.dtype):
        text = raw.astype(str).str.strip()
        empty = text.eq("") | raw.isna()
        if empty.any():
            raise InputError("missing value", path=path, row=int(np.flatnonzero(empty)[0]) + 1,
                             column=name)
        numbers = pd.to_numeric(text, errors="coerce")
        bad = numbers.isna() & ~text.str.lower().isin(["nan", "-nan", "+nan"])
        if bad.any():
            row = int(np.flatnonzero(bad.to_numpy())[0])
            raise InputError(f"not a number: {text.iloc[row]!r}", path=path, row=row + 1,
                             column=name)
    else:
        try:
            numbers = pd.to_numeric(raw)
        except (TypeError, ValueError):
            raise InputError("column is not numeric", path=path, column=name) from None
    values = numbers.to_numpy(dtype=float)
    nonfinite = ~np.isfinite(values)
    if nonfinite.any():
        row = int(np.flatnonzero(nonfinite)[0])
        raise InputError(f"value is {values[row]} (must be finite)", path=path, row=row + 1,
                         column=name)
    huge = np.abs(values) > MAX_MAGNITUDE
    if huge.any():
        row = int(np.flatnonzero(huge)[0])
        raise InputError(f"value is {float(values[row])!r}; at most {MAX_MAGNITUDE:g} in magnitude",
                         path=path, row=row + 1, column=name)
    return pd.Series(values, index=column.index)
