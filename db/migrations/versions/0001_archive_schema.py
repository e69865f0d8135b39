"""Archive schema: blocks as delivered, immutable once archived.

Revision ID: 0001
Revises:
Create Date: 2026-12-12 17:01:59.147576
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op
from geoalchemy2 import Geometry
from sqlalchemy.dialects import postgresql

revision = "0001"
down_revision = None
branch_labels = None
depends_on = None


ARCHIVE_TABLES = (
    "block",
    "camera",
    "strip",
    "gnss_profile",
    "observation_group",
    "photo",
    "object_point",
    "image_measurement",
    "control_measurement",
    "gnss_measurement",
    "imu_measurement",
    "contractor_report",
    "contractor_group_result",
)

FORBID_CHANGE = """
CREATE FUNCTION atqc.forbid_archive_change() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
    RAISE EXCEPTION 'archived % rows are immutable: a correction is a new block version',
        TG_TABLE_NAME USING ERRCODE = 'AQ001';
END
$$
"""


def upgrade() -> None:
    op.execute("CREATE EXTENSION IF NOT EXISTS postgis")
    op.create_table(
        "contractor",
        sa.Column("id", sa.BigInteger(), autoincrement=True, nullable=False),
        sa.Column("name", sa.Text(), nullable=False),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_contractor")),
        sa.UniqueConstraint("name", name=op.f("uq_contractor_name")),
        schema="atqc",
    )
    op.create_table(
        "project",
        sa.Column("id", sa.BigInteger(), autoincrement=True, nullable=False),
        sa.Column("name", sa.Text(), nullable=False),
        sa.Column("contractor_id", sa.BigInteger(), nullable=True),
        sa.ForeignKeyConstraint(
            ["contractor_id"], ["atqc.contractor.id"], name=op.f("fk_project_contractor_id")
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_project")),
        sa.UniqueConstraint("name", "contractor_id", name=op.f("uq_project_name_contractor_id")),
        schema="atqc",
    )
    op.create_geospatial_table(
        "block",
        sa.Column("id", sa.BigInteger(), autoincrement=True, nullable=False),
        sa.Column("name", sa.Text(), nullable=False),
        sa.Column("version", sa.Integer(), nullable=False),
        sa.Column("project_id", sa.BigInteger(), nullable=True),
        sa.Column("contractor_id", sa.BigInteger(), nullable=True),
        sa.Column("description", sa.Text(), nullable=True),
        sa.Column("flown", sa.Date(), nullable=True),
        sa.Column("photo_scale", sa.Double(), nullable=True),
        sa.Column("horizontal_epsg", sa.Integer(), nullable=True),
        sa.Column("vertical_epsg", sa.Integer(), nullable=True),
        sa.Column("height_type", sa.Text(), nullable=False),
        sa.Column("local_frame", sa.Boolean(), nullable=False),
        sa.Column("srid", sa.Integer(), nullable=False),
        sa.Column("angle_unit", sa.Text(), nullable=False),
        sa.Column("image_unit", sa.Text(), nullable=False),
        sa.Column("image_origin", sa.Text(), nullable=False),
        sa.Column("image_y_axis", sa.Text(), nullable=False),
        sa.Column(
            "footprint",
            Geometry(
                geometry_type="POLYGON",
                dimension=2,
                spatial_index=False,
                from_text="ST_GeomFromEWKT",
                name="geometry",
            ),
            nullable=True,
        ),
        sa.Column("files", postgresql.JSONB(astext_type=sa.Text()), nullable=False),
        sa.Column("source_hash", sa.Text(), nullable=False),
        sa.Column(
            "archived_at",
            postgresql.TIMESTAMP(timezone=True),
            server_default=sa.text("now()"),
            nullable=False,
        ),
        sa.CheckConstraint(
            "angle_unit IN ('gon', 'deg', 'rad')", name=op.f("ck_block_angle_unit_known")
        ),
        sa.CheckConstraint(
            "height_type <> 'orthometric' OR vertical_epsg IS NOT NULL",
            name=op.f("ck_block_orthometric_needs_vertical"),
        ),
        sa.CheckConstraint(
            "height_type IN ('orthometric', 'ellipsoidal', 'local')",
            name=op.f("ck_block_height_type_known"),
        ),
        sa.CheckConstraint(
            "image_origin IN ('centre', 'corner')", name=op.f("ck_block_image_origin_known")
        ),
        sa.CheckConstraint("image_unit IN ('mm', 'px')", name=op.f("ck_block_image_unit_known")),
        sa.CheckConstraint(
            "image_y_axis IN ('up', 'down')", name=op.f("ck_block_image_y_axis_known")
        ),
        sa.CheckConstraint(
            "local_frame OR horizontal_epsg IS NOT NULL", name=op.f("ck_block_crs_given")
        ),
        sa.CheckConstraint(
            "photo_scale IS NULL OR photo_scale > 0", name=op.f("ck_block_photo_scale_positive")
        ),
        sa.CheckConstraint("version > 0", name=op.f("ck_block_version_positive")),
        sa.ForeignKeyConstraint(
            ["contractor_id"], ["atqc.contractor.id"], name=op.f("fk_block_contractor_id")
        ),
        sa.ForeignKeyConstraint(
            ["project_id"], ["atqc.project.id"], name=op.f("fk_block_project_id")
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_block")),
        sa.UniqueConstraint("name", "version", name=op.f("uq_block_name_version")),
        schema="atqc",
    )
    op.create_geospatial_index(
        "ix_block_footprint",
        "block",
        ["footprint"],
        unique=False,
        schema="atqc",
        postgresql_using="gist",
        postgresql_ops={},
    )
    op.create_index(
        op.f("ix_block_source_hash"), "block", ["source_hash"], unique=False, schema="atqc"
    )
    op.create_table(
        "camera",
        sa.Column("id", sa.BigInteger(), autoincrement=True, nullable=False),
        sa.Column("block_id", sa.BigInteger(), nullable=False),
        sa.Column("name", sa.Text(), nullable=False),
        sa.Column("principal_distance", sa.Double(), nullable=False),
        sa.Column("principal_point_x", sa.Double(), nullable=False),
        sa.Column("principal_point_y", sa.Double(), nullable=False),
        sa.Column("format_width", sa.Double(), nullable=False),
        sa.Column("format_height", sa.Double(), nullable=False),
        sa.Column("pixel_size", sa.Double(), nullable=True),
        sa.Column("pixels_x", sa.Integer(), nullable=True),
        sa.Column("pixels_y", sa.Integer(), nullable=True),
        sa.Column("distortion_model", sa.Text(), nullable=False),
        sa.Column("distortion", postgresql.JSONB(astext_type=sa.Text()), nullable=False),
        sa.Column("lever_arm_x", sa.Double(), nullable=False),
        sa.Column("lever_arm_y", sa.Double(), nullable=False),
        sa.Column("lever_arm_z", sa.Double(), nullable=False),
        sa.CheckConstraint(
            "distortion_model IN ('none', 'brown')", name=op.f("ck_camera_distortion_model_known")
        ),
        sa.CheckConstraint(
            "format_height IS NULL OR format_height > 0",
            name=op.f("ck_camera_format_height_positive"),
        ),
        sa.CheckConstraint(
            "format_width IS NULL OR format_width > 0", name=op.f("ck_camera_format_width_positive")
        ),
        sa.CheckConstraint(
            "pixel_size IS NULL OR pixel_size > 0", name=op.f("ck_camera_pixel_size_positive")
        ),
        sa.CheckConstraint(
            "pixels_x IS NULL OR pixels_x > 0", name=op.f("ck_camera_pixels_x_positive")
        ),
        sa.CheckConstraint(
            "pixels_y IS NULL OR pixels_y > 0", name=op.f("ck_camera_pixels_y_positive")
        ),
        sa.CheckConstraint(
            "principal_distance IS NULL OR principal_distance > 0",
            name=op.f("ck_camera_principal_distance_positive"),
        ),
        sa.ForeignKeyConstraint(["block_id"], ["atqc.block.id"], name=op.f("fk_camera_block_id")),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_camera")),
        sa.UniqueConstraint("block_id", "name", name=op.f("uq_camera_block_id_name")),
        schema="atqc",
    )
    op.create_index(op.f("ix_camera_block_id"), "camera", ["block_id"], unique=False, schema="atqc")
    op.create_table(
        "contractor_report",
        sa.Column("id", sa.BigInteger(), autoincrement=True, nullable=False),
        sa.Column("block_id", sa.BigInteger(), nullable=False),
        sa.Column("sigma0", sa.Double(), nullable=True),
        sa.Column("software", sa.Text(), nullable=True),
        sa.CheckConstraint(
            "sigma0 IS NULL OR sigma0 > 0", name=op.f("ck_contractor_report_sigma0_positive")
        ),
        sa.ForeignKeyConstraint(
            ["block_id"], ["atqc.block.id"], name=op.f("fk_contractor_report_block_id")
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_contractor_report")),
        sa.UniqueConstraint("block_id", name=op.f("uq_contractor_report_block_id")),
        schema="atqc",
    )
    op.create_index(
        op.f("ix_contractor_report_block_id"),
        "contractor_report",
        ["block_id"],
        unique=False,
        schema="atqc",
    )
    op.create_table(
        "gnss_profile",
        sa.Column("id", sa.BigInteger(), autoincrement=True, nullable=False),
        sa.Column("block_id", sa.BigInteger(), nullable=False),
        sa.Column("name", sa.Text(), nullable=False),
        sa.Column("model", sa.Text(), nullable=False),
        sa.CheckConstraint(
            "model IN ('none', 'shift', 'shift+drift')", name=op.f("ck_gnss_profile_model_known")
        ),
        sa.ForeignKeyConstraint(
            ["block_id"], ["atqc.block.id"], name=op.f("fk_gnss_profile_block_id")
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_gnss_profile")),
        sa.UniqueConstraint("block_id", "name", name=op.f("uq_gnss_profile_block_id_name")),
        schema="atqc",
    )
    op.create_index(
        op.f("ix_gnss_profile_block_id"), "gnss_profile", ["block_id"], unique=False, schema="atqc"
    )
    op.create_geospatial_table(
        "object_point",
        sa.Column("block_id", sa.BigInteger(), nullable=False),
        sa.Column("id", sa.BigInteger(), autoincrement=True, nullable=False),
        sa.Column("name", sa.Text(), nullable=False),
        sa.Column("kind", sa.Text(), nullable=False),
        sa.Column("x", sa.Double(), nullable=True),
        sa.Column("y", sa.Double(), nullable=True),
        sa.Column("z", sa.Double(), nullable=True),
        sa.Column(
            "geom",
            Geometry(
                geometry_type="POINTZ",
                dimension=3,
                spatial_index=False,
                from_text="ST_GeomFromEWKT",
                name="geometry",
            ),
            nullable=True,
        ),
        sa.CheckConstraint(
            "kind IN ('tie', 'control', 'check')", name=op.f("ck_object_point_kind_known")
        ),
        sa.ForeignKeyConstraint(
            ["block_id"], ["atqc.block.id"], name=op.f("fk_object_point_block_id")
        ),
        sa.PrimaryKeyConstraint("block_id", "id", name=op.f("pk_object_point")),
        sa.UniqueConstraint("block_id", "name", name=op.f("uq_object_point_block_id_name")),
        schema="atqc",
        postgresql_partition_by="LIST (block_id)",
    )
    op.create_geospatial_index(
        "ix_object_point_geom",
        "object_point",
        ["geom"],
        unique=False,
        schema="atqc",
        postgresql_using="gist",
        postgresql_ops={},
    )
    op.create_table(
        "observation_group",
        sa.Column("id", sa.BigInteger(), autoincrement=True, nullable=False),
        sa.Column("block_id", sa.BigInteger(), nullable=False),
        sa.Column("name", sa.Text(), nullable=False),
        sa.Column("kind", sa.Text(), nullable=False),
        sa.Column("sigma", sa.Double(), nullable=True),
        sa.Column("sigma_horizontal", sa.Double(), nullable=True),
        sa.Column("sigma_vertical", sa.Double(), nullable=True),
        sa.CheckConstraint(
            "kind IN ('image', 'control', 'gnss', 'imu')",
            name=op.f("ck_observation_group_kind_known"),
        ),
        sa.CheckConstraint(
            "sigma IS NULL OR sigma > 0", name=op.f("ck_observation_group_sigma_positive")
        ),
        sa.CheckConstraint(
            "sigma_horizontal IS NULL OR sigma_horizontal > 0",
            name=op.f("ck_observation_group_sigma_horizontal_positive"),
        ),
        sa.CheckConstraint(
            "sigma_vertical IS NULL OR sigma_vertical > 0",
            name=op.f("ck_observation_group_sigma_vertical_positive"),
        ),
        sa.ForeignKeyConstraint(
            ["block_id"], ["atqc.block.id"], name=op.f("fk_observation_group_block_id")
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_observation_group")),
        sa.UniqueConstraint("block_id", "id", name=op.f("uq_observation_group_block_id_id")),
        sa.UniqueConstraint("block_id", "name", name=op.f("uq_observation_group_block_id_name")),
        schema="atqc",
    )
    op.create_index(
        op.f("ix_observation_group_block_id"),
        "observation_group",
        ["block_id"],
        unique=False,
        schema="atqc",
    )
    op.create_table(
        "strip",
        sa.Column("id", sa.BigInteger(), autoincrement=True, nullable=False),
        sa.Column("block_id", sa.BigInteger(), nullable=False),
        sa.Column("name", sa.Text(), nullable=False),
        sa.ForeignKeyConstraint(["block_id"], ["atqc.block.id"], name=op.f("fk_strip_block_id")),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_strip")),
        sa.UniqueConstraint("block_id", "name", name=op.f("uq_strip_block_id_name")),
        schema="atqc",
    )
    op.create_index(op.f("ix_strip_block_id"), "strip", ["block_id"], unique=False, schema="atqc")
    op.create_table(
        "contractor_group_result",
        sa.Column("id", sa.BigInteger(), autoincrement=True, nullable=False),
        sa.Column("block_id", sa.BigInteger(), nullable=False),
        sa.Column("group_id", sa.BigInteger(), nullable=False),
        sa.Column("sigma_apriori", sa.Double(), nullable=True),
        sa.Column("sigma_verified", sa.Double(), nullable=True),
        sa.Column("rms_x", sa.Double(), nullable=True),
        sa.Column("rms_y", sa.Double(), nullable=True),
        sa.Column("rms_z", sa.Double(), nullable=True),
        sa.Column("redundancy_x", sa.Double(), nullable=True),
        sa.Column("redundancy_y", sa.Double(), nullable=True),
        sa.Column("redundancy_z", sa.Double(), nullable=True),
        sa.CheckConstraint(
            "redundancy_x IS NULL OR redundancy_x BETWEEN 0 AND 1",
            name=op.f("ck_contractor_group_result_redundancy_x_range"),
        ),
        sa.CheckConstraint(
            "redundancy_y IS NULL OR redundancy_y BETWEEN 0 AND 1",
            name=op.f("ck_contractor_group_result_redundancy_y_range"),
        ),
        sa.CheckConstraint(
            "redundancy_z IS NULL OR redundancy_z BETWEEN 0 AND 1",
            name=op.f("ck_contractor_group_result_redundancy_z_range"),
        ),
        sa.CheckConstraint(
            "sigma_apriori IS NULL OR sigma_apriori > 0",
            name=op.f("ck_contractor_group_result_sigma_apriori_positive"),
        ),
        sa.CheckConstraint(
            "sigma_verified IS NULL OR sigma_verified > 0",
            name=op.f("ck_contractor_group_result_sigma_verified_positive"),
        ),
        sa.ForeignKeyConstraint(
            ["block_id"], ["atqc.block.id"], name=op.f("fk_contractor_group_result_block_id")
        ),
        sa.ForeignKeyConstraint(
            ["group_id"],
            ["atqc.observation_group.id"],
            name=op.f("fk_contractor_group_result_group_id"),
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_contractor_group_result")),
        sa.UniqueConstraint("group_id", name=op.f("uq_contractor_group_result_group_id")),
        schema="atqc",
    )
    op.create_index(
        op.f("ix_contractor_group_result_block_id"),
        "contractor_group_result",
        ["block_id"],
        unique=False,
        schema="atqc",
    )
    op.create_table(
        "control_measurement",
        sa.Column("id", sa.BigInteger(), autoincrement=True, nullable=False),
        sa.Column("block_id", sa.BigInteger(), nullable=False),
        sa.Column("point_id", sa.BigInteger(), nullable=False),
        sa.Column("group_id", sa.BigInteger(), nullable=False),
        sa.Column("use", sa.Text(), nullable=False),
        sa.Column("x", sa.Double(), nullable=True),
        sa.Column("y", sa.Double(), nullable=True),
        sa.Column("z", sa.Double(), nullable=True),
        sa.Column("sigma_x", sa.Double(), nullable=True),
        sa.Column("sigma_y", sa.Double(), nullable=True),
        sa.Column("sigma_z", sa.Double(), nullable=True),
        sa.CheckConstraint(
            "use = 'horizontal' OR z IS NOT NULL", name=op.f("ck_control_measurement_height_given")
        ),
        sa.CheckConstraint(
            "use = 'vertical' OR (x IS NOT NULL AND y IS NOT NULL)",
            name=op.f("ck_control_measurement_horizontal_given"),
        ),
        sa.CheckConstraint(
            "use IN ('full', 'horizontal', 'vertical')",
            name=op.f("ck_control_measurement_use_known"),
        ),
        sa.CheckConstraint(
            "sigma_x IS NULL OR sigma_x > 0", name=op.f("ck_control_measurement_sigma_x_positive")
        ),
        sa.CheckConstraint(
            "sigma_y IS NULL OR sigma_y > 0", name=op.f("ck_control_measurement_sigma_y_positive")
        ),
        sa.CheckConstraint(
            "sigma_z IS NULL OR sigma_z > 0", name=op.f("ck_control_measurement_sigma_z_positive")
        ),
        sa.ForeignKeyConstraint(
            ["block_id", "point_id"],
            ["atqc.object_point.block_id", "atqc.object_point.id"],
            name=op.f("fk_control_measurement_block_id_point_id"),
        ),
        sa.ForeignKeyConstraint(
            ["block_id"], ["atqc.block.id"], name=op.f("fk_control_measurement_block_id")
        ),
        sa.ForeignKeyConstraint(
            ["group_id"],
            ["atqc.observation_group.id"],
            name=op.f("fk_control_measurement_group_id"),
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_control_measurement")),
        sa.UniqueConstraint("point_id", name=op.f("uq_control_measurement_point_id")),
        schema="atqc",
    )
    op.create_index(
        op.f("ix_control_measurement_block_id"),
        "control_measurement",
        ["block_id"],
        unique=False,
        schema="atqc",
    )
    op.create_geospatial_table(
        "photo",
        sa.Column("id", sa.BigInteger(), autoincrement=True, nullable=False),
        sa.Column("block_id", sa.BigInteger(), nullable=False),
        sa.Column("name", sa.Text(), nullable=False),
        sa.Column("camera_id", sa.BigInteger(), nullable=False),
        sa.Column("strip_id", sa.BigInteger(), nullable=True),
        sa.Column("gnss_profile_id", sa.BigInteger(), nullable=True),
        sa.Column("exposure_time", sa.Double(), nullable=True),
        sa.Column("x0", sa.Double(), nullable=True),
        sa.Column("y0", sa.Double(), nullable=True),
        sa.Column("z0", sa.Double(), nullable=True),
        sa.Column("omega", sa.Double(), nullable=True),
        sa.Column("phi", sa.Double(), nullable=True),
        sa.Column("kappa", sa.Double(), nullable=True),
        sa.Column("omega_delivered", sa.Double(), nullable=True),
        sa.Column("phi_delivered", sa.Double(), nullable=True),
        sa.Column("kappa_delivered", sa.Double(), nullable=True),
        sa.Column(
            "centre",
            Geometry(
                geometry_type="POINTZ",
                dimension=3,
                spatial_index=False,
                from_text="ST_GeomFromEWKT",
                name="geometry",
            ),
            nullable=True,
        ),
        sa.ForeignKeyConstraint(["block_id"], ["atqc.block.id"], name=op.f("fk_photo_block_id")),
        sa.ForeignKeyConstraint(["camera_id"], ["atqc.camera.id"], name=op.f("fk_photo_camera_id")),
        sa.ForeignKeyConstraint(
            ["gnss_profile_id"], ["atqc.gnss_profile.id"], name=op.f("fk_photo_gnss_profile_id")
        ),
        sa.ForeignKeyConstraint(["strip_id"], ["atqc.strip.id"], name=op.f("fk_photo_strip_id")),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_photo")),
        sa.UniqueConstraint("block_id", "id", name=op.f("uq_photo_block_id_id")),
        sa.UniqueConstraint("block_id", "name", name=op.f("uq_photo_block_id_name")),
        schema="atqc",
    )
    op.create_index(op.f("ix_photo_block_id"), "photo", ["block_id"], unique=False, schema="atqc")
    op.create_geospatial_index(
        "ix_photo_centre",
        "photo",
        ["centre"],
        unique=False,
        schema="atqc",
        postgresql_using="gist",
        postgresql_ops={},
    )
    op.create_geospatial_table(
        "gnss_measurement",
        sa.Column("id", sa.BigInteger(), autoincrement=True, nullable=False),
        sa.Column("block_id", sa.BigInteger(), nullable=False),
        sa.Column("photo_id", sa.BigInteger(), nullable=False),
        sa.Column("group_id", sa.BigInteger(), nullable=False),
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
            ),
            nullable=True,
        ),
        sa.CheckConstraint(
            "sigma_x IS NULL OR sigma_x > 0", name=op.f("ck_gnss_measurement_sigma_x_positive")
        ),
        sa.CheckConstraint(
            "sigma_y IS NULL OR sigma_y > 0", name=op.f("ck_gnss_measurement_sigma_y_positive")
        ),
        sa.CheckConstraint(
            "sigma_z IS NULL OR sigma_z > 0", name=op.f("ck_gnss_measurement_sigma_z_positive")
        ),
        sa.ForeignKeyConstraint(
            ["block_id"], ["atqc.block.id"], name=op.f("fk_gnss_measurement_block_id")
        ),
        sa.ForeignKeyConstraint(
            ["group_id"], ["atqc.observation_group.id"], name=op.f("fk_gnss_measurement_group_id")
        ),
        sa.ForeignKeyConstraint(
            ["photo_id"], ["atqc.photo.id"], name=op.f("fk_gnss_measurement_photo_id")
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_gnss_measurement")),
        sa.UniqueConstraint("photo_id", name=op.f("uq_gnss_measurement_photo_id")),
        schema="atqc",
    )
    op.create_index(
        op.f("ix_gnss_measurement_block_id"),
        "gnss_measurement",
        ["block_id"],
        unique=False,
        schema="atqc",
    )
    op.create_geospatial_index(
        "ix_gnss_measurement_geom",
        "gnss_measurement",
        ["geom"],
        unique=False,
        schema="atqc",
        postgresql_using="gist",
        postgresql_ops={},
    )
    op.create_table(
        "image_measurement",
        sa.Column("block_id", sa.BigInteger(), nullable=False),
        sa.Column("id", sa.BigInteger(), autoincrement=True, nullable=False),
        sa.Column("photo_id", sa.BigInteger(), nullable=False),
        sa.Column("point_id", sa.BigInteger(), nullable=False),
        sa.Column("group_id", sa.BigInteger(), nullable=False),
        sa.Column("x_delivered", sa.Double(), nullable=False),
        sa.Column("y_delivered", sa.Double(), nullable=False),
        sa.Column("x_mm", sa.Double(), nullable=False),
        sa.Column("y_mm", sa.Double(), nullable=False),
        sa.Column("sigma", sa.Double(), nullable=True),
        sa.CheckConstraint(
            "sigma IS NULL OR sigma > 0", name=op.f("ck_image_measurement_sigma_positive")
        ),
        sa.ForeignKeyConstraint(
            ["block_id", "group_id"],
            ["atqc.observation_group.block_id", "atqc.observation_group.id"],
            name=op.f("fk_image_measurement_block_id_group_id"),
        ),
        sa.ForeignKeyConstraint(
            ["block_id", "photo_id"],
            ["atqc.photo.block_id", "atqc.photo.id"],
            name=op.f("fk_image_measurement_block_id_photo_id"),
        ),
        sa.ForeignKeyConstraint(
            ["block_id", "point_id"],
            ["atqc.object_point.block_id", "atqc.object_point.id"],
            name=op.f("fk_image_measurement_block_id_point_id"),
        ),
        sa.ForeignKeyConstraint(
            ["block_id"], ["atqc.block.id"], name=op.f("fk_image_measurement_block_id")
        ),
        sa.PrimaryKeyConstraint("block_id", "id", name=op.f("pk_image_measurement")),
        sa.UniqueConstraint(
            "block_id",
            "photo_id",
            "point_id",
            name=op.f("uq_image_measurement_block_id_photo_id_point_id"),
        ),
        schema="atqc",
        postgresql_partition_by="LIST (block_id)",
    )
    op.create_index(
        "ix_image_measurement_block_id_point_id",
        "image_measurement",
        ["block_id", "point_id"],
        unique=False,
        schema="atqc",
    )
    op.create_table(
        "imu_measurement",
        sa.Column("id", sa.BigInteger(), autoincrement=True, nullable=False),
        sa.Column("block_id", sa.BigInteger(), nullable=False),
        sa.Column("photo_id", sa.BigInteger(), nullable=False),
        sa.Column("group_id", sa.BigInteger(), nullable=False),
        sa.Column("omega", sa.Double(), nullable=False),
        sa.Column("phi", sa.Double(), nullable=False),
        sa.Column("kappa", sa.Double(), nullable=False),
        sa.Column("omega_delivered", sa.Double(), nullable=False),
        sa.Column("phi_delivered", sa.Double(), nullable=False),
        sa.Column("kappa_delivered", sa.Double(), nullable=False),
        sa.Column("sigma_omega", sa.Double(), nullable=True),
        sa.Column("sigma_phi", sa.Double(), nullable=True),
        sa.Column("sigma_kappa", sa.Double(), nullable=True),
        sa.CheckConstraint(
            "sigma_kappa IS NULL OR sigma_kappa > 0",
            name=op.f("ck_imu_measurement_sigma_kappa_positive"),
        ),
        sa.CheckConstraint(
            "sigma_omega IS NULL OR sigma_omega > 0",
            name=op.f("ck_imu_measurement_sigma_omega_positive"),
        ),
        sa.CheckConstraint(
            "sigma_phi IS NULL OR sigma_phi > 0", name=op.f("ck_imu_measurement_sigma_phi_positive")
        ),
        sa.ForeignKeyConstraint(
            ["block_id"], ["atqc.block.id"], name=op.f("fk_imu_measurement_block_id")
        ),
        sa.ForeignKeyConstraint(
            ["group_id"], ["atqc.observation_group.id"], name=op.f("fk_imu_measurement_group_id")
        ),
        sa.ForeignKeyConstraint(
            ["photo_id"], ["atqc.photo.id"], name=op.f("fk_imu_measurement_photo_id")
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_imu_measurement")),
        sa.UniqueConstraint("photo_id", name=op.f("uq_imu_measurement_photo_id")),
        schema="atqc",
    )
    op.create_index(
        op.f("ix_imu_measurement_block_id"),
        "imu_measurement",
        ["block_id"],
        unique=False,
        schema="atqc",
    )
    op.execute(FORBID_CHANGE)
    for table in ARCHIVE_TABLES:
        op.execute(
            f"CREATE TRIGGER {table}_immutable BEFORE UPDATE OR DELETE ON atqc.{table} "
            "FOR EACH ROW EXECUTE FUNCTION atqc.forbid_archive_change()"
        )
        op.execute(
            f"CREATE TRIGGER {table}_no_truncate BEFORE TRUNCATE ON atqc.{table} "
            "FOR EACH STATEMENT EXECUTE FUNCTION atqc.forbid_archive_change()"
        )


def downgrade() -> None:
    op.drop_index(op.f("ix_imu_measurement_block_id"), table_name="imu_measurement", schema="atqc")
    op.drop_table("imu_measurement", schema="atqc")
    op.drop_index(
        "ix_image_measurement_block_id_point_id", table_name="image_measurement", schema="atqc"
    )
    op.drop_table("image_measurement", schema="atqc")
    op.drop_geospatial_index(
        "ix_gnss_measurement_geom",
        table_name="gnss_measurement",
        schema="atqc",
        postgresql_using="gist",
        column_name="geom",
    )
    op.drop_index(
        op.f("ix_gnss_measurement_block_id"), table_name="gnss_measurement", schema="atqc"
    )
    op.drop_geospatial_table("gnss_measurement", schema="atqc")
    op.drop_geospatial_index(
        "ix_photo_centre",
        table_name="photo",
        schema="atqc",
        postgresql_using="gist",
        column_name="centre",
    )
    op.drop_index(op.f("ix_photo_block_id"), table_name="photo", schema="atqc")
    op.drop_geospatial_table("photo", schema="atqc")
    op.drop_index(
        op.f("ix_control_measurement_block_id"), table_name="control_measurement", schema="atqc"
    )
    op.drop_table("control_measurement", schema="atqc")
    op.drop_index(
        op.f("ix_contractor_group_result_block_id"),
        table_name="contractor_group_result",
        schema="atqc",
    )
    op.drop_table("contractor_group_result", schema="atqc")
    op.drop_index(op.f("ix_strip_block_id"), table_name="strip", schema="atqc")
    op.drop_table("strip", schema="atqc")
    op.drop_index(
        op.f("ix_observation_group_block_id"), table_name="observation_group", schema="atqc"
    )
    op.drop_table("observation_group", schema="atqc")
    op.drop_geospatial_index(
        "ix_object_point_geom",
        table_name="object_point",
        schema="atqc",
        postgresql_using="gist",
        column_name="geom",
    )
    op.drop_geospatial_table("object_point", schema="atqc")
    op.drop_index(op.f("ix_gnss_profile_block_id"), table_name="gnss_profile", schema="atqc")
    op.drop_table("gnss_profile", schema="atqc")
    op.drop_index(
        op.f("ix_contractor_report_block_id"), table_name="contractor_report", schema="atqc"
    )
    op.drop_table("contractor_report", schema="atqc")
    op.drop_index(op.f("ix_camera_block_id"), table_name="camera", schema="atqc")
    op.drop_table("camera", schema="atqc")
    op.drop_index(op.f("ix_block_source_hash"), table_name="block", schema="atqc")
    op.drop_geospatial_index(
        "ix_block_footprint",
        table_name="block",
        schema="atqc",
        postgresql_using="gist",
        column_name="footprint",
    )
    op.drop_geospatial_table("block", schema="atqc")
    op.drop_table("project", schema="atqc")
    op.drop_table("contractor", schema="atqc")
    op.execute("DROP FUNCTION atqc.forbid_archive_change()")
