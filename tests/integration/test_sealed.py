"""Sealed blocks and a queue that only claim-checking functions change.

Each statement is what a role could do before revision 0004 (a ghost photo, a control
measurement on a tie point, a partition for the next block, a rewritten run) and must now be
refused by the database itself.
"""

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


ADMIN_INSERTS = [
    # a ghost photo
    "INSERT INTO atqc.photo (block_id, name, camera_id) "
    "SELECT block_id, 'ghost', id FROM atqc.camera WHERE block_id = {block}",
    # a control measurement on a tie point
    "INSERT INTO atqc.control_measurement (block_id, point_id, group_id, use, x, y, z) "
    "SELECT p.block_id, p.id, g.id, 'full', 0, 0, 0 FROM atqc.object_point p "
    "JOIN atqc.observation_group g ON g.block_id = p.block_id AND g.kind = 'control' "
    "WHERE p.block_id = {block} AND p.kind = 'tie' LIMIT 1",
    # a contractor's claim
    "INSERT INTO atqc.contractor_group_result (block_id, group_id, sigma_verified) "
    "SELECT block_id, id, 0.001 FROM atqc.observation_group "
    "WHERE block_id = {block} AND kind = 'image'",
    "INSERT INTO atqc.strip (block_id, name) VALUES ({block}, 'S9')",
    "INSERT INTO atqc.observation_group (block_id, name, kind, sigma) "
    "VALUES ({block}, 'extra', 'image', 1)",
]


@pytest.mark.parametrize("statement", ADMIN_INSERTS)
@pytest.mark.parametrize("role", ["atqc_admin", "postgres"])
def test_no_role_can_add_rows_to_an_archived_block(db_url: str, archived: tuple[int, int],
                                                   statement: str, role: str) -> None:
    block_id, _ = archived
    with as_role(db_url, role) as c, pytest.raises(psycopg.Error) as exc:
        c.execute(statement.format(block=block_id))
    assert exc.value.sqlstate == "AQ001" and "archived" in str(exc.value)


def test_a_block_cannot_be_committed_unsealed(db_url: str) -> None:
    with as_role(db_url, "atqc_admin") as c, pytest.raises(psycopg.Error) as exc:
        c.execute("INSERT INTO atqc.block (name, version, height_type, local_frame, srid, "
                  "angle_unit, image_unit, image_origin, image_y_axis, files, source_hash) "
                  "VALUES ('open', 1, 'local', true, 0, 'rad', 'mm', 'centre', 'up', '{}', 'x')")
    assert exc.value.sqlstate == "AQ002"


def test_a_sealed_block_stays_sealed(db_url: str, archived: tuple[int, int]) -> None:
    block_id, _ = archived
    with as_role(db_url, "postgres") as c, pytest.raises(psycopg.Error) as exc:
        c.execute("UPDATE atqc.block SET sealed_at = NULL WHERE id = %s", (block_id,))
    assert exc.value.sqlstate == "AQ001"


@pytest.mark.parametrize("role", ["atqc_admin", "atqc_worker"])
@pytest.mark.parametrize("call", [
    "SELECT atqc.new_partition('object_point', {next_block})",
    "SELECT atqc.new_partition('image_measurement', {block})",
    "SELECT atqc.attach_partition('object_point', {block})",
    "SELECT atqc.new_partition('run_observation', {run})",
])
def test_partitions_only_for_what_is_being_loaded(db_url: str, archived: tuple[int, int],
                                                 role: str, call: str) -> None:
    block_id, run_id = archived
    with as_role(db_url, role) as c, pytest.raises(psycopg.Error) as exc:
        c.execute(call.format(block=block_id, next_block=block_id + 1, run=run_id))
    assert exc.value.sqlstate in ("AQ001", "42501")  # refused, or no privilege at all


def test_the_next_import_still_succeeds_after_a_partition_attempt(
        db_url: str, archived: tuple[int, int], sample_block: Path, tmp_path: Path) -> None:
    block_id, _ = archived
    with as_role(db_url, "atqc_admin") as c, pytest.raises(psycopg.Error):
        c.execute("SELECT atqc.new_partition('object_point', %s)", (block_id + 1,))
    with connect(db_url) as c:
        again = archive_block(c, read_block(sample_block), new_version=True)
    assert again.version == 2


@pytest.mark.parametrize("statement", [
    "UPDATE atqc.adjustment_run SET status = 'succeeded', summary = '{{}}' WHERE id = {run}",
    "UPDATE atqc.adjustment_run SET progress = '{{}}' WHERE id = {run}",
    "INSERT INTO atqc.adjustment_run (block_id, config, config_hash) "
    "VALUES ({block}, '{{}}', 'x')",
])
def test_a_worker_changes_runs_only_through_the_queue_functions(
        db_url: str, archived: tuple[int, int], statement: str) -> None:
    block_id, run_id = archived
    with as_role(db_url, "atqc_worker") as c, pytest.raises(
            psycopg.errors.InsufficientPrivilege):
        c.execute(statement.format(run=run_id, block=block_id))


def test_an_admin_cannot_queue_a_run_as_succeeded(db_url: str,
                                                  archived: tuple[int, int]) -> None:
    block_id, _ = archived
    with as_role(db_url, "atqc_admin") as c, pytest.raises(
            psycopg.errors.InsufficientPrivilege):
        c.execute("INSERT INTO atqc.adjustment_run (block_id, config, config_hash, status, "
                  "summary) VALUES (%s, '{}', 'x', 'succeeded', '{}')", (block_id,))


def test_no_results_are_added_to_a_finished_run(db_url: str, archived: tuple[int, int]) -> None:
    _, run_id = archived
    with as_role(db_url, "atqc_worker") as c:
        claim = queue.claim(c, "w1", 30)
        assert claim is not None and claim.run_id == run_id
        with c.transaction():  # results are written in the claim's own transaction only
            assert queue.assert_claim(c, claim)
            c.execute("INSERT INTO atqc.run_parameter (run_id, name, kind, value) "
                      "VALUES (%s, 'ap[c].b1', 'ap', 0.5)", (run_id,))
            assert queue.succeed(c, claim, "test", {}, {})
        for statement in (
                "INSERT INTO atqc.run_parameter (run_id, name, kind, value) "
                "VALUES (%s, 'ap[c].b2', 'ap', 9)",
                "SELECT atqc.new_partition('run_observation', %s)"):
            with pytest.raises(psycopg.Error) as exc:
                c.execute(statement, (run_id,))
            assert exc.value.sqlstate == "AQ001"
        assert not queue.heartbeat(c, claim, 30, {"phase": "x"})
        assert queue.fail(c, claim, "late", final=False) is None
