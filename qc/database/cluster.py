"""A private PostgreSQL + PostGIS cluster, so a newcomer needs no database administration.

Without ``ATQC_DATABASE_URL`` atqc uses one cluster per user, in its home: ``$ATQC_HOME``,
else the XDG data folder (``$XDG_DATA_HOME/atqc``, ``~/.local/share/atqc``), whatever the
current folder is. Only ``atqc db init`` creates it (with the system's own ``initdb`` /
``pg_ctl``); a stopped cluster is started by ``atqc db start`` (or a verb given ``--start``),
never silently. The cluster belongs to the account that starts it and to no one else:

- no TCP listener (``listen_addresses = ''``): clients connect through the Unix socket in the
  data directory, which is 0700;
- ``peer`` authentication: the kernel names the connecting OS account, and only the owning
  account (and, when root runs it, the cluster's own system account) may log in, as the
  superuser or one of the atqc roles;
- nothing atqc did not make is taken over: a home or data directory that is not the right
  account's own, that others may write, or that holds symbolic links is refused, and the
  configuration files are written as new files (``O_EXCL``) renamed into place.

PostgreSQL refuses to run as root: as root the cluster runs as a system account made for it,
``atqc`` (not ``postgres``, which the machine's own server runs as). When a parent of the home
is not traversable by that account, the data directory lives in a fresh directory with an
unpredictable name under ``/var/tmp`` (recorded in the home), and :func:`init` says where.
"""

from __future__ import annotations

import glob
import grp
import os
import pwd
import shutil
import stat
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path
from urllib.parse import quote

from qc.database.owned import own_directory, read_own_file, write_own_file
from qc.errors import ClusterError

DATABASE = "atqc"
SUPERUSER = "postgres"
"""The cluster's superuser role (a database role; the OS account running it is
:data:`SERVICE_ACCOUNT` when root starts it)."""
SERVICE_ACCOUNT = "atqc"
"""The system account a cluster runs as when root runs atqc."""
START_ON_DEMAND = "ATQC_START"
"""Set (to 1) by ``--start``: a verb may start a stopped cluster."""
ROLES = (SUPERUSER, "atqc_admin", "atqc_worker", "atqc_reader", "atqc_gis")
"""The database roles the owning account may log in as."""
PORT = 5432
"""The socket's port number: without a TCP listener it only names the socket file."""
FALLBACK_RECORD = "data_dir"
SOCKET_PATH_MAX = 107
INCLUDE = "\n# atqc private cluster\ninclude_if_exists = 'atqc.conf'\n"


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
        return self.data_dir / "postgres.log"

    @property
    def socket_dir(self) -> Path:
        return self.data_dir

    @property
    def fallback(self) -> bool:
        """True when the data directory lives outside the home (under ``/var/tmp``)."""
        return self.data_dir.parent != self.home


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
    """True when every existing directory of ``path`` lets ``user`` in (owned and u+x, in
    its group and g+x, or o+x)."""
    pw = pwd.getpwnam(user)
    groups = set(os.getgrouplist(user, pw.pw_gid))
    for parent in [path, *path.parents]:
        if not parent.exists():
            continue
        st = parent.stat()
        if st.st_uid == pw.pw_uid:
            bit = 0o100
        elif st.st_gid in groups:
            bit = 0o010
        else:
            bit = 0o001
        if not st.st_mode & bit:
            return False
    return True


def default_home() -> Path:
    """``$ATQC_HOME``, else ``$XDG_DATA_HOME/atqc``, else ``~/.local/share/atqc``."""
    given = os.environ.get("ATQC_HOME")
    if given:
        return Path(given)
    data = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(data) / "atqc"


def service_account() -> str:
    """The system account clusters run as for root, made when missing."""
    try:
        pwd.getpwnam(SERVICE_ACCOUNT)
    except KeyError:
        made = subprocess.run(["useradd", "--system", "--user-group", "--no-create-home",
                               "--home-dir", "/nonexistent", "--shell", "/usr/sbin/nologin",
                               "--comment", "atqc private PostgreSQL clusters",
                               SERVICE_ACCOUNT], capture_output=True, text=True)
        if made.returncode != 0 and SERVICE_ACCOUNT not in _accounts():
            raise ClusterError(f"cannot make the system account {SERVICE_ACCOUNT!r} the "
                               f"cluster runs as: {made.stderr.strip()}") from None
    return SERVICE_ACCOUNT


def _accounts() -> set[str]:
    return {p.pw_name for p in pwd.getpwall()}


def locate(home: Path | None = None, fast: bool = False) -> Cluster:
    """The cluster for ``home`` (default :func:`default_home`)."""
    home = (home or default_home()).absolute()
    run_as = service_account() if os.geteuid() == 0 else None
    data_dir = home / "pgdata"
    if run_as and not _traversable_by(home.parent, run_as):
        data_dir = _recorded_fallback(home, run_as) or data_dir
    return Cluster(home, data_dir, find_bindir(), run_as, fast)


def _recorded_fallback(home: Path, run_as: str) -> Path | None:
    """The ``/var/tmp`` data directory recorded in ``home``, checked to be the cluster's."""
    text = read_own_file(home / FALLBACK_RECORD)
    if text is None:
        return None
    parent = Path(text.strip())
    try:
        st = os.lstat(parent)
    except FileNotFoundError:
        return None
    owners = {pwd.getpwnam(a).pw_uid for a in (run_as, LEGACY_ACCOUNT) if a in _accounts()}
    if (parent.parent != Path("/var/tmp") or not stat.S_ISDIR(st.st_mode)
            or st.st_uid not in owners or st.st_mode & 0o077):
        raise ClusterError(f"{home / FALLBACK_RECORD} names {parent}, which is not a private "
                           "directory of this cluster: remove the record to start afresh")
    return parent / "pgdata"


def _current(cluster: Cluster) -> Cluster:
    """``cluster`` with the data directory its home records now: a cluster located before its
    first start does not know the ``/var/tmp`` directory that the start made."""
    if cluster.run_as and not cluster.fallback and not cluster.data_dir.exists():
        recorded = _recorded_fallback(cluster.home, cluster.run_as)
        if recorded is not None:
            return replace(cluster, data_dir=recorded)
    return cluster


def _run(cluster: Cluster, args: list[str], check: bool = True,
         stdin: str | None = None) -> subprocess.CompletedProcess[str]:
    """Run a PostgreSQL program (or ``sh`` / ``cat``) as the cluster's owner."""
    program = args[0] if args[0] in ("sh", "cat") else str(cluster.bindir / args[0])
    cmd = [program, *args[1:]]
    if cluster.run_as:
        cmd = ["runuser", "-u", cluster.run_as, "--", *cmd]
    result = subprocess.run(cmd, capture_output=True, text=True, input=stdin,
                            stdin=subprocess.DEVNULL if stdin is None else None)
    if check and result.returncode != 0:
        raise ClusterError(f"{args[0]} failed: {result.stderr.strip() or result.stdout.strip()}")
    return result


# A new file (noclobber: O_EXCL, so never through a link), renamed over the old one.
_NEW_FILE = ('set -C; umask 077; new="$1.atqc-new"; rm -f -- "$new"; '
             'cat > "$new" && mv -f -- "$new" "$1"')


def _write_as_owner(cluster: Cluster, path: Path, text: str) -> None:
    """Write a file of the data directory as the account that owns it: a new file renamed
    into place, so a link planted there is replaced, never followed."""
    _run(cluster, ["sh", "-c", _NEW_FILE, "sh", str(path)], stdin=text)


def _owner_uid(cluster: Cluster) -> int:
    return pwd.getpwnam(cluster.run_as).pw_uid if cluster.run_as else os.geteuid()


def _check_data_dir(cluster: Cluster) -> None:
    """An existing data directory must be the cluster account's own, closed to others, and
    hold no symbolic link."""
    st = own_directory(cluster.data_dir, _owner_uid(cluster), "the cluster's data directory")
    if st.st_mode & 0o077:
        raise ClusterError(f"{cluster.data_dir}: the cluster's data directory is open to "
                           f"other accounts (mode {st.st_mode & 0o777:o})")
    with os.scandir(cluster.data_dir) as entries:
        links = sorted(e.name for e in entries if e.is_symlink())
    if links:
        raise ClusterError(f"{cluster.data_dir}: the cluster's data directory holds symbolic "
                           f"links ({', '.join(links[:5])}); atqc writes nothing through them")


def _prepare_home(cluster: Cluster) -> None:
    """The home: this account's own, 0700 (0710 with the cluster account's group when that
    account must reach the data directory in it); refused when it is not."""
    cluster.home.mkdir(parents=True, exist_ok=True, mode=0o700)
    st = own_directory(cluster.home, os.geteuid(), "the atqc home")
    gid, mode = os.getegid(), 0o700
    if cluster.run_as and not cluster.fallback:
        gid, mode = grp.getgrnam(cluster.run_as).gr_gid, 0o710
    if st.st_gid != gid:
        os.chown(cluster.home, os.geteuid(), gid, follow_symlinks=False)
    os.chmod(cluster.home, mode, follow_symlinks=False)


def _prepare_data_dir(cluster: Cluster) -> Cluster:
    """An empty data directory owned by the cluster's account (a fresh one under
    ``/var/tmp`` when the home is out of its reach); returns the cluster with it."""
    outside = cluster.run_as and not _traversable_by(cluster.home.parent, cluster.run_as)
    if outside:
        parent = Path(tempfile.mkdtemp(prefix="atqc-", dir="/var/tmp"))
        cluster = replace(cluster, data_dir=parent / "pgdata")
    _prepare_home(cluster)
    if outside:
        write_own_file(cluster.home / FALLBACK_RECORD, f"{cluster.data_dir.parent}\n")
        _chown_to(cluster, cluster.data_dir.parent)
        print(f"atqc: cluster data in {cluster.data_dir.parent} ({cluster.home} is not "
              f"traversable by {cluster.run_as})", file=sys.stderr)
    if len(str(cluster.socket_dir / f".s.PGSQL.{PORT}")) > SOCKET_PATH_MAX:
        raise ClusterError(f"{cluster.data_dir} is too long a path for the cluster's socket: "
                           "set ATQC_HOME to a shorter one")
    try:
        os.mkdir(cluster.data_dir, 0o700)
    except FileExistsError:
        raise ClusterError(f"{cluster.data_dir} exists but holds no cluster: atqc makes its "
                           "data directory itself (remove it, or set ATQC_HOME)") from None
    _chown_to(cluster, cluster.data_dir)
    return cluster


def _chown_to(cluster: Cluster, path: Path) -> None:
    if cluster.run_as:
        pw = pwd.getpwnam(cluster.run_as)
        os.chown(path, pw.pw_uid, pw.pw_gid, follow_symlinks=False)


def _clients(cluster: Cluster) -> list[str]:
    """The OS accounts that may connect: this one, and the cluster's own."""
    me = pwd.getpwuid(os.geteuid()).pw_name
    return list(dict.fromkeys([me, *([cluster.run_as] if cluster.run_as else [])]))


def _initdb(cluster: Cluster) -> Cluster:
    cluster = _prepare_data_dir(cluster)
    _run(cluster, ["initdb", "-D", str(cluster.data_dir), "-U", SUPERUSER,
                   "--auth-local=peer", "--auth-host=reject", "-E", "UTF8", "--locale=C.UTF-8"])
    _include_atqc_conf(cluster)
    return cluster


def _include_atqc_conf(cluster: Cluster) -> None:
    conf = cluster.data_dir / "postgresql.conf"
    text = _run(cluster, ["cat", str(conf)]).stdout
    if INCLUDE.strip() not in text:
        _write_as_owner(cluster, conf, text + INCLUDE)


def _configure(cluster: Cluster) -> None:
    """(Re)write the cluster's access rules and settings, as its owner, before it starts.

    A cluster made by an older atqc (TCP, ``trust``) gets the same rules at its next start.
    """
    _include_atqc_conf(cluster)
    # no TCP at all: the socket in the 0700 data directory is the only way in
    # jit off: the QC views are short OLAP queries that JIT compilation only slows down
    settings = ["listen_addresses = ''", f"port = {PORT}",
                f"unix_socket_directories = '{cluster.socket_dir}'",
                "unix_socket_permissions = 0700", "jit = off"]
    if cluster.fast:
        settings += ["fsync = off", "synchronous_commit = off", "full_page_writes = off"]
    _write_as_owner(cluster, cluster.data_dir / "atqc.conf",
                    "# written by atqc at every start\n" + "\n".join(settings) + "\n")
    _write_as_owner(cluster, cluster.data_dir / "pg_hba.conf",
                    "# atqc private cluster: local peer connections of the mapped accounts only\n"
                    "local all all peer map=atqc\n")
    ident = [f"atqc {account} {role}" for account in _clients(cluster) for role in ROLES]
    _write_as_owner(cluster, cluster.data_dir / "pg_ident.conf", "\n".join(ident) + "\n")


def is_running(cluster: Cluster) -> bool:
    """True when the cluster's postmaster runs."""
    cluster = _current(cluster)
    if not (cluster.data_dir / "PG_VERSION").exists():
        return False
    status = _run(cluster, ["pg_ctl", "status", "-D", str(cluster.data_dir)], check=False)
    return status.returncode == 0


def _socket(cluster: Cluster) -> Path:
    return cluster.socket_dir / f".s.PGSQL.{PORT}"


def running_port(cluster: Cluster) -> int | None:
    """The socket's port of the running cluster, or None when it is not running."""
    return PORT if is_running(cluster) else None


LEGACY_ACCOUNT = "postgres"
"""The account older atqc versions ran root's clusters as."""


def _adopt_legacy(cluster: Cluster) -> Cluster:
    """A cluster an older atqc made as root, running as ``postgres``, handed to the service
    account: in root's own home (checked before), no other account could have made it."""
    try:
        legacy = pwd.getpwnam(LEGACY_ACCOUNT)
    except KeyError:
        return cluster
    st = os.lstat(cluster.data_dir)
    if (not cluster.run_as or st.st_uid != legacy.pw_uid or stat.S_ISLNK(st.st_mode)
            or st.st_mode & 0o077):
        return cluster
    old = replace(cluster, run_as=LEGACY_ACCOUNT)
    if is_running(old):
        _run(old, ["pg_ctl", "stop", "-w", "-m", "fast", "-D", str(cluster.data_dir)])
    owner = pwd.getpwnam(cluster.run_as)
    top = cluster.data_dir.parent if cluster.fallback else cluster.data_dir
    for path in [top, *sorted(top.rglob("*"))]:
        os.chown(path, owner.pw_uid, owner.pw_gid, follow_symlinks=False)
    print(f"atqc: the cluster in {cluster.data_dir} now runs as {cluster.run_as}, not "
          f"{LEGACY_ACCOUNT}", file=sys.stderr)
    return cluster


def exists(cluster: Cluster) -> bool:
    """True when the cluster has been made (``atqc db init``)."""
    return (_current(cluster).data_dir / "PG_VERSION").exists()


def init(cluster: Cluster | None = None) -> str:
    """Make the private cluster when it does not exist yet, and start it; returns its URL."""
    cluster = _current(cluster or locate())
    if not exists(cluster):
        cluster = _initdb(cluster)
    return start(cluster)


def start(cluster: Cluster | None = None) -> str:
    """Start (or reuse) the existing private cluster; returns its SQLAlchemy URL."""
    cluster = _current(cluster or locate())
    if not exists(cluster):
        raise ClusterError(f"no archive at {cluster.home}: create it with `atqc db init` "
                           "(or set ATQC_HOME, or ATQC_DATABASE_URL for a server)")
    _prepare_home(cluster)
    cluster = _adopt_legacy(cluster)
    _check_data_dir(cluster)
    if is_running(cluster) and not _socket(cluster).exists():
        # Started by an older atqc (TCP listener, trust rules): restart it configured as now.
        _run(cluster, ["pg_ctl", "stop", "-w", "-m", "fast", "-D", str(cluster.data_dir)])
    if not is_running(cluster):
        _configure(cluster)
        _run(cluster, ["pg_ctl", "start", "-w", "-t", "60", "-D", str(cluster.data_dir),
                       "-l", str(cluster.log_file)])
    _ensure_database(cluster)
    return url_for(cluster)


def stop(cluster: Cluster | None = None, mode: str = "fast") -> bool:
    """Stop the private cluster (``mode``: pg_ctl's smart, fast or immediate); False when it
    was not running."""
    cluster = _current(cluster or locate())
    if not is_running(cluster):
        return False
    _run(cluster, ["pg_ctl", "stop", "-w", "-m", mode, "-D", str(cluster.data_dir)])
    return True


def url_for(cluster: Cluster, database: str = DATABASE, user: str = SUPERUSER) -> str:
    """The SQLAlchemy URL of ``database`` on the cluster's socket, as ``user``."""
    return (f"postgresql+psycopg://{user}@/{database}"
            f"?host={quote(str(cluster.socket_dir), safe='')}&port={PORT}")


def _ensure_database(cluster: Cluster) -> None:
    import psycopg
    from psycopg import sql as pgsql

    deadline = time.monotonic() + 30
    while True:
        try:
            conn = psycopg.connect(host=str(cluster.socket_dir), port=PORT, user=SUPERUSER,
                                   dbname="postgres", autocommit=True)
            break
        except psycopg.OperationalError as exc:
            if time.monotonic() > deadline:
                raise ClusterError(f"cluster in {cluster.data_dir} does not answer: {exc}"
                                   ) from exc
            time.sleep(0.2)
    from qc.database.connection import sql  # connection imports this module

    with conn:
        exists = conn.execute(sql("database/database_exists.sql"), {"name": DATABASE}).fetchone()
        if not exists:
            conn.execute(pgsql.SQL(sql("database/create_database.sql")).format(
                database=pgsql.Identifier(DATABASE)))
    with psycopg.connect(host=str(cluster.socket_dir), port=PORT, user=SUPERUSER,
                         dbname=DATABASE, autocommit=True) as db:
        try:
            db.execute(sql("database/create_postgis.sql"))
        except psycopg.Error as exc:
            raise ClusterError(
                f"PostGIS is not available ({exc}): apt-get install postgresql-15-postgis-3"
            ) from exc


def database_url(create: bool = False) -> str:
    """``ATQC_DATABASE_URL`` when set, else the running private cluster's URL. A stopped one
    is started only with ``--start`` (``ATQC_START=1``) or ``create``; a missing one is made
    only with ``create`` (benchmarks; users run ``atqc db init``)."""
    url = os.environ.get("ATQC_DATABASE_URL")
    if url:
        return url
    cluster = _current(locate())
    if create:
        return init(cluster)
    if not exists(cluster):
        raise ClusterError(f"no archive at {cluster.home}: create it with `atqc db init` "
                           "(or set ATQC_HOME, or ATQC_DATABASE_URL for a server)")
    if not is_running(cluster):
        if os.environ.get(START_ON_DEMAND) != "1":
            raise ClusterError(f"the archive's database at {cluster.home} is stopped: start "
                               "it with `atqc db start` (or give --start)")
        return start(cluster)
    return url_for(cluster)
