"""Run records: one experiment run's results, config, seed and package version in one Parquet file.

A record is a Parquet table whose schema metadata (key ``b"thomas"``) holds a JSON object
``{"experiment", "config", "config_id", "seed", "version", "python", "elapsed_s"}``. It is
written atomically -- to a temporary file in the destination folder, flushed and ``fsync``-ed,
then renamed over the destination -- so a reader (or a resumed sweep) sees either the complete
record or none: a run killed while writing leaves only a hidden ``.*.tmp`` file, which
:func:`remove_partial_files` deletes.
"""

from __future__ import annotations

import hashlib
import json
import platform
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from thomas import __version__
from thomas.errors import InputError
from thomas.io.atomic import METADATA_KEY, TEMPORARY_SUFFIX, write_parquet_atomic

__all__ = [
    "METADATA_KEY",
    "RunRecord",
    "config_id",
    "write_record",
    "read_record",
    "read_record_metadata",
    "remove_partial_files",
]

CONFIG_ID_LENGTH = 10
"""Hex digits of the SHA-256 of the canonical config JSON used as its id."""


def config_id(config: dict) -> str:
    """Stable short id of a configuration (SHA-256 of its canonical JSON, sorted keys).

    Raises
    ------
    TypeError
        If the config is not JSON-serialisable.
    """
    canonical = json.dumps(config, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(canonical.encode()).hexdigest()[:CONFIG_ID_LENGTH]


@dataclass(frozen=True)
class RunRecord:
    """Metadata of one run.

    Attributes
    ----------
    experiment : str
    config : dict
    seed : int
    version : str
        ``thomas`` version that produced it.
    elapsed_s : float
        Wall-clock seconds the experiment took.
    """

    experiment: str
    config: dict
    seed: int
    version: str = __version__
    elapsed_s: float = 0.0

    @property
    def config_id(self) -> str:
        """:func:`config_id` of the config."""
        return config_id(self.config)

    def as_dict(self) -> dict:
        """JSON-ready ``dict`` including ``config_id`` and the Python version."""
        return {"experiment": self.experiment, "config": self.config, "config_id": self.config_id,
                "seed": self.seed, "version": self.version, "python": platform.python_version(),
                "elapsed_s": self.elapsed_s}


def write_record(frame: pd.DataFrame, record: RunRecord, path: str | PathLike) -> Path:
    """Write one run's results with its :class:`RunRecord` metadata, atomically."""
    if not isinstance(frame, pd.DataFrame):
        raise TypeError(f"an experiment must return a pandas DataFrame, got {type(frame).__name__}")
    return write_parquet_atomic(frame, path, record.as_dict())


def read_record(path: str | PathLike) -> tuple[pd.DataFrame, dict]:
    """Read a record: ``(results, metadata)``.

    Raises
    ------
    InputError
        If the file is empty, truncated, not Parquet, or has no ``thomas`` metadata (names the
        file).
    FileNotFoundError
        If it does not exist.
    """
    path = Path(path)
    table = _open_record(path, pq.read_table)
    return table.to_pandas(), _metadata(table.schema, path)


def read_record_metadata(path: str | PathLike) -> dict:
    """A record's metadata from its Parquet footer alone (cheap: the results are not read).

    Raises
    ------
    InputError
        As :func:`read_record`.
    """
    path = Path(path)
    return _metadata(_open_record(path, pq.read_schema), path)


def _open_record(path: Path, read):
    """``read(path)`` (the whole table or its schema); a damaged file is an :class:`InputError`
    naming it, a missing one stays :class:`FileNotFoundError`."""
    try:
        return read(path)
    except FileNotFoundError:
        raise
    except (OSError, pa.ArrowException) as error:
        raise InputError(f"not a readable run record ({error})", path=path) from None


def _metadata(schema: pa.Schema, path: Path) -> dict:
    raw = (schema.metadata or {}).get(METADATA_KEY)
    if raw is None:
        raise InputError(f"not a thomas run record (no {METADATA_KEY!r} metadata)", path=path)
    try:
        metadata = json.loads(raw)
    except ValueError as error:
        raise InputError(f"run record metadata is not JSON ({error})", path=path) from None
    if not isinstance(metadata, dict):
        raise InputError("run record metadata is not a JSON object", path=path)
    return metadata


def remove_partial_files(folder: str | PathLike) -> int:
    """Delete temporary files a killed writer left under ``folder``; returns how many."""
    removed = 0
    for leftover in Path(folder).rglob(f".*{TEMPORARY_SUFFIX}"):
        leftover.unlink(missing_ok=True)
        removed += 1
    return removed
