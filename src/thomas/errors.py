"""The error contract: bad input is an :class:`InputError`, a missing extra a :class:`MissingExtraError`.

The CLI (``thomas.cli``) turns an :class:`InputError` into one line on stderr naming the file or
option, row and column, with exit code :data:`EXIT_BAD_INPUT` (2); a :class:`MissingExtraError`
into one line with the ``pip install`` command that fixes it and exit code
:data:`EXIT_MISSING_EXTRA` (3). Library callers get ordinary ``ValueError`` / ``ImportError``
subclasses they can catch. The contract is written out in the README ("Errors and exit codes").
"""

from __future__ import annotations

import importlib
from os import PathLike

__all__ = [
    "EXIT_BAD_INPUT",
    "EXIT_MISSING_EXTRA",
    "EXTRAS",
    "InputError",
    "MissingExtraError",
    "extra_providing",
    "one_line",
    "require_extra",
]

EXIT_BAD_INPUT = 2
"""Process exit status for malformed input (files, options), as in ``argparse`` and ``typer``."""

EXIT_MISSING_EXTRA = 3
"""Process exit status when a command needs an optional extra that is not installed."""

EXTRAS: dict[str, tuple[str, ...]] = {
    "sim": ("mujoco", "gymnasium"),
    "io": ("mcap", "rosbags"),
    "video": ("imageio", "imageio_ffmpeg"),
    "ray": ("ray",),
}
"""Optional extras of ``pyproject.toml`` and the top-level modules each one provides."""


_LINE_BREAKS = "\n\r\v\f\x1c\x1d\x1e\x85\u2028\u2029"
_ONE_LINE = str.maketrans(
    {"\n": "\\n", "\r": "\\r", "\t": "\\t", "\x00": "\\0"}
    | {c: c.encode("unicode_escape").decode("ascii") for c in _LINE_BREAKS if c not in "\n\r"}
)
"""Control characters from data (a quoted newline in a header) shown escaped: one line always.
Covers every character :meth:`str.splitlines` breaks on."""


def one_line(text: str) -> str:
    """``text`` with every line-breaking character escaped (``"a\\nb"`` for ``"a\nb"``)."""
    return text.translate(_ONE_LINE)


class InputError(ValueError):
    """Malformed input: says what was wrong and where.

    Parameters
    ----------
    message : str
        What is wrong, in words a user can act on.
    path : str or PathLike, optional
        The file the problem is in.
    row : int, optional
        1-based data row (the header is row 0), as a spreadsheet user counts.
    column : str, optional
        The column name.
    line : int, optional
        1-based line of the file where that row starts, when it differs from ``row + 1``
        (blank lines, quoted newlines); shown beside the row.
    option : str, optional
        The command-line option or parameter at fault (``"--cap"``, ``"bic_margin"``).
    """

    def __init__(
        self,
        message: str,
        *,
        path: str | PathLike | None = None,
        row: int | None = None,
        column: str | None = None,
        line: int | None = None,
        option: str | None = None,
    ) -> None:
        self.message = message
        self.path = None if path is None else str(path)
        self.row = row
        self.column = column
        self.line = line
        self.option = option
        super().__init__(self._render())

    def located(self, *, path=None, line: int | None = None) -> "InputError":
        """A copy with the file and/or the line filled in (keeps what is already known)."""
        return InputError(
            self.message,
            path=self.path if self.path is not None else path,
            row=self.row,
            column=self.column,
            line=self.line if self.line is not None else line,
            option=self.option,
        )

    def _render(self) -> str:
        where = []
        if self.option is not None:
            where.append(self.option)
        if self.path is not None:
            where.append(self.path)
        if self.row is not None:
            shown = f"row {self.row}"
            if self.line is not None and self.line != self.row + 1:
                shown += f" (line {self.line})"
            where.append(shown)
        elif self.line is not None:
            where.append(f"line {self.line}")
        if self.column is not None:
            where.append(f"column {self.column!r}")
        text = f"{', '.join(where)}: {self.message}" if where else self.message
        return text.translate(_ONE_LINE)


class MissingExtraError(ImportError):
    """An optional extra (``sim``, ``io``, ``ray``) is needed but not installed.

    Parameters
    ----------
    extra : str
        Key of :data:`EXTRAS`.
    what : str
        What needs it, e.g. ``"thomas buttons"`` or ``"reading MCAP files"``.
    module : str
        The module that failed to import.
    """

    def __init__(self, extra: str, what: str, module: str) -> None:
        self.extra = extra
        self.what = what
        self.pip_command = f"pip install 'thomas[{extra}]'"
        super().__init__(
            f"{what} needs the '{extra}' extra ({module} is not installed); install it with: "
            f"{self.pip_command}",
            name=module,
        )


def extra_providing(module: str | None) -> str | None:
    """The extra whose modules include ``module``'s top-level package, or None."""
    if not module:
        return None
    top = module.split(".")[0]
    for extra, modules in EXTRAS.items():
        if top in modules:
            return extra
    return None


def require_extra(extra: str, what: str) -> None:
    """Import every module of ``extra``; raise :class:`MissingExtraError` if one is missing.

    Parameters
    ----------
    extra : str
        Key of :data:`EXTRAS`.
    what : str
        Named in the message (``"thomas babble"``).
    """
    for module in EXTRAS[extra]:
        try:
            importlib.import_module(module)
        except ImportError:
            raise MissingExtraError(extra, what, module) from None
