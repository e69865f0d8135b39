"""The archive tables of schema ``atqc`` (SQLAlchemy 2 typed models).

Alembic revisions in ``db/migrations`` create the schema; a test checks that these models and
the migrated database do not drift. Archive rows are immutable once written (database
triggers); a correction is a new block version.

Units as stored: lengths in metres, image coordinates in millimetres (fiducial system: origin
at the format centre, x right, y up) next to the values as delivered, angles in radians next to
the values as delivered, image sigmas in micrometres, other sigmas in metres (IMU: radians).
Geometry columns carry the block's SRID (0 for a local engineering frame).
"""

from __future__ import annotations

import datetime as dt
from typing import Any

from geoalchemy2 import Geometry
from sqlalchemy import (
    BigInteger,
    Boolean,
    CheckConstraint,
    Date,
    Double,
    ForeignKey,
    ForeignKeyConstraint,
    Index,
    Integer,
    MetaData,
    Text,
    UniqueConstraint,
    func,
)
from sqlalchemy.dialects.postgresql import JSONB, TIMESTAMP
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column

SCHEMA = "atqc"


class Base(DeclarativeBase):
    metadata = MetaData(
        schema=SCHEMA,
        naming_convention={
            "ix": "ix_%(table_name)s_%(column_0_N_name)s",
            "uq": "uq_%(table_name)s_%(column_0_N_name)s",
            "ck": "ck_%(table_name)s_%(constraint_name)s",
            "fk": "fk_%(table_name)s_%(column_0_N_name)s",
            "pk": "pk_%(table_name)s",
        },
    )


def _pk() -> Mapped[int]:
    return mapped_column(BigInteger, primary_key=True, autoincrement=True)


def _block_fk() -> Mapped[int]:
    return mapped_column(BigInteger, ForeignKey("block.id"), nullable=False, index=True)


def _point_z() -> Any:
    return mapped_column(Geometry("POINTZ", srid=-1, spatial_index=False), nullable=True)


def _positive(*columns: str) -> list[CheckConstraint]:
    return [CheckConstraint(f"{c} IS NULL OR {c} > 0", name=f"{c}_positive") for c in columns]


class Contractor(Base):
    __tablename__ = "contractor"
    id: Mapped[int] = _pk()
    name: Mapped[str] = mapped_column(Text, unique=True)


class Project(Base):
    __tablename__ = "project"
    __table_args__ = (UniqueConstraint("name", "contractor_id"),)
    id: Mapped[int] = _pk()
    name: Mapped[str] = mapped_column(Text)
    contractor_id: Mapped[int | None] = mapped_column(BigInteger, ForeignKey("contractor.id"))


class Block(Base):
    """One delivered AT block (one version of it)."""

    __tablename__ = "block"
    __table_args__ = (
        UniqueConstraint("name", "version"),
        CheckConstraint("photo_scale IS NULL OR photo_scale > 0", name="photo_scale_positive"),
        CheckConstraint("version > 0", name="version_positive"),
        CheckConstraint("height_type IN ('orthometric', 'ellipsoidal', 'local')",
                        name="height_type_known"),
        CheckConstraint("local_frame OR horizontal_epsg IS NOT NULL", name="crs_given"),
        CheckConstraint("height_type <> 'orthometric' OR vertical_epsg IS NOT NULL",
                        name="orthometric_needs_vertical"),
        CheckConstraint("angle_unit IN ('gon', 'deg', 'rad')", name="angle_unit_known"),
        CheckConstraint("image_unit IN ('mm', 'px')", name="image_unit_known"),
        CheckConstraint("image_origin IN ('centre', 'corner')", name="image_origin_known"),
        CheckConstraint("image_y_axis IN ('up', 'down')", name="image_y_axis_known"),
        Index("ix_block_footprint", "footprint", postgresql_using="gist"),
    )
    id: Mapped[int] = _pk()
    name: Mapped[str] = mapped_column(Text)
    version: Mapped[int] = mapped_column(Integer, default=1)
    project_id: Mapped[int | None] = mapped_column(BigInteger, ForeignKey("project.id"))
    contractor_id: Mapped[int | None] = mapped_column(BigInteger, ForeignKey("contractor.id"))
    description: Mapped[str | None] = mapped_column(Text)
    flown: Mapped[dt.date | None] = mapped_column(Date)
    photo_scale: Mapped[float | None] = mapped_column(Double)
    horizontal_epsg: Mapped[int | None] = mapped_column(Integer)
    vertical_epsg: Mapped[int | None] = mapped_column(Integer)
    height_type: Mapped[str] = mapped_column(Text)
    local_frame: Mapped[bool] = mapped_column(Boolean, default=False)
    srid: Mapped[int] = mapped_column(Integer)
    angle_unit: Mapped[str] = mapped_column(Text)
    image_unit: Mapped[str] = mapped_column(Text)
    image_origin: Mapped[str] = mapped_column(Text)
    image_y_axis: Mapped[str] = mapped_column(Text)
    footprint: Mapped[Any] = mapped_column(
        Geometry("POLYGON", srid=-1, spatial_index=False), nullable=True)
    files: Mapped[dict[str, str]] = mapped_column(JSONB)
    source_hash: Mapped[str] = mapped_column(Text, index=True)
    archived_at: Mapped[dt.datetime] = mapped_column(
        TIMESTAMP(timezone=True), server_default=func.now())
    sealed_at: Mapped[dt.datetime | None] = mapped_column(TIMESTAMP(timezone=True))
    """Set at the end of the block's import; no row can be added to a sealed block."""


class Camera(Base):
    """A camera calibration as delivered with the block."""

    __tablename__ = "camera"
    __table_args__ = (
        UniqueConstraint("block_id", "name"),
        *_positive("principal_distance", "format_width", "format_height", "pixel_size",
                   "pixels_x", "pixels_y"),
        CheckConstraint("distortion_model IN ('none', 'brown', 'opencv', 'metashape', 'pix4d')",
                        name="distortion_model_known"),
    )
    id: Mapped[int] = _pk()
    block_id: Mapped[int] = _block_fk()
    name: Mapped[str] = mapped_column(Text)
    principal_distance: Mapped[float] = mapped_column(Double)
    principal_point_x: Mapped[float] = mapped_column(Double)
    principal_point_y: Mapped[float] = mapped_column(Double)
    format_width: Mapped[float] = mapped_column(Double)
    format_height: Mapped[float] = mapped_column(Double)
    pixel_size: Mapped[float | None] = mapped_column(Double)
    pixels_x: Mapped[int | None] = mapped_column(Integer)
    pixels_y: Mapped[int | None] = mapped_column(Integer)
    distortion_model: Mapped[str] = mapped_column(Text)
    distortion: Mapped[dict[str, float]] = mapped_column(JSONB)
    lever_arm_x: Mapped[float] = mapped_column(Double)
    lever_arm_y: Mapped[float] = mapped_column(Double)
    lever_arm_z: Mapped[float] = mapped_column(Double)


class Strip(Base):
    __tablename__ = "strip"
    __table_args__ = (UniqueConstraint("block_id", "name"),)
    id: Mapped[int] = _pk()
    block_id: Mapped[int] = _block_fk()
    name: Mapped[str] = mapped_column(Text)


class GnssProfile(Base):
    """A GNSS profile and the error model delivered for it."""

    __tablename__ = "gnss_profile"
    __table_args__ = (
        UniqueConstraint("block_id", "name"),
        CheckConstraint("model IN ('none', 'shift', 'shift+drift')", name="model_known"),
    )
    id: Mapped[int] = _pk()
    block_id: Mapped[int] = _block_fk()
    name: Mapped[str] = mapped_column(Text)
    model: Mapped[str] = mapped_column(Text)


class ObservationGroup(Base):
    """A group of observations with its a-priori sigma as delivered."""

    __tablename__ = "observation_group"
    __table_args__ = (
        UniqueConstraint("block_id", "name"),
        UniqueConstraint("block_id", "id"),
        CheckConstraint("kind IN ('image', 'control', 'gnss', 'imu')", name="kind_known"),
        *_positive("sigma", "sigma_horizontal", "sigma_vertical"),
    )
    id: Mapped[int] = _pk()
    block_id: Mapped[int] = _block_fk()
    name: Mapped[str] = mapped_column(Text)
    kind: Mapped[str] = mapped_column(Text)
    sigma: Mapped[float | None] = mapped_column(Double)
    sigma_horizontal: Mapped[float | None] = mapped_column(Double)
    sigma_vertical: Mapped[float | None] = mapped_column(Double)


class Photo(Base):
    __tablename__ = "photo"
    __table_args__ = (UniqueConstraint("block_id", "name"), UniqueConstraint("block_id", "id"),
                      Index("ix_photo_centre", "centre", postgresql_using="gist"))
    id: Mapped[int] = _pk()
    block_id: Mapped[int] = _block_fk()
    name: Mapped[str] = mapped_column(Text)
    camera_id: Mapped[int] = mapped_column(BigInteger, ForeignKey("camera.id"))
    strip_id: Mapped[int | None] = mapped_column(BigInteger, ForeignKey("strip.id"))
    gnss_profile_id: Mapped[int | None] = mapped_column(BigInteger, ForeignKey("gnss_profile.id"))
    exposure_time: Mapped[float | None] = mapped_column(Double)
    x0: Mapped[float | None] = mapped_column(Double)
    y0: Mapped[float | None] = mapped_column(Double)
    z0: Mapped[float | None] = mapped_column(Double)
    omega_delivered: Mapped[float | None] = mapped_column(Double)
    phi_delivered: Mapped[float | None] = mapped_column(Double)
    kappa_delivered: Mapped[float | None] = mapped_column(Double)
    centre: Mapped[Any] = _point_z()


class ObjectPoint(Base):
    """A tie, control or check point; partitioned by block like :class:`ImageMeasurement`."""

    __tablename__ = "object_point"
    __table_args__ = (
        UniqueConstraint("block_id", "name"),
        CheckConstraint("kind IN ('tie', 'control', 'check')", name="kind_known"),
        Index("ix_object_point_geom", "geom", postgresql_using="gist"),
        {"postgresql_partition_by": "LIST (block_id)"},
    )
    block_id: Mapped[int] = mapped_column(BigInteger, ForeignKey("block.id"), primary_key=True)
    id: Mapped[int] = mapped_column(BigInteger, primary_key=True, autoincrement=True)
    name: Mapped[str] = mapped_column(Text)
    kind: Mapped[str] = mapped_column(Text)
    x: Mapped[float | None] = mapped_column(Double)
    y: Mapped[float | None] = mapped_column(Double)
    z: Mapped[float | None] = mapped_column(Double)
    geom: Mapped[Any] = _point_z()


class ImageMeasurement(Base):
    """Image coordinates of one point in one photo: as delivered and in mm.

    Partitioned by block: each import loads its block's rows into a table of their own
    (``image_measurement_b<block id>``) and attaches it, so indexes are built and foreign keys
    checked once per block, after the bulk load.
    """

    __tablename__ = "image_measurement"
    __table_args__ = (
        UniqueConstraint("block_id", "photo_id", "point_id"),
        ForeignKeyConstraint(["block_id", "photo_id"], ["photo.block_id", "photo.id"]),
        ForeignKeyConstraint(["block_id", "point_id"],
                             ["object_point.block_id", "object_point.id"]),
        ForeignKeyConstraint(["block_id", "group_id"],
                             ["observation_group.block_id", "observation_group.id"]),
        Index("ix_image_measurement_block_id_point_id", "block_id", "point_id"),
        *_positive("sigma"),
        {"postgresql_partition_by": "LIST (block_id)"},
    )
    block_id: Mapped[int] = mapped_column(BigInteger, ForeignKey("block.id"), primary_key=True)
    id: Mapped[int] = mapped_column(BigInteger, primary_key=True, autoincrement=True)
    photo_id: Mapped[int] = mapped_column(BigInteger)
    point_id: Mapped[int] = mapped_column(BigInteger)
    group_id: Mapped[int] = mapped_column(BigInteger)
    x_delivered: Mapped[float] = mapped_column(Double)
    y_delivered: Mapped[float] = mapped_column(Double)
    x_mm: Mapped[float] = mapped_column(Double)
    y_mm: Mapped[float] = mapped_column(Double)
    sigma: Mapped[float | None] = mapped_column(Double)


class ControlMeasurement(Base):
    """Ground coordinates of a control or check point, weighted per component."""

    __tablename__ = "control_measurement"
    __table_args__ = (
        UniqueConstraint("point_id"),
        CheckConstraint("use IN ('full', 'horizontal', 'vertical')", name="use_known"),
        CheckConstraint("use = 'vertical' OR (x IS NOT NULL AND y IS NOT NULL)",
                        name="horizontal_given"),
        CheckConstraint("use = 'horizontal' OR z IS NOT NULL", name="height_given"),
        ForeignKeyConstraint(["block_id", "point_id"],
                             ["object_point.block_id", "object_point.id"]),
        *_positive("sigma_x", "sigma_y", "sigma_z"),
    )
    id: Mapped[int] = _pk()
    block_id: Mapped[int] = _block_fk()
    point_id: Mapped[int] = mapped_column(BigInteger)
    group_id: Mapped[int] = mapped_column(BigInteger, ForeignKey("observation_group.id"))
    use: Mapped[str] = mapped_column(Text)
    x: Mapped[float | None] = mapped_column(Double)
    y: Mapped[float | None] = mapped_column(Double)
    z: Mapped[float | None] = mapped_column(Double)
    sigma_x: Mapped[float | None] = mapped_column(Double)
    sigma_y: Mapped[float | None] = mapped_column(Double)
    sigma_z: Mapped[float | None] = mapped_column(Double)


class GnssMeasurement(Base):
    """A GNSS antenna position of a photo (the lever arm is the camera's)."""

    __tablename__ = "gnss_measurement"
    __table_args__ = (UniqueConstraint("photo_id"), *_positive("sigma_x", "sigma_y", "sigma_z"),
                      Index("ix_gnss_measurement_geom", "geom", postgresql_using="gist"))
    id: Mapped[int] = _pk()
    block_id: Mapped[int] = _block_fk()
    photo_id: Mapped[int] = mapped_column(BigInteger, ForeignKey("photo.id"))
    group_id: Mapped[int] = mapped_column(BigInteger, ForeignKey("observation_group.id"))
    x: Mapped[float] = mapped_column(Double)
    y: Mapped[float] = mapped_column(Double)
    z: Mapped[float] = mapped_column(Double)
    sigma_x: Mapped[float | None] = mapped_column(Double)
    sigma_y: Mapped[float | None] = mapped_column(Double)
    sigma_z: Mapped[float | None] = mapped_column(Double)
    geom: Mapped[Any] = _point_z()


class ImuMeasurement(Base):
    """An IMU attitude of a photo as delivered (the block's angle unit; revision 0010)."""

    __tablename__ = "imu_measurement"
    __table_args__ = (UniqueConstraint("photo_id"),
                      *_positive("sigma_omega", "sigma_phi", "sigma_kappa"))
    id: Mapped[int] = _pk()
    block_id: Mapped[int] = _block_fk()
    photo_id: Mapped[int] = mapped_column(BigInteger, ForeignKey("photo.id"))
    group_id: Mapped[int] = mapped_column(BigInteger, ForeignKey("observation_group.id"))
    omega_delivered: Mapped[float] = mapped_column(Double)
    phi_delivered: Mapped[float] = mapped_column(Double)
    kappa_delivered: Mapped[float] = mapped_column(Double)
    sigma_omega: Mapped[float | None] = mapped_column(Double)
    sigma_phi: Mapped[float | None] = mapped_column(Double)
    sigma_kappa: Mapped[float | None] = mapped_column(Double)


class ContractorReport(Base):
    """The contractor's own adjustment report, as stated."""

    __tablename__ = "contractor_report"
    __table_args__ = (UniqueConstraint("block_id"), *_positive("sigma0"))
    id: Mapped[int] = _pk()
    block_id: Mapped[int] = _block_fk()
    sigma0: Mapped[float | None] = mapped_column(Double)
    software: Mapped[str | None] = mapped_column(Text)


class ContractorGroupResult(Base):
    """Per observation group figures from the contractor's report (empty = not stated)."""

    __tablename__ = "contractor_group_result"
    __table_args__ = (
        UniqueConstraint("group_id"),
        *_positive("sigma_apriori", "sigma_verified"),
        *[CheckConstraint(f"redundancy_{c} IS NULL OR redundancy_{c} BETWEEN 0 AND 1",
                          name=f"redundancy_{c}_range") for c in "xyz"],
    )
    id: Mapped[int] = _pk()
    block_id: Mapped[int] = _block_fk()
    group_id: Mapped[int] = mapped_column(BigInteger, ForeignKey("observation_group.id"))
    sigma_apriori: Mapped[float | None] = mapped_column(Double)
    sigma_verified: Mapped[float | None] = mapped_column(Double)
    rms_x: Mapped[float | None] = mapped_column(Double)
    rms_y: Mapped[float | None] = mapped_column(Double)
    rms_z: Mapped[float | None] = mapped_column(Double)
    redundancy_x: Mapped[float | None] = mapped_column(Double)
    redundancy_y: Mapped[float | None] = mapped_column(Double)
    redundancy_z: Mapped[float | None] = mapped_column(Double)


def _report_fk() -> Mapped[int]:
    return mapped_column(BigInteger, ForeignKey("contractor_report.block_id"), nullable=False,
                         index=True)


class ReportedPhoto(Base):
    """A photo's exterior orientation as the contractor's adjustment reports it: the centre in
    metres, angles and their sigmas as delivered (the block's angle unit)."""

    __tablename__ = "reported_photo"
    __table_args__ = (
        UniqueConstraint("photo_id"),
        ForeignKeyConstraint(["block_id", "photo_id"], ["photo.block_id", "photo.id"]),
        *_positive("sigma_x0", "sigma_y0", "sigma_z0", "sigma_omega", "sigma_phi",
                   "sigma_kappa"),
    )
    id: Mapped[int] = _pk()
    block_id: Mapped[int] = _report_fk()
    photo_id: Mapped[int] = mapped_column(BigInteger)
    x0: Mapped[float | None] = mapped_column(Double)
    y0: Mapped[float | None] = mapped_column(Double)
    z0: Mapped[float | None] = mapped_column(Double)
    omega_delivered: Mapped[float | None] = mapped_column(Double)
    phi_delivered: Mapped[float | None] = mapped_column(Double)
    kappa_delivered: Mapped[float | None] = mapped_column(Double)
    sigma_x0: Mapped[float | None] = mapped_column(Double)
    sigma_y0: Mapped[float | None] = mapped_column(Double)
    sigma_z0: Mapped[float | None] = mapped_column(Double)
    sigma_omega: Mapped[float | None] = mapped_column(Double)
    sigma_phi: Mapped[float | None] = mapped_column(Double)
    sigma_kappa: Mapped[float | None] = mapped_column(Double)


class ReportedPoint(Base):
    """An object point (tie, control or check) as the contractor's adjustment reports it, in
    metres, with its reported sigmas."""

    __tablename__ = "reported_point"
    __table_args__ = (
        UniqueConstraint("block_id", "point_id"),
        ForeignKeyConstraint(["block_id", "point_id"],
                             ["object_point.block_id", "object_point.id"]),
        *_positive("sigma_x", "sigma_y", "sigma_z"),
    )
    id: Mapped[int] = _pk()
    block_id: Mapped[int] = _report_fk()
    point_id: Mapped[int] = mapped_column(BigInteger)
    x: Mapped[float | None] = mapped_column(Double)
    y: Mapped[float | None] = mapped_column(Double)
    z: Mapped[float | None] = mapped_column(Double)
    sigma_x: Mapped[float | None] = mapped_column(Double)
    sigma_y: Mapped[float | None] = mapped_column(Double)
    sigma_z: Mapped[float | None] = mapped_column(Double)


class ReadingCheck(Base):
    """The reading check of a delivery with the contractor's orientations: its tie points
    intersected from the delivered orientations and camera and reprojected (RMS of the x and
    y residuals; px NULL when a camera has no pixel size); ``image_sigma_um`` the delivered
    a-priori image sigma it was judged against; ``flagged`` when the RMS is above 1.5 px or
    above 3 times that sigma."""

    __tablename__ = "reading_check"
    __table_args__ = (*_positive("image_sigma_um"),)
    block_id: Mapped[int] = mapped_column(BigInteger, ForeignKey("contractor_report.block_id"),
                                          primary_key=True)
    rms_px: Mapped[float | None] = mapped_column(Double)
    rms_um: Mapped[float | None] = mapped_column(Double)
    n_points: Mapped[int] = mapped_column(Integer, nullable=False)
    n_observations: Mapped[int] = mapped_column(Integer, nullable=False)
    image_sigma_um: Mapped[float | None] = mapped_column(Double)
    flagged: Mapped[bool] = mapped_column(Boolean, nullable=False)


class ReadingCheckPhoto(Base):
    """The reading check per photo: the RMS of its checked image measurements."""

    __tablename__ = "reading_check_photo"
    __table_args__ = (
        ForeignKeyConstraint(["block_id", "photo_id"], ["photo.block_id", "photo.id"]),
    )
    block_id: Mapped[int] = mapped_column(BigInteger, ForeignKey("reading_check.block_id"),
                                          primary_key=True)
    photo_id: Mapped[int] = mapped_column(BigInteger, primary_key=True)
    rms_px: Mapped[float | None] = mapped_column(Double)
    rms_um: Mapped[float | None] = mapped_column(Double)
    n_observations: Mapped[int] = mapped_column(Integer, nullable=False)


ARCHIVE_TABLES: tuple[str, ...] = tuple(
    t.name for t in Base.metadata.sorted_tables if t.name not in ("contractor", "project")
)
