"""The run queue in PostgreSQL: every state change is one named SQL statement (``qc/sql/queue``)
calling a database function (revision 0004); the worker role cannot UPDATE the run table.

A claim holds a lease (``lease_expires_at``) that the worker's heartbeat renews; a run whose
lease expired is claimed again by any worker, and ``attempts`` counts the claims. Changes by a
worker are conditioned on (worker, attempt), so a worker that lost its lease can neither
renew it nor finish the run. A failed attempt is queued again after a back-off
(``not_before``); admins cancel and requeue runs.

Results are written in one transaction that first asserts the claim (:func:`assert_claim`)
and ends by marking the run succeeded (:func:`succeed`); the database refuses result rows and
the run's partition in any other transaction, and a claim clears what earlier attempts left.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from typing import Any

import psycopg
from psycopg.rows import dict_row
from psycopg.types.json import Jsonb

from qc.database.connection import fetch_rows, sql
from qc.errors import NotFoundError, QueueError


@dataclass(frozen=True)
class Claim:
    """A run claimed by a worker: its attempt number identifies the claim."""

    run_id: int
    block_id: int
    config: dict[str, Any]
    attempt: int
    max_attempts: int
    worker: str


def config_hash(config: dict[str, Any]) -> str:
    """SHA-256 of the canonical JSON of a run configuration."""
    return hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()


def enqueue(conn: psycopg.Connection, block_id: int, config: dict[str, Any],
            priority: int = 0, max_attempts: int = 3) -> int:
    """Queue a run of ``block_id``; returns the run id."""
    row = conn.execute(sql("queue/enqueue.sql"), {
        "block_id": block_id, "config": Jsonb(config), "config_hash": config_hash(config),
        "priority": priority, "max_attempts": max_attempts}).fetchone()
    assert row is not None
    return int(row[0])


def claim(conn: psycopg.Connection, worker: str, lease_seconds: float) -> Claim | None:
    """Claim the next run (None when there is none); fails runs out of attempts first."""
    row = conn.execute(sql("queue/claim.sql"),
                       {"worker": worker, "lease_seconds": lease_seconds}).fetchone()
    if row is None:
        return None
    return Claim(int(row[0]), int(row[1]), dict(row[2]), int(row[3]), int(row[4]), worker)


def _claimed(c: Claim) -> dict[str, Any]:
    return {"run_id": c.run_id, "worker": c.worker, "attempt": c.attempt}


def heartbeat(conn: psycopg.Connection, c: Claim, lease_seconds: float,
              progress: dict[str, Any]) -> bool:
    """Renew the lease and store progress; False when the lease was lost."""
    row = conn.execute(sql("queue/heartbeat.sql"), {
        **_claimed(c), "lease_seconds": lease_seconds, "progress": Jsonb(progress)}).fetchone()
    return row is not None and row[0] is not None


def assert_claim(conn: psycopg.Connection, c: Claim) -> bool:
    """Assert the claim in the caller's transaction, before it writes the run's results
    (which it must end with :func:`succeed`); clears leftovers of earlier attempts. False
    when the claim was lost."""
    row = conn.execute(sql("queue/assert_claim.sql"), _claimed(c)).fetchone()
    return row is not None and row[0] is not None


def succeed(conn: psycopg.Connection, c: Claim, solver_version: str,
            summary: dict[str, Any], timings: dict[str, Any]) -> bool:
    """Mark the run succeeded (in the results' transaction); False when the lease was lost."""
    row = conn.execute(sql("queue/succeed.sql"), {
        **_claimed(c), "solver_version": solver_version, "summary": Jsonb(summary),
        "timings": Jsonb(timings)}).fetchone()
    return row is not None and row[0] is not None


def fail(conn: psycopg.Connection, c: Claim, error: str, final: bool,
         retry_seconds: float = 0.0) -> str | None:
    """Record a failed attempt; returns the new status ('queued' or 'failed'), None if lost.
    A queued run is not claimed again for ``retry_seconds``."""
    row = conn.execute(sql("queue/fail.sql"), {**_claimed(c), "error": error, "final": final,
                                                "retry_seconds": retry_seconds}).fetchone()
    return None if row is None or row[0] is None else str(row[0])


def release(conn: psycopg.Connection, c: Claim) -> bool:
    """Give the run back to the queue without counting the attempt."""
    row = conn.execute(sql("queue/release.sql"), _claimed(c)).fetchone()
    return row is not None and row[0] is not None


def cancel(conn: psycopg.Connection, run_id: int) -> str:
    """Cancel a queued or running run; returns the status it had."""
    return _admin_change(conn, "queue/cancel.sql", run_id)


def requeue(conn: psycopg.Connection, run_id: int) -> str:
    """Queue a failed or cancelled run again, with all its attempts; returns its old status."""
    return _admin_change(conn, "queue/requeue.sql", run_id)


def _admin_change(conn: psycopg.Connection, name: str, run_id: int) -> str:
    try:
        with conn.transaction():
            row = conn.execute(sql(name), {"run_id": run_id}).fetchone()
    except psycopg.Error as exc:
        if exc.sqlstate == "AQ004":
            raise NotFoundError(f"no run {run_id}") from None
        if exc.sqlstate == "AQ005":
            raise QueueError(exc.diag.message_primary or str(exc)) from None
        raise
    assert row is not None
    return str(row[0])


def runs(conn: psycopg.Connection, block_id: int | None = None,
         limit: int = 50) -> list[dict[str, Any]]:
    """Runs, newest first."""
    with conn.cursor(row_factory=dict_row) as cur:
        return fetch_rows(cur.execute(sql("queue/runs.sql"),
                                      {"block_id": block_id, "limit": limit}))


def run(conn: psycopg.Connection, run_id: int) -> dict[str, Any]:
    """One run, whole."""
    with conn.cursor(row_factory=dict_row) as cur:
        row = cur.execute(sql("queue/run.sql"), {"run_id": run_id}).fetchone()
    if row is None:
        raise NotFoundError(f"no run {run_id}")
    run = dict(row)
    run.pop("results_xact", None)  # the queue's bookkeeping (the transaction of the results)
    return run
