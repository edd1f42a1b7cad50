"""Atomic file writing: a file is either absent, its old version, or complete -- never half-written.

Everything thomas writes (CSV, Parquet, JSON, figures, reports, recordings) goes through
:func:`atomic_path`: the writer fills a temporary file in the target's folder (so the final rename
stays on one file system), which is flushed to disk and renamed over the target only when the
writer returned without an exception. A killed process leaves at most a hidden ``.NAME.*.tmp``
file behind, never a truncated ``NAME``.

The writers of each format are here too: :func:`write_text_atomic`, :func:`write_csv_atomic`,
:func:`write_json_atomic`, :func:`write_parquet_atomic` and :func:`save_figure` (the one figure
saver, at :data:`FIGURE_DPI`).
"""

from __future__ import annotations

import os
import tempfile
from contextlib import contextmanager
from os import PathLike
from pathlib import Path
from typing import Any, Callable, Iterator

__all__ = [
    "FIGURE_DPI",
    "METADATA_KEY",
    "TEMPORARY_SUFFIX",
    "atomic_path",
    "save_figure",
    "write_csv_atomic",
    "write_json_atomic",
    "write_parquet_atomic",
    "write_text_atomic",
]

TEMPORARY_SUFFIX = ".tmp"
#: Resolution of every saved raster figure (dots per inch).
FIGURE_DPI = 120
#: Parquet schema-metadata key under which :func:`write_parquet_atomic` stores its JSON metadata.
METADATA_KEY = b"thomas"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_DEFAULT_MODE = 0o666 & ~_umask()
"""The mode ``open()`` would give a new file (0666 less the process umask)."""


@contextmanager
def atomic_path(path: str | PathLike, *, keep_suffix: bool = False) -> Iterator[Path]:
    """Yield a temporary path to write; on success it replaces ``path`` atomically.

    Parameters
    ----------
    path : str or PathLike
        The final file. Its folder is created if needed.
    keep_suffix : bool
        End the temporary name with ``path``'s own suffix (for writers that pick the format from
        it, such as matplotlib's ``savefig``).

    Yields
    ------
    Path
        Where to write. Removed if the block raises.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    suffix = path.suffix if keep_suffix else TEMPORARY_SUFFIX
    prefix = f".{path.name}."
    with _named_as(path, prefix):
        handle, name = tempfile.mkstemp(dir=path.parent, prefix=prefix, suffix=suffix)
    os.close(handle)
    temporary = Path(name)
    os.chmod(temporary, _DEFAULT_MODE)  # mkstemp makes 0600; give the file the usual mode
    try:
        with _named_as(path, prefix):
            yield temporary
            with open(temporary, "rb+") as stream:
                os.fsync(stream.fileno())
            os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


@contextmanager
def _named_as(path: Path, prefix: str) -> Iterator[None]:
    """An OSError about the temporary file is reported for ``path``, the file the user named."""
    try:
        yield
    except OSError as error:
        if error.filename is None or not Path(error.filename).name.startswith(prefix):
            raise
        raise type(error)(error.errno, error.strerror, str(path)) from None


def write_text_atomic(text: str, path: str | PathLike, *, newline: str | None = None) -> Path:
    """Write ``text`` to ``path`` atomically (UTF-8) and return the path."""
    path = Path(path)
    with atomic_path(path) as temporary:
        with open(temporary, "w", encoding="utf-8", newline=newline) as stream:
            stream.write(text)
    return path


def write_csv_atomic(frame, path: str | PathLike, **to_csv: Any) -> Path:
    """Write a DataFrame as CSV (no index; ``to_csv`` options passed on) atomically; return the path."""
    return write_text_atomic(frame.to_csv(index=False, **to_csv), path, newline="")


def write_json_atomic(document, path: str | PathLike, *, default: Callable[[Any], Any] | None = None) -> Path:
    """Write a JSON document atomically (indented, sorted keys, trailing newline); return the path.

    ``default`` converts objects :mod:`json` cannot (e.g. ``float`` for NumPy scalars).
    """
    import json

    return write_text_atomic(json.dumps(document, indent=2, sort_keys=True, default=default) + "\n", path)


def write_parquet_atomic(frame, path: str | PathLike, metadata: dict | None = None) -> Path:
    """Write a DataFrame to Parquet atomically, optionally with JSON metadata under :data:`METADATA_KEY`.

    Parameters
    ----------
    frame : DataFrame
    path : str or PathLike
    metadata : dict, optional
        Stored as JSON in the schema metadata.

    Returns
    -------
    Path
    """
    import json

    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(path)
    table = pa.Table.from_pandas(frame, preserve_index=False)
    if metadata is not None:
        merged = dict(table.schema.metadata or {})
        merged[METADATA_KEY] = json.dumps(metadata, sort_keys=True).encode()
        table = table.replace_schema_metadata(merged)
    with atomic_path(path) as temporary:
        pq.write_table(table, temporary)
    return path


def save_figure(figure, path: str | PathLike, *, dpi: float = FIGURE_DPI) -> Path:
    """Write a matplotlib figure atomically (format from the suffix, ``dpi`` dots per inch), close
    it and return the path."""
    import matplotlib.pyplot as plt

    path = Path(path)
    try:
        with atomic_path(path, keep_suffix=True) as temporary:
            figure.savefig(temporary, dpi=dpi)
    finally:
        plt.close(figure)
    return path
