"""Test databases: a real PostgreSQL + PostGIS cluster started for the test run.

Without ``ATQC_TEST_SERVER_URL`` (a libpq URL of a server where the tests may create
databases) the tests start a private cluster under ``.atqc/test`` (fsync off). One template
database is migrated to the newest revision; a test that commits gets its own copy of it
(``db_url``); other tests share one database inside a transaction rolled back afterwards
(``conn``).
"""

from __future__ import annotations

import grp
import os
import uuid
from collections.abc import Iterator
from pathlib import Path

import psycopg
import pytest

from qc.database import cluster
from qc.database.connection import url_with
from qc.schema import migrate

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared"
TEMPLATE = "atqc_test_template"


def _admin(server: str) -> psycopg.Connection:
    url = server.replace("postgresql+psycopg://", "postgresql://")
    return psycopg.connect(url, autocommit=True)


def _with_db(server: str, name: str) -> str:
    return url_with(server, database=name)


def as_role(url: str, role: str) -> str:
    """``url`` for database role ``role`` (the private cluster maps this account to it)."""
    return url_with(url, user=role)


@pytest.fixture(scope="session")
def server_url() -> str:
    """URL of the test server's maintenance database (``postgres``)."""
    given = os.environ.get("ATQC_TEST_SERVER_URL")
    if given:
        return given
    top = ROOT / ".atqc"
    top.mkdir(mode=0o700, exist_ok=True)
    if os.geteuid() == 0:  # the cluster runs as atqc: its group passes through, no one else
        os.chown(top, 0, grp.getgrnam(cluster.service_account()).gr_gid)
        top.chmod(0o710)
    c = cluster.locate(top / "test", fast=True)
    url = cluster.init(c)
    return _with_db(url, "postgres")


@pytest.fixture(scope="session")
def template_url(server_url: str) -> str:
    """A database migrated to the newest revision, used as template for test databases."""
    with _admin(server_url) as admin:
        admin.execute(f"DROP DATABASE IF EXISTS {TEMPLATE} WITH (FORCE)")
        admin.execute(f"CREATE DATABASE {TEMPLATE}")
    url = _with_db(server_url, TEMPLATE)
    migrate.upgrade(url)
    return url


def _copy_of_template(server_url: str, name: str) -> str:
    with _admin(server_url) as admin:
        admin.execute(f"CREATE DATABASE {name} TEMPLATE {TEMPLATE}")
    return _with_db(server_url, name)


def _drop(server_url: str, name: str) -> None:
    with _admin(server_url) as admin:
        admin.execute(f"DROP DATABASE IF EXISTS {name} WITH (FORCE)")


@pytest.fixture
def db_url(server_url: str, template_url: str) -> Iterator[str]:
    """A fresh migrated database of this test's own (for tests that commit)."""
    name = f"atqc_test_{uuid.uuid4().hex[:10]}"
    url = _copy_of_template(server_url, name)
    yield url
    _drop(server_url, name)


@pytest.fixture(scope="session")
def shared_url(server_url: str, template_url: str) -> Iterator[str]:
    name = f"atqc_test_shared_{os.getpid()}"
    url = _copy_of_template(server_url, name)
    yield url
    _drop(server_url, name)


@pytest.fixture
def conn(shared_url: str) -> Iterator[psycopg.Connection]:
    """A connection in a transaction that is rolled back after the test."""
    with psycopg.connect(shared_url.replace("postgresql+psycopg://", "postgresql://")) as c:
        yield c
        c.rollback()


@pytest.fixture
def sample_block() -> Path:
    return ROOT / "examples" / "sample-block"


@pytest.fixture
def dbat_dir() -> Path:
    d = SHARED / "data" / "dbat-sxb"
    if not d.is_dir():
        pytest.skip("the DBAT Strasbourg block (../shared/data/dbat-sxb) is not present")
    return d
