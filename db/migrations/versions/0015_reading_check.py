"""The reading check of a delivery, archived with it.

``reading_check``: per block with the contractor's orientations, its tie points intersected
from the delivered orientations and camera and reprojected: the RMS of the x and y residuals
(px and um), the points and measurements checked, the delivered image sigma it was judged
against and whether it was flagged (above 1.5 px or above 3x that sigma).
``reading_check_photo``: the same RMS per photo. Both are immutable like the rest of the
archive (no update, delete or truncate; no row added to a sealed block).

Revision ID: 0015
Revises: 0014
Create Date: 2026-12-24 02:40:00.000000
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0015"
down_revision = "0014"
branch_labels = None
depends_on = None

TABLES = ("reading_check", "reading_check_photo")


def _guard(table: str) -> None:
    op.execute(f"CREATE TRIGGER {table}_immutable BEFORE UPDATE OR DELETE ON atqc.{table} "
               "FOR EACH ROW EXECUTE FUNCTION atqc.forbid_archive_change()")
    op.execute(f"CREATE TRIGGER {table}_no_truncate BEFORE TRUNCATE ON atqc.{table} "
               "FOR EACH STATEMENT EXECUTE FUNCTION atqc.forbid_archive_change()")
    op.execute(f"CREATE TRIGGER {table}_sealed AFTER INSERT ON atqc.{table} "
               "REFERENCING NEW TABLE AS new_rows FOR EACH STATEMENT "
               "EXECUTE FUNCTION atqc.forbid_insert_into_sealed()")
    op.execute(f"GRANT SELECT ON atqc.{table} TO atqc_reader, atqc_worker, atqc_admin")
    op.execute(f"GRANT INSERT ON atqc.{table} TO atqc_admin")


def upgrade() -> None:
    op.create_table(
        "reading_check",
        sa.Column("block_id", sa.BigInteger(), nullable=False),
        sa.Column("rms_px", sa.Double(), nullable=True),
        sa.Column("rms_um", sa.Double(), nullable=True),
        sa.Column("n_points", sa.Integer(), nullable=False),
        sa.Column("n_observations", sa.Integer(), nullable=False),
        sa.Column("image_sigma_um", sa.Double(), nullable=True),
        sa.Column("flagged", sa.Boolean(), nullable=False),
        sa.CheckConstraint("image_sigma_um IS NULL OR image_sigma_um > 0",
                           name=op.f("ck_reading_check_image_sigma_um_positive")),
        sa.ForeignKeyConstraint(["block_id"], ["atqc.contractor_report.block_id"],
                                name=op.f("fk_reading_check_block_id")),
        sa.PrimaryKeyConstraint("block_id", name=op.f("pk_reading_check")),
        schema="atqc",
    )
    op.create_table(
        "reading_check_photo",
        sa.Column("block_id", sa.BigInteger(), nullable=False),
        sa.Column("photo_id", sa.BigInteger(), nullable=False),
        sa.Column("rms_px", sa.Double(), nullable=True),
        sa.Column("rms_um", sa.Double(), nullable=True),
        sa.Column("n_observations", sa.Integer(), nullable=False),
        sa.ForeignKeyConstraint(["block_id"], ["atqc.reading_check.block_id"],
                                name=op.f("fk_reading_check_photo_block_id")),
        sa.ForeignKeyConstraint(["block_id", "photo_id"], ["atqc.photo.block_id", "atqc.photo.id"],
                                name=op.f("fk_reading_check_photo_block_id_photo_id")),
        sa.PrimaryKeyConstraint("block_id", "photo_id", name=op.f("pk_reading_check_photo")),
        schema="atqc",
    )
    for table in TABLES:
        _guard(table)


def downgrade() -> None:
    for table in reversed(TABLES):
        op.drop_table(table, schema="atqc")
