"""A full disk under the database: a private cluster whose data directory is on a small
tmpfs, filled by a filler file to a little room, during an import, a worker's result write and
a report archive (and a report's files on a full disk of their own). Each command fails with
one clear line naming the full disk and stores nothing; once the filler is gone the same
command succeeds.

With a little room left, PostgreSQL refuses the write (``could not extend file``, SQLSTATE
53100) and goes on. With no room for a new WAL segment it PANICs, and its crash recovery
fails the same way, so the cluster is down until space is freed: a legitimate outcome as long
as the command fails clearly and the cluster comes back.

As root only (the tmpfs is mounted for the test); skipped where ``mount -t tmpfs`` is not
permitted.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import psycopg
import pytest

from qc.database import cluster
from qc.schema import migrate
from tests.acceptance.cli import atqc
from tests.acceptance.test_worker import query

pytestmark = pytest.mark.acceptance

SIZE = "256m"
ROOM = {"import": 1024 * 1024, "worker": 1024 * 1024, "report": 128 * 1024, "wal": 256 * 1024}
"""Bytes left free for each stage: enough for the server to go on (sessions, WAL in its
current segment), not enough for what the command writes (found by experiment: the block
takes 3.3 MB, its results 8 MB, its report 0.4 MB; a WAL segment 16 MB)."""
FILES_SIZE = "768k"
"""The disk of a report's files: room for its HTML (0.6 MB), not for its PDF as well."""
BLOCK = "full"
DESIGN = ("--strips", "10", "--photos-per-strip", "30", "--seed", "7")
TIMEOUT = 90.0
"""The longest any one command may take (a full disk must not be waited for)."""


@dataclass(frozen=True)
class Disk:
    """A cluster on a tmpfs of its own, and the filler file that fills it."""

    mount: Path
    cluster: cluster.Cluster
    url: str

    @property
    def filler(self) -> Path:
        return self.mount / "filler"

    def fill(self, room: int) -> None:
        """Fill the filesystem up to ``room`` free bytes."""
        st = os.statvfs(self.mount)
        free = st.f_bavail * st.f_frsize
        fd = os.open(self.filler, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        try:
            os.posix_fallocate(fd, 0, free - room)
        finally:
            os.close(fd)

    def free(self) -> None:
        """Delete the filler; start the cluster when it went down (or wait while it
        recovers from a PANIC)."""
        self.filler.unlink(missing_ok=True)
        cluster.start(self.cluster)

    def run(self, *args: str) -> subprocess.CompletedProcess[str]:
        """``atqc ARGS`` against this cluster."""
        return atqc(*args, url=self.url, check=False, timeout=TIMEOUT)

    def log(self) -> str:
        """The server's log."""
        return (self.cluster.data_dir / "postgres.log").read_text(errors="replace")


@contextmanager
def tmpfs(size: str) -> Iterator[Path]:
    """A fresh tmpfs of ``size`` (mode 0755) mounted under ``/tmp``, unmounted after;
    skips the test where it cannot be mounted."""
    if os.geteuid() != 0 or not shutil.which("mount"):
        pytest.skip("a tmpfs is mounted as root only")
    mount = Path(tempfile.mkdtemp(prefix="atqc-full-disk-", dir="/tmp"))
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size},mode=0755", "tmpfs",
                           str(mount)], capture_output=True, text=True)
    if done.returncode != 0:
        mount.rmdir()
        pytest.skip(f"cannot mount a tmpfs: {done.stderr.strip()}")
    try:
        yield mount
    finally:
        _unmount(mount)


def _unmount(mount: Path) -> None:
    if subprocess.run(["umount", str(mount)], capture_output=True).returncode != 0:
        subprocess.run(["umount", "--lazy", str(mount)], capture_output=True)
    mount.rmdir()


def _stop(c: cluster.Cluster) -> None:
    try:
        cluster.stop(c, mode="immediate")
    except Exception as exc:  # the mount is unmounted all the same (lazily when busy)
        print(f"stopping the cluster on the full disk: {exc}")


@pytest.fixture(scope="module")
def block(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A simulated block of 300 photos (its folder)."""
    out = tmp_path_factory.mktemp("full-disk") / BLOCK
    atqc("simulate", "--out", str(out), "--name", BLOCK, *DESIGN)
    return out


@pytest.fixture
def disk() -> Iterator[Disk]:
    """A migrated private cluster whose home and data are on a fresh 256 MB tmpfs."""
    with tmpfs(SIZE) as mount:
        c = cluster.locate(mount / "home", fast=False)
        try:
            assert c.data_dir.is_relative_to(mount), "the data would not be on the tmpfs"
            url = cluster.init(c)
            migrate.upgrade(url)
            yield Disk(mount, c, url)
        finally:
            _stop(c)


def fails_clearly(done: subprocess.CompletedProcess[str], cause: str = "disk is full") -> str:
    """The one error line of a command that failed for ``cause``."""
    output = done.stdout + done.stderr
    assert done.returncode == 1 and "Traceback" not in output, output
    errors = [line for line in done.stderr.splitlines() if line.startswith("atqc: error:")]
    assert len(errors) == 1 and cause in errors[0], output
    return errors[0]


def blocks(disk: Disk) -> list[str]:
    return [b["name"] for b in json.loads(disk.run("blocks", "--json").stdout)]


def results(disk: Disk, run_id: int) -> int:
    """The result rows of run ``run_id`` (photos, points, observations)."""
    (n,), = query(disk.url, "SELECT (SELECT count(*) FROM atqc.run_photo WHERE run_id = %s) "
                  "+ (SELECT count(*) FROM atqc.run_point WHERE run_id = %s) "
                  "+ (SELECT count(*) FROM atqc.run_observation WHERE run_id = %s)",
                  run_id, run_id, run_id)
    return int(n)


def queued_run(disk: Disk, block: Path) -> int:
    """``block`` archived and a run of it queued."""
    assert disk.run("import", str(block)).returncode == 0
    return int(disk.run("run", BLOCK).stdout.split()[-1])


def adjusted(disk: Disk, block: Path) -> int:
    """``block`` archived and its run succeeded."""
    run_id = queued_run(disk, block)
    assert disk.run("worker", "--once").returncode == 0
    return run_id


def panic(disk: Disk) -> None:
    """WAL segment switches until one needs a new segment file, which does not fit."""
    with psycopg.connect(disk.url.replace("+psycopg", ""), autocommit=True) as conn, \
            pytest.raises(psycopg.Error):
        for _ in range(4):
            conn.execute("SELECT pg_switch_wal()")
            conn.execute("CREATE TEMPORARY TABLE IF NOT EXISTS wal ()")


def test_an_import_on_a_full_disk(disk: Disk, block: Path) -> None:
    disk.fill(ROOM["import"])
    line = fails_clearly(disk.run("import", str(block)))
    disk.free()
    assert "could not extend file" in line and "nothing was stored" in line
    assert "PANIC" not in disk.log() and blocks(disk) == []
    assert disk.run("import", str(block)).returncode == 0
    assert blocks(disk) == [BLOCK]


def test_a_result_write_on_a_full_disk(disk: Disk, block: Path) -> None:
    run_id = queued_run(disk, block)
    disk.fill(ROOM["worker"])
    done = disk.run("worker", "--once", "--retry-delay", "0")
    disk.free()
    assert done.returncode == 1 and "disk is full" in done.stdout, done.stdout + done.stderr
    assert f"run {run_id} queued" in done.stdout, done.stdout
    assert "Traceback" not in done.stderr, done.stderr
    status = json.loads(disk.run("status", str(run_id), "--json").stdout)
    assert status["status"] == "queued" and "disk is full" in status["error"], status
    assert results(disk, run_id) == 0
    again = disk.run("worker", "--once", "--retry-delay", "0")
    assert again.returncode == 0, again.stdout + again.stderr
    status = json.loads(disk.run("status", str(run_id), "--json").stdout)
    assert (status["status"], status["attempts"]) == ("succeeded", 2), status
    assert results(disk, run_id) > 0


def test_a_report_archive_on_a_full_disk(disk: Disk, block: Path, tmp_path: Path) -> None:
    run_id = adjusted(disk, block)
    disk.fill(ROOM["report"])
    line = fails_clearly(disk.run("report", "block", BLOCK, "--out", str(tmp_path / "full")))
    assert "could not extend file" in line
    disk.free()
    assert "PANIC" not in disk.log() and json.loads(disk.run("reports", "--json").stdout) == []
    assert not (tmp_path / "full").exists() or not any((tmp_path / "full").iterdir())
    done = disk.run("report", "block", BLOCK, "--out", str(tmp_path / "freed"))
    assert done.returncode == 0, done.stdout + done.stderr
    (archived,) = json.loads(disk.run("reports", "--json").stdout)
    assert archived["run_ids"] == [run_id]


def test_report_files_on_a_full_disk(disk: Disk, block: Path, tmp_path: Path) -> None:
    adjusted(disk, block)
    with tmpfs(FILES_SIZE) as small:
        line = fails_clearly(disk.run("report", "block", BLOCK, "--out", str(small / "out")))
        assert "No space left on device writing" in line and ".pdf" in line
        assert not any((small / "out").iterdir())
    assert json.loads(disk.run("reports", "--json").stdout) == []
    assert disk.run("report", "block", BLOCK, "--out", str(tmp_path)).returncode == 0


def test_a_wal_segment_on_a_full_disk(disk: Disk, block: Path) -> None:
    disk.fill(ROOM["wal"])
    panic(disk)
    fails_clearly(disk.run("import", str(block)), cause="database")
    disk.free()
    assert "PANIC:  could not write to file" in disk.log()
    assert blocks(disk) == []
    assert disk.run("import", str(block)).returncode == 0 and blocks(disk) == [BLOCK]
