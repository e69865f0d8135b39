"""The files of a delivered block (a folder or a .zip), read defensively.

Only regular files are read: a symbolic link or a special file (FIFO, device, socket) in a
block folder is refused, as is a zip member that is not a regular file. Sub-folders are not
part of the format and are left alone. Every file is bounded in size, declared (a zip
member's header) and actual (bytes read): ``ATQC_MAX_FILE_MB`` (default 1024 MiB per file)
raises the bound for very large blocks. A name the block does not declare is refused with
the closest declared one ("did you mean gnss.csv?"), so a misnamed file cannot be silently
ignored.
"""

from __future__ import annotations

import difflib
import os
import stat
import zipfile
import zlib
from collections.abc import Iterable
from pathlib import Path

from qc.errors import FormatError
from qc.exchange.metadata import TOML

DEFAULT_MAX_FILE_MB = 1024
CHUNK = 2**20
"""Zip members are inflated this many bytes at a time, counted against the bound."""
ZIP_ERRORS = (zipfile.BadZipFile, zlib.error, EOFError, NotImplementedError, RuntimeError,
              ValueError, OSError)
"""What :mod:`zipfile` raises for a corrupt, truncated, encrypted or unsupported member."""


def max_file_bytes() -> int:
    """The size bound of one delivered file, from ``ATQC_MAX_FILE_MB``."""
    raw = os.environ.get("ATQC_MAX_FILE_MB", str(DEFAULT_MAX_FILE_MB))
    try:
        mb = int(raw)
    except ValueError:
        raise FormatError("ATQC_MAX_FILE_MB", None, f"must be a whole number, not {raw!r}"
                          ) from None
    return mb * 2**20


def too_big(where: str, limit: int) -> FormatError:
    """The refusal of a file over the bound, with the variable that raises it."""
    return FormatError(where, None, f"is larger than {limit / 2**20:g} MiB, the bound of one "
                       "file: set ATQC_MAX_FILE_MB to raise it")


def read_regular(path: Path, where: str, limit: int, not_regular: str) -> bytes:
    """The bytes of regular file ``path`` (no link followed), at most ``limit``: its size is
    checked on the opened file (``fstat``) before anything is read, and the bytes read are
    counted too (a file that grows while read). ``where`` names it in a refusal."""
    fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    with os.fdopen(fd, "rb") as f:
        st = os.fstat(f.fileno())
        if not stat.S_ISREG(st.st_mode):
            raise FormatError(where, None, not_regular)
        if st.st_size > limit:
            raise too_big(where, limit)
        data = f.read(limit + 1)
    if len(data) > limit:
        raise too_big(where, limit)
    return data


def read_member(zf: zipfile.ZipFile, info: zipfile.ZipInfo, where: str, limit: int) -> bytes:
    """The bytes of zip member ``info``, at most ``limit``. The header's size is a first
    check only: the member is inflated in chunks, the bytes counted against the bound as
    they come (a header that lies never makes one large allocation, and its CRC mismatch
    is a refusal). A corrupt, truncated, encrypted or unsupported member is refused naming
    ``where``."""
    if info.file_size > limit:
        raise too_big(where, limit)
    parts: list[bytes] = []
    size = 0
    try:
        with zf.open(info) as f:
            while chunk := f.read(CHUNK):
                size += len(chunk)
                if size > limit:
                    raise too_big(where, limit)
                parts.append(chunk)
    except ZIP_ERRORS as exc:
        raise FormatError(where, None, f"cannot be read from the zip (corrupt or "
                          f"unsupported member: {exc})") from None
    return b"".join(parts)


def open_zip(path: Path) -> zipfile.ZipFile:
    """``path`` opened as a zip; a corrupt one refused (no traceback)."""
    try:
        return zipfile.ZipFile(path)
    except ZIP_ERRORS as exc:
        raise FormatError(str(path), None, f"not a readable .zip file: {exc}") from None


class Source:
    """The files of a block folder or zip, by name relative to the folder of block.toml."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.limit = max_file_bytes()
        self.zip: zipfile.ZipFile | None = None
        if path.is_dir() and not path.is_symlink():
            self.members = self._folder_members()
        elif path.is_file() and zipfile.is_zipfile(path):
            self.zip = open_zip(path)
            self.members = self._zip_members(self.zip)
        else:
            raise FormatError(str(path), None, "not a block folder or .zip file")

    def close(self) -> None:
        if self.zip is not None:
            self.zip.close()

    def __enter__(self) -> Source:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _folder_members(self) -> dict[str, str]:
        members = {}
        with os.scandir(self.path) as entries:
            for e in entries:
                if e.is_symlink():
                    raise FormatError(e.name, None, "is a symbolic link: only regular files "
                                      "of the block folder are read")
                if e.is_dir(follow_symlinks=False):
                    continue
                if not e.is_file(follow_symlinks=False):
                    raise FormatError(e.name, None, "is not a regular file (FIFO, device or "
                                      "socket): only regular files are read")
                members[e.name] = e.name
        return members

    def _zip_members(self, zf: zipfile.ZipFile) -> dict[str, str]:
        infos = [i for i in zf.infolist() if not i.is_dir()]
        tomls = [i.filename for i in infos if Path(i.filename).name == TOML]
        if len(tomls) != 1:
            raise FormatError(str(self.path), None, f"the zip must hold exactly one {TOML}")
        prefix = tomls[0][: -len(TOML)]
        members = {}
        for info in infos:
            rest = info.filename[len(prefix):]
            if not info.filename.startswith(prefix) or "/" in rest:
                continue
            kind = stat.S_IFMT(info.external_attr >> 16)
            if kind not in (0, stat.S_IFREG):
                raise FormatError(rest, None, "is not a regular file in the zip (a link or "
                                  "special file): only regular files are read")
            members[rest] = info.filename
        return members

    def check_names(self, declared: Iterable[str]) -> None:
        """Refuse every file that the block does not declare (say which one was meant)."""
        known = sorted(set(declared))
        for name in sorted(self.members):
            if name in known:
                continue
            close = [k for k in known if k.lower() == name.lower()]
            close = close or difflib.get_close_matches(name, known, n=1, cutoff=0.6)
            hint = f": did you mean {close[0]}?" if close else ""
            raise FormatError(name, None, f"is not a file of the block (declared: "
                              f"{', '.join(known)}){hint}")

    def __contains__(self, name: str) -> bool:
        return name in self.members

    def read(self, name: str) -> bytes:
        """The bytes of file ``name``, at most the size bound."""
        if self.zip is not None:
            return self._read_member(name)
        return read_regular(self.path / name, name, self.limit, "is not a regular file: "
                            "only regular files are read")

    def _read_member(self, name: str) -> bytes:
        assert self.zip is not None
        return read_member(self.zip, self.zip.getinfo(self.members[name]), name, self.limit)
