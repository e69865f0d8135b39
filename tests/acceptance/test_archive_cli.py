"""The archive through the command line, as a user runs it."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path

import psycopg
import pytest

from qc.database import cluster
from qc.database.connection import conninfo, url_with
from tests.acceptance.cli import atqc

pytestmark = pytest.mark.acceptance


def test_import_list_export_reimport(db_url: str, sample_block: Path, tmp_path: Path) -> None:
    r = atqc("import", str(sample_block), url=db_url)
    assert "archived block 'sample-13000' version 1" in r.stdout
    (row,) = json.loads(atqc("blocks", "--json", url=db_url).stdout)
    assert (row["name"], row["photos"], row["image_points"], row["control_points"],
            row["check_points"]) == ("sample-13000", 10, 219, 6, 2)
    table = atqc("blocks", url=db_url).stdout
    assert "sample-13000" in table and "219" in table
    atqc("export", "sample-13000", str(tmp_path / "out"), url=db_url)
    assert (tmp_path / "out" / "block.toml").exists()
    again = atqc("import", str(tmp_path / "out"), "--new-version", url=db_url)
    assert "version 2" in again.stdout


def test_errors_are_one_line_without_traceback(db_url: str, sample_block: Path,
                                               tmp_path: Path) -> None:
    d = tmp_path / "b"
    shutil.copytree(sample_block, d)
    (d / "gnss.csv").write_text("photo,X,Y,Z\nnope,1,2,3\n")
    r = atqc("import", str(d), url=db_url, check=False)
    assert r.returncode == 1
    assert "gnss.csv:2: unknown photo 'nope'" in r.stderr
    assert "Traceback" not in r.stderr
    atqc("import", str(sample_block), url=db_url)
    dup = atqc("import", str(sample_block), url=db_url, check=False)
    assert dup.returncode == 1 and "already archived" in dup.stderr
    skip = atqc("import", str(sample_block), "--skip-archived", url=db_url)
    assert "already archived" in skip.stdout


def test_private_cluster_starts_without_a_database_url(tmp_path: Path, sample_block: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("ATQC_DATABASE_URL", raising=False)
    home = tmp_path / "home" / ".atqc"
    monkeypatch.setenv("ATQC_HOME", str(home))
    # another account squats the name older versions chose under /var/tmp
    squat = Path("/var/tmp") / f"atqc-{hashlib.sha256(str(home).encode()).hexdigest()[:12]}"
    squat.mkdir(mode=0o777)
    try:
        if os.geteuid() == 0:
            os.chown(squat, 65534, 65534)
        r = atqc("db", "start", cwd=tmp_path, check=False)
        assert r.returncode == 1 and "`atqc db init`" in r.stderr  # only init makes one
        url = atqc("db", "init", cwd=tmp_path).stdout.strip()
        assert url.startswith("postgresql+psycopg://")
        data = cluster.locate(home).data_dir
        assert data.exists() and data.parent != squat
        with psycopg.connect(conninfo(url_with(url, database="postgres"))) as c:
            assert c.execute("SHOW listen_addresses").fetchone() == ("",)
            rules = c.execute("SELECT auth_method FROM pg_hba_file_rules").fetchall()
        assert rules == [("peer",)]
        if os.geteuid() == 0:  # /tmp is out of atqc's reach: a fresh private directory
            assert data.parent.parent == Path("/var/tmp")
            assert oct(data.parent.stat().st_mode & 0o777) == "0o700"
        status = json.loads(atqc("db", "status", "--json", cwd=tmp_path).stdout)
        assert status["running"] and status["private"] and status["revision"] == status["head"]
        atqc("import", str(sample_block), cwd=tmp_path)
        assert json.loads(atqc("blocks", "--json", cwd=tmp_path).stdout)[0]["photos"] == 10
    finally:
        atqc("db", "stop", cwd=tmp_path, check=False)
        squat.rmdir()
    status = json.loads(atqc("db", "status", "--json", cwd=tmp_path).stdout)
    assert not status["running"] and status["home"] == str(home)
    r = atqc("blocks", cwd=tmp_path, check=False)  # a stopped cluster is not started silently
    assert r.returncode == 1 and "`atqc db start`" in r.stderr and "--start" in r.stderr
    assert json.loads(atqc("--start", "blocks", "--json", cwd=tmp_path).stdout)[0]["photos"] == 10
    atqc("db", "stop", cwd=tmp_path)
    shutil.rmtree(cluster.locate(tmp_path / "home" / ".atqc").data_dir.parent, ignore_errors=True)
