"""Collecting a sweep: every recorded run, in spec order, as one table."""

from __future__ import annotations

import json
from os import PathLike
from pathlib import Path

import numpy as np
import pandas as pd

from thomas.errors import InputError
from thomas.experiments.records import read_record
from thomas.experiments.sweep.spec import SPEC_FILE, SweepSpec


def _config_value(value):
    return value if isinstance(value, str | int | float | bool) or value is None else json.dumps(
        value, sort_keys=True)


def collect_results(out: str | PathLike, *, missing_ok: bool = True,
                    unreadable: list | None = None) -> pd.DataFrame:
    """All recorded runs of a sweep, in spec order (config, then seed), as one table.

    Columns: ``config_id``, ``config_index``, ``seed``, ``config.<key>`` for every config key
    (non-scalar values as JSON), then the experiment's own columns.

    Parameters
    ----------
    out : path
        Sweep folder.
    missing_ok : bool
        Skip runs without a record (else raise ``FileNotFoundError``).
    unreadable : list, optional
        If given, records that cannot be read are skipped and their :class:`InputError` appended
        here (a resumed sweep runs them again); otherwise the first one raises.

    Raises
    ------
    InputError
        Not a sweep folder, an unreadable ``sweep.json``, or (without ``unreadable``) an
        unreadable record.
    """
    out = Path(out)
    if not (out / SPEC_FILE).is_file():
        raise InputError(f"not a sweep folder (no {SPEC_FILE})", path=out)
    spec = SweepSpec.read(out / SPEC_FILE)
    keys = sorted({k for c in spec.configs for k in c})
    frames = []
    for task in spec.tasks():
        path = task.record_path(out)
        if not path.exists():
            if missing_ok:
                continue
            raise FileNotFoundError(path)
        try:
            frame, _ = read_record(path)
        except InputError as error:
            if unreadable is None:
                raise
            unreadable.append(error)
            continue
        header = {"config_id": task.config_id, "config_index": task.config_index,
                  "seed": task.seed}
        header.update({f"config.{k}": _config_value(task.config.get(k)) for k in keys})
        frames.append(frame.assign(**header)[[*header, *frame.columns]])
    if not frames:
        return pd.DataFrame(columns=["config_id", "config_index", "seed"])
    table = pd.concat(frames, ignore_index=True)
    for key in keys:  # one type per column, as Parquet needs: text where configs mix text and numbers
        column = table[f"config.{key}"]
        kinds = {type(v) for v in column if v is not None and not (isinstance(v, float) and np.isnan(v))}
        if str in kinds and len(kinds) > 1:
            table[f"config.{key}"] = [v if v is None or isinstance(v, str) else json.dumps(v) for v in column]
    return table
