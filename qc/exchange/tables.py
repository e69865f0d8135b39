"""The CSV files of a block: strict, line-numbered parsing into rows."""

from __future__ import annotations

import csv
import io
import math
import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

from qc.errors import FormatError


@dataclass(frozen=True)
class Column:
    name: str
    parse: Callable[[str], Any]
    required: bool = False
    nullable: bool = True


MAX_NAME = 256
"""Longest id or name (characters)."""
MIN_SIGMA = 1e-9
"""Smallest a-priori sigma: below it the weight 1/sigma^2 is no longer a usable number."""
INVISIBLE = "\u061c\u180e\u200b-\u200f\u202a-\u202e\u2060-\u2064\u2066-\u2069\ufeff"
"""Bidirectional controls and zero-width characters: a name holding one prints as another
(U+202E turns the rest of a line around, U+200B is invisible)."""
CONTROL = re.compile(f"[\x00-\x1f\x7f-\x9f{INVISIBLE}]")


def check_name(value: str, what: str = "id") -> str:
    """A name as delivered: no control characters (NUL, ESC, ...), at most MAX_NAME long."""
    bad = CONTROL.search(value)
    if bad:
        kind = "an invisible or bidirectional" if bad.group() >= "\u0600" else "a control"
        raise ValueError(f"{what} {value[:40].encode('unicode_escape').decode()!r} holds "
                         f"{kind} character U+{ord(bad.group()):04X}")
    if len(value) > MAX_NAME:
        raise ValueError(f"{what} {value[:40]!r}... is {len(value)} characters long "
                         f"(at most {MAX_NAME})")
    return value


def text(value: str) -> str:
    if value != value.strip():
        raise ValueError(f"id {value!r} has leading or trailing spaces")
    return check_name(value)


def number(value: str) -> float:
    try:
        x = float(value)
    except ValueError:
        raise ValueError(f"{value!r} is not a number") from None
    if not math.isfinite(x):
        raise ValueError(f"{value!r} is not a finite number")
    return x


MAX_PLANAR = 1e8
"""Largest |X| or |Y| [m] of a physical coordinate (ten times the earth's circumference)."""
MAX_HEIGHT = 1e5
"""Largest |Z| [m] of a physical coordinate (flying heights and terrain with a wide margin)."""


def planar(value: str) -> float:
    """A ground X or Y [m] within +-MAX_PLANAR."""
    return physical(number(value), MAX_PLANAR, "X, Y")


def height(value: str) -> float:
    """A ground height Z [m] within +-MAX_HEIGHT."""
    return physical(number(value), MAX_HEIGHT, "heights")


def physical(x: float, bound: float, what: str) -> float:
    """``x``, refused beyond +-``bound`` (no physical coordinate is that large)."""
    if abs(x) > bound:
        raise ValueError(f"{x:g} m is beyond any physical coordinate ({what} at most "
                         f"+-{bound:g} m)")
    return x


def positive(value: str) -> float:
    x = number(value)
    if x <= 0:
        raise ValueError(f"sigma must be > 0, got {value}")
    if x < MIN_SIGMA:
        raise ValueError(f"sigma must be at least {MIN_SIGMA:g}, got {value}")
    return x


def not_utf8(file: str, data: bytes, offset: int, reason: str) -> FormatError:
    """The error of a file that is not UTF-8 at byte ``offset``: named by its line."""
    line = data.count(b"\n", 0, offset) + 1
    column = offset - (data.rfind(b"\n", 0, offset) + 1) + 1
    return FormatError(file, line, f"not UTF-8 text ({reason} at byte {column} of the line)")


def rows(name: str, data: bytes, columns: list[Column]) -> Iterator[tuple[int, dict[str, Any]]]:
    """(line number, values by column) for every data row of CSV file ``name``.

    The header is line 1. Missing required columns, unknown columns, empty required cells
    and unparsable values raise :class:`FormatError` naming the file and line.
    """
    try:
        decoded = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise not_utf8(name, data, exc.start + (3 if data.startswith(b"\xef\xbb\xbf") else 0),
                       exc.reason) from exc
    reader = csv.reader(io.StringIO(decoded, newline=""))
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration:
        raise FormatError(name, 1, "empty file: a header row is required") from None
    except csv.Error as exc:
        raise FormatError(name, 1, f"not valid CSV: {exc}") from exc
    by_name = {c.name: c for c in columns}
    _check_header(name, header, by_name)
    yield from _parse_rows(name, reader, header, by_name)


def _check_header(name: str, header: list[str], by_name: dict[str, Column]) -> None:
    unknown = [h for h in header if h not in by_name]
    if unknown:
        raise FormatError(name, 1, f"unknown column(s): {', '.join(unknown)}")
    dup = {h for h in header if header.count(h) > 1}
    if dup:
        raise FormatError(name, 1, f"duplicate column(s): {', '.join(sorted(dup))}")
    missing = [c.name for c in by_name.values() if c.required and c.name not in header]
    if missing:
        raise FormatError(name, 1, f"missing required column(s): {', '.join(missing)}")


def _parse_rows(
    name: str, reader: Any, header: list[str], by_name: dict[str, Column]
) -> Iterator[tuple[int, dict[str, Any]]]:
    cols = [by_name[h] for h in header]
    absent = {c.name: None for c in by_name.values() if c.name not in header}
    while True:
        try:
            cells = next(reader)
        except StopIteration:
            return
        except csv.Error as exc:
            raise FormatError(name, reader.line_num, f"not valid CSV: {exc}") from exc
        line = reader.line_num
        if not cells or (len(cells) == 1 and not cells[0].strip()):
            continue
        if len(cells) != len(cols):
            raise FormatError(name, line, f"{len(cells)} fields, the header has {len(cols)}")
        values = dict(absent)
        for col, cell in zip(cols, cells, strict=True):
            values[col.name] = _cell(name, line, col, cell)
        yield line, values


def _cell(name: str, line: int, col: Column, cell: str) -> Any:
    if cell.strip() == "" and col.parse is not text:
        if col.required and not col.nullable:
            raise FormatError(name, line, f"'{col.name}' is empty")
        return None
    if cell == "" and col.parse is text:
        if col.required:
            raise FormatError(name, line, f"'{col.name}' is empty")
        return None
    try:
        return col.parse(cell.strip() if col.parse is not text else cell)
    except ValueError as exc:
        raise FormatError(name, line, f"'{col.name}': {exc}") from None
