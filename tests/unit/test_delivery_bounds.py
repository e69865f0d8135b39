"""Delivered files are bounded before and while they are read: the size of an opened file
(``fstat``) before reading, a zip member inflated in chunks against the bound whatever its
header says; a corrupt zip or member is a refusal naming it, never a traceback."""

from __future__ import annotations

import random
import struct
import zipfile
from pathlib import Path

import pytest

from qc.errors import FormatError
from qc.exchange.source import Source
from qc.formats.source import read_delivery

MIB = 2**20


def _lying_zip(path: Path, real: bytes, declared: int) -> Path:
    """A zip of one member ``image.dat`` whose central directory declares ``declared``
    bytes (the real member is ``real``)."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("image.dat", real)
    raw = bytearray(path.read_bytes())
    at = raw.rindex(b"PK\x01\x02")
    raw[at + 24:at + 28] = struct.pack("<I", declared)
    path.write_bytes(bytes(raw))
    return path


def test_a_sparse_file_over_the_bound_is_refused_before_reading(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ATQC_MAX_FILE_MB", "1")
    with (tmp_path / "image.dat").open("wb") as f:
        f.truncate(64 * 2**30)  # 64 GiB of holes: reading it would take minutes
    with pytest.raises(FormatError, match=r"larger than 1 MiB.*ATQC_MAX_FILE_MB"):
        read_delivery(tmp_path).data("image.dat")


def test_a_zip_header_that_lies_about_the_size_is_refused_naming_the_member(
        tmp_path: Path) -> None:
    path = _lying_zip(tmp_path / "d.zip", bytes(8 * MIB), MIB)
    with pytest.raises(FormatError, match=r"d\.zip:image\.dat: cannot be read from the zip"):
        read_delivery(path).data("image.dat")


def test_a_lying_header_in_an_exchange_zip_is_refused(tmp_path: Path) -> None:
    path = _lying_zip(tmp_path / "b.zip", bytes(8 * MIB), MIB)
    with zipfile.ZipFile(path, "a") as zf:
        zf.writestr("block.toml", "")
    with Source(path) as source, pytest.raises(FormatError, match=r"image\.dat: cannot be read"):
        source.read("image.dat")


def test_a_corrupt_member_is_refused_naming_it(tmp_path: Path) -> None:
    path = tmp_path / "d.zip"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("image.dat", random.Random(1).randbytes(20_000))
    raw = bytearray(path.read_bytes())
    raw[2_000:4_000] = bytes(2_000)  # inside the member's data
    path.write_bytes(bytes(raw))
    with pytest.raises(FormatError, match=r"image\.dat: cannot be read from the zip"):
        read_delivery(path).data("image.dat")


def test_a_corrupt_central_directory_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "d.zip"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("image.dat", b"1 2 3\n")
    raw = bytearray(path.read_bytes())
    at = raw.rindex(b"PK\x01\x02")
    raw[at:at + 4] = b"XXXX"  # the central directory's entry is not one
    path.write_bytes(bytes(raw))
    with pytest.raises(FormatError, match=r"not a readable \.zip file"):
        read_delivery(path)
    with pytest.raises(FormatError, match=r"not a readable \.zip file"):
        Source(path)


def test_a_member_within_the_bound_reads_whole(tmp_path: Path) -> None:
    path = tmp_path / "d.zip"
    data = bytes(range(256)) * (3 * MIB // 256 + 7)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("image.dat", data)
    assert read_delivery(path).data("image.dat") == data
