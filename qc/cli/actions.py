"""One function per CLI verb: load -> compute -> save. The CLI only parses and prints."""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from qc.archive.load import find_block, list_blocks, load_block_file
from qc.archive.store import ArchivedBlock, archive_block
from qc.database import cluster
from qc.database.connection import (
    connect,
    fetch_rows,
    redacted,
    sql,
    sqlalchemy_url,
    unreachable,
)
from qc.errors import (
    AdjustmentError,
    AlreadyArchivedError,
    DatabaseError,
    DatabaseUnavailable,
    NotFoundError,
)
from qc.exchange.reader import read_block
from qc.exchange.writer import write_block
from qc.runs import queue
from qc.schema import migrate

if TYPE_CHECKING:  # the solver is imported by the verbs that use it: the CLI starts fast
    from qc.formats.options import Provenance
    from qc.runs.config import RunConfig
    from solver.block import Block
    from solver.reliability.quality import QualityControlResult
    from solver.simulation.simulate import BlockDesign, SimulatedBlock


QUIET_SECONDS = 10.0
"""A queued run that no worker has claimed for this long, with no live lease and nothing
claimed or finished meanwhile, gets the no-live-worker notice."""


def database_url() -> str:
    """``ATQC_DATABASE_URL`` in SQLAlchemy's form (any of the accepted forms), else the
    private cluster's URL (started on demand)."""
    return sqlalchemy_url(cluster.database_url())


def database() -> str:
    """The database URL, with the schema at the newest revision.

    The private cluster is migrated on demand; a server named by ``ATQC_DATABASE_URL`` is
    only checked (its administrator runs ``atqc db upgrade``).
    """
    url = database_url()
    head = migrate.head()
    if _revision(url) != head:
        if os.environ.get("ATQC_DATABASE_URL"):
            raise DatabaseError(f"the database schema is not at revision {head}: "
                                "run `atqc db upgrade`")
        migrate.upgrade(url)
    return url


def _revision(url: str) -> str | None:
    """The schema revision of the database at ``url``; unreachable: DatabaseUnavailable."""
    try:
        return migrate.current(url)
    except Exception as exc:
        reason = unreachable(exc)
        if reason is None:
            raise
        raise reason from None


@dataclass(frozen=True)
class DbStatus:
    url: str
    private: bool
    running: bool
    revision: str | None
    head: str
    error: str | None = None
    home: str | None = None
    warnings: tuple[str, ...] = ()


def db_status() -> DbStatus:
    """Where the database is, whether it runs (can be reached) and its schema revision; for
    the private cluster its home, and warnings about the machine's own server."""
    from qc.database.system_server import trust_warnings

    external = os.environ.get("ATQC_DATABASE_URL")
    if external:
        url = sqlalchemy_url(external)
        try:
            return DbStatus(redacted(url), False, True, _revision(url), migrate.head())
        except DatabaseUnavailable as exc:
            return DbStatus(redacted(url), False, False, None, migrate.head(), str(exc))
    c = cluster.locate()
    warnings = tuple(trust_warnings())
    if not cluster.exists(c):
        return DbStatus("", True, False, None, migrate.head(), "no archive here: `atqc db "
                        "init` creates it", str(c.home), warnings)
    running = cluster.is_running(c)
    url = cluster.url_for(c) if running else ""
    revision = _revision(url) if running else None
    return DbStatus(url, True, running, revision, migrate.head(),
                    None if running else "not running: `atqc db start` starts it",
                    str(c.home), warnings)


def db_init() -> str:
    """Make the private cluster in this user's home (when missing), start and migrate it."""
    url = cluster.init()
    migrate.upgrade(url)
    return url


def db_start() -> str:
    """Start the existing private cluster and migrate it."""
    url = cluster.start()
    migrate.upgrade(url)
    return url


def db_upgrade(revision: str = "head") -> str:
    url = database_url()
    _revision(url)
    migrate.upgrade(url, revision)
    return migrate.current(url) or "base"


def import_block(path: Path, new_version: bool = False,
                 skip_archived: bool = False) -> ArchivedBlock | AlreadyArchivedError:
    """Read, check and archive the block at ``path`` in one transaction.

    With ``skip_archived``, a source that is archived already is not an error: the
    :class:`AlreadyArchivedError` is returned instead of raised.
    """
    block = read_block(path)
    try:
        with connect(database()) as conn:
            return archive_block(conn, block, new_version=new_version)
    except AlreadyArchivedError as exc:
        if skip_archived and not new_version:
            return exc
        raise


def export_block(ref: str, out: Path) -> Path:
    """Write the archived block ``ref`` as delivered into folder ``out``."""
    with connect(database()) as conn:
        block = load_block_file(conn, find_block(conn, ref))
    return write_block(block, out)


def blocks() -> list[dict[str, Any]]:
    with connect(database()) as conn:
        return list_blocks(conn)


def simulate_block(design: BlockDesign, out: Path, name: str | None = None,
                   provenance: Provenance | None = None) -> SimulatedBlock:
    """Simulate a block of ``design`` and write it (exchange format + ``truth/``) to ``out``,
    with ``provenance`` (contractor, project, date flown) in its ``block.toml``."""
    from qc.exchange.convert import from_solver_block
    from qc.exchange.truth import write_truth
    from qc.formats.options import Provenance
    from solver.simulation.simulate import simulate

    sim = simulate(design)
    block = dataclasses.replace(sim.block, name=name) if name else sim.block
    who = provenance or Provenance()
    write_block(from_solver_block(block, sim.photo_strip, contractor=who.contractor,
                                  description=f"simulated: {describe(design)}",
                                  project=who.project, flown=who.flown), out)
    write_truth(sim, out)
    return sim


def describe(design: BlockDesign) -> str:
    return (f"1:{design.photo_scale:.0f}, {design.strips} strips x {design.photos_per_strip} "
            f"photos, {design.photos_per_gcp:g} photos per GCP, "
            f"{design.tie_points_per_photo:g} tie points per photo, seed {design.seed}")


def queue_run(ref: str, config: RunConfig, priority: int = 0) -> int:
    """Queue a QC run of the archived block ``ref``; returns the run id."""
    with connect(database()) as conn:
        return queue.enqueue(conn, find_block(conn, ref), config.to_json(), priority)


def run_status(run_id: int) -> dict[str, Any]:
    with connect(database()) as conn:
        return queue.run(conn, run_id)


def run_details(run_id: int) -> dict[str, list[dict[str, Any]]]:
    """The rejected observations (with the w that rejected each) and the check point
    residuals a run stored."""
    from psycopg.rows import dict_row

    with connect(database()) as conn, conn.cursor(row_factory=dict_row) as cur:
        params = {"run_id": run_id}
        rejected = fetch_rows(cur.execute(sql("reports/rejected.sql"), params))
        points = fetch_rows(cur.execute(sql("reports/check_points.sql"), params))
    return {"rejected": [_rejected_row(r) for r in rejected],
            "check_points": [{"point": p["point"], "dx": p["dx"], "dy": p["dy"], "dz": p["dz"]}
                             for p in points]}


def _rejected_row(r: dict[str, Any]) -> dict[str, Any]:
    return {"round": r["rejected_round"], "w": r["rejection_w"], "kind": r["kind"],
            "group": r["group_name"], "photo": r["photo"], "point": r["point"],
            "component": r["component"], "residual": r["residual"], "sigma": r["sigma"]}


def waiting_notice(run_id: int) -> str | None:
    """What to tell about a queued run that no worker claims: no live worker for a while,
    or how many runs are ahead of it while the workers are busy (None: nothing to say)."""
    from psycopg.rows import dict_row

    with connect(database()) as conn, conn.cursor(row_factory=dict_row) as cur:
        a = cur.execute(sql("queue/activity.sql"), {"run_id": run_id}).fetchone()
    if a is None or a["backing_off"] or a["waited_seconds"] < QUIET_SECONDS:
        return None
    idle = a["idle_seconds"]
    if a["live_leases"] == 0 and (idle is None or idle >= QUIET_SECONDS):
        since = "yet" if idle is None else f"for {QUIET_SECONDS:.0f} s or more"
        return (f"no live worker: no run has been claimed or finished {since} and none is "
                "held under a live lease; start one with `atqc worker`")
    if a["ahead"]:
        return f"{a['ahead']} queued run(s) ahead; {a['live_leases']} held by live workers"
    return None


def list_runs(ref: str | None = None, limit: int = 50) -> list[dict[str, Any]]:
    with connect(database()) as conn:
        block_id = find_block(conn, ref) if ref else None
        return queue.runs(conn, block_id, limit)


def work(once: bool = False, drain: bool = False, lease_seconds: float = 60.0,
         log: Any = print, retry_seconds: float = 30.0) -> int:
    """Run one worker in this process; returns the number of runs that succeeded."""
    from qc.runs.process import process
    from qc.runs.worker import Worker, worker_url

    return Worker(worker_url(database()), process, lease_seconds=lease_seconds,
                  log=log, retry_seconds=retry_seconds).run(once=once, drain=drain)


def cancel_run(run_id: int) -> str:
    """Cancel a queued or running run; returns the status it had."""
    with connect(database()) as conn:
        return queue.cancel(conn, run_id)


def requeue_run(run_id: int) -> str:
    """Queue a failed or cancelled run again with all its attempts; returns its old status."""
    with connect(database()) as conn:
        return queue.requeue(conn, run_id)


@dataclass(frozen=True, eq=False)
class Adjusted:
    """``atqc adjust``: the block, its QC result and the summary; the delivered angle unit
    and the EPSG code of the block's CRS (-1 for a local frame), for the written files."""

    block: Block
    qc: QualityControlResult
    summary: dict[str, Any]
    angle_unit: str = "rad"
    srid: int = -1


def adjust_folder(path: Path, config: RunConfig,
                  progress: Callable[[dict[str, Any]], None] | None = None) -> Adjusted:
    """QC-adjust a block from its exchange-format files, without any database;
    ``progress`` receives the QC run's stage, round, adjustment and iteration. A block the
    solver cannot adjust raises :class:`qc.errors.AdjustmentError` (one clear message)."""
    from qc.exchange.convert import to_solver_block
    from qc.runs.process import gnss_checked, run_quality_control
    from qc.runs.summary import summary
    from solver.errors import SolverError

    bf = read_block(path)
    try:
        block, adjustment, gnss = gnss_checked(to_solver_block(bf), config, progress)
        qc = run_quality_control(block, config, progress, adjustment=adjustment)
    except SolverError as exc:
        raise AdjustmentError(f"{path}: {exc}") from exc
    m = bf.meta
    srid = -1 if m.local or m.horizontal_epsg is None else int(m.horizontal_epsg)
    return Adjusted(block, qc, summary(block.name, qc, gnss, block), m.angle_unit, srid)


def write_adjusted(adjusted: Adjusted, eo: Path | None, points: Path | None) -> list[str]:
    """``atqc adjust --eo/--points``: write the files asked for; returns what was written."""
    from qc.cli.adjust_output import write_orientations, write_points

    done = []
    if eo is not None:
        done.append(f"wrote {write_orientations(adjusted, eo)} adjusted orientations to {eo}")
    if points is not None:
        done.append(f"wrote {write_points(adjusted, points)} adjusted points to {points}")
    return done


def write_observations(adjusted: Adjusted, out: Path) -> int:
    """One CSV row per observation component with its statistics; returns the row count."""
    import csv

    from qc.runs.summary import COMPONENTS

    b, qc = adjusted.block, adjusted.qc
    obs, st = qc.observations, qc.reliability.observations
    kinds = [g.kind for g in obs.groups]
    with out.open("w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["observation", "group", "photo", "point", "component", "residual", "sigma",
                    "redundancy", "w_test", "mdb", "testable", "rejected_round",
                    "rejection_w"])
        for i in range(obs.n_rows):
            kind = kinds[obs.group[i]]
            row = int(obs.source_row[i])
            photo = b.photo_ids[obs.photo[i]] if obs.photo[i] >= 0 else ""
            point = b.point_ids[obs.point[i]] if obs.point[i] >= 0 else ""
            if kind == "control":
                point = b.point_ids[b.control.point[row]]
            w.writerow([f"{kind}:{row}", obs.groups[obs.group[i]].name, photo, point,
                        COMPONENTS[kind][obs.component[i]],
                        *[_cell(v) for v in (st.residual[i], st.sigma[i], st.redundancy[i],
                                             st.w_test[i], st.mdb[i])],
                        bool(st.testable[i]),
                        "" if st.rejected_round[i] < 0 else int(st.rejected_round[i]),
                        _cell(st.rejection_w[i])])
    return obs.n_rows


def adjusted_details(adjusted: Adjusted) -> dict[str, list[dict[str, Any]]]:
    """The rejected observations (in the order of rejection, with the w that rejected
    each; residual and sigma in the group's unit) and each check point's residuals [m]."""
    from qc.runs.summary import COMPONENTS, UNIT, num

    b, qc = adjusted.block, adjusted.qc
    obs, st = qc.observations, qc.reliability.observations
    rejected = []
    for i in np.flatnonzero(st.rejected_round >= 0):
        group = obs.groups[obs.group[i]]
        row = int(obs.source_row[i])
        point = b.point_ids[obs.point[i]] if obs.point[i] >= 0 else None
        if group.kind == "control":
            point = b.point_ids[b.control.point[row]]
        f = UNIT[group.kind][1]
        rejected.append({"round": int(st.rejected_round[i]), "w": num(st.rejection_w[i]),
                         "kind": group.kind, "group": group.name,
                         "photo": b.photo_ids[obs.photo[i]] if obs.photo[i] >= 0 else None,
                         "point": point,
                         "component": COMPONENTS[group.kind][obs.component[i]],
                         "residual": num(st.residual[i], f), "sigma": num(st.sigma[i], f)})
    rejected.sort(key=lambda r: r["round"])
    cp = qc.adjustment.check_points
    points = [{"point": name, **{f"d{c}": num(d) for c, d in zip("xyz", row, strict=True)}}
              for name, row in zip(cp.point_ids, cp.differences, strict=True)]
    return {"rejected": rejected, "check_points": points}


def _cell(v: float) -> str:
    return "" if not np.isfinite(v) else repr(float(v))


def qc_rows(name: str, where: Any, **params: Any) -> list[dict[str, Any]]:
    """``atqc qc``: rows of the block-level QC query ``name`` over the blocks ``where``
    (a :class:`qc.queries.views.BlockFilter`) selects."""
    from qc.queries import views as queries

    with connect(database()) as conn:
        return queries.block_query(conn, name, where, **params)


def qc_delivered(ref: str, which: str) -> list[dict[str, Any]]:
    """``atqc qc delivered``: the block's reported orientations and points against its
    newest succeeded run (``which``: summary, photos or points)."""
    from qc.queries import views as queries

    with connect(database()) as conn:
        block_id = find_block(conn, ref)
        found = queries.delivered(conn, block_id, which)
        if not found and not queries.delivered(conn, block_id, "summary"):
            raise NotFoundError(f"block {ref!r} has no reported orientations or points beside "
                                "a succeeded QC run (import its report; run it: atqc run)")
        return found


def qc_place_rows(name: str, where: Any, place: Any, limit: int | None,
                  **params: Any) -> list[dict[str, Any]]:
    """``atqc qc``: rows of a QC query that also filters by place (a
    :class:`qc.queries.views.SpatialFilter`)."""
    from qc.queries import views as queries

    with connect(database()) as conn:
        return queries.spatial_query(conn, name, where, place, limit, **params)


def qc_observations(which: str, where: Any, place: Any, kind: str | None,
                    limit: int | None) -> list[dict[str, Any]]:
    """``atqc qc suspect`` / ``atqc qc weak``: observations of the accepted runs."""
    from qc.queries import views as queries

    with connect(database()) as conn:
        return queries.observations(conn, which, where, place, kind, limit)


def qc_settings(changes: dict[str, float] | None = None) -> list[dict[str, Any]]:
    """``atqc qc settings``: apply ``changes`` (name -> value), return the thresholds."""
    from qc.queries import views as queries

    with connect(database()) as conn:
        for name, value in (changes or {}).items():
            queries.set_setting(conn, name, value)
        if changes:
            queries.check_settings(conn)
        return queries.settings(conn)


def qc_accept(run_id: int) -> None:
    """``atqc qc accept RUN``: make the run its block's accepted result."""
    from qc.queries import views as queries

    with connect(database()) as conn:
        queries.accept_run(conn, run_id)


def predict_design(design: BlockDesign) -> dict[str, Any]:
    """Reliability of a block design before the flight: r_i, MDB and classes per group."""
    from qc.runs.summary import prediction_summary
    from solver.reliability.prediction import predict, true_geometry
    from solver.simulation.simulate import nominal

    sim = nominal(design)
    rel, _ = predict(true_geometry(sim))
    return prediction_summary(sim.block.name, rel)
