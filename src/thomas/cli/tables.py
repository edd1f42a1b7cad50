"""How the commands print tables: whole, in a terminal of any width and in a pipe.

A rich table squeezed into 80 columns cuts its cells to ``"s…"``; :func:`print_table` never cuts.
In a terminal, cells wrap inside their column (long words fold) to the terminal's width. Anywhere
else (a pipe, a file) the table is printed at its natural width without box lines or colour:
one line per row, columns aligned, every value whole, so ``grep`` and ``awk`` can read it.
"""

from __future__ import annotations

import io

from rich import box
from rich.console import Console
from rich.measure import Measurement
from rich.table import Table

__all__ = ["print_table"]

UNLIMITED_WIDTH = 10**6
"""Width to measure a table's natural size at (columns, characters)."""


def print_table(table: Table, console: Console) -> None:
    """Print ``table`` on ``console`` without cutting any cell (see the module docstring).

    Parameters
    ----------
    table : rich.table.Table
        Changed in place: every column folds instead of cutting and is at least as wide as its
        widest cell (so numbers stay whole; headers wrap), and off a terminal the box is removed.
    console : rich.console.Console
        Where to print; whether it is a terminal decides the layout.
    """
    wide = console.options.update(width=UNLIMITED_WIDTH)
    for column in table.columns:
        column.overflow = "fold"
        cells = [Measurement.get(console, wide, cell).maximum for cell in column.cells]
        column.min_width = max(cells, default=None)
    if console.is_terminal:
        console.print(table)
        return
    for column in table.columns:
        column.no_wrap = True
    table.box = box.SIMPLE_HEAD  # one rule under the header, no vertical lines
    table.title_justify = "left"
    buffer = io.StringIO()
    natural = Measurement.get(console, wide, table).maximum
    Console(file=buffer, width=natural, color_system=None, highlight=False, emoji=False).print(table)
    console.file.write("".join(line.rstrip() + "\n" for line in buffer.getvalue().splitlines()))
