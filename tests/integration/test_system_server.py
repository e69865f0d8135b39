"""``atqc db status`` warns when the machine's own PostgreSQL trusts local or TCP
connections. The probe is checked against psql's own answer for the same role-less login,
and against the tests' private cluster, which trusts no one."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from qc.database import cluster
from qc.database.system_server import SOCKET_DIR, trust_warnings, trusts
from tests.acceptance.cli import atqc
from tests.conftest import ROOT

pytestmark = pytest.mark.integration


def _psql_gets_past_authentication(host: str) -> bool:
    psql = shutil.which("psql")
    if psql is None:
        pytest.skip("no psql")
    done = subprocess.run([psql, "-X", "-w", "-h", host, "-U", "atqc_probe_nobody", "-d",
                           "postgres", "-c", "SELECT 1"], capture_output=True, text=True,
                          timeout=30)
    return 'role "atqc_probe_nobody" does not exist' in done.stderr


def test_the_probe_agrees_with_psql_on_the_machine_s_own_server() -> None:
    for host in (SOCKET_DIR, "127.0.0.1"):
        assert trusts(host) == _psql_gets_past_authentication(host)


def test_the_private_cluster_is_not_trusting(server_url: str) -> None:
    test_cluster = cluster.locate(ROOT / ".atqc" / "test")
    assert not trusts(str(test_cluster.socket_dir))


def test_db_status_warns_when_the_machine_trusts(tmp_path: object) -> None:
    expected = trust_warnings()
    r = atqc("db", "status", env={"ATQC_DATABASE_URL": "", "ATQC_HOME": "/nonexistent/x"})
    assert r.returncode == 0 and "no archive here" in r.stdout
    if expected:
        assert "atqc: warning: the machine's own PostgreSQL trusts connections" in r.stderr
        assert "pg_hba.conf" in r.stderr
    else:
        assert "warning" not in r.stderr
