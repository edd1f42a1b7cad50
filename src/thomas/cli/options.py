"""The options every command shares, declared once, and the checks shared by the commands.

Option types: :func:`out_folder` and :func:`out_file` (``--out``/``-o``), :func:`seed_option`
(``--seed``, default 0), :func:`alpha_option` (``--alpha``, default 0.05), :func:`json_option`
(``--json``). Each gives the flag names, default and help shape once; the command says what the
option is for. The checks run first in every command, before any file is read or work is done,
and raise :class:`thomas.errors.InputError` naming the option. :func:`registered_spelling` lets a
choice from a registry be typed with ``-`` or ``_`` (``gap_permutation``, ``uncertainty-reduction``).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import typer

from thomas.errors import InputError
from thomas.params import Real, Seed, check

STRATEGY_HELP = ("Exploration strategy, snake_case as registered in thomas.exploration (random, "
                 "epsilon_greedy, ...); - is read as _.")
"""Help of ``--strategy`` (the registry is not imported to show it: it loads the learners)."""
DEFAULT_ALPHA = 0.05
"""Default ``--alpha`` of every command that tests."""


def out_folder(default: Any = ..., *, holds: str) -> Any:
    """``--out``/``-o <folder>``: the folder a command writes ``holds`` into (required unless
    ``default`` is given); check it with :func:`_check_output_folder`."""
    return typer.Option(default, "--out", "-o", metavar="<folder>", help=f"Folder for {holds}.")


def out_file(default: Any = ..., *, holds: str) -> Any:
    """``--out``/``-o <file>``: the one file a command writes ``holds`` into (required unless
    ``default`` is given); check it with :func:`_check_output_file`."""
    return typer.Option(default, "--out", "-o", metavar="<file>", help=f"File for {holds}.")


def seed_option(seeds: str) -> Any:
    """``--seed`` (default 0): the random seed of the command's ``seeds``; check it with
    :func:`_check_seed`."""
    return typer.Option(0, "--seed", help=f"Random seed of {seeds}.")


def alpha_option(levels: str) -> Any:
    """``--alpha`` (default :data:`DEFAULT_ALPHA`): an error level in (0, 1); ``levels`` (a sentence)
    says which error rate it bounds. Check it with ``check("--alpha", alpha, LEVEL)``."""
    return typer.Option(DEFAULT_ALPHA, "--alpha", help=f"Error level in (0, 1). {levels}")


def json_option(prints: str = "the result as JSON instead of a table") -> Any:
    """``--json``: print ``prints`` on stdout, machine-readable (no progress bars)."""
    return typer.Option(False, "--json", help=f"Print {prints}.")


def _spelling(name: str) -> str:
    return name.replace("-", "_")


def registered_spelling(value: str, names: Iterable[str]) -> str:
    """The registered name ``value`` spells with ``-`` and ``_`` taken as the same character
    (``gap_permutation`` -> ``gap-permutation``); ``value`` itself when it spells none, for the
    choice check to refuse."""
    names = tuple(names)
    if value in names:
        return value
    matches = [name for name in names if _spelling(name) == _spelling(value)]
    return matches[0] if len(matches) == 1 else value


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
