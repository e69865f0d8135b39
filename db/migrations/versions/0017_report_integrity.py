"""Archived reports are immutable and carry the hashes of both their files.

``report.pdf_sha256`` (the SHA-256 of the PDF, beside the HTML's ``html_sha256``; filled for
reports archived before); a trigger refuses an insert whose HTML or PDF does not match its
hash, and every update, delete or truncate (a report is archived once; a new one is
generated instead).

Revision ID: 0017
Revises: 0016
Create Date: 2026-12-24 03:00:00.000000
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0017"
down_revision = "0016"
branch_labels = None
depends_on = None

FUNCTIONS = r"""
CREATE FUNCTION atqc.check_report_hashes() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
    IF NEW.html_sha256 <> encode(sha256(NEW.html), 'hex')
       OR NEW.pdf_sha256 <> encode(sha256(NEW.pdf), 'hex') THEN
        RAISE EXCEPTION 'report %: its HTML or PDF does not match its SHA-256', NEW.title
            USING ERRCODE = 'AQ004';
    END IF;
    RETURN NEW;
END
$$;

CREATE FUNCTION atqc.forbid_report_change() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
    RAISE EXCEPTION 'archived reports are immutable: generate a new report instead'
        USING ERRCODE = 'AQ001';
END
$$;
"""


def upgrade() -> None:
    op.add_column("report", sa.Column("pdf_sha256", sa.Text(), nullable=True), schema="atqc")
    op.execute("UPDATE atqc.report SET pdf_sha256 = encode(sha256(pdf), 'hex')")
    op.alter_column("report", "pdf_sha256", nullable=False, schema="atqc")
    op.create_check_constraint(op.f("ck_report_pdf_sha256_hex"), "report",
                               "pdf_sha256 ~ '^[0-9a-f]{64}$'", schema="atqc")
    op.execute(FUNCTIONS)
    op.execute("CREATE TRIGGER report_hashes BEFORE INSERT ON atqc.report "
               "FOR EACH ROW EXECUTE FUNCTION atqc.check_report_hashes()")
    op.execute("CREATE TRIGGER report_immutable BEFORE UPDATE OR DELETE ON atqc.report "
               "FOR EACH ROW EXECUTE FUNCTION atqc.forbid_report_change()")
    op.execute("CREATE TRIGGER report_no_truncate BEFORE TRUNCATE ON atqc.report "
               "FOR EACH STATEMENT EXECUTE FUNCTION atqc.forbid_report_change()")


def downgrade() -> None:
    for trigger in ("report_no_truncate", "report_immutable", "report_hashes"):
        op.execute(f"DROP TRIGGER {trigger} ON atqc.report")
    op.execute("DROP FUNCTION atqc.forbid_report_change(), atqc.check_report_hashes()")
    op.drop_constraint(op.f("ck_report_pdf_sha256_hex"), "report", schema="atqc")
    op.drop_column("report", "pdf_sha256", schema="atqc")
