"""Result writes under the claim (revision 0016): no worker poisons a run another one holds.

Before 0016 result rows and the run's ``run_observation`` partition were checked only for
``status = 'running'``: a second worker could add rows, or make and attach an empty partition,
for a run held by another claim, and every later attempt then failed (``duplicate key ...
pk_run_point``, ``relation "run_observation_r<id>" already exists``). Now they are refused
unless the transaction asserted the run's current claim (worker, attempt) and marks the run
succeeded, and a claim clears what earlier attempts left.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import psycopg
import pytest

from qc.archive.store import archive_block
from qc.database.connection import connect, conninfo, url_with
from qc.exchange.reader import read_block
from qc.runs import queue
from qc.runs.process import process
from qc.runs.queue import Claim
from qc.runs.worker import LeaseLost, Progress, Worker

pytestmark = pytest.mark.integration

WORKER = "atqc_worker"
STRAY_POINT = ("INSERT INTO atqc.run_point (run_id, point_id, x, y, z, geom) "
               "SELECT {run}, id, 0, 0, 0, public.ST_MakePoint(0, 0, 0) "
               "FROM atqc.object_point WHERE block_id = {block} LIMIT 1")
STRAY_PARAMETER = ("INSERT INTO atqc.run_parameter (run_id, name, kind, value) "
                   "VALUES ({run}, 'stray', 'ap', 1)")
POISONING = [
    STRAY_POINT,
    STRAY_PARAMETER,
    "SELECT atqc.new_partition('run_observation', {run})",
    "SELECT atqc.attach_partition('run_observation', {run})",
]


def as_role(url: str, role: str, autocommit: bool = True) -> psycopg.Connection:
    return psycopg.connect(conninfo(url_with(url, user=role)), autocommit=autocommit)


def query(url: str, statement: str, *args: object) -> list[tuple]:
    with psycopg.connect(conninfo(url)) as c:
        return c.execute(statement, args).fetchall()


@pytest.fixture
def archived(db_url: str, sample_block: Path) -> tuple[int, int]:
    with connect(db_url) as c:
        block_id = archive_block(c, read_block(sample_block)).block_id
        run_id = queue.enqueue(c, block_id, {"version": 1})
    return block_id, run_id


def claimed(url: str, worker: str, lease_seconds: float = 60) -> Claim:
    with as_role(url, WORKER) as c:
        claim = queue.claim(c, worker, lease_seconds)
    assert claim is not None
    return claim


def expire(url: str, run_id: int) -> None:
    """The lease of the run's worker runs out (the worker died)."""
    query(url, "UPDATE atqc.adjustment_run SET lease_expires_at = now() - interval '1 s' "
          "WHERE id = %s RETURNING id", run_id)


def finish(url: str, claim: Claim) -> None:
    """What the worker holding ``claim`` does with it: adjust, store, mark succeeded."""
    process(url_with(url, user=WORKER), claim, Progress())


def leftovers(url: str, run_id: int) -> tuple[int, int, str | None]:
    """Planted rows of the run (stray parameter, points at 0 0 0) and its partition."""
    (params, points, partition), = query(
        url, "SELECT (SELECT count(*) FROM atqc.run_parameter WHERE run_id = %s "
        "AND name = 'stray'), (SELECT count(*) FROM atqc.run_point WHERE run_id = %s "
        "AND x = 0 AND y = 0 AND z = 0), to_regclass(format('atqc.run_observation_r%%s', "
        "%s::bigint))::text", run_id, run_id, run_id)
    return int(params), int(points), partition


def assert_finished_once(url: str, block_id: int, run_id: int, attempts: int) -> None:
    """The run succeeded with ``attempts`` claims and one complete result set, nothing stray."""
    (status, tries), = query(url, "SELECT status, attempts FROM atqc.adjustment_run "
                             "WHERE id = %s", run_id)
    assert (status, tries) == ("succeeded", attempts)
    (photos, expected), = query(
        url, "SELECT (SELECT count(*) FROM atqc.run_photo WHERE run_id = %s), "
        "(SELECT count(*) FROM atqc.photo WHERE block_id = %s)", run_id, block_id)
    (rows, ids, points), = query(
        url, "SELECT count(*), count(DISTINCT id), "
        "(SELECT count(*) FROM atqc.run_point WHERE run_id = %s) "
        "FROM atqc.run_observation WHERE run_id = %s", run_id, run_id)
    assert photos == expected > 0 and rows == ids > 0 and points > 0
    assert leftovers(url, run_id)[:2] == (0, 0)


@contextmanager
def planted_as_owner(url: str) -> Iterator[psycopg.Connection]:
    """A transaction of the tables' owner with every trigger off: rows that a worker who
    died mid-write could leave only if the claim checks did not hold."""
    with psycopg.connect(conninfo(url)) as c:
        c.execute("SET LOCAL session_replication_role = replica")
        yield c


def plant(url: str, block_id: int, run_id: int, attached: bool) -> None:
    with planted_as_owner(url) as c:
        for statement in (STRAY_PARAMETER, STRAY_POINT.replace(" LIMIT 1", "")):
            c.execute(statement.format(run=run_id, block=block_id))
        c.execute(f"CREATE TABLE atqc.run_observation_r{run_id} "
                  "(LIKE atqc.run_observation INCLUDING DEFAULTS INCLUDING CONSTRAINTS)")
        if attached:
            c.execute(f"ALTER TABLE atqc.run_observation ATTACH PARTITION "
                      f"atqc.run_observation_r{run_id} FOR VALUES IN ({run_id})")


@pytest.mark.parametrize("statement", POISONING)
def test_a_second_worker_cannot_poison_a_held_run(db_url: str, archived: tuple[int, int],
                                                  statement: str) -> None:
    block_id, run_id = archived
    claim = claimed(db_url, "holder")
    with as_role(db_url, WORKER) as intruder, pytest.raises(psycopg.Error) as exc:
        intruder.execute(statement.format(run=run_id, block=block_id))
    assert exc.value.sqlstate == "AQ001"
    assert leftovers(db_url, run_id) == (0, 0, None)
    finish(db_url, claim)
    assert_finished_once(db_url, block_id, run_id, attempts=1)


def test_a_worker_whose_lease_was_taken_over_cannot_write(db_url: str,
                                                          archived: tuple[int, int]) -> None:
    block_id, run_id = archived
    stale = claimed(db_url, "stale")
    expire(db_url, run_id)
    current = claimed(db_url, "current")
    assert (current.run_id, current.attempt) == (run_id, 2)
    with as_role(db_url, WORKER, autocommit=False) as c:
        assert not queue.assert_claim(c, stale)
        for statement in POISONING[1:3]:
            with pytest.raises(psycopg.Error) as exc, c.transaction():
                c.execute(statement.format(run=run_id, block=block_id))
            assert exc.value.sqlstate == "AQ001"
    with pytest.raises(LeaseLost):
        finish(db_url, stale)
    finish(db_url, current)
    assert_finished_once(db_url, block_id, run_id, attempts=2)


def test_results_are_refused_without_the_runs_success(db_url: str,
                                                      archived: tuple[int, int]) -> None:
    """Even the holder's claim (or one forged from what every worker can read) keeps nothing
    that is not committed together with the run marked succeeded."""
    block_id, run_id = archived
    claim = claimed(db_url, "holder")
    (worker, attempt), = query(db_url, "SELECT worker, attempts FROM atqc.adjustment_run "
                               "WHERE id = %s", run_id)
    forged = Claim(run_id, block_id, {}, attempt, 3, worker)
    with as_role(db_url, WORKER, autocommit=False) as c:
        with pytest.raises(psycopg.Error) as exc, c.transaction():
            assert queue.assert_claim(c, forged)
            c.execute(STRAY_PARAMETER.format(run=run_id))
            c.execute("SELECT atqc.new_partition('run_observation', %s)", (run_id,))
        assert exc.value.sqlstate == "AQ001" and "succeeded" in str(exc.value)
        c.rollback()
    assert leftovers(db_url, run_id) == (0, 0, None)
    finish(db_url, claim)
    assert_finished_once(db_url, block_id, run_id, attempts=1)


@pytest.mark.parametrize("attached", [True, False])
def test_a_claim_clears_what_a_dead_attempt_left(db_url: str, archived: tuple[int, int],
                                                 attached: bool) -> None:
    block_id, run_id = archived
    claimed(db_url, "died-mid-write", lease_seconds=60)
    plant(db_url, block_id, run_id, attached)
    assert leftovers(db_url, run_id) == (1, len(query(
        db_url, "SELECT 1 FROM atqc.object_point WHERE block_id = %s", block_id)),
        f"atqc.run_observation_r{run_id}")
    expire(db_url, run_id)
    again = claimed(db_url, "next")
    assert again.attempt == 2
    assert leftovers(db_url, run_id) == (0, 0, None)  # cleared in the claim's transaction
    finish(db_url, again)
    assert_finished_once(db_url, block_id, run_id, attempts=2)


def test_a_requeued_run_finishes_once_after_a_stale_attempt(db_url: str,
                                                            archived: tuple[int, int]) -> None:
    """The worker itself: a failed run with an earlier attempt's rows (attached partition),
    requeued by an admin, claimed and finished by ``Worker.run``."""
    block_id, run_id = archived
    first = claimed(db_url, "first")
    plant(db_url, block_id, run_id, attached=True)
    with as_role(db_url, WORKER) as c:
        assert queue.fail(c, first, "disk full", final=True) == "failed"
    with as_role(db_url, "atqc_admin") as c:
        assert queue.requeue(c, run_id) == "failed"
    worker = Worker(url_with(db_url, user=WORKER), process, name="worker", log=lambda _: None)
    assert worker.run(once=True) == 1
    assert_finished_once(db_url, block_id, run_id, attempts=1)


def test_the_holder_plants_after_its_claim_and_still_finishes(
        db_url: str, archived: tuple[int, int]) -> None:
    """Rows that appear after the claim (an owner's hand) are cleared when the holder
    asserts its claim to write."""
    block_id, run_id = archived
    claim = claimed(db_url, "holder")
    plant(db_url, block_id, run_id, attached=False)
    finish(db_url, claim)
    assert_finished_once(db_url, block_id, run_id, attempts=1)
