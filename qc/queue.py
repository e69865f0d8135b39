"""The run queue in PostgreSQL: every state change is one named SQL statement (``qc/sql/queue``).

A claim holds a lease (``lease_expires_at``) that the worker's heartbeat renews; a run whose
lease expired is claimed again by any worker, and ``attempts`` counts the claims. Changes by a
worker are conditioned on (worker, attempt), so a worker that lost its lease can neither
renew it nor finish the run.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from typing import Any

import psycopg
from psycopg.rows import dict_row
from psycopg.types.json import Jsonb

from qc.db import sql
from qc.errors import NotFoundError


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
    conn.execute(sql("queue/expire.sql"))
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
    return row is not None


def succeed(conn: psycopg.Connection, c: Claim, solver_version: str,
            summary: dict[str, Any], timings: dict[str, Any]) -> bool:
    """Mark the run succeeded (in the results' transaction); False when the lease was lost."""
    row = conn.execute(sql("queue/succeed.sql"), {
        **_claimed(c), "solver_version": solver_version, "summary": Jsonb(summary),
        "timings": Jsonb(timings)}).fetchone()
    return row is not None


def fail(conn: psycopg.Connection, c: Claim, error: str, final: bool) -> str | None:
    """Record a failed attempt; returns the new status ('queued' or 'failed'), None if lost."""
    row = conn.execute(sql("queue/fail.sql"),
                       {**_claimed(c), "error": error, "final": final}).fetchone()
    return None if row is None else str(row[0])


def release(conn: psycopg.Connection, c: Claim) -> bool:
    """Give the run back to the queue without counting the attempt."""
    return conn.execute(sql("queue/release.sql"), _claimed(c)).fetchone() is not None


def runs(conn: psycopg.Connection, block_id: int | None = None,
         limit: int = 50) -> list[dict[str, Any]]:
    """Runs, newest first."""
    with conn.cursor(row_factory=dict_row) as cur:
        return list(cur.execute(sql("queue/runs.sql"),
                                {"block_id": block_id, "limit": limit}).fetchall())


def run(conn: psycopg.Connection, run_id: int) -> dict[str, Any]:
    """One run, whole."""
    with conn.cursor(row_factory=dict_row) as cur:
        row = cur.execute(sql("queue/run.sql"), {"run_id": run_id}).fetchone()
    if row is None:
        raise NotFoundError(f"no run {run_id}")
    return dict(row)
