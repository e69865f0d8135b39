"""One function per ``atqc report`` verb: read the archive -> render HTML and PDF -> archive the
report -> write its files. The HTML is rendered from one consistent snapshot of the database
(a repeatable-read transaction), so the same archive state gives the same bytes."""

from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path
from typing import Any

import psycopg

from qc.database.connection import sql
from reports.archive import GeneratedReport, checked_files, fetch, store
from reports.block import block_report_html
from reports.block_data import load_block_report
from reports.labels import Language
from reports.period import period_report_html
from reports.period_data import PeriodFilter, load_period_report
from reports.render import html_to_pdf
from reports.spec import AcceptanceSpec


def snapshot(conn: psycopg.Connection) -> None:
    """Make the transaction of ``conn`` read one snapshot (call before any query)."""
    conn.execute(sql("reports/snapshot.sql"))


def file_stem(kind: str, parameters: dict[str, Any], language: str) -> str:
    """The name of a report's files (without extension), from what it reports on."""
    if kind == "block":
        raw = (f"block-{parameters.get('block', 'unnamed')}-v{parameters.get('version', 0)}"
               f"-run{parameters.get('run', 0)}")
    else:
        raw = f"period-{parameters.get('period', 'unnamed')}"
        for key in ("contractor", "scale"):
            if parameters.get(key) is not None:
                raw += f"-{parameters[key]}"
    return re.sub(r"[^A-Za-z0-9._-]+", "_", f"{raw}-{language}")


def block_report(conn: psycopg.Connection, block: str, run_id: int | None,
                 spec: AcceptanceSpec, lang: Language) -> GeneratedReport:
    """The acceptance report of ``block`` from run ``run_id`` (default: the accepted run)."""
    data = load_block_report(conn, block, run_id)
    html = block_report_html(data, spec, lang)
    b = data.block
    params = {"block": b["block"], "version": b["version"], "block_id": b["block_id"],
              "run": data.run["run_id"], "run_given": run_id is not None}
    return GeneratedReport("block", f"{b['block']} v{b['version']} run {data.run['run_id']}",
                           params, lang.code, spec.to_json(), [int(b["block_id"])],
                           [int(data.run["run_id"])], html, html_to_pdf(html),
                           file_stem("block", params, lang.code))


def period_report(conn: psycopg.Connection, where: PeriodFilter, spec: AcceptanceSpec,
                  lang: Language) -> GeneratedReport:
    """The reliability report of the blocks archived in ``where``'s period."""
    data = load_period_report(conn, where, spec.reliability.insufficient)
    html = period_report_html(data, spec, lang)
    p = where.period
    params = {"period": p.name, "from": p.first.isoformat(), "to": p.last.isoformat(),
              "contractor": where.contractor, "scale": where.photo_scale}
    return GeneratedReport("period", p.name, params, lang.code, spec.to_json(),
                           data.block_ids, data.run_ids, html, html_to_pdf(html),
                           file_stem("period", params, lang.code))


def _written_beside(path: Path, data: bytes) -> Path:
    """``data`` written to a new hidden file beside ``path`` (removed when the write fails;
    an error names ``path``, e.g. a full disk's ``ENOSPC``)."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
    except BaseException as exc:
        Path(tmp).unlink(missing_ok=True)
        if isinstance(exc, OSError) and exc.filename is None:
            raise OSError(exc.errno, exc.strerror, str(path)) from exc
        raise
    return Path(tmp)


def write_files(out: Path, stem: str, html: bytes, pdf: bytes) -> tuple[Path, Path]:
    """Write ``stem.html`` and ``stem.pdf`` into folder ``out`` (created when missing): both
    are written in full before either is renamed into place, so a failed write (a full disk)
    leaves neither."""
    out.mkdir(parents=True, exist_ok=True)
    paths = out / f"{stem}.html", out / f"{stem}.pdf"
    written: list[Path] = []
    try:
        for path, data in zip(paths, (html, pdf), strict=True):
            written.append(_written_beside(path, data))
        for tmp, path in zip(written, paths, strict=True):
            os.replace(tmp, path)
    finally:
        for tmp in written:
            tmp.unlink(missing_ok=True)
    return paths


def archive_and_write(conn: psycopg.Connection, report: GeneratedReport,
                      out: Path) -> tuple[int, Path, Path]:
    """Archive ``report`` (in the transaction of ``conn``) and write its files to ``out``."""
    report_id = store(conn, report)
    html, pdf = write_files(out, report.file_stem, report.html_bytes, report.pdf)
    return report_id, html, pdf


def show(conn: psycopg.Connection, report_id: int, out: Path) -> tuple[Path, Path]:
    """Write archived report ``report_id`` back out, byte for byte as archived."""
    r = fetch(conn, report_id)
    html, pdf = checked_files(r)
    stem = file_stem(r["kind"], r["parameters"], r["language"])
    return write_files(out, stem, html, pdf)
