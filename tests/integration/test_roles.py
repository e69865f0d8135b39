"""Database roles: readers read, workers write run results only, archives stay untouched."""

from __future__ import annotations

from pathlib import Path

import psycopg
import pytest

from qc.archive.store import archive_block
from qc.database.connection import connect, conninfo, url_with
from qc.exchange.reader import read_block
from qc.runs import queue

pytestmark = pytest.mark.integration


def as_role(url: str, role: str) -> psycopg.Connection:
    return psycopg.connect(conninfo(url_with(url, user=role)), autocommit=True)


@pytest.fixture
def archived(db_url: str, sample_block: Path) -> tuple[int, int]:
    with connect(db_url) as c:
        block_id = archive_block(c, read_block(sample_block)).block_id
        run_id = queue.enqueue(c, block_id, {"version": 1})
    return block_id, run_id


@pytest.mark.parametrize("statement", [
    "INSERT INTO atqc.run_parameter (run_id, name, kind, value) VALUES ({run}, 'x', 'ap', 1)",
    "UPDATE atqc.adjustment_run SET status = 'failed' WHERE id = {run}",
    "INSERT INTO atqc.contractor (name) VALUES ('intruder')",
    "DELETE FROM atqc.adjustment_run WHERE id = {run}",
])
def test_a_reader_cannot_write(db_url: str, archived: tuple[int, int], statement: str) -> None:
    block_id, run_id = archived
    with as_role(db_url, "atqc_reader") as c:
        assert c.execute("SELECT count(*) FROM atqc.image_measurement").fetchone()[0] > 0
        with pytest.raises(psycopg.errors.InsufficientPrivilege):
            c.execute(statement.format(run=run_id, block=block_id))


@pytest.mark.parametrize("statement", [
    "UPDATE atqc.image_measurement SET x_mm = 0 WHERE block_id = {block}",
    "INSERT INTO atqc.gnss_measurement (block_id, photo_id, group_id, x, y, z) "
    "SELECT block_id, photo_id, group_id, x, y, z FROM atqc.gnss_measurement LIMIT 1",
    "DELETE FROM atqc.control_measurement WHERE block_id = {block}",
    "UPDATE atqc.block SET photo_scale = 1 WHERE id = {block}",
    "INSERT INTO atqc.adjustment_run (block_id, config, config_hash) "
    "VALUES ({block}, '{{}}', 'x')",
    "UPDATE atqc.adjustment_run SET block_id = block_id WHERE id = {run}",
])
def test_a_worker_cannot_alter_the_archive(db_url: str, archived: tuple[int, int],
                                           statement: str) -> None:
    block_id, run_id = archived
    with as_role(db_url, "atqc_worker") as c, pytest.raises(
            psycopg.errors.InsufficientPrivilege):
        c.execute(statement.format(run=run_id, block=block_id))


def test_a_worker_claims_and_writes_results(db_url: str, archived: tuple[int, int]) -> None:
    _, run_id = archived
    with as_role(db_url, "atqc_worker") as c:
        claim = queue.claim(c, "w1", 30)
        assert claim is not None and claim.run_id == run_id
        assert queue.heartbeat(c, claim, 30, {"phase": "adjusting"})
        with c.transaction():  # results are written in the claim's own transaction only
            assert queue.assert_claim(c, claim)
            c.execute("INSERT INTO atqc.run_parameter (run_id, name, kind, value) "
                      "VALUES (%s, 'ap[c].b1', 'ap', 0.5)", (run_id,))
            assert queue.succeed(c, claim, "test", {}, {})
