"""Listings as text tables, laid out by rich: on a terminal a long cell wraps within its own column at the
terminal's width; written to a file or a pipe each row stays on one line, for grep and scripts."""

import io
import shutil
import sys

from rich.console import Console
from rich.table import Table

UNWRAPPED = 100_000  # columns: wide enough that no row wraps


def table_text(headers, rows, stream=None):
    """`rows` (tuples of str) under `headers`, as the text to print on `stream` (default standard output)."""
    stream = stream or sys.stdout
    width = shutil.get_terminal_size().columns if stream.isatty() else UNWRAPPED
    table = Table(*headers, box=None, pad_edge=False, padding=(0, 2, 0, 0))
    for row in rows:
        table.add_row(*row)
    buffer = io.StringIO()
    Console(file=buffer, width=width, force_terminal=False, color_system=None).print(table)
    return "\n".join(line.rstrip() for line in buffer.getvalue().splitlines())
