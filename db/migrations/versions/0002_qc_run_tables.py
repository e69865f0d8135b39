"""QC run tables, per-block and per-run partition functions, and the database roles.

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-12 17:04:19.150917
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op
from geoalchemy2 import Geometry
from sqlalchemy.dialects import postgresql

revision = "0002"
down_revision = "0001"
branch_labels = None
depends_on = None


PARTITION_FUNCTIONS = """
CREATE FUNCTION atqc.new_partition(parent text, key bigint) RETURNS text
LANGUAGE plpgsql SECURITY DEFINER SET search_path = pg_catalog AS $$
DECLARE
    col text := CASE WHEN parent = 'run_observation' THEN 'run_id' ELSE 'block_id' END;
    name text := parent || CASE WHEN parent = 'run_observation' THEN '_r' ELSE '_b' END || key;
    loader text := CASE WHEN parent = 'run_observation' THEN 'atqc_worker' ELSE 'atqc_admin' END;
BEGIN
    IF parent NOT IN ('image_measurement', 'object_point', 'run_observation') THEN
        RAISE EXCEPTION 'atqc.new_partition: % is not partitioned', parent;
    END IF;
    EXECUTE format('CREATE TABLE atqc.%I (LIKE atqc.%I INCLUDING DEFAULTS INCLUDING CONSTRAINTS)',
                   name, parent);
    EXECUTE format('ALTER TABLE atqc.%I ADD CONSTRAINT %I CHECK (%I = %s)',
                   name, name || '_key', col, key);
    EXECUTE format('GRANT SELECT, INSERT ON atqc.%I TO %I', name, loader);
    RETURN name;
END
$$;

CREATE FUNCTION atqc.attach_partition(parent text, key bigint) RETURNS void
LANGUAGE plpgsql SECURITY DEFINER SET search_path = pg_catalog AS $$
DECLARE
    name text := parent || CASE WHEN parent = 'run_observation' THEN '_r' ELSE '_b' END || key;
BEGIN
    IF parent NOT IN ('image_measurement', 'object_point', 'run_observation') THEN
        RAISE EXCEPTION 'atqc.attach_partition: % is not partitioned', parent;
    END IF;
    EXECUTE format('ALTER TABLE atqc.%I ATTACH PARTITION atqc.%I FOR VALUES IN (%s)',
                   parent, name, key);
    EXECUTE format('REVOKE INSERT ON atqc.%I FROM atqc_admin, atqc_worker', name);
    IF parent <> 'run_observation' THEN
        EXECUTE format('CREATE TRIGGER %I BEFORE TRUNCATE ON atqc.%I FOR EACH STATEMENT '
                       'EXECUTE FUNCTION atqc.forbid_archive_change()',
                       name || '_no_truncate', name);
    END IF;
END
$$;
"""

ROLES = """
DO $$
BEGIN
    IF NOT EXISTS (SELECT 1 FROM pg_roles WHERE rolname = 'atqc_reader') THEN
        CREATE ROLE atqc_reader LOGIN;
    END IF;
    IF NOT EXISTS (SELECT 1 FROM pg_roles WHERE rolname = 'atqc_worker') THEN
        CREATE ROLE atqc_worker LOGIN;
    END IF;
    IF NOT EXISTS (SELECT 1 FROM pg_roles WHERE rolname = 'atqc_admin') THEN
        CREATE ROLE atqc_admin LOGIN;
    END IF;
END
$$;
GRANT USAGE ON SCHEMA atqc TO atqc_reader, atqc_worker, atqc_admin;
GRANT SELECT ON ALL TABLES IN SCHEMA atqc TO atqc_reader, atqc_worker, atqc_admin;
ALTER DEFAULT PRIVILEGES IN SCHEMA atqc GRANT SELECT ON TABLES
    TO atqc_reader, atqc_worker, atqc_admin;
GRANT INSERT ON atqc.contractor, atqc.project, atqc.block, atqc.camera, atqc.strip,
    atqc.gnss_profile, atqc.observation_group, atqc.photo, atqc.control_measurement,
    atqc.gnss_measurement, atqc.imu_measurement, atqc.contractor_report,
    atqc.contractor_group_result TO atqc_admin;
GRANT INSERT, UPDATE ON atqc.adjustment_run TO atqc_admin;
GRANT UPDATE (status, worker, attempts, started_at, finished_at, lease_expires_at, progress,
    error, solver_version, summary, timings) ON atqc.adjustment_run TO atqc_worker;
GRANT INSERT ON atqc.run_group, atqc.run_photo, atqc.run_point, atqc.run_parameter,
    atqc.run_check_point, atqc.run_iteration TO atqc_worker;
GRANT USAGE ON ALL SEQUENCES IN SCHEMA atqc TO atqc_admin, atqc_worker;
REVOKE EXECUTE ON FUNCTION atqc.new_partition(text, bigint), atqc.attach_partition(text, bigint)
    FROM PUBLIC;
GRANT EXECUTE ON FUNCTION atqc.new_partition(text, bigint), atqc.attach_partition(text, bigint)
    TO atqc_admin, atqc_worker;
"""

REVOKE_ROLES = """
REVOKE ALL ON ALL TABLES IN SCHEMA atqc FROM atqc_reader, atqc_worker, atqc_admin;
REVOKE ALL ON ALL SEQUENCES IN SCHEMA atqc FROM atqc_admin, atqc_worker;
ALTER DEFAULT PRIVILEGES IN SCHEMA atqc REVOKE SELECT ON TABLES
    FROM atqc_reader, atqc_worker, atqc_admin;
REVOKE USAGE ON SCHEMA atqc FROM atqc_reader, atqc_worker, atqc_admin;
"""


def upgrade() -> None:
    op.create_table(
        "adjustment_run",
        sa.Column("id", sa.BigInteger(), autoincrement=True, nullable=False),
        sa.Column("block_id", sa.BigInteger(), nullable=False),
        sa.Column("config", postgresql.JSONB(astext_type=sa.Text()), nullable=False),
        sa.Column("config_hash", sa.Text(), nullable=False),
        sa.Column("status", sa.Text(), server_default="queued", nullable=False),
        sa.Column("priority", sa.Integer(), server_default="0", nullable=False),
        sa.Column("accepted", sa.Boolean(), server_default="false", nullable=False),
        sa.Column(
            "queued_at",
            postgresql.TIMESTAMP(timezone=True),
            server_default=sa.text("now()"),
            nullable=False,
        ),
        sa.Column("started_at", postgresql.TIMESTAMP(timezone=True), nullable=True),
        sa.Column("finished_at", postgresql.TIMESTAMP(timezone=True), nullable=True),
        sa.Column("worker", sa.Text(), nullable=True),
        sa.Column("lease_expires_at", postgresql.TIMESTAMP(timezone=True), nullable=True),
        sa.Column("attempts", sa.Integer(), server_default="0", nullable=False),
        sa.Column("max_attempts", sa.Integer(), server_default="3", nullable=False),
        sa.Column(
            "progress",
            postgresql.JSONB(astext_type=sa.Text()),
            server_default=sa.text("'{}'::jsonb"),
            nullable=False,
        ),
        sa.Column("error", sa.Text(), nullable=True),
        sa.Column("solver_version", sa.Text(), nullable=True),
        sa.Column("summary", postgresql.JSONB(astext_type=sa.Text()), nullable=True),
        sa.Column("timings", postgresql.JSONB(astext_type=sa.Text()), nullable=True),
        sa.CheckConstraint(
            "status IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')",
            name=op.f("ck_adjustment_run_status_known"),
        ),
        sa.CheckConstraint(
            "attempts >= 0 AND max_attempts > 0", name=op.f("ck_adjustment_run_attempts_valid")
        ),
        sa.ForeignKeyConstraint(
            ["block_id"], ["atqc.block.id"], name=op.f("fk_adjustment_run_block_id")
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_adjustment_run")),
        schema="atqc",
    )
    op.create_index(
        "ix_adjustment_run_block_id_status",
        "adjustment_run",
        ["block_id", "status"],
        unique=False,
        schema="atqc",
    )
    op.create_index(
        "ix_adjustment_run_queue",
        "adjustment_run",
        ["priority", "id"],
        unique=False,
        schema="atqc",
        postgresql_where=sa.text("status IN ('queued', 'running')"),
    )
    op.create_table(
        "run_check_point",
        sa.Column("run_id", sa.BigInteger(), nullable=False),
        sa.Column("point_id", sa.BigInteger(), nullable=False),
        sa.Column("dx", sa.Double(), nullable=True),
        sa.Column("dy", sa.Double(), nullable=True),
        sa.Column("dz", sa.Double(), nullable=True),
        sa.ForeignKeyConstraint(
            ["run_id"],
            ["atqc.adjustment_run.id"],
            name=op.f("fk_run_check_point_run_id"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("run_id", "point_id", name=op.f("pk_run_check_point")),
        schema="atqc",
    )
    op.create_table(
        "run_group",
        sa.Column("id", sa.BigInteger(), autoincrement=True, nullable=False),
        sa.Column("run_id", sa.BigInteger(), nullable=False),
        sa.Column("group_id", sa.BigInteger(), nullable=True),
        sa.Column("name", sa.Text(), nullable=False),
        sa.Column("kind", sa.Text(), nullable=False),
        sa.Column("unit", sa.Text(), nullable=False),
        sa.Column("n", sa.Integer(), nullable=False),
        sa.Column("sigma_apriori", sa.Double(), nullable=True),
        sa.Column("sigma_verified", sa.Double(), nullable=True),
        sa.Column("variance_factor", sa.Double(), nullable=True),
        sa.Column("redundancy_sum", sa.Double(), nullable=True),
        sa.Column("n_x", sa.Integer(), nullable=True),
        sa.Column("n_y", sa.Integer(), nullable=True),
        sa.Column("n_z", sa.Integer(), nullable=True),
        sa.Column("global_redundancy_x", sa.Double(), nullable=True),
        sa.Column("global_redundancy_y", sa.Double(), nullable=True),
        sa.Column("global_redundancy_z", sa.Double(), nullable=True),
        sa.Column("rms_x", sa.Double(), nullable=True),
        sa.Column("rms_y", sa.Double(), nullable=True),
        sa.Column("rms_z", sa.Double(), nullable=True),
        sa.Column("mean_mdb_x", sa.Double(), nullable=True),
        sa.Column("mean_mdb_y", sa.Double(), nullable=True),
        sa.Column("mean_mdb_z", sa.Double(), nullable=True),
        sa.ForeignKeyConstraint(
            ["group_id"], ["atqc.observation_group.id"], name=op.f("fk_run_group_group_id")
        ),
        sa.ForeignKeyConstraint(
            ["run_id"],
            ["atqc.adjustment_run.id"],
            name=op.f("fk_run_group_run_id"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_run_group")),
        schema="atqc",
    )
    op.create_index(
        op.f("ix_run_group_run_id"), "run_group", ["run_id"], unique=False, schema="atqc"
    )
    op.create_table(
        "run_iteration",
        sa.Column("run_id", sa.BigInteger(), nullable=False),
        sa.Column("seq", sa.Integer(), nullable=False),
        sa.Column("stage", sa.Text(), nullable=False),
        sa.Column("round", sa.Integer(), nullable=False),
        sa.Column("iteration", sa.Integer(), nullable=False),
        sa.Column("cost", sa.Double(), nullable=True),
        sa.Column("sigma0", sa.Double(), nullable=True),
        sa.Column("step", sa.Double(), nullable=True),
        sa.Column("damping", sa.Double(), nullable=True),
        sa.Column("detail", postgresql.JSONB(astext_type=sa.Text()), nullable=True),
        sa.ForeignKeyConstraint(
            ["run_id"],
            ["atqc.adjustment_run.id"],
            name=op.f("fk_run_iteration_run_id"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("run_id", "seq", name=op.f("pk_run_iteration")),
        schema="atqc",
    )
    op.create_table(
        "run_observation",
        sa.Column("run_id", sa.BigInteger(), nullable=False),
        sa.Column("id", sa.BigInteger(), nullable=False),
        sa.Column("kind", sa.Text(), nullable=False),
        sa.Column("measurement_id", sa.BigInteger(), nullable=False),
        sa.Column("group_id", sa.BigInteger(), nullable=True),
        sa.Column("photo_id", sa.BigInteger(), nullable=True),
        sa.Column("point_id", sa.BigInteger(), nullable=True),
        sa.Column("component", sa.SmallInteger(), nullable=False),
        sa.Column("residual", sa.Double(), nullable=True),
        sa.Column("sigma", sa.Double(), nullable=False),
        sa.Column("redundancy", sa.Double(), nullable=True),
        sa.Column("w_test", sa.Double(), nullable=True),
        sa.Column("mdb", sa.Double(), nullable=True),
        sa.Column("external_effect", sa.Double(), nullable=True),
        sa.Column("testable", sa.Boolean(), nullable=False),
        sa.Column("rejected_round", sa.SmallInteger(), nullable=True),
        sa.CheckConstraint(
            "kind IN ('image', 'control', 'gnss', 'imu')",
            name=op.f("ck_run_observation_kind_known"),
        ),
        sa.CheckConstraint(
            "component BETWEEN 0 AND 2", name=op.f("ck_run_observation_component_range")
        ),
        sa.ForeignKeyConstraint(
            ["run_id"],
            ["atqc.adjustment_run.id"],
            name=op.f("fk_run_observation_run_id"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("run_id", "id", name=op.f("pk_run_observation")),
        schema="atqc",
        postgresql_partition_by="LIST (run_id)",
    )
    op.create_index(
        "ix_run_observation_run_id_kind_measurement_id",
        "run_observation",
        ["run_id", "kind", "measurement_id"],
        unique=False,
        schema="atqc",
    )
    op.create_index(
        "ix_run_observation_run_id_redundancy",
        "run_observation",
        ["run_id", "redundancy"],
        unique=False,
        schema="atqc",
    )
    op.create_index(
        "ix_run_observation_run_id_w_test",
        "run_observation",
        ["run_id", "w_test"],
        unique=False,
        schema="atqc",
    )
    op.create_table(
        "run_parameter",
        sa.Column("id", sa.BigInteger(), autoincrement=True, nullable=False),
        sa.Column("run_id", sa.BigInteger(), nullable=False),
        sa.Column("name", sa.Text(), nullable=False),
        sa.Column("kind", sa.Text(), nullable=False),
        sa.Column("value", sa.Double(), nullable=False),
        sa.Column("sigma", sa.Double(), nullable=True),
        sa.Column("significant", sa.Boolean(), nullable=True),
        sa.ForeignKeyConstraint(
            ["run_id"],
            ["atqc.adjustment_run.id"],
            name=op.f("fk_run_parameter_run_id"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_run_parameter")),
        sa.UniqueConstraint("run_id", "name", name=op.f("uq_run_parameter_run_id_name")),
        schema="atqc",
    )
    op.create_geospatial_table(
        "run_photo",
        sa.Column("run_id", sa.BigInteger(), nullable=False),
        sa.Column("photo_id", sa.BigInteger(), nullable=False),
        sa.Column("x0", sa.Double(), nullable=False),
        sa.Column("y0", sa.Double(), nullable=False),
        sa.Column("z0", sa.Double(), nullable=False),
        sa.Column("omega", sa.Double(), nullable=False),
        sa.Column("phi", sa.Double(), nullable=False),
        sa.Column("kappa", sa.Double(), nullable=False),
        sa.Column("sigma_x0", sa.Double(), nullable=True),
        sa.Column("sigma_y0", sa.Double(), nullable=True),
        sa.Column("sigma_z0", sa.Double(), nullable=True),
        sa.Column("sigma_omega", sa.Double(), nullable=True),
        sa.Column("sigma_phi", sa.Double(), nullable=True),
        sa.Column("sigma_kappa", sa.Double(), nullable=True),
        sa.Column(
            "centre",
            Geometry(
                geometry_type="POINTZ",
                dimension=3,
                spatial_index=False,
                from_text="ST_GeomFromEWKT",
                name="geometry",
                nullable=False,
            ),
            nullable=False,
        ),
        sa.ForeignKeyConstraint(
            ["run_id"],
            ["atqc.adjustment_run.id"],
            name=op.f("fk_run_photo_run_id"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("run_id", "photo_id", name=op.f("pk_run_photo")),
        schema="atqc",
    )
    op.create_geospatial_index(
        "ix_run_photo_centre",
        "run_photo",
        ["centre"],
        unique=False,
        schema="atqc",
        postgresql_using="gist",
        postgresql_ops={},
    )
    op.create_geospatial_table(
        "run_point",
        sa.Column("run_id", sa.BigInteger(), nullable=False),
        sa.Column("point_id", sa.BigInteger(), nullable=False),
        sa.Column("x", sa.Double(), nullable=False),
        sa.Column("y", sa.Double(), nullable=False),
        sa.Column("z", sa.Double(), nullable=False),
        sa.Column("sigma_x", sa.Double(), nullable=True),
        sa.Column("sigma_y", sa.Double(), nullable=True),
        sa.Column("sigma_z", sa.Double(), nullable=True),
        sa.Column(
            "geom",
            Geometry(
                geometry_type="POINTZ",
                dimension=3,
                spatial_index=False,
                from_text="ST_GeomFromEWKT",
                name="geometry",
                nullable=False,
            ),
            nullable=False,
        ),
        sa.ForeignKeyConstraint(
            ["run_id"],
            ["atqc.adjustment_run.id"],
            name=op.f("fk_run_point_run_id"),
            ondelete="CASCADE",
        ),
        sa.PrimaryKeyConstraint("run_id", "point_id", name=op.f("pk_run_point")),
        schema="atqc",
    )
    op.create_geospatial_index(
        "ix_run_point_geom",
        "run_point",
        ["geom"],
        unique=False,
        schema="atqc",
        postgresql_using="gist",
        postgresql_ops={},
    )
    op.execute(PARTITION_FUNCTIONS)
    op.execute(ROLES)


def downgrade() -> None:
    # Roles belong to the cluster and may hold privileges in other databases: only this
    # database's grants are revoked.
    op.execute(REVOKE_ROLES)
    op.execute("DROP FUNCTION atqc.attach_partition(text, bigint)")
    op.execute("DROP FUNCTION atqc.new_partition(text, bigint)")
    op.drop_geospatial_index(
        "ix_run_point_geom",
        table_name="run_point",
        schema="atqc",
        postgresql_using="gist",
        column_name="geom",
    )
    op.drop_geospatial_table("run_point", schema="atqc")
    op.drop_geospatial_index(
        "ix_run_photo_centre",
        table_name="run_photo",
        schema="atqc",
        postgresql_using="gist",
        column_name="centre",
    )
    op.drop_geospatial_table("run_photo", schema="atqc")
    op.drop_table("run_parameter", schema="atqc")
    op.drop_index("ix_run_observation_run_id_w_test", table_name="run_observation", schema="atqc")
    op.drop_index(
        "ix_run_observation_run_id_redundancy", table_name="run_observation", schema="atqc"
    )
    op.drop_index(
        "ix_run_observation_run_id_kind_measurement_id", table_name="run_observation", schema="atqc"
    )
    op.drop_table("run_observation", schema="atqc")
    op.drop_table("run_iteration", schema="atqc")
    op.drop_index(op.f("ix_run_group_run_id"), table_name="run_group", schema="atqc")
    op.drop_table("run_group", schema="atqc")
    op.drop_table("run_check_point", schema="atqc")
    op.drop_index(
        "ix_adjustment_run_queue",
        table_name="adjustment_run",
        schema="atqc",
        postgresql_where=sa.text("status IN ('queued', 'running')"),
    )
    op.drop_index("ix_adjustment_run_block_id_status", table_name="adjustment_run", schema="atqc")
    op.drop_table("adjustment_run", schema="atqc")
