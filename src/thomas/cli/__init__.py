"""The ``thomas`` command line.

Each command is a thin layer over a library function: it parses options, calls the library, and
prints a table (rich) or JSON. Every command checks its options first, then its input files,
before any expensive work; malformed input raises :class:`thomas.errors.InputError`, printed as
one line on stderr with exit code 2, and a missing optional extra exits with code 3 and the
``pip install`` command that fixes it -- never a traceback (:func:`reports_input_errors`).

This module holds the app and the error contract; the commands live in one module per area:
:mod:`thomas.cli.selfdetect` (``selfdetect``, ``babble``), :mod:`thomas.cli.buttons`
(``buttons``, ``buttons-figures``, ``panels``), :mod:`thomas.cli.phase` (``phase detect``,
``phase study``, ``phase control-study``), :mod:`thomas.cli.sweep` (``sweep run``, ``sweep collect``, ``sweep list``) and
:mod:`thomas.cli.demo` (``demo``); the option checks they share are in :mod:`thomas.cli.options`,
and :func:`thomas.cli.tables.print_table` prints their tables whole, in a terminal or a pipe.
"""

from __future__ import annotations

import contextlib
import functools
import sys
import warnings
from typing import Callable

import typer
from rich.console import Console
from rich.text import Text
from typer.core import TyperGroup

try:  # typer vendors click since 0.26; its usage errors are that copy's classes
    from typer._click import exceptions as click_errors
except ImportError:  # pragma: no cover - older typer on the real click
    from click import exceptions as click_errors

from thomas import __version__
from thomas.errors import (
    EXIT_BAD_INPUT,
    EXIT_MISSING_EXTRA,
    InputError,
    MissingExtraError,
    extra_providing,
    one_line,
)

__all__ = ["app", "main", "reports_input_errors"]


class _OneLineErrors(TyperGroup):
    """The app's command group: a usage error -- a value of the wrong type (``--alpha abc``), an
    unknown option, a missing argument -- is one ``error:`` line naming the option and exit 2, as
    an :class:`InputError` is, instead of a usage box."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        try:
            code = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except click_errors.NoArgsIsHelpError:  # a bare group: show its help, as before
            return super().main(args, prog_name, complete_var, standalone_mode=True, **extra)
        except click_errors.UsageError as error:
            _print_error(_usage_line(error))
            sys.exit(EXIT_BAD_INPUT)
        except click_errors.ClickException as error:
            _print_error(error.format_message())
            sys.exit(error.exit_code)
        except typer.Abort:
            err_console.print("Aborted!", markup=False, highlight=False)
            sys.exit(1)
        sys.exit(code if isinstance(code, int) else 0)


def _usage_line(error) -> str:
    """``--alpha: 'abc' is not a valid float (see thomas selfdetect --help)``."""
    param = getattr(error, "param", None)
    if isinstance(error, click_errors.BadParameter) \
            and not isinstance(error, click_errors.MissingParameter) \
            and param is not None:
        name = max(param.opts, key=len) if param.opts else str(param.name)
        text = f"{name if param.param_type_name == 'option' else name.upper()}: {error.message}"
    else:
        text = error.format_message()
    command = error.ctx.command_path if error.ctx is not None else "thomas"
    return f"{text.rstrip('.')} (see {command} --help)"


app = typer.Typer(
    name="thomas",
    cls=_OneLineErrors,
    help="Robots that reduce uncertainty in their own representations: self-detection, "
    "button learning, phase transitions.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

console = Console()
err_console = Console(stderr=True)


def _print_error(message: str) -> None:
    """One line on stderr; the message is plain text (a path like ``T[bold].csv`` is not markup)."""
    message = one_line(message)  # one line, whatever the data
    err_console.print(Text.assemble(("error: ", "bold red"), message), highlight=False, soft_wrap=True)


def _arrow_error(error: BaseException) -> bool:
    arrow = sys.modules.get("pyarrow.lib")
    return arrow is not None and isinstance(error, arrow.ArrowException)


def reports_input_errors(command: Callable) -> Callable:
    """Apply the error contract (README, "Errors and exit codes") to a command.

    :class:`InputError`, a missing or unreadable file, an unwritable output and an unreadable
    Parquet file print one line and exit with :data:`EXIT_BAD_INPUT` (2); a missing optional extra
    prints the ``pip install`` command that fixes it and exits with :data:`EXIT_MISSING_EXTRA` (3).
    Anything else is a bug and keeps its traceback.
    """

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            with _numerical_warnings_in_one_line():
                return command(*args, **kwargs)
        except InputError as error:
            _print_error(str(error))
        except MissingExtraError as error:
            _print_error(str(error))
            raise typer.Exit(EXIT_MISSING_EXTRA) from None
        except ImportError as error:  # e.g. mujoco installed but its shared libraries missing
            extra = extra_providing(error.name)
            if extra is None:
                raise
            _print_error(str(MissingExtraError(extra, f"thomas {command.__name__.replace('_', ' ')}",
                                               error.name)))
            raise typer.Exit(EXIT_MISSING_EXTRA) from None
        except FileNotFoundError as error:
            _print_error(f"no such file: {error.filename}" if error.filename else f"no such file ({error})")
        except OSError as error:  # a directory given as a file, a read-only output, a full disk
            if error.filename is None:
                raise
            _print_error(f"{error.filename}: {error.strerror or error}")
        except UnicodeDecodeError as error:
            _print_error(f"not UTF-8 text ({error.reason} at byte {error.start})")
        except Exception as error:
            if not _arrow_error(error):
                raise
            _print_error(f"not a readable Parquet/Arrow file ({error})")
        raise typer.Exit(EXIT_BAD_INPUT)

    return wrapper


@contextlib.contextmanager
def _numerical_warnings_in_one_line():
    """numpy's RuntimeWarnings (overflow, invalid value) of a command that completes become one
    ``warning:`` line on stderr instead of Python's multi-line warnings; other warnings pass."""
    with warnings.catch_warnings(record=True) as caught:  # the filters in force still apply
        yield
    numerical = [w for w in caught if issubclass(w.category, RuntimeWarning)]
    for w in caught:
        if not issubclass(w.category, RuntimeWarning):
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    if numerical:
        err_console.print(Text.assemble(
            ("warning: ", "bold yellow"),
            one_line(f"{len(numerical)} numerical warning(s) from numpy, first: {numerical[0].message}; "
                     "the input may be at the edge of what the analysis resolves")),
            highlight=False, soft_wrap=True)



def _version_callback(value: bool) -> None:
    if value:
        console.print(f"thomas {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: bool = typer.Option(
        False, "--version", callback=_version_callback, is_eager=True, help="Print the version."
    ),
) -> None:
    """thomas: verify by acting, believe what your own senses confirm."""


# The commands register themselves on ``app`` when their modules are imported, in this order
# (the order of ``thomas --help``).
from thomas.cli import selfdetect, buttons, phase, sweep, demo  # noqa: E402,F401  isort: skip
