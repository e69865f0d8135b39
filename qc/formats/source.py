"""The files of a delivery (a folder or a .zip), by relative name, and its source hash.

Files are read when a reader asks for them, so a delivery folder that also holds the photos
costs nothing but a listing. As for the exchange format (the same functions of
:mod:`qc.exchange.source`), only regular files are read (links are not followed) and every
file is bounded in size before it is read (``fstat`` of the opened file, a zip member's
header) and while it is read (a zip member is inflated in chunks against the bound):
``ATQC_MAX_FILE_MB``. A corrupt zip or member is refused naming it.
"""

from __future__ import annotations

import os
import stat
import zipfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

from qc.errors import FormatError
from qc.exchange.reader import source_hash
from qc.exchange.source import max_file_bytes, open_zip, read_member, read_regular

MAX_FILES = 200_000


@dataclass
class Delivery:
    """A delivery's files by relative POSIX name; names are matched without regard to case."""

    path: Path
    names: tuple[str, ...]
    _load: Callable[[str], bytes] = field(repr=False)
    _cache: dict[str, bytes] = field(default_factory=dict, repr=False)

    def find(self, *names: str) -> str | None:
        """The delivered name of the first of ``names`` present (case-insensitive)."""
        lower = {n.lower(): n for n in self.names}
        for name in names:
            found = lower.get(str(PurePosixPath(name)).lower())
            if found is not None:
                return found
        return None

    def require(self, name: str, what: str) -> str:
        found = self.find(name)
        if found is None:
            raise FormatError(str(self.path / name), None, f"missing: the {what} file")
        return found

    def data(self, name: str) -> bytes:
        """The bytes of file ``name`` (one of :attr:`names`)."""
        if name not in self._cache:
            self._cache[name] = self._load(name)
        return self._cache[name]

    def top_level(self, suffix: str) -> list[str]:
        return sorted(n for n in self.names if "/" not in n and n.lower().endswith(suffix))

    def hash(self, used: list[str]) -> str:
        """SHA-256 over the delivery files the reader used (names and contents)."""
        return source_hash({n: self.data(n) for n in used}, used)


def read_delivery(path: Path) -> Delivery:
    """The files of folder ``path``, or of a .zip (its top level, or its one folder)."""
    path = Path(path)
    if path.is_dir():
        return _folder(path)
    if path.is_file() and zipfile.is_zipfile(path):
        return _zip(path)
    raise FormatError(str(path), None, "not a delivery folder or .zip file")


def _folder(path: Path) -> Delivery:
    names = []
    for top, dirs, files in os.walk(path, followlinks=False):
        dirs.sort()
        for f in sorted(files):
            p = Path(top) / f
            if p.is_file() and not p.is_symlink():
                names.append(p.relative_to(path).as_posix())
        if len(names) > MAX_FILES:
            raise FormatError(str(path), None, f"more than {MAX_FILES} files")
    limit = max_file_bytes()

    def load(name: str) -> bytes:
        return read_regular(path / name, str(path / name), limit, "is not a regular file")

    return Delivery(path, tuple(sorted(names)), load)


def _zip(path: Path) -> Delivery:
    with open_zip(path) as zf:
        infos = {i.filename: i for i in zf.infolist() if not i.is_dir()}
    tops = {n.split("/")[0] for n in infos}
    prefix = f"{next(iter(tops))}/" if len(tops) == 1 and all("/" in n for n in infos) else ""
    names = {n[len(prefix):]: n for n in infos
             if n.startswith(prefix) and ".." not in PurePosixPath(n).parts}

    limit = max_file_bytes()

    def load(name: str) -> bytes:
        info = infos[names[name]]
        where = f"{path}:{info.filename}"
        if stat.S_IFMT(info.external_attr >> 16) not in (0, stat.S_IFREG):
            raise FormatError(where, None, "is not a regular file in the zip")
        with open_zip(path) as zf:
            return read_member(zf, info, where, limit)

    return Delivery(path, tuple(sorted(names)), load)
