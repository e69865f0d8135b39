"""Workers under faults: a database crash while results are written, SIGTERM to a pool of
worker processes, failed runs cancelled and requeued by an admin."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import threading
import time
import uuid
from collections.abc import Iterator
from pathlib import Path

import psycopg
import pytest

from qc.database import cluster
from qc.schema import migrate
from tests.acceptance.cli import ATQC, atqc
from tests.acceptance.test_worker import query, queued, queued_slowly, simulated
from tests.conftest import ROOT

pytestmark = pytest.mark.acceptance


def start_worker(url: str, *options: str) -> tuple[subprocess.Popen[str], list[str]]:
    """A worker process and the lines of its log, collected as they come."""
    env = {**os.environ, "ATQC_DATABASE_URL": url, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([ATQC, "worker", *options], env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL)
    lines: list[str] = []

    def collect() -> None:
        assert proc.stdout is not None
        lines.extend(proc.stdout)

    threading.Thread(target=collect, daemon=True).start()
    return proc, lines


def wait_for(condition: object, timeout: float = 180) -> None:
    deadline = time.monotonic() + timeout
    while not condition():  # type: ignore[operator]
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.05)


def phases(url: str, *runs: int) -> list[str | None]:
    rows = query(url, "SELECT id, progress ->> 'phase' FROM atqc.adjustment_run "
                 "WHERE id = ANY(%s)", list(runs))
    return [dict(rows)[r] for r in runs]


def iterations(url: str, *runs: int) -> list[str | None]:
    """The Gauss-Newton iteration each run has published (None before its first)."""
    rows = query(url, "SELECT id, progress ->> 'iteration' FROM atqc.adjustment_run "
                 "WHERE id = ANY(%s)", list(runs))
    return [dict(rows)[r] for r in runs]


@pytest.fixture
def crashable() -> Iterator[tuple[cluster.Cluster, str]]:
    """A private cluster of this test's own, which it may crash."""
    # durable commits (no fast mode): a crash must lose nothing that was committed
    c = cluster.locate(ROOT / ".atqc" / f"fault-{uuid.uuid4().hex[:8]}")
    try:
        url = cluster.init(c)
        migrate.upgrade(url)
        yield c, url
    finally:
        cluster.stop(c, mode="immediate")
        data = cluster.locate(c.home).data_dir
        shutil.rmtree(c.home, ignore_errors=True)
        shutil.rmtree(data.parent, ignore_errors=True)  # under /var/tmp when it fell back


def test_results_survive_a_database_crash(crashable: tuple[cluster.Cluster, str],
                                          tmp_path: Path) -> None:
    c, url = crashable
    simulated(tmp_path, url, "crash", "--strips", "6", "--photos-per-strip", "20", "--seed", "3")
    run_id = queued(url, "crash")
    # a reader of run_observation holds the worker's write at its last step (the observations'
    # partition), after the other result tables are written in its transaction
    blocker = psycopg.connect(url.replace("+psycopg", ""))
    blocker.execute("LOCK TABLE atqc.run_observation IN ACCESS SHARE MODE")
    proc, log = start_worker(url, "--once")
    wait_for(lambda: writes_waiting(url) > 0)
    (written,), = query(url, "SELECT count(*) FROM atqc.run_photo")
    cluster.stop(c, mode="immediate")  # pg_ctl stop -m immediate: a crash, mid-write
    blocker.close()
    wait_for(lambda: any(line.startswith("database unavailable") for line in log), 600)
    cluster.start(c)
    assert proc.wait(timeout=300) == 0, "".join(log)
    (status, attempts), = query(url, "SELECT status, attempts FROM atqc.adjustment_run "
                                "WHERE id = %s", run_id)
    assert (status, attempts) == ("succeeded", 1)
    (sets, rows), = query(url, "SELECT count(DISTINCT run_id), count(*) "
                          "FROM atqc.run_observation")
    (photos,), = query(url, "SELECT count(*) FROM atqc.run_photo WHERE run_id = %s", run_id)
    assert written == 0 and sets == 1 and rows > 0 and photos == 120


def writes_waiting(url: str) -> int:
    """Backends of the worker role waiting for the lock of a partitioned table."""
    (n,), = query(url, "SELECT count(*) FROM pg_stat_activity WHERE usename = 'atqc_worker' "
                  "AND wait_event_type = 'Lock' AND query ILIKE %s", "%new_partition%")
    return int(n)


def test_sigterm_stops_every_worker_of_a_pool(db_url: str, tmp_path: Path) -> None:
    # large enough that a heartbeat publishes an iteration while both runs adjust: with one
    # rejection per round, each run adjusts for about 15 s on an idle machine
    simulated(tmp_path, db_url, "pool", "--strips", "12", "--photos-per-strip", "60",
              "--seed", "5")
    runs = [queued_slowly(db_url, "pool", tmp_path) for _ in range(2)]
    proc, log = start_worker(db_url, "--concurrency", "2", "--lease", "30")
    wait_for(lambda: phases(db_url, *runs) == ["adjusting", "adjusting"]
             and all(iterations(db_url, *runs)))
    names = [r[0] for r in query(db_url, "SELECT worker FROM atqc.adjustment_run "
                                 "WHERE id = ANY(%s)", runs)]
    children = [int(n.rsplit(":", 1)[1]) for n in names]
    proc.send_signal(signal.SIGTERM)
    try:
        returncode = proc.wait(timeout=120)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail("the pool did not stop:\n" + "".join(log))
    assert returncode == 0, "".join(log)
    for pid in children:
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
    rows = query(db_url, "SELECT status, attempts, worker FROM atqc.adjustment_run "
                 "WHERE id = ANY(%s)", runs)
    assert rows == [("queued", 0, None)] * 2
    assert sum("released" in line for line in log) == 2


def test_a_failed_run_is_requeued_and_cancelled_by_an_admin(db_url: str,
                                                            tmp_path: Path) -> None:
    simulated(tmp_path, db_url, "nodatum", "--strips", "2", "--photos-per-strip", "5",
              "--no-gnss", "--gcp-every", "100000")
    run_id = queued(db_url, "nodatum")
    once = atqc("worker", "--once", url=db_url, check=False)
    assert once.returncode == 1 and f"run {run_id} failed" in once.stdout
    assert "queued again (was failed)" in atqc("requeue", str(run_id), url=db_url).stdout
    (status,), = query(db_url, "SELECT status FROM atqc.adjustment_run WHERE id = %s", run_id)
    assert status == "queued"
    assert "cancelled (was queued)" in atqc("cancel", str(run_id), url=db_url).stdout
    again = atqc("cancel", str(run_id), url=db_url, check=False)
    assert again.returncode == 1 and "cancelled already" in again.stderr
    assert atqc("worker", "--drain", url=db_url).returncode == 0
    (status,), = query(db_url, "SELECT status FROM atqc.adjustment_run WHERE id = %s", run_id)
    assert status == "cancelled"
