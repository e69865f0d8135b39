"""Connections to the atqc database (psycopg 3), with errors translated at this boundary."""

from __future__ import annotations

import errno
import re
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from importlib import resources
from typing import Any, TypeVar

import psycopg

from qc.database.cluster import database_url
from qc.errors import AtqcError, DatabaseError, DatabaseUnavailable, DiskFullError, ImmutableError

IMMUTABLE_SQLSTATE = "AQ001"
DISK_FULL_SQLSTATE = "53100"
DISK_FULL_SIGNS = ("no space left on device", "could not write init file")
"""What PostgreSQL's message says when it cannot write for want of space (any case): its
``ENOSPC`` text, or a session that could not start (the relation cache's init file, written
without an errno)."""


def url_with(url: str, database: str | None = None, user: str | None = None) -> str:
    """``url`` naming another database and/or role (host, socket and options kept)."""
    from sqlalchemy.engine import make_url

    u = make_url(url)
    if database is not None:
        u = u.set(database=database)
    if user is not None:
        u = u.set(username=user)
    return u.render_as_string(hide_password=False)


URL_SCHEMES = ("postgresql+psycopg://", "postgresql://", "postgres://")
"""The URL forms ``ATQC_DATABASE_URL`` takes: SQLAlchemy's (psycopg 3) and libpq's."""


def sqlalchemy_url(url: str) -> str:
    """``url`` in SQLAlchemy's form for psycopg 3 (``postgresql+psycopg://``), from any of
    :data:`URL_SCHEMES`; other URLs are returned as they are."""
    for scheme in URL_SCHEMES[1:]:
        if url.startswith(scheme):
            return "postgresql+psycopg://" + url[len(scheme):]
    return url


def libpq_url(url: str) -> str:
    """``url`` in the form libpq, psql and GDAL take (``postgresql://``)."""
    for scheme in (URL_SCHEMES[0], URL_SCHEMES[2]):
        if url.startswith(scheme):
            return "postgresql://" + url[len(scheme):]
    return url


def conninfo(url: str | None = None) -> str:
    """A libpq connection string from an SQLAlchemy-style or libpq URL."""
    return libpq_url(url or database_url())


def redacted(url: str) -> str:
    """``url`` without its password (for messages)."""
    from sqlalchemy.engine import make_url
    from sqlalchemy.exc import ArgumentError

    try:
        u = make_url(sqlalchemy_url(url))
    except ArgumentError:
        return "(an unreadable URL)"
    text = u.render_as_string(hide_password=True)
    return libpq_url(text) if not url.startswith(URL_SCHEMES[0]) else text


def unreachable(exc: BaseException) -> DatabaseError | None:
    """The :class:`DatabaseUnavailable` for an exception of psycopg or SQLAlchemy that
    means the server cannot be reached (a :class:`DiskFullError` when it cannot start a
    session for want of space; None for any other exception)."""
    from sqlalchemy.exc import OperationalError

    cause = exc.orig if isinstance(exc, OperationalError) else exc
    if not isinstance(cause, psycopg.OperationalError):
        return None
    return disk_full(cause) or DatabaseUnavailable(unavailable_message(str(cause)))


def reportable(exc: BaseException) -> AtqcError | None:
    """The one-line atqc error for an exception no layer translated: a full disk (the
    database's, or a file's ``ENOSPC``) or a database that cannot be reached; None for any
    other exception."""
    return disk_full(exc) or unreachable(exc)


def disk_full(exc: BaseException) -> DiskFullError | None:
    """The :class:`DiskFullError` for a database error of a full disk (SQLSTATE 53100, or
    one of :data:`DISK_FULL_SIGNS`: a PANIC, a session that cannot start) or a file write
    that found no space (``ENOSPC``); None for any other exception."""
    from sqlalchemy.exc import DBAPIError

    cause = exc.orig if isinstance(exc, DBAPIError) else exc
    if isinstance(cause, psycopg.Error):
        reason = server_reason(cause)
        if cause.sqlstate == DISK_FULL_SQLSTATE or _says_disk_full(reason):
            return DiskFullError(disk_full_message(reason))
        return None
    if isinstance(cause, OSError) and cause.errno == errno.ENOSPC:
        where = f" writing {cause.filename}" if cause.filename else ""
        return DiskFullError(f"the disk is full (No space left on device{where}): nothing "
                             "was stored; free space and run the command again")
    return None


def _says_disk_full(reason: str) -> bool:
    text = reason.lower()
    return any(sign in text for sign in DISK_FULL_SIGNS)


def server_reason(exc: psycopg.Error) -> str:
    """The server's own message of ``exc`` on one line (its primary message, else the last
    line of the error without libpq's ``FATAL:`` prefix)."""
    primary = exc.diag.message_primary
    if primary:
        return one_line(primary)
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    last = lines[-1] if lines else "no reason given"
    return re.sub(r"^.*\b(?:FATAL|PANIC|ERROR):\s+", "", last)


def disk_full_message(reason: str) -> str:
    """What to say when the database's disk is full."""
    return (f"the database's disk is full (PostgreSQL: {reason}): nothing was stored; free "
            "space and run the command again")


def one_line(text: str) -> str:
    """``text`` with its lines joined by spaces."""
    return " ".join(line.strip() for line in text.splitlines() if line.strip())


def unavailable_message(reason: str, url: str | None = None) -> str:
    """What to say when the database cannot be reached: where, why and what to do."""
    import os

    external = os.environ.get("ATQC_DATABASE_URL")
    given = url or external
    lines = [line.strip() for line in reason.strip().splitlines() if line.strip()]
    why = lines[-1] if lines else "no reason given"
    where = f"the database at {redacted(given)}" if given else "the private database"
    todo = ("check that the server runs and accepts connections, or fix ATQC_DATABASE_URL "
            "(unset it to use the private cluster)" if external else
            "start the private cluster with `atqc db start` (see `atqc db status`)")
    return f"cannot connect to {where}: {why}; {todo}"


class Rows(list[dict[str, Any]]):
    """Query rows that know their column names (so that an empty result keeps its header)."""

    def __init__(self, rows: Iterable[dict[str, Any]], columns: Sequence[str]) -> None:
        super().__init__(rows)
        self.columns = list(columns)


def fetch_rows(cur: psycopg.Cursor[dict[str, Any]]) -> Rows:
    """All rows of a dict-row cursor's result, with its column names."""
    return Rows(cur.fetchall(), [c.name for c in cur.description or ()])


@contextmanager
def connect(url: str | None = None) -> Iterator[psycopg.Connection]:
    """A connection whose block is one transaction: committed on success, rolled back on error.

    Database errors leave as :class:`DatabaseError` (or :class:`ImmutableError` for an attempt
    to change archived rows).
    """
    try:
        conn = psycopg.connect(conninfo(url))
    except psycopg.OperationalError as exc:
        full = disk_full(exc)
        raise full or DatabaseUnavailable(unavailable_message(str(exc), url)) from exc
    try:
        with conn.transaction():
            yield conn
    except psycopg.Error as exc:
        raise translate(exc) from exc
    finally:
        conn.close()


T = TypeVar("T")


def with_retry(url: str, work: Callable[[psycopg.Connection], T], patience: float = 600.0,
               log: Callable[[str], None] = print) -> T:
    """``work(conn)`` in one transaction; while the database is unavailable (connection lost,
    server restarting) it is retried with back-off for up to ``patience`` seconds. A full
    disk is not waited for: its :class:`DiskFullError` is raised at once.

    Nothing of a failed try is kept (its transaction is rolled back), so ``work`` runs whole
    exactly once in the committed outcome.
    """
    delay, deadline = 0.5, time.monotonic() + patience
    while True:
        try:
            with connect(url) as conn:
                return work(conn)
        except DatabaseUnavailable as exc:
            if time.monotonic() + delay > deadline:
                raise
            log(f"database unavailable ({str(exc).splitlines()[0]}); retry in {delay:g} s")
            time.sleep(delay)
            delay = min(delay * 2, 30.0)


def translate(exc: psycopg.Error) -> Exception:
    """The atqc error for a database error."""
    if exc.sqlstate == IMMUTABLE_SQLSTATE:
        return ImmutableError(exc.diag.message_primary or str(exc))
    full = disk_full(exc)
    if full is not None:
        return full
    if isinstance(exc, psycopg.OperationalError):
        return DatabaseUnavailable(one_line(str(exc)))
    return DatabaseError(str(exc).strip())


def sql(name: str) -> str:
    """The text of the named SQL file in ``qc/sql/`` (e.g. ``"queries/blocks.sql"``)."""
    return resources.files("qc").joinpath("sql", name).read_text()
