"""Line-oriented text files of the delivery formats: records with their file and line.

Every format reader works on :class:`Record` objects so that each refusal names the file
and the line (``file:line: what is wrong``), as the exchange format does.
"""

from __future__ import annotations

import codecs
import math
from collections.abc import Iterator
from typing import NamedTuple, NoReturn

from qc.errors import FormatError
from qc.exchange.tables import not_utf8


class Record(NamedTuple):
    """One non-blank, non-comment line split into fields."""

    file: str
    line: int
    fields: tuple[str, ...]

    @property
    def key(self) -> str:
        return self.fields[0]

    def fail(self, message: str) -> NoReturn:
        raise FormatError(self.file, self.line, message)

    def number(self, i: int, what: str) -> float:
        """Field ``i`` as a finite number."""
        try:
            value = float(self.fields[i])
        except ValueError:
            self.fail(f"{what}: {self.fields[i]!r} is not a number")
        if not math.isfinite(value):
            self.fail(f"{what}: {self.fields[i]!r} is not a finite number")
        return value

    def numbers(self, start: int, names: tuple[str, ...]) -> tuple[float, ...]:
        """Fields ``start``, ``start + 1``, ... as finite numbers named ``names``."""
        try:
            values = tuple(map(float, self.fields[start:start + len(names)]))
        except ValueError:
            values = ()
        if len(values) == len(names) and all(map(math.isfinite, values)):
            return values
        return tuple(self.number(start + k, n) for k, n in enumerate(names))

    def expect(self, counts: tuple[int, ...], layout: str) -> None:
        """Refuse a record whose field count is not one of ``counts``."""
        if len(self.fields) not in counts:
            self.fail(f"{len(self.fields)} fields, expected {layout}")


VALIDATE_CHUNK = 2**20


def decode(file: str, data: bytes) -> str:
    """The text of a delivered file (UTF-8, a byte-order mark allowed)."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        bom = 3 if data.startswith(codecs.BOM_UTF8) else 0
        raise not_utf8(file, data, exc.start + bom, exc.reason) from exc


def check_utf8(file: str, data: bytes) -> None:
    """Refuse ``data`` unless it is UTF-8, checked a chunk at a time (no decoded copy)."""
    decoder = codecs.getincrementaldecoder("utf-8")()
    view = memoryview(data)
    for start in range(0, len(data), VALIDATE_CHUNK):
        try:
            decoder.decode(view[start:start + VALIDATE_CHUNK],
                           final=start + VALIDATE_CHUNK >= len(data))
        except UnicodeDecodeError as exc:
            at = exc.start + start - len(decoder.getstate()[0])
            raise not_utf8(file, data, at, exc.reason) from exc


def text_lines(file: str, data: bytes) -> Iterator[tuple[int, str]]:
    """(line number, line) of a UTF-8 text file, decoded one line at a time: the same lines
    and numbers as ``decode(file, data).splitlines()``, without the whole text in memory."""
    check_utf8(file, data)
    if b"\x00" in data:
        number = next(n for n, line in enumerate(decode(file, data).splitlines(), start=1)
                      if "\x00" in line)
        raise FormatError(file, number, "NUL byte in a text file")
    start = 3 if data.startswith(codecs.BOM_UTF8) else 0
    number = 0
    while start < len(data):
        end = data.find(b"\n", start)
        end = len(data) if end < 0 else end
        for line in data[start:end].decode("utf-8").splitlines() or [""]:
            number += 1
            yield number, line
        start = end + 1


def fields(file: str, data: bytes, comments: tuple[str, ...] = ("#", "*")
           ) -> Iterator[tuple[int, list[str]]]:
    """(line number, fields) of a whitespace-separated text file; lines starting with one of
    ``comments`` and blank lines are skipped. Read line by line; for large files: no
    :class:`Record` per line."""
    for number, line in text_lines(file, data):
        words = line.split()
        if words and not words[0].startswith(comments):
            yield number, words


def records(file: str, data: bytes, comments: tuple[str, ...] = ("#", "*")
            ) -> Iterator[Record]:
    """The records of a whitespace-separated text file; lines starting with one of
    ``comments`` and blank lines are skipped."""
    for number, words in fields(file, data, comments):
        yield Record(file, number, tuple(words))
