"""Listings as text tables, laid out by rich: on a terminal a long cell wraps within its own column at the
terminal's width; written to a file or a pipe each row stays on one line, for grep and scripts."""

import io
import shutil
import sys

from rich.console import Console
from rich.table import Table

from .printed import escaped

UNWRAPPED = 100_000  # columns: wide enough that no row wraps


def table_text(headers, rows, stream=None, indent=0):
    """`rows` (tuples of str) under `headers` (None: no header row), `indent` spaces in, as the text to print
    on `stream` (default standard output); control characters in cells are escaped."""
    stream = stream or sys.stdout
    width = shutil.get_terminal_size().columns if stream.isatty() else UNWRAPPED
    columns = [escaped(h) for h in headers] if headers else [""] * max((len(row) for row in rows), default=0)
    table = Table(*columns, show_header=headers is not None, box=None, pad_edge=False, padding=(0, 2, 0, 0))
    for row in rows:
        table.add_row(*(escaped(cell) for cell in row))  # names from files: no escape sequence reaches a terminal
    buffer = io.StringIO()
    Console(file=buffer, width=width - indent, force_terminal=False, color_system=None, markup=False, emoji=False,
            highlight=False).print(table)  # cells are plain text: "[n]" or ":x:" stay as they are
    return "\n".join((" " * indent + line).rstrip() for line in buffer.getvalue().splitlines())
