"""A private PostgreSQL + PostGIS cluster, so a newcomer needs no database administration.

Without ``ATQC_DATABASE_URL`` atqc starts (or reuses) a cluster under ``./.atqc/`` (or
``$ATQC_HOME``) with the system's own ``initdb`` / ``pg_ctl``. PostgreSQL refuses to run as
root: as root the commands run as the ``postgres`` system user, with the data directory owned
by it; when a parent directory is not traversable by that user, the cluster lives under
``/var/tmp/atqc-<hash>/`` instead, and :func:`start` says where.
"""

from __future__ import annotations

import glob
import hashlib
import os
import pwd
import shutil
import socket
import stat
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from qc.errors import ClusterError

DATABASE = "atqc"
SUPERUSER = "postgres"


@dataclass(frozen=True)
class Cluster:
    """Where a private cluster lives and how it is run."""

    home: Path
    data_dir: Path
    bindir: Path
    run_as: str | None
    fast: bool = False

    @property
    def log_file(self) -> Path:
        return self.data_dir.parent / "postgres.log"

    @property
    def port_file(self) -> Path:
        return self.home / "port"


def find_bindir() -> Path:
    """The directory holding ``initdb`` and ``pg_ctl`` (pg_config first, then Debian's)."""
    candidates: list[str] = []
    if shutil.which("pg_config"):
        out = subprocess.run(["pg_config", "--bindir"], capture_output=True, text=True)
        candidates.append(out.stdout.strip())
    candidates += sorted(glob.glob("/usr/lib/postgresql/*/bin"), key=_version_key, reverse=True)
    for c in candidates:
        if c and (Path(c) / "initdb").exists() and (Path(c) / "pg_ctl").exists():
            return Path(c)
    raise ClusterError(
        "initdb/pg_ctl not found: install PostgreSQL 15 and PostGIS "
        "(apt-get install postgresql-15 postgresql-15-postgis-3) or set ATQC_DATABASE_URL"
    )


def _version_key(path: str) -> float:
    try:
        return float(Path(path).parent.name)
    except ValueError:
        return 0.0


def _traversable_by(path: Path, user: str) -> bool:
    """True when every parent of ``path`` lets ``user`` in (o+x, or owned by ``user``)."""
    uid = pwd.getpwnam(user).pw_uid
    for parent in [path, *path.parents]:
        if not parent.exists():
            continue
        st = parent.stat()
        if st.st_uid == uid:
            continue
        if not st.st_mode & 0o001:
            return False
    return True


def locate(home: Path | None = None, fast: bool = False) -> Cluster:
    """The cluster for ``home`` (default ``$ATQC_HOME`` or ``./.atqc``)."""
    home = (home or Path(os.environ.get("ATQC_HOME", ".atqc"))).resolve()
    run_as = SUPERUSER if os.geteuid() == 0 else None
    data_parent = home
    if run_as and not _traversable_by(home, run_as):
        digest = hashlib.sha256(str(home).encode()).hexdigest()[:12]
        data_parent = Path("/var/tmp") / f"atqc-{digest}"
    return Cluster(home, data_parent / "pgdata", find_bindir(), run_as, fast)


def _run(cluster: Cluster, args: list[str], check: bool = True) -> subprocess.CompletedProcess[str]:
    cmd = [str(cluster.bindir / args[0]), *args[1:]]
    if cluster.run_as:
        cmd = ["runuser", "-u", cluster.run_as, "--", *cmd]
    result = subprocess.run(cmd, capture_output=True, text=True, stdin=subprocess.DEVNULL)
    if check and result.returncode != 0:
        raise ClusterError(f"{args[0]} failed: {result.stderr.strip() or result.stdout.strip()}")
    return result


def _prepare_dirs(cluster: Cluster) -> None:
    cluster.home.mkdir(parents=True, exist_ok=True)
    parent = cluster.data_dir.parent
    if parent != cluster.home:  # a shared directory (/var/tmp): never follow a planted link
        try:
            os.mkdir(parent, 0o700)
        except FileExistsError:
            st = os.lstat(parent)
            allowed = {0, pwd.getpwnam(cluster.run_as).pw_uid if cluster.run_as else os.geteuid()}
            if stat.S_ISLNK(st.st_mode) or not stat.S_ISDIR(st.st_mode) or st.st_uid not in allowed:
                raise ClusterError(f"{parent} exists and is not a directory of this cluster's: "
                                   "remove it or set ATQC_HOME to a traversable place") from None
    parent.mkdir(parents=True, exist_ok=True)
    if cluster.run_as:
        pw = pwd.getpwnam(cluster.run_as)
        os.chown(parent, pw.pw_uid, pw.pw_gid, follow_symlinks=False)
    if parent != cluster.home:
        print(f"atqc: cluster data in {parent} ({cluster.home} is not traversable by "
              f"{cluster.run_as})", file=sys.stderr)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _port_in_use(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


def _initdb(cluster: Cluster) -> None:
    _prepare_dirs(cluster)
    _run(cluster, ["initdb", "-D", str(cluster.data_dir), "-U", SUPERUSER,
                   "--auth=trust", "-E", "UTF8", "--locale=C.UTF-8"])
    # jit off: the QC views are short OLAP queries that JIT compilation only slows down
    settings = ["listen_addresses = '127.0.0.1'", f"unix_socket_directories = '{cluster.data_dir}'",
                "jit = off"]
    if cluster.fast:
        settings += ["fsync = off", "synchronous_commit = off", "full_page_writes = off"]
    conf = cluster.data_dir / "postgresql.conf"
    with conf.open("a") as f:
        f.write("\n# atqc private cluster\n" + "\n".join(settings) + "\n")


def running_port(cluster: Cluster) -> int | None:
    """The port of the running cluster, or None when it is not running."""
    pid_file = cluster.data_dir / "postmaster.pid"
    if not pid_file.exists():
        return None
    if _run(cluster, ["pg_ctl", "status", "-D", str(cluster.data_dir)], check=False).returncode:
        return None
    lines = pid_file.read_text().splitlines()
    return int(lines[3]) if len(lines) > 3 else None


def start(cluster: Cluster | None = None) -> str:
    """Start (or reuse) the private cluster; returns its SQLAlchemy URL."""
    cluster = cluster or locate()
    if not (cluster.data_dir / "PG_VERSION").exists():
        _initdb(cluster)
    port = running_port(cluster)
    if port is None:
        port = _stored_port(cluster)
        if port is None or _port_in_use(port):
            port = _free_port()
        _run(cluster, ["pg_ctl", "start", "-w", "-t", "60", "-D", str(cluster.data_dir),
                       "-l", str(cluster.log_file), "-o", f"-p {port}"])
        cluster.port_file.write_text(str(port))
    _ensure_database(port)
    return url_for(port)


def _stored_port(cluster: Cluster) -> int | None:
    try:
        return int(cluster.port_file.read_text().strip())
    except (FileNotFoundError, ValueError):
        return None


def stop(cluster: Cluster | None = None) -> bool:
    """Stop the private cluster; False when it was not running."""
    cluster = cluster or locate()
    if running_port(cluster) is None:
        return False
    _run(cluster, ["pg_ctl", "stop", "-w", "-m", "fast", "-D", str(cluster.data_dir)])
    return True


def url_for(port: int, database: str = DATABASE) -> str:
    return f"postgresql+psycopg://{SUPERUSER}@127.0.0.1:{port}/{database}"


def _ensure_database(port: int) -> None:
    import psycopg

    deadline = time.monotonic() + 30
    while True:
        try:
            conn = psycopg.connect(host="127.0.0.1", port=port, user=SUPERUSER,
                                   dbname="postgres", autocommit=True)
            break
        except psycopg.OperationalError as exc:
            if time.monotonic() > deadline:
                raise ClusterError(f"cluster on port {port} does not answer: {exc}") from exc
            time.sleep(0.2)
    with conn:
        query = "SELECT 1 FROM pg_database WHERE datname = %s"
        exists = conn.execute(query, (DATABASE,)).fetchone()
        if not exists:
            conn.execute(f'CREATE DATABASE "{DATABASE}"')
    with psycopg.connect(host="127.0.0.1", port=port, user=SUPERUSER, dbname=DATABASE,
                         autocommit=True) as db:
        try:
            db.execute("CREATE EXTENSION IF NOT EXISTS postgis")
        except psycopg.Error as exc:
            raise ClusterError(
                f"PostGIS is not available ({exc}): apt-get install postgresql-15-postgis-3"
            ) from exc


def database_url() -> str:
    """``ATQC_DATABASE_URL`` when set, else the private cluster's URL (started on demand)."""
    url = os.environ.get("ATQC_DATABASE_URL")
    if url:
        return url
    return start()
