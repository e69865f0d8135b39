"""Terminal output of the ``atqc`` command line: consoles, tables, JSON, CSV, one-line
errors and warnings.

stdout carries the result only (a table, JSON or CSV); messages, notes, warnings and progress
go to stderr. On a terminal the width is the terminal's (or ``COLUMNS``); piped, nothing is
wrapped or folded unless ``COLUMNS`` is set.
"""

from __future__ import annotations

import csv
import json
import math
import os
import sys
from collections.abc import Callable, Sequence
from functools import wraps
from typing import Any, TypeVar

import typer
from rich.console import Console
from rich.text import Text

from qc.cli import tables
from qc.cli.progress import ProgressDisplay, progress_line
from qc.cli.tables import format_cell
from qc.cli.text import clean
from qc.errors import AtqcError

__all__ = ["ProgressDisplay", "clean", "err", "format_cell", "out", "print_csv", "print_json",
           "print_rows", "print_table", "progress_line", "reports_errors",
           "show_warnings_briefly"]

PIPE_WIDTH = 1_000_000
"""Width of piped output without ``COLUMNS``: lines as long as their content."""


def stdout_width() -> int | None:
    """``COLUMNS`` when set, the terminal's width (None: rich asks it), else unlimited."""
    columns = os.environ.get("COLUMNS", "")
    if columns.isdigit() and int(columns) > 0:
        return int(columns)
    return None if sys.stdout.isatty() else PIPE_WIDTH


class TerminalConsole(Console):
    """A console that takes text literally: no markup, no emoji codes, no highlighting, and
    no control character reaches the terminal. Values from files and the database are
    printed through it as they are."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(markup=False, emoji=False, highlight=False, **kwargs)

    def print(self, *objects: Any, **kwargs: Any) -> None:  # type: ignore[override]
        super().print(*[clean(o) if isinstance(o, str) else o for o in objects], **kwargs)


out = TerminalConsole(width=stdout_width())
err = TerminalConsole(stderr=True)

F = TypeVar("F", bound=Callable[..., Any])


def reports_errors(func: F) -> F:
    """Print an :class:`AtqcError` (or a database that cannot be reached, or a full disk) as
    one line on stderr and exit 1 (no traceback)."""

    @wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except AtqcError as exc:
            error(str(exc))
        except Exception as exc:
            from qc.database.connection import reportable

            reason = reportable(exc)
            if reason is None:
                raise
            error(str(reason))
        raise typer.Exit(1)

    return wrapper  # type: ignore[return-value]


def warn(message: str) -> None:
    """``atqc: warning: MESSAGE`` on stderr, in bold."""
    err.print(Text.assemble(("atqc: warning:", "bold yellow"), " ", (clean(message), "bold")),
              soft_wrap=True)


def error(message: str) -> None:
    """``atqc: error: MESSAGE`` on stderr."""
    err.print(Text.assemble(("atqc: error:", "red"), " ", clean(message)), soft_wrap=True)


def note(message: str) -> None:
    """``atqc: MESSAGE`` on stderr (e.g. that ``--limit`` cut the rows)."""
    err.print(f"atqc: {message}", highlight=False, soft_wrap=True)


def print_json(data: Any) -> None:
    """Strict JSON (a non-finite number is null; control characters are escaped)."""
    sys.stdout.write(json.dumps(_finite(data), indent=2, default=str, allow_nan=False) + "\n")


def _finite(data: Any) -> Any:
    if isinstance(data, float):
        return data if math.isfinite(data) else None
    if isinstance(data, dict):
        return {k: _finite(v) for k, v in data.items()}
    if isinstance(data, list | tuple):
        return [_finite(v) for v in data]
    return data


def print_table(rows: list[dict[str, Any]], title: str | None = None) -> None:
    """``rows`` as a table on stdout that fits its width (see :mod:`qc.cli.tables`)."""
    tables.print_table(out, rows, title)


FORMULA_START = ("=", "+", "-", "@", "\t", "\r")
"""What makes a spreadsheet read a text cell as a formula."""


def csv_cell(v: Any) -> Any:
    """A CSV cell: text that a spreadsheet would run as a formula gets a leading quote
    (OWASP's advice); numbers stay numbers."""
    if v is None:
        return ""
    if isinstance(v, float) and not math.isfinite(v):
        return ""
    if isinstance(v, dict | list):
        return json.dumps(_finite(v), default=str)
    if isinstance(v, str):
        v = clean(v)
        return f"'{v}" if v.startswith(FORMULA_START) else v
    return v


def print_csv(rows: list[dict[str, Any]], columns: Sequence[str] = ()) -> None:
    """``rows`` as CSV on stdout; the header row is written even when there are no rows
    (``columns`` names them then, or the rows' own ``columns``)."""
    w = csv.writer(sys.stdout, lineterminator="\n")
    header = list(rows[0].keys()) if rows else list(getattr(rows, "columns", None) or columns)
    if header:
        w.writerow(header)
    w.writerows([csv_cell(r.get(k)) for k in header] for r in rows)


def print_rows(rows: list[dict[str, Any]], as_json: bool, as_csv: bool, title: str,
               columns: Sequence[str] = ()) -> None:
    """Rows as JSON, CSV or a table."""
    if as_json and as_csv:
        raise typer.BadParameter("--json and --csv exclude each other")
    if as_json:
        print_json(rows)
    elif as_csv:
        print_csv(rows, columns)
    else:
        print_table(rows, title=title)


def limited(rows: list[dict[str, Any]], limit: int | None) -> list[dict[str, Any]]:
    """The first ``limit`` of ``rows`` (fetched with one more); says on stderr when it cut."""
    if limit is None or len(rows) <= limit:
        return rows
    note(f"showing the first {limit} rows; there are more (raise --limit to see them)")
    kept = rows[:limit]
    columns = getattr(rows, "columns", None)
    if columns is not None:
        from qc.database.connection import Rows

        return Rows(kept, columns)
    return kept


_shown: set[str] = set()


def warned(message: str) -> bool:
    """Whether this warning was printed on stderr already (by this process)."""
    return clean(message) in _shown


def show_warnings_briefly() -> None:
    """Print each warning (e.g. the solver's) once, as one ``atqc: warning:`` line on
    stderr."""
    import warnings

    def show(message: Warning | str, category: type[Warning], filename: str, lineno: int,
             file: Any = None, line: str | None = None) -> None:
        text = clean(str(message))
        if text in _shown:
            return
        _shown.add(text)
        err.print(Text.assemble(("atqc: warning:", "yellow"), " ", text), soft_wrap=True)

    warnings.showwarning = show
