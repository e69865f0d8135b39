"""QC run tables: the queue of adjustment runs and every statistic a run produces.

A run's results are written in one transaction (binary COPY) when the run succeeds, so a
reader sees all of them or none. ``run_observation`` (millions of rows per run) is
partitioned by run: each run's rows are loaded into ``run_observation_r<run id>`` and
attached, so its indexes are built after the load and old runs can be detached or dropped
whole.

Units: residuals, sigmas and MDB in the observation's unit as stored (image mm, control and
GNSS m, IMU rad); per-group sigmas and RMS in the group's unit of ``docs/adjust-json.md``
(image um, lengths m, IMU deg).
"""

from __future__ import annotations

import datetime as dt
from typing import Any

from geoalchemy2 import Geometry
from sqlalchemy import (
    BigInteger,
    Boolean,
    CheckConstraint,
    Double,
    ForeignKey,
    ForeignKeyConstraint,
    Index,
    Integer,
    SmallInteger,
    Text,
    UniqueConstraint,
    func,
    text,
)
from sqlalchemy.dialects.postgresql import JSONB, TIMESTAMP
from sqlalchemy.orm import Mapped, mapped_column

from qc.schema.archive import Base

RUN_STATUSES = ("queued", "running", "succeeded", "failed", "cancelled")


def _run_fk() -> Mapped[int]:
    return mapped_column(BigInteger, ForeignKey("adjustment_run.id", ondelete="CASCADE"),
                         primary_key=True)


class AdjustmentRun(Base):
    """One QC adjustment of one block: queued, claimed by a worker under a lease, finished."""

    __tablename__ = "adjustment_run"
    __table_args__ = (
        CheckConstraint(f"status IN {RUN_STATUSES!r}", name="status_known"),
        CheckConstraint("attempts >= 0 AND max_attempts > 0", name="attempts_valid"),
        Index("ix_adjustment_run_queue", "priority", "id",
              postgresql_where=text("status IN ('queued', 'running')")),
        Index("ix_adjustment_run_block_id_status", "block_id", "status"),
    )
    id: Mapped[int] = mapped_column(BigInteger, primary_key=True, autoincrement=True)
    block_id: Mapped[int] = mapped_column(BigInteger, ForeignKey("block.id"))
    config: Mapped[dict[str, Any]] = mapped_column(JSONB)
    config_hash: Mapped[str] = mapped_column(Text)
    status: Mapped[str] = mapped_column(Text, server_default="queued")
    priority: Mapped[int] = mapped_column(Integer, server_default="0")
    accepted: Mapped[bool] = mapped_column(Boolean, server_default="false")
    queued_at: Mapped[dt.datetime] = mapped_column(TIMESTAMP(timezone=True),
                                                   server_default=func.now())
    started_at: Mapped[dt.datetime | None] = mapped_column(TIMESTAMP(timezone=True))
    finished_at: Mapped[dt.datetime | None] = mapped_column(TIMESTAMP(timezone=True))
    worker: Mapped[str | None] = mapped_column(Text)
    lease_expires_at: Mapped[dt.datetime | None] = mapped_column(TIMESTAMP(timezone=True))
    attempts: Mapped[int] = mapped_column(Integer, server_default="0")
    max_attempts: Mapped[int] = mapped_column(Integer, server_default="3")
    progress: Mapped[dict[str, Any]] = mapped_column(JSONB, server_default=text("'{}'::jsonb"))
    error: Mapped[str | None] = mapped_column(Text)
    solver_version: Mapped[str | None] = mapped_column(Text)
    summary: Mapped[dict[str, Any] | None] = mapped_column(JSONB)
    timings: Mapped[dict[str, Any] | None] = mapped_column(JSONB)
    not_before: Mapped[dt.datetime | None] = mapped_column(TIMESTAMP(timezone=True))
    """A re-queued attempt is not claimed before this (back-off after a failure)."""
    results_xact: Mapped[int | None] = mapped_column(BigInteger)
    """The transaction that asserted the claim to write the results (``atqc.assert_claim``):
    result rows and the run's partition are refused in any other, and it must mark the run
    succeeded (revision 0016)."""


class RunGroup(Base):
    """Per observation group of a run: verified sigma, variance factor, redundancy, RMS.

    ``sigma_apriori`` / ``sigma_verified``: the group's figure, the median of its rows'
    sigmas; ``sigma_apriori_x`` ... ``sigma_verified_z``: per component, the RMS of the rows'
    sigmas (a-priori and as the final adjustment used them); ``rms_ratio_x/y/z``:
    sqrt(mean (v_i / sigma_i)^2) over the component's rows, each against its verified sigma.
    """

    __tablename__ = "run_group"
    id: Mapped[int] = mapped_column(BigInteger, primary_key=True, autoincrement=True)
    run_id: Mapped[int] = mapped_column(BigInteger, ForeignKey("adjustment_run.id",
                                                               ondelete="CASCADE"), index=True)
    group_id: Mapped[int | None] = mapped_column(BigInteger, ForeignKey("observation_group.id"))
    name: Mapped[str] = mapped_column(Text)
    kind: Mapped[str] = mapped_column(Text)
    unit: Mapped[str] = mapped_column(Text)
    n: Mapped[int] = mapped_column(Integer)
    sigma_apriori: Mapped[float | None] = mapped_column(Double)
    sigma_verified: Mapped[float | None] = mapped_column(Double)
    variance_factor: Mapped[float | None] = mapped_column(Double)
    redundancy_sum: Mapped[float | None] = mapped_column(Double)
    n_x: Mapped[int | None] = mapped_column(Integer)
    n_y: Mapped[int | None] = mapped_column(Integer)
    n_z: Mapped[int | None] = mapped_column(Integer)
    global_redundancy_x: Mapped[float | None] = mapped_column(Double)
    global_redundancy_y: Mapped[float | None] = mapped_column(Double)
    global_redundancy_z: Mapped[float | None] = mapped_column(Double)
    rms_x: Mapped[float | None] = mapped_column(Double)
    rms_y: Mapped[float | None] = mapped_column(Double)
    rms_z: Mapped[float | None] = mapped_column(Double)
    mean_mdb_x: Mapped[float | None] = mapped_column(Double)
    mean_mdb_y: Mapped[float | None] = mapped_column(Double)
    mean_mdb_z: Mapped[float | None] = mapped_column(Double)
    sigma_apriori_x: Mapped[float | None] = mapped_column(Double)
    sigma_apriori_y: Mapped[float | None] = mapped_column(Double)
    sigma_apriori_z: Mapped[float | None] = mapped_column(Double)
    sigma_verified_x: Mapped[float | None] = mapped_column(Double)
    sigma_verified_y: Mapped[float | None] = mapped_column(Double)
    sigma_verified_z: Mapped[float | None] = mapped_column(Double)
    rms_ratio_x: Mapped[float | None] = mapped_column(Double)
    rms_ratio_y: Mapped[float | None] = mapped_column(Double)
    rms_ratio_z: Mapped[float | None] = mapped_column(Double)


class RunObservation(Base):
    """Per scalar observation of a run (partitioned by run).

    ``kind`` image / control / gnss / imu and ``measurement_id`` the archive row it comes
    from (image_measurement, control_measurement, ... id); ``component`` 0, 1, 2 = x, y, z
    (IMU: omega, phi, kappa). ``rejected_round`` is the data-snooping round in which the
    observation was rejected (NULL: kept) and ``rejection_w`` the test value that rejected
    it (its w in that round's analysis, on the a-posteriori sigma while the variance
    components were pending); ``testable`` false when r < 0.01.
    """

    __tablename__ = "run_observation"
    __table_args__ = (
        CheckConstraint("kind IN ('image', 'control', 'gnss', 'imu')", name="kind_known"),
        CheckConstraint("component BETWEEN 0 AND 2", name="component_range"),
        Index("ix_run_observation_run_id_w_test", "run_id", "w_test"),
        Index("ix_run_observation_run_id_redundancy", "run_id", "redundancy"),
        Index("ix_run_observation_run_id_kind_measurement_id", "run_id", "kind", "measurement_id"),
        {"postgresql_partition_by": "LIST (run_id)"},
    )
    run_id: Mapped[int] = _run_fk()
    id: Mapped[int] = mapped_column(BigInteger, primary_key=True)
    kind: Mapped[str] = mapped_column(Text)
    measurement_id: Mapped[int] = mapped_column(BigInteger)
    group_id: Mapped[int | None] = mapped_column(BigInteger)
    photo_id: Mapped[int | None] = mapped_column(BigInteger)
    point_id: Mapped[int | None] = mapped_column(BigInteger)
    component: Mapped[int] = mapped_column(SmallInteger)
    residual: Mapped[float | None] = mapped_column(Double)
    sigma: Mapped[float] = mapped_column(Double)
    redundancy: Mapped[float | None] = mapped_column(Double)
    w_test: Mapped[float | None] = mapped_column(Double)
    mdb: Mapped[float | None] = mapped_column(Double)
    external_effect: Mapped[float | None] = mapped_column(Double)
    testable: Mapped[bool] = mapped_column(Boolean)
    rejected_round: Mapped[int | None] = mapped_column(SmallInteger)
    rejection_w: Mapped[float | None] = mapped_column(Double)


class RunPhoto(Base):
    """Adjusted exterior orientation of a photo, with standard deviations."""

    __tablename__ = "run_photo"
    __table_args__ = (Index("ix_run_photo_centre", "centre", postgresql_using="gist"),)
    run_id: Mapped[int] = _run_fk()
    photo_id: Mapped[int] = mapped_column(BigInteger, primary_key=True)
    x0: Mapped[float] = mapped_column(Double)
    y0: Mapped[float] = mapped_column(Double)
    z0: Mapped[float] = mapped_column(Double)
    omega: Mapped[float] = mapped_column(Double)
    phi: Mapped[float] = mapped_column(Double)
    kappa: Mapped[float] = mapped_column(Double)
    sigma_x0: Mapped[float | None] = mapped_column(Double)
    sigma_y0: Mapped[float | None] = mapped_column(Double)
    sigma_z0: Mapped[float | None] = mapped_column(Double)
    sigma_omega: Mapped[float | None] = mapped_column(Double)
    sigma_phi: Mapped[float | None] = mapped_column(Double)
    sigma_kappa: Mapped[float | None] = mapped_column(Double)
    centre: Mapped[Any] = mapped_column(Geometry("POINTZ", srid=-1, spatial_index=False))


class RunPoint(Base):
    """Adjusted object point coordinates with standard deviations."""

    __tablename__ = "run_point"
    __table_args__ = (Index("ix_run_point_geom", "geom", postgresql_using="gist"),)
    run_id: Mapped[int] = _run_fk()
    point_id: Mapped[int] = mapped_column(BigInteger, primary_key=True)
    x: Mapped[float] = mapped_column(Double)
    y: Mapped[float] = mapped_column(Double)
    z: Mapped[float] = mapped_column(Double)
    sigma_x: Mapped[float | None] = mapped_column(Double)
    sigma_y: Mapped[float | None] = mapped_column(Double)
    sigma_z: Mapped[float | None] = mapped_column(Double)
    geom: Mapped[Any] = mapped_column(Geometry("POINTZ", srid=-1, spatial_index=False))


class RunParameter(Base):
    """A global parameter of a run: self-calibration, GNSS shift/drift, lever arm, boresight."""

    __tablename__ = "run_parameter"
    __table_args__ = (UniqueConstraint("run_id", "name"),)
    id: Mapped[int] = mapped_column(BigInteger, primary_key=True, autoincrement=True)
    run_id: Mapped[int] = mapped_column(BigInteger, ForeignKey("adjustment_run.id",
                                                               ondelete="CASCADE"))
    name: Mapped[str] = mapped_column(Text)
    kind: Mapped[str] = mapped_column(Text)
    value: Mapped[float] = mapped_column(Double)
    sigma: Mapped[float | None] = mapped_column(Double)
    significant: Mapped[bool | None] = mapped_column(Boolean)


class RunCheckPoint(Base):
    """Adjusted minus check coordinates of a check point."""

    __tablename__ = "run_check_point"
    run_id: Mapped[int] = _run_fk()
    point_id: Mapped[int] = mapped_column(BigInteger, primary_key=True)
    dx: Mapped[float | None] = mapped_column(Double)
    dy: Mapped[float | None] = mapped_column(Double)
    dz: Mapped[float | None] = mapped_column(Double)


class RunGnssFinding(Base):
    """A finding of the GNSS profile check that ran as the run's first stage: ``test``
    'snooping' (it decides) or 'neighbour' (the vector neighbour test, reported), ``kind``
    gross / step / drift / shift, the centre's photo (none for a shift or drift), the
    ``component`` of the test value (x/y/z; none: all), the ``size`` per axis [m, drift
    m/s] with its sigma, the ``test_value`` (w, or max |t|) and the ``action`` the run took
    ('left out', 'split: NAME/2', 'estimated', 'reported', ...)."""

    __tablename__ = "run_gnss_finding"
    __table_args__ = (
        CheckConstraint("test IN ('snooping', 'neighbour')", name="test_known"),
        CheckConstraint("kind IN ('gross', 'step', 'drift', 'shift', 'latency', 'lever_arm', "
                        "'alternating')", name="kind_known"),
    )
    run_id: Mapped[int] = _run_fk()
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    profile_id: Mapped[int | None] = mapped_column(BigInteger)
    profile: Mapped[str] = mapped_column(Text)
    test: Mapped[str] = mapped_column(Text)
    kind: Mapped[str] = mapped_column(Text)
    photo_id: Mapped[int | None] = mapped_column(BigInteger)
    component: Mapped[str | None] = mapped_column(Text)
    size_x: Mapped[float | None] = mapped_column(Double)
    size_y: Mapped[float | None] = mapped_column(Double)
    size_z: Mapped[float | None] = mapped_column(Double)
    sigma_x: Mapped[float | None] = mapped_column(Double)
    sigma_y: Mapped[float | None] = mapped_column(Double)
    sigma_z: Mapped[float | None] = mapped_column(Double)
    test_value: Mapped[float | None] = mapped_column(Double)
    action: Mapped[str] = mapped_column(Text)


class RunIteration(Base):
    """History of a run: each Gauss-Newton iteration of each stage (adjustment, VCE round,
    data-snooping round)."""

    __tablename__ = "run_iteration"
    __table_args__ = (ForeignKeyConstraint(["run_id"], ["adjustment_run.id"],
                                           ondelete="CASCADE"),)
    run_id: Mapped[int] = mapped_column(BigInteger, primary_key=True)
    seq: Mapped[int] = mapped_column(Integer, primary_key=True)
    stage: Mapped[str] = mapped_column(Text)
    round: Mapped[int] = mapped_column(Integer)
    iteration: Mapped[int] = mapped_column(Integer)
    cost: Mapped[float | None] = mapped_column(Double)
    sigma0: Mapped[float | None] = mapped_column(Double)
    step: Mapped[float | None] = mapped_column(Double)
    damping: Mapped[float | None] = mapped_column(Double)
    detail: Mapped[dict[str, Any] | None] = mapped_column(JSONB)
