"""Delivery formats: one reader per format, each producing the exchange model.

Every reader returns a :class:`~qc.exchange.model.BlockFile` checked by
:func:`qc.formats.check.check_block`, so every format is archived by the same single-
transaction import, with its source hash and ``file:line`` errors. See ``docs/formats.md``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

from qc.errors import AtqcError
from qc.exchange.metadata import TOML
from qc.exchange.model import BlockFile
from qc.formats.options import (
    SIGMA_KINDS,
    ImportOptions,
    MissingOptionError,
    MissingSigmaError,
    sigma_option,
)
from qc.formats.source import Delivery, read_delivery


class UnknownFormatError(AtqcError):
    """The format is not named and cannot be told from the files, or is not known."""


def _read_exchange(delivery: Delivery, options: ImportOptions) -> BlockFile:
    from qc.exchange.reader import read_block

    given = [f"--{k}" for k, v in (("name", options.name), ("scale", options.photo_scale),
                                   ("crs", options.crs), ("sigma", options.sigmas),
                                   ("pixel-size", options.pixel_size),
                                   ("gnss-model", options.gnss_model_given)) if v]
    if given:
        raise UnknownFormatError(f"{', '.join(given)}: not used with the exchange format "
                                 f"({TOML} states everything)")
    return read_block(delivery.path)


def _read_bingo(delivery: Delivery, options: ImportOptions) -> BlockFile:
    from qc.formats.bingo import read_bingo

    return read_bingo(delivery, options)


def _read_dbat(delivery: Delivery, options: ImportOptions) -> BlockFile:
    from qc.formats.dbat import read_dbat

    return read_dbat(delivery, options)


def _read_text(delivery: Delivery, options: ImportOptions) -> BlockFile:
    from qc.formats.text import read_text

    return read_text(delivery, options)


def _read_colmap(delivery: Delivery, options: ImportOptions) -> BlockFile:
    from qc.formats.colmap import read_colmap

    return read_colmap(delivery, options)


def _read_pix4d(delivery: Delivery, options: ImportOptions) -> BlockFile:
    from qc.formats.pix4d import read_pix4d

    return read_pix4d(delivery, options)


def _is_pix4d(delivery: Delivery) -> bool:
    from qc.formats.pix4d import is_pix4d

    return is_pix4d(delivery)


def _read_metashape(delivery: Delivery, options: ImportOptions) -> BlockFile:
    from qc.formats.metashape import read_metashape

    return read_metashape(delivery, options)


def _is_metashape(delivery: Delivery) -> bool:
    """A Metashape cameras XML (``<document>`` with ``<chunk>`` and ``<sensors>``)."""
    from qc.formats.metashape import find_cameras_xml

    return bool(find_cameras_xml(delivery))


def _is_dbat(delivery: Delivery) -> bool:
    from qc.formats.dbat import is_dbat

    return is_dbat(delivery)


Reader = Callable[[Delivery, ImportOptions], BlockFile]
READERS: dict[str, Reader] = {"exchange": _read_exchange, "bingo": _read_bingo,
                              "photomodeler": _read_dbat, "text": _read_text,
                              "colmap": _read_colmap, "pix4d": _read_pix4d,
                              "metashape": _read_metashape}
SIGNATURES: dict[str, Callable[[Delivery], bool]] = {
    "exchange": lambda d: d.find(TOML) is not None,
    "bingo": lambda d: d.find("image.dat") is not None and d.find("geoin.dat") is not None,
    "photomodeler": _is_dbat,
    "text": lambda d: d.find("atqc-text.toml") is not None,
    "colmap": lambda d: (all(d.find(n) for n in ("cameras.txt", "images.txt", "points3D.txt"))
                         and not _is_metashape(d)),
    "pix4d": _is_pix4d,
    "metashape": _is_metashape,
}


def detect(delivery: Delivery) -> str:
    """The one format whose files the delivery holds; refused when none or several match."""
    found = [f for f, matches in SIGNATURES.items() if matches(delivery)]
    if len(found) == 1:
        return found[0]
    what = "several formats: " + ", ".join(found) if found else "no known format"
    raise UnknownFormatError(f"{delivery.path}: the files match {what}; give --format "
                             f"({', '.join(READERS)})")


def read_format(path: Path, fmt: str | None, options: ImportOptions) -> tuple[BlockFile, str]:
    """Read the delivery at ``path`` in format ``fmt`` (detected when ``None``)."""
    delivery = read_delivery(path)
    if options.presets and fmt not in (None, "text"):
        raise UnknownFormatError(f"--preset: the {fmt} format has no presets (they are layouts "
                                 "of the text reader: give --format text or no --format)")
    if fmt is None:
        fmt = "text" if options.presets else detect(delivery)
    reader = READERS.get(fmt)
    if reader is None:
        raise UnknownFormatError(f"unknown format {fmt!r}: one of {', '.join(READERS)}")
    if options.pixel_size is not None and fmt not in ("colmap", "exchange", "pix4d",
                                                      "metashape"):
        raise UnknownFormatError(f"--pixel-size: not used with the {fmt} format")
    if options.gnss_model_given and fmt == "photomodeler":
        raise UnknownFormatError("--gnss-model: not used with the photomodeler format "
                                 "(it has no GNSS centres)")
    return options.provenance.applied(_read_naming_every_missing_sigma(
        reader, delivery, options)), fmt


PLACEHOLDER_SIGMA = 1.0
"""Stands for a missing sigma while the rest of the delivery is read for further missing ones."""


def _read_naming_every_missing_sigma(reader: Reader, delivery: Delivery,
                                     options: ImportOptions) -> BlockFile:
    """``reader(delivery, options)``; when sigmas are missing, one error names every
    observation group that lacks one, with the option that gives it."""
    missing: list[MissingSigmaError] = []
    while True:
        try:
            block = reader(delivery, options)
            break
        except MissingSigmaError as exc:
            if any(m.kind == exc.kind for m in missing):
                raise
            missing.append(exc)
            values = (PLACEHOLDER_SIGMA,) * SIGMA_KINDS[exc.kind]
            options = replace(options, sigmas={**options.sigmas, exc.kind: values})
    if len(missing) == 1:
        raise missing[0]
    if missing:
        raise MissingOptionError(
            f"a {missing[0].fmt} delivery has no a-priori sigma for its "
            f"{', '.join(m.kind for m in missing)} observations: give "
            + ", ".join(sigma_option(m.kind) for m in missing))
    return block
