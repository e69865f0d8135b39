"""The report archive: every report ``atqc report`` generates, HTML and PDF as generated.

One row per report: its kind (``block`` or ``period``), the parameters it was asked with,
language, the acceptance specification it used, the blocks and QC runs it read, when it was
created, the SHA-256 of its HTML and the HTML and PDF themselves (bytes as written). Rows are
only added (role ``atqc_admin`` may insert, no one may change them).
"""

from __future__ import annotations

import datetime as dt
from typing import Any

from sqlalchemy import BigInteger, CheckConstraint, Index, LargeBinary, Text, func
from sqlalchemy.dialects.postgresql import ARRAY, JSONB, TIMESTAMP
from sqlalchemy.orm import Mapped, mapped_column

from qc.schema.archive import Base

REPORT_KINDS = ("block", "period")


class Report(Base):
    """A generated report (``docs/reports.md``)."""

    __tablename__ = "report"
    __table_args__ = (
        CheckConstraint(f"kind IN {REPORT_KINDS!r}", name="kind_known"),
        CheckConstraint("language IN ('en', 'pl')", name="language_known"),
        CheckConstraint("html_sha256 ~ '^[0-9a-f]{64}$'", name="sha256_hex"),
        CheckConstraint("pdf_sha256 ~ '^[0-9a-f]{64}$'", name="pdf_sha256_hex"),
        Index("ix_report_kind_created_at", "kind", "created_at"),
    )
    id: Mapped[int] = mapped_column(BigInteger, primary_key=True, autoincrement=True)
    kind: Mapped[str] = mapped_column(Text)
    title: Mapped[str] = mapped_column(Text)
    parameters: Mapped[dict[str, Any]] = mapped_column(JSONB)
    language: Mapped[str] = mapped_column(Text)
    spec: Mapped[dict[str, Any]] = mapped_column(JSONB)
    block_ids: Mapped[list[int]] = mapped_column(ARRAY(BigInteger))
    run_ids: Mapped[list[int]] = mapped_column(ARRAY(BigInteger))
    created_at: Mapped[dt.datetime] = mapped_column(TIMESTAMP(timezone=True),
                                                    server_default=func.now())
    html_sha256: Mapped[str] = mapped_column(Text)
    html: Mapped[bytes] = mapped_column(LargeBinary)
    pdf: Mapped[bytes] = mapped_column(LargeBinary)
    pdf_sha256: Mapped[str] = mapped_column(Text)
