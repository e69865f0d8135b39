"""A worker's QC run of a UAV block flown with a 0.1 s camera-GNSS time offset stores the
offset as a finding of its GNSS check (``run_gnss_finding``, revision 0018)."""

from __future__ import annotations

import uuid
from collections.abc import Iterator

import psycopg
import pytest

from qc.archive.store import archive_block
from qc.database.connection import connect, conninfo, url_with
from qc.exchange.convert import from_solver_block
from qc.runs import queue
from qc.runs.config import RunConfig
from tests.conftest import TEMPLATE
from tests.integration.test_views_runs import run_workers
from tests.unit.test_gnss_latency import LATENCY, _uav

pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def run(server_url: str, template_url: str) -> Iterator[tuple[str, int]]:
    name = f"atqc_test_motion_{uuid.uuid4().hex[:8]}"
    with psycopg.connect(server_url.replace("+psycopg", ""), autocommit=True) as admin:
        admin.execute(f"CREATE DATABASE {name} TEMPLATE {TEMPLATE}")
    url = url_with(server_url, database=name)
    with connect(url) as conn:
        block_id = archive_block(conn, from_solver_block(_uav(latency=LATENCY))).block_id
        run_id = queue.enqueue(conn, block_id, RunConfig().to_json())
    run_workers(url)
    yield url, run_id
    with psycopg.connect(server_url.replace("+psycopg", ""), autocommit=True) as admin:
        admin.execute(f"DROP DATABASE IF EXISTS {name} WITH (FORCE)")


def test_the_time_offset_is_stored_as_a_finding(run: tuple[str, int]) -> None:
    url, run_id = run
    with psycopg.connect(conninfo(url)) as c:
        status = c.execute("SELECT status FROM atqc.adjustment_run WHERE id = %s",
                           (run_id,)).fetchone()
        rows = c.execute("SELECT kind, photo_id, size_x, sigma_x, action FROM "
                         "atqc.run_gnss_finding WHERE run_id = %s AND kind = 'latency'",
                         (run_id,)).fetchall()
    assert status == ("succeeded",)
    ((kind, photo, dt, sigma, action),) = rows
    assert kind == "latency"
    assert photo is None and abs(dt - LATENCY) < 3.0 * sigma
    assert "corrected" in action
