"""The private cluster belongs to the account that started it: no other account gets in.

Run as root (as CI does): the cluster runs as ``postgres``; a second OS account, created by
the test and removed after it, tries the socket, TCP and the files.
"""

from __future__ import annotations

import os
import pwd
import shutil
import subprocess
import uuid
from collections.abc import Iterator
from pathlib import Path

import psycopg
import pytest

from qc.database import cluster
from qc.database.connection import conninfo
from tests.conftest import ROOT

pytestmark = pytest.mark.acceptance

needs_root = pytest.mark.skipif(os.geteuid() != 0, reason="the cluster runs as postgres only "
                                "when the tests run as root")


@pytest.fixture(scope="module")
def private(tmp_path_factory: pytest.TempPathFactory) -> Iterator[cluster.Cluster]:
    """A cluster in a home made by an older atqc: owned by postgres, a planted link in it."""
    if os.geteuid() != 0:
        pytest.skip("needs root (the cluster then runs as postgres)")
    home = ROOT / ".atqc" / f"probe-{uuid.uuid4().hex[:8]}"
    victim = tmp_path_factory.mktemp("victim") / "victim"
    victim.write_text("precious\n")
    home.mkdir(parents=True)
    pg = pwd.getpwnam("postgres")
    os.chown(home, pg.pw_uid, pg.pw_gid)
    as_postgres("ln", "-sf", str(victim), str(home / "port"))
    c = cluster.locate(home, fast=True)
    try:
        cluster.start(c)
        # located again: where postgres cannot reach the checkout, the data went to /var/tmp
        c = cluster.locate(home, fast=True)
        assert cluster.stop(c)
        cluster.start(c)
        assert victim.read_text() == "precious\n"
        yield c
    finally:
        cluster.stop(c)
        data = cluster.locate(home).data_dir
        shutil.rmtree(home, ignore_errors=True)
        shutil.rmtree(data.parent, ignore_errors=True)  # under /var/tmp when it fell back


def as_postgres(*cmd: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["runuser", "-u", "postgres", "--", *cmd], capture_output=True,
                          text=True)


@pytest.fixture(scope="module")
def stranger() -> Iterator[str]:
    """A second OS account, created for these tests and removed after them."""
    if os.geteuid() != 0 or not shutil.which("useradd"):
        pytest.skip("cannot create a second OS account (needs root and useradd)")
    name = f"atqcprobe{uuid.uuid4().hex[:6]}"
    made = subprocess.run(["useradd", "--system", "--no-create-home", "--shell",
                           "/usr/sbin/nologin", name], capture_output=True, text=True)
    if made.returncode != 0:
        pytest.skip(f"cannot create a second OS account: {made.stderr.strip()}")
    try:
        yield name
    finally:
        subprocess.run(["userdel", name], capture_output=True)


def as_account(account: str, *cmd: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["runuser", "-u", account, "--", *cmd], capture_output=True,
                          text=True, cwd="/")


def psql(c: cluster.Cluster, account: str, conn: str) -> subprocess.CompletedProcess[str]:
    return as_account(account, str(c.bindir / "psql"), "-X", "-w", "-c", "SELECT 1", conn)


def postmaster_pid(c: cluster.Cluster) -> int:
    return int((c.data_dir / "postmaster.pid").read_text().split()[0])


def tcp_listeners(pid: int) -> set[int]:
    """Inodes of the listening TCP sockets (v4 and v6) that process ``pid`` holds."""
    listening = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with open(table) as f:
            for line in f.readlines()[1:]:
                fields = line.split()
                if fields[3] == "0A":  # TCP_LISTEN
                    listening.add(int(fields[9]))
    held = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        target = os.readlink(fd)
        if target.startswith("socket:["):
            held.add(int(target[8:-1]))
    return listening & held


def test_the_cluster_listens_on_no_tcp_port_and_trusts_no_one(
        private: cluster.Cluster) -> None:
    with psycopg.connect(conninfo(cluster.url_for(private, "postgres"))) as c:
        assert c.execute("SHOW listen_addresses").fetchone() == ("",)
        assert c.execute("SHOW unix_socket_permissions").fetchone() == ("0700",)
        rules = c.execute("SELECT type, auth_method, options FROM pg_hba_file_rules").fetchall()
    assert rules == [("local", "peer", ["map=atqc"])]
    assert tcp_listeners(postmaster_pid(private)) == set()
    assert oct(private.data_dir.stat().st_mode & 0o777) == "0o700"


def test_root_writes_nothing_through_a_planted_link(private: cluster.Cluster) -> None:
    st = private.home.stat()
    # 0710 lets postgres reach its data in the home; with the data under /var/tmp it needs none
    assert st.st_uid == 0 and oct(st.st_mode & 0o777) == ("0o700" if private.fallback else "0o710")
    planted = as_postgres("ln", "-sf", "/root/victim", str(private.home / "new-link"))
    assert planted.returncode != 0 and "Permission denied" in planted.stderr
    assert not (private.home / "new-link").exists()


@needs_root
def test_another_account_cannot_connect_or_read(private: cluster.Cluster, stranger: str) -> None:
    test_cluster = cluster.locate(ROOT / ".atqc" / "test")
    for c in (private, *([test_cluster] if cluster.is_running(test_cluster) else [])):
        by_socket = psql(c, stranger, f"host={c.socket_dir} port={cluster.PORT} user=postgres "
                         "dbname=postgres")
        assert by_socket.returncode != 0 and "Permission denied" in by_socket.stderr, by_socket
        assert tcp_listeners(postmaster_pid(c)) == set()  # no TCP port leads to it
        for path in (c.home, c.data_dir):
            listing = as_account(stranger, "ls", str(path))
            assert listing.returncode != 0 and "Permission denied" in listing.stderr
        read = as_account(stranger, "cat", str(c.data_dir / "PG_VERSION"))
        assert read.returncode != 0 and "Permission denied" in read.stderr
    listing = as_account(stranger, "ls", str(ROOT / ".atqc"))
    assert listing.returncode != 0 and "Permission denied" in listing.stderr


@needs_root
def test_only_this_account_and_the_clusters_are_mapped(private: cluster.Cluster) -> None:
    """Peer authentication: an account that reached the socket still needs a mapping."""
    with psycopg.connect(conninfo(cluster.url_for(private, "postgres"))) as c:
        mapped = c.execute("SELECT DISTINCT sys_name FROM pg_ident_file_mappings").fetchall()
        roles = c.execute("SELECT DISTINCT pg_username FROM pg_ident_file_mappings").fetchall()
    assert sorted(mapped) == [("postgres",), ("root",)]
    assert {r for (r,) in roles} == set(cluster.ROLES)


@needs_root
def test_a_cluster_located_before_its_first_start_is_stopped_and_restarted(
        tmp_path: Path) -> None:
    """Home out of postgres's reach (a 0700 parent): the data goes to /var/tmp, and the object
    located before the first start still stops and restarts that cluster, not a new one."""
    closed = tmp_path / "closed"
    closed.mkdir(mode=0o700)
    c = cluster.locate(closed / ".atqc", fast=True)
    try:
        url = cluster.start(c)
        where = cluster.locate(c.home).data_dir
        assert where.parent.parent == Path("/var/tmp") and not c.fallback
        assert cluster.is_running(c) and cluster.stop(c, mode="immediate")
        assert not cluster.is_running(cluster.locate(c.home))
        assert cluster.start(c) == url and cluster.locate(c.home).data_dir == where
    finally:
        cluster.stop(c)
        shutil.rmtree(cluster.locate(c.home).data_dir.parent, ignore_errors=True)
