"""Option checks shared by the commands: they run first in every command, before any file is
read or work is done, and raise :class:`thomas.errors.InputError` naming the option."""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

from thomas.errors import InputError
from thomas.params import Real, Seed, check

def _check_number(option: str, value: float | None, *, above: float | None = None,
                  at_least: float | None = None, below: float | None = None,
                  at_most: float | None = None) -> None:
    """Raise :class:`InputError` unless ``value`` is finite and inside the given bounds
    (:class:`thomas.params.Real`; ``None`` is not checked)."""
    if value is None:
        return
    low = above if above is not None else at_least
    high = below if below is not None else at_most
    closed = {(True, True): "both", (True, False): "left", (False, True): "right",
              (False, False): "neither"}[(above is None, below is None)]
    check(option, value, Real(low, high, closed=closed))


def _check_seed(option: str, value: int) -> None:
    """A seed option: an integer in ``[0, MAX_SEED]`` (seeds are stored as 64-bit integers)."""
    check(option, value, Seed())


def _check_output_file(option: str, path: str | None, *, figure: bool = False) -> None:
    """An output file: not a folder, in a folder that exists or can be created, writable."""
    if path is None:
        return
    target = Path(path)
    if target.is_dir():
        raise InputError("is a folder; give a file name", option=option, path=target)
    _check_creatable(option, target.parent)
    if target.exists() and not os.access(target, os.W_OK):
        raise InputError("exists and is read-only", option=option, path=target)
    if figure:
        from matplotlib.figure import Figure

        formats = Figure().canvas.get_supported_filetypes()
        suffix = target.suffix.lower().lstrip(".")
        if suffix not in formats:
            raise InputError(f"unknown image format {target.suffix or '(no suffix)'!r}; use one of "
                             f"{', '.join('.' + f for f in sorted(formats))}", option=option, path=target)


def _check_output_folder(option: str, path: str) -> None:
    """An output folder: not an existing file, creatable and writable."""
    target = Path(path)
    if target.exists() and not target.is_dir():
        raise InputError("exists and is not a folder", option=option, path=target)
    _check_creatable(option, target)


PSEUDO_FILESYSTEMS = (Path("/proc"), Path("/sys"))
"""Kernel interfaces, not storage: nothing can be created under them (even as root, whom
``os.access`` lets through)."""


def _check_creatable(option: str, folder: Path) -> None:
    existing = folder.absolute()
    resolved = folder.resolve()
    for root in PSEUDO_FILESYSTEMS:
        if resolved == root or root in resolved.parents:
            raise InputError(f"is under {root}, a kernel interface where no output can be written",
                             option=option, path=folder)
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise InputError(f"{existing} is a file, not a folder", option=option, path=folder)
    if not os.access(existing, os.W_OK | os.X_OK):
        raise InputError(f"cannot write in {existing} (permission denied)", option=option,
                         path=folder)


@contextlib.contextmanager
def _output_folder(path: str | Path):
    """Create ``path`` for a command's outputs; if the command fails, remove it again when this
    call created it and nothing was finished in it (no empty output folders are left behind)."""
    folder = Path(path)
    created = not folder.exists()
    folder.mkdir(parents=True, exist_ok=True)
    try:
        yield folder
    except BaseException:
        if created and folder.is_dir() and not any(folder.iterdir()):
            folder.rmdir()
        raise
