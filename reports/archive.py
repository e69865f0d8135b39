"""The report archive (table ``atqc.report``): store a generated report, list the archived
ones, fetch one back byte for byte."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Any

import psycopg
from psycopg.rows import dict_row
from psycopg.types.json import Jsonb

from qc.database.connection import sql
from qc.errors import AtqcError, NotFoundError


class IntegrityError(AtqcError):
    """An archived report's files no longer match their hashes."""


@dataclass(frozen=True)
class GeneratedReport:
    """A report as generated: what it is, what it read, its HTML and PDF."""

    kind: str
    title: str
    parameters: dict[str, Any]
    language: str
    spec: dict[str, Any]
    block_ids: list[int]
    run_ids: list[int]
    html: str
    pdf: bytes
    file_stem: str

    @property
    def html_bytes(self) -> bytes:
        return self.html.encode()


def store(conn: psycopg.Connection, report: GeneratedReport) -> int:
    """Archive ``report`` with the SHA-256 of its HTML and PDF (checked by the database);
    its id."""
    row = conn.execute(sql("reports/store.sql"), {
        "kind": report.kind, "title": report.title, "parameters": Jsonb(report.parameters),
        "language": report.language, "spec": Jsonb(report.spec), "block_ids": report.block_ids,
        "run_ids": report.run_ids, "html_sha256": sha256_hex(report.html_bytes),
        "html": report.html_bytes, "pdf": report.pdf,
        "pdf_sha256": sha256_hex(report.pdf)}).fetchone()
    assert row is not None
    return int(row[0])


def sha256_hex(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def checked_files(report: dict[str, Any]) -> tuple[bytes, bytes]:
    """The HTML and PDF of an archived report, refused unless they match their hashes."""
    html, pdf = bytes(report["html"]), bytes(report["pdf"])
    for name, data, digest in (("HTML", html, report["html_sha256"]),
                               ("PDF", pdf, report.get("pdf_sha256"))):
        if sha256_hex(data) != digest:
            raise IntegrityError(f"archived report {report['id']}: its {name} does not match "
                                 f"its SHA-256 {digest}: the archive was altered")
    return html, pdf


def list_reports(conn: psycopg.Connection, kind: str | None = None,
                 limit: int = 50) -> list[dict[str, Any]]:
    """The archived reports, newest first (without their HTML and PDF)."""
    with conn.cursor(row_factory=dict_row) as cur:
        return list(cur.execute(sql("reports/list.sql"), {"kind": kind, "limit": limit}))


def fetch(conn: psycopg.Connection, report_id: int) -> dict[str, Any]:
    """Archived report ``report_id`` with its HTML and PDF bytes."""
    with conn.cursor(row_factory=dict_row) as cur:
        row = cur.execute(sql("reports/fetch.sql"), {"id": report_id}).fetchone()
    if row is None:
        raise NotFoundError(f"no archived report {report_id}")
    return row
