"""``atqc import --format`` and ``atqc export --format``: load -> convert -> save."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from qc.archive.load import find_block, load_block_file
from qc.archive.store import ArchivedBlock, archive_block
from qc.database.connection import connect
from qc.errors import AlreadyArchivedError
from qc.formats import UnknownFormatError, read_format
from qc.formats.options import (
    ImportOptions,
    OptionError,
    Provenance,
    parse_presets,
    parse_sigmas,
)

EXPORTS = ("exchange", "bingo", "colmap")


@dataclass(frozen=True)
class Imported:
    archived: ArchivedBlock | AlreadyArchivedError
    format: str
    detected: bool


def import_options(name: str | None, scale: float | None, crs: str | None,
                   sigma: list[str] | None, pixel_size: float | None = None,
                   preset: list[str] | None = None, gnss_model: str | None = None,
                   provenance: Provenance | None = None) -> ImportOptions:
    """The options of ``atqc import`` as :class:`ImportOptions` (checked)."""
    from qc.exchange.metadata import PROFILE_MODELS

    if pixel_size is not None and not pixel_size > 0:
        raise OptionError(f"--pixel-size must be > 0, got {pixel_size}")
    if gnss_model is not None and gnss_model not in PROFILE_MODELS:
        raise OptionError(f"--gnss-model must be one of {', '.join(PROFILE_MODELS)}, "
                          f"got {gnss_model!r}")
    return ImportOptions(name=name, photo_scale=scale, crs=crs, sigmas=parse_sigmas(sigma or []),
                         pixel_size=pixel_size, presets=parse_presets(preset or []),
                         gnss_model=gnss_model or "shift", gnss_model_given=gnss_model is not None,
                         provenance=provenance or Provenance())


def import_delivery(path: Path, fmt: str | None, options: ImportOptions,
                    new_version: bool = False, skip_archived: bool = False) -> Imported:
    """Read the delivery at ``path`` and archive it in one transaction."""
    from qc.cli.actions import database

    block, used = read_format(path, fmt, options)
    try:
        with connect(database()) as conn:
            return Imported(archive_block(conn, block, new_version=new_version), used,
                            fmt is None)
    except AlreadyArchivedError as exc:
        if skip_archived and not new_version:
            return Imported(exc, used, fmt is None)
        raise


def export_delivery(ref: str, out: Path, fmt: str) -> tuple[Path, tuple[str, ...]]:
    """Write the archived block ``ref`` in format ``fmt`` into ``out``; returns notes."""
    from qc.cli.actions import database, export_block
    from qc.formats.bingo_write import write_bingo
    from qc.formats.colmap_write import write_colmap

    if fmt not in EXPORTS:
        raise UnknownFormatError(f"atqc exports {', '.join(EXPORTS)}, not {fmt!r}")
    if fmt == "exchange":
        return export_block(ref, out), ()
    with connect(database()) as conn:
        block = load_block_file(conn, find_block(conn, ref))
    written = (write_bingo if fmt == "bingo" else write_colmap)(block, out)
    return out, written.notes


def export_tar(ref: str, fmt: str, stream: BinaryIO) -> tuple[tuple[str, ...], int]:
    """Write the archived block ``ref`` in format ``fmt`` as an uncompressed tar stream of
    the folder's files (no folder of their own) to ``stream``; returns the notes and the
    number of files."""
    import tarfile
    import tempfile

    with tempfile.TemporaryDirectory(prefix="atqc-export-") as tmp:
        folder = Path(tmp) / "block"
        _, notes = export_delivery(ref, folder, fmt)
        files = sorted(p for p in folder.rglob("*") if p.is_file())
        with tarfile.open(fileobj=stream, mode="w|") as tar:
            for p in files:
                tar.add(p, arcname=str(p.relative_to(folder)), recursive=False)
    return notes, len(files)
