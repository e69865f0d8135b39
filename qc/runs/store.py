"""Write every result of a QC run to the run tables, in the caller's one transaction.

The rows come from the typed QC result (:class:`QualityControlResult`); the JSON summary is
stored with the run by the queue, for output only. Rows are bulk-loaded with binary COPY; the
per-observation rows go into a partition of their own (``run_observation_r<run id>``) that is
attached after the load. The transaction first asserts the run's claim (the database refuses
result rows and the partition in any other transaction, and clears leftovers of earlier
attempts).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
import psycopg

from qc.database.bulk import (
    FLOAT8,
    INT8,
    Column,
    attach_partition,
    copy_columns,
    copy_rows,
    new_partition,
    point_column,
)
from qc.database.connection import sql
from qc.runs import queue
from qc.runs.queue import Claim
from qc.runs.summary import UNIT, num
from qc.runs.worker import LeaseLost
from solver.adjustment.result import AdjustmentResult, IterationRecord
from solver.reliability.gnss_stage import GnssStage
from solver.reliability.quality import QualityControlResult
from solver.reliability.redundancy import LinearizedObservations
from solver.reliability.result import GroupStatistics, ReliabilityResult

IntArray = npt.NDArray[np.int64]
KINDS = ("image", "control", "gnss", "imu")


@dataclass(frozen=True)
class BlockIds:
    """Database ids aligned with a solver block's arrays (photos, points, groups, rows)."""

    photo: IntArray
    point: IntArray
    group: dict[str, int]
    measurement: dict[str, IntArray]
    srid: int


@dataclass(frozen=True)
class Stage:
    """One adjustment of a run's history: ``stage`` (adjustment / vce / snooping), ``round``."""

    stage: str
    round: int
    history: tuple[IterationRecord, ...]
    detail: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class RunOutcome:
    """What a QC run computed (``qc``: the final adjustment, its reliability, the group scale
    factors, the parameter tests), its history, and the JSON summary built from it."""

    qc: QualityControlResult
    stages: tuple[Stage, ...]
    summary: dict[str, Any]
    timings: dict[str, float]
    gnss: GnssStage | None = None

    @property
    def adjustment(self) -> AdjustmentResult:
        return self.qc.adjustment

    @property
    def reliability(self) -> ReliabilityResult:
        return self.qc.reliability

    @property
    def observations(self) -> LinearizedObservations:
        return self.qc.observations


def store(conn: psycopg.Connection, claim: Claim, ids: BlockIds, out: RunOutcome
          ) -> dict[str, int]:
    """Insert all results of the claimed run; returns the number of rows per table.

    The claim is asserted first in the caller's transaction, which must then mark the run
    succeeded (:func:`queue.succeed`); :class:`LeaseLost` when the claim is not held."""
    run_id = _assert_claim(conn, claim)
    counts = {
        "run_photo": _photos(conn, run_id, ids, out),
        "run_point": _points(conn, run_id, ids, out),
        "run_parameter": _parameters(conn, run_id, out),
        "run_check_point": _check_points(conn, run_id, ids, out),
        "run_group": _groups(conn, run_id, ids, out),
        "run_iteration": _iterations(conn, run_id, out),
        "run_gnss_finding": _gnss_findings(conn, run_id, ids, out),
        # last: attaching its partition locks run_observation against readers to the commit
        "run_observation": _observations(conn, run_id, ids, out),
    }
    return counts


def _assert_claim(conn: psycopg.Connection, claim: Claim) -> int:
    """Assert ``claim`` in the transaction (clearing leftovers of earlier attempts); its run
    id."""
    if not queue.assert_claim(conn, claim):
        raise LeaseLost(f"run {claim.run_id}: lease lost before the results were written")
    return claim.run_id


def _observations(conn: psycopg.Connection, run_id: int, ids: BlockIds, out: RunOutcome) -> int:
    """Per-observation rows, bulk-copied from numpy columns into the run's own partition."""
    obs, st = out.observations, out.reliability.observations
    kind_of_group = np.array([KINDS.index(g.kind) for g in obs.groups], dtype=np.int64)
    kind = kind_of_group[obs.group]
    measurement = np.full(obs.n_rows, -1, dtype=np.int64)
    for k, name in enumerate(KINDS):
        sel = kind == k
        measurement[sel] = ids.measurement[name][obs.source_row[sel]]
    photo = np.where(obs.photo >= 0, ids.photo[np.maximum(obs.photo, 0)], -1)
    point = np.where(obs.point >= 0, ids.point[np.maximum(obs.point, 0)], -1)
    group = _group_ids(obs, ids)
    table = new_partition(conn, "run_observation", run_id)
    copy_columns(conn, f"atqc.{table}", [
        Column("run_id", np.full(obs.n_rows, run_id, dtype=np.int64)),
        Column("id", np.arange(obs.n_rows, dtype=np.int64)),
        Column("kind", np.array(KINDS)[kind]),
        Column("measurement_id", measurement),
        Column("group_id", group, group < 0),
        Column("photo_id", photo, photo < 0),
        Column("point_id", point, point < 0),
        Column("component", obs.component.astype(np.int16)),
        Column("residual", np.asarray(st.residual, dtype=np.float64)),
        Column("sigma", np.asarray(st.sigma, dtype=np.float64)),
        Column("redundancy", np.asarray(st.redundancy, dtype=np.float64)),
        Column("w_test", np.asarray(st.w_test, dtype=np.float64)),
        Column("mdb", np.asarray(st.mdb, dtype=np.float64)),
        Column("external_effect", np.fmax(st.centre_effect, st.point_effect)),
        Column("testable", st.testable.astype(bool)),
        Column("rejected_round", st.rejected_round.astype(np.int16), st.rejected_round < 0),
        Column("rejection_w", np.asarray(st.rejection_w, dtype=np.float64)),
    ])
    attach_partition(conn, "run_observation", run_id)
    return obs.n_rows


def archive_group(ids: BlockIds, name: str) -> int | None:
    """The archive id of a solver group; a split group (``name.part`` for control, ``name[P01]``
    for a GNSS profile) maps to its parent."""
    if name in ids.group:
        return ids.group[name]
    return ids.group.get(name.split("[", 1)[0].rsplit(".", 1)[0])


def _group_ids(obs: LinearizedObservations, ids: BlockIds) -> IntArray:
    per_group = np.array([archive_group(ids, g.name) or -1 for g in obs.groups], dtype=np.int64)
    return per_group[obs.group]


def _photos(conn: psycopg.Connection, run_id: int, ids: BlockIds, out: RunOutcome) -> int:
    eo = out.adjustment.exterior_orientation
    n = len(eo)
    sig = out.reliability.precision.camera_sigma[: 6 * n].reshape(n, 6)
    names = ("x0", "y0", "z0", "omega", "phi", "kappa")
    return copy_columns(conn, "atqc.run_photo", [
        Column("run_id", np.full(n, run_id, dtype=np.int64)), Column("photo_id", ids.photo),
        *[Column(c, eo[:, j].astype(np.float64)) for j, c in enumerate(names)],
        *[Column(f"sigma_{c}", sig[:, j].astype(np.float64)) for j, c in enumerate(names)],
        point_column("centre", eo[:, :3], ids.srid)])


def _points(conn: psycopg.Connection, run_id: int, ids: BlockIds, out: RunOutcome) -> int:
    res = out.adjustment
    sig = out.reliability.precision.point_sigma
    idx = np.flatnonzero(res.point_adjusted & np.isfinite(res.point_xyz).all(axis=1))
    xyz = res.point_xyz[idx]
    return copy_columns(conn, "atqc.run_point", [
        Column("run_id", np.full(len(idx), run_id, dtype=np.int64)),
        Column("point_id", ids.point[idx]),
        *[Column(c, xyz[:, j].astype(np.float64)) for j, c in enumerate("xyz")],
        *[Column(f"sigma_{c}", sig[idx, j].astype(np.float64)) for j, c in enumerate("xyz")],
        point_column("geom", xyz, ids.srid)])


def parameter_kind(name: str) -> str:
    """``ap``, ``lever_arm``, ``gnss_shift``, ``gnss_drift`` or ``boresight`` of a name."""
    return name.split("[", 1)[0]


def _parameters(conn: psycopg.Connection, run_id: int, out: RunOutcome) -> int:
    res, tests = out.adjustment, out.qc.parameters
    n_eo = 6 * len(res.photo_ids)
    sig = out.reliability.precision.camera_sigma[n_eo:n_eo + len(res.global_names)]
    rows = []
    for j, (name, value, s) in enumerate(zip(res.global_names, res.global_values, sig,
                                             strict=True)):
        sigma = num(s)
        significant = bool(tests.significant[j]) if (tests is not None and sigma) else None
        rows.append((run_id, name, parameter_kind(name), float(value), sigma, significant))
    copy_rows(conn, "atqc.run_parameter",
              ("run_id", "name", "kind", "value", "sigma", "significant"),
              [INT8, "text", "text", FLOAT8, FLOAT8, "bool"], rows)
    return len(rows)


def _check_points(conn: psycopg.Connection, run_id: int, ids: BlockIds, out: RunOutcome) -> int:
    cp = out.adjustment.check_points
    index = {name: i for i, name in enumerate(out.adjustment.point_ids)}
    rows = [(run_id, int(ids.point[index[p]]), *map(num, d))
            for p, d in zip(cp.point_ids, cp.differences, strict=True)]
    copy_rows(conn, "atqc.run_check_point", ("run_id", "point_id", "dx", "dy", "dz"),
              [INT8, INT8, FLOAT8, FLOAT8, FLOAT8], rows)
    return len(rows)


def _groups(conn: psycopg.Connection, run_id: int, ids: BlockIds, out: RunOutcome) -> int:
    """One row per group of the final adjustment (its figures, in the group's unit)."""
    rows = [_group_row(run_id, ids, g, float(scale))
            for g, scale in zip(out.reliability.groups, out.qc.scale, strict=True)]
    copy_rows(conn, "atqc.run_group", (
        "run_id", "group_id", "name", "kind", "unit", "n", "sigma_apriori", "sigma_verified",
        "variance_factor", "redundancy_sum", "n_x", "n_y", "n_z", "global_redundancy_x",
        "global_redundancy_y", "global_redundancy_z", "rms_x", "rms_y", "rms_z", "mean_mdb_x",
        "mean_mdb_y", "mean_mdb_z", "sigma_apriori_x", "sigma_apriori_y", "sigma_apriori_z",
        "sigma_verified_x", "sigma_verified_y", "sigma_verified_z", "rms_ratio_x",
        "rms_ratio_y", "rms_ratio_z"),
        [INT8, INT8, "text", "text", "text", "int4"] + [FLOAT8] * 4 + ["int4"] * 3
        + [FLOAT8] * 18, rows)
    return len(rows)


def _group_row(run_id: int, ids: BlockIds, g: GroupStatistics, scale: float
               ) -> tuple[Any, ...]:
    """A-priori sigma = verified / ``scale`` (the group's VCE factor); per component, the
    verified sigma is the RMS of the rows' sigmas of the final adjustment."""
    unit, k = UNIT[g.kind]
    verified = g.sigma_verified if g.sigma_verified is not None else g.sigma_apriori
    by = {c.component: c for c in g.components}

    def per(attr: str, scale: float | None) -> list[Any]:
        values = [getattr(by[c], attr) if c in by else None for c in "xyz"]
        return values if scale is None else [num(v, scale) for v in values]

    return (run_id, archive_group(ids, g.name), g.name, g.kind, unit,
            sum(c.n for c in g.components), num(verified / scale, k), num(g.sigma_verified, k),
            num(g.variance_factor), num(g.redundancy_sum), *per("n", None),
            *per("global_redundancy", 1.0), *per("rms", k), *per("mean_mdb", k),
            *per("sigma_rms", k / scale), *per("sigma_rms", k), *per("rms_ratio", 1.0))


def _gnss_findings(conn: psycopg.Connection, run_id: int, ids: BlockIds, out: RunOutcome
                   ) -> int:
    """The findings of the run's GNSS check stage (none when it did not run)."""
    if out.gnss is None:
        return 0
    rows = []
    for k, f in enumerate(out.gnss.findings, start=1):
        sigma = f.sigma if f.sigma is not None else (None, None, None)
        rows.append({
            "run_id": run_id, "id": k, "profile": f.profile, "test": f.test, "kind": f.kind,
            "photo_id": int(ids.photo[f.photo]) if f.photo >= 0 else None,
            "component": "xyz"[f.component] if f.component >= 0 else None,
            **{f"size_{c}": num(v) for c, v in zip("xyz", f.size, strict=True)},
            **{f"sigma_{c}": num(v) for c, v in zip("xyz", sigma, strict=True)},
            "test_value": num(f.test_value), "action": f.action})
    with conn.cursor() as cur:
        cur.executemany(sql("runs/insert_gnss_finding.sql"), rows)
    return len(rows)


def _iterations(conn: psycopg.Connection, run_id: int, out: RunOutcome) -> int:
    from psycopg.types.json import Jsonb

    rows: list[tuple[Any, ...]] = []
    for stage in out.stages:
        if not stage.history:  # a VCE or snooping stage: its figures are in the detail
            rows.append((run_id, len(rows) + 1, stage.stage, stage.round, 0, None, None, None,
                         None, Jsonb(stage.detail)))
        for h in stage.history:
            rows.append((run_id, len(rows) + 1, stage.stage, stage.round, h.iteration,
                         num(h.cost), num(h.sigma0), num(h.step), num(h.damping),
                         Jsonb(stage.detail) if h is stage.history[-1] else None))
    with conn.cursor() as cur:
        cur.executemany(sql("runs/insert_iteration.sql"), rows)
    return len(rows)
