"""The private cluster belongs to the account that started it: no other account gets in,
and atqc takes over nothing it did not make.

Run as root (as CI does): the cluster runs as the system account ``atqc``; a second OS
account, created by the test and removed after it, tries the socket, TCP and the files, and
plants a home for root to take over.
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
from qc.errors import ClusterError
from tests.acceptance.cli import atqc
from tests.conftest import ROOT

pytestmark = pytest.mark.acceptance

needs_root = pytest.mark.skipif(os.geteuid() != 0, reason="the cluster runs as atqc only "
                                "when the tests run as root")


@pytest.fixture(scope="module")
def private() -> Iterator[cluster.Cluster]:
    """A cluster of these tests' own, made by ``init`` and restarted by ``start``."""
    if os.geteuid() != 0:
        pytest.skip("needs root (the cluster then runs as atqc)")
    home = ROOT / ".atqc" / f"probe-{uuid.uuid4().hex[:8]}"
    c = cluster.locate(home, fast=True)
    try:
        cluster.init(c)
        c = cluster.locate(home, fast=True)  # where the data went (/var/tmp when it fell back)
        assert cluster.stop(c)
        cluster.start(c)
        yield c
    finally:
        cluster.stop(c)
        data = cluster.locate(home).data_dir
        shutil.rmtree(home, ignore_errors=True)
        shutil.rmtree(data.parent, ignore_errors=True)  # under /var/tmp when it fell back


def as_service(*cmd: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["runuser", "-u", cluster.SERVICE_ACCOUNT, "--", *cmd],
                          capture_output=True, text=True)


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
    # 0710 lets atqc reach its data in the home; with the data under /var/tmp it needs none
    assert st.st_uid == 0 and oct(st.st_mode & 0o777) == ("0o700" if private.fallback else "0o710")
    planted = as_service("ln", "-sf", "/root/victim", str(private.home / "new-link"))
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
    assert sorted(mapped) == [(cluster.SERVICE_ACCOUNT,), ("root",)]
    assert {r for (r,) in roles} == set(cluster.ROLES)


@needs_root
def test_a_cluster_located_before_its_first_start_is_stopped_and_restarted(
        tmp_path: Path) -> None:
    """Home out of atqc's reach (a 0700 parent): the data goes to /var/tmp, and the object
    located before the first start still stops and restarts that cluster, not a new one."""
    closed = tmp_path / "closed"
    closed.mkdir(mode=0o700)
    c = cluster.locate(closed / ".atqc", fast=True)
    try:
        url = cluster.init(c)
        where = cluster.locate(c.home).data_dir
        assert where.parent.parent == Path("/var/tmp") and not c.fallback
        assert cluster.is_running(c) and cluster.stop(c, mode="immediate")
        assert not cluster.is_running(cluster.locate(c.home))
        assert cluster.start(c) == url and cluster.locate(c.home).data_dir == where
    finally:
        cluster.stop(c)
        shutil.rmtree(cluster.locate(c.home).data_dir.parent, ignore_errors=True)


def _victim(tmp_path: Path) -> Path:
    """A file the cluster's account could write (and a takeover would)."""
    victim = tmp_path / "victim"
    victim.write_text("precious\n")
    owner = pwd.getpwnam(cluster.SERVICE_ACCOUNT) if os.geteuid() == 0 else None
    if owner is not None:
        tmp_path.chmod(0o755)
        os.chown(victim, owner.pw_uid, owner.pw_gid)
    return victim


def _planted_home(base: Path, victim: Path, account: str | None) -> Path:
    """The layout of the probe: a 0777 ``pgdata`` with PG_VERSION, a postgresql.conf that
    includes atqc.conf, and pg_hba.conf a link to ``victim``; made by ``account``."""
    script = (f"mkdir -p {base}/.atqc/pgdata && chmod 777 {base}/.atqc/pgdata && "
              f"cd {base}/.atqc/pgdata && echo 15 > PG_VERSION && "
              "printf \"include_if_exists = 'atqc.conf'\\n\" > postgresql.conf && "
              f"ln -s {victim} pg_hba.conf")
    cmd = ["sh", "-c", script]
    if account:
        cmd = ["runuser", "-u", account, "--", *cmd]
    subprocess.run(cmd, check=True, capture_output=True)
    return base / ".atqc"


@pytest.fixture
def shared_tmp() -> Iterator[Path]:
    """A folder every account can reach (pytest's own is root's 0700)."""
    import tempfile

    path = Path(tempfile.mkdtemp(prefix="atqc-probe-", dir="/var/tmp"))
    path.chmod(0o777)
    try:
        yield path
    finally:
        shutil.rmtree(path, ignore_errors=True)


@needs_root
def test_a_home_planted_by_another_account_is_refused_and_nothing_is_written(
        shared_tmp: Path, stranger: str) -> None:
    victim = _victim(shared_tmp)
    shared_tmp.chmod(0o777)
    base = shared_tmp / "a"
    base.mkdir(mode=0o777)
    base.chmod(0o777)
    home = _planted_home(base, victim, stranger)
    before = {p: (p.lstat().st_uid, p.lstat().st_mode) for p in [home, *home.rglob("*")]}
    for verb in ("start", "init"):
        r = atqc("db", verb, cwd=base, env={"ATQC_HOME": str(home)}, check=False)
        assert r.returncode == 1 and "atqc does not take over" in r.stderr, r.stderr
        assert "Traceback" not in r.stderr
    assert victim.read_text() == "precious\n"
    assert {p: (p.lstat().st_uid, p.lstat().st_mode) for p in [home, *home.rglob("*")]} == before
    assert not (home / "pgdata" / "atqc.conf").exists()


def test_a_home_open_to_others_or_holding_links_is_refused(tmp_path: Path) -> None:
    victim = _victim(tmp_path)
    open_home = tmp_path / "open"
    open_home.mkdir()
    open_home.chmod(0o777)
    with pytest.raises(ClusterError, match="writable by other accounts"):
        cluster.init(cluster.locate(open_home))
    linked = tmp_path / "linked"
    linked.symlink_to(open_home)
    with pytest.raises(ClusterError, match="symbolic link"):
        cluster.init(cluster.locate(linked))
    own = tmp_path / "own"
    own.mkdir(mode=0o700)
    data = own / "pgdata"
    data.mkdir(mode=0o700)
    if os.geteuid() == 0:
        owner = pwd.getpwnam(cluster.SERVICE_ACCOUNT)
        os.chown(data, owner.pw_uid, owner.pw_gid)
    (data / "PG_VERSION").write_text("15\n")
    (data / "pg_hba.conf").symlink_to(victim)
    with pytest.raises(ClusterError, match="holds symbolic links"):
        cluster.start(cluster.locate(own))
    assert victim.read_text() == "precious\n"


def test_verbs_neither_make_nor_start_a_cluster(tmp_path: Path) -> None:
    home = tmp_path / "nowhere"
    env = {"ATQC_HOME": str(home), "ATQC_DATABASE_URL": ""}
    r = atqc("blocks", env=env, check=False)
    assert r.returncode == 1 and "create it with `atqc db init`" in r.stderr
    assert not home.exists()
    r = atqc("db", "start", env=env, check=False)
    assert r.returncode == 1 and "`atqc db init`" in r.stderr and not home.exists()


def test_a_data_directory_atqc_did_not_make_is_not_used(shared_tmp: Path) -> None:
    """A home the cluster's account can reach keeps its data in ``pgdata``: a folder of that
    name that atqc did not make is not initialised."""
    home = shared_tmp / "home"
    (home / "pgdata").mkdir(parents=True, mode=0o700)
    home.chmod(0o700)
    with pytest.raises(ClusterError, match="exists but holds no cluster"):
        cluster.init(cluster.locate(home))
