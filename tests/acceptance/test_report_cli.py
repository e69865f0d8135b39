"""``atqc report`` and ``atqc reports`` as processes: generate, archive, list, write back;
bad input gets a one-line error naming what is wrong and leaves no file behind."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from tests.acceptance.cli import atqc
from tests.integration.test_report_block import reported

pytestmark = [pytest.mark.acceptance, pytest.mark.integration]
__all__ = ["reported"]  # the session fixture of the report tests


def test_generate_list_and_show(reported: Any, tmp_path: Path) -> None:
    url, _ids = reported
    done = atqc("report", "block", "east", "--lang", "pl", "--out", str(tmp_path / "a"), url=url)
    html = tmp_path / "a" / "block-east-v1-run1-pl.html"
    assert html.is_file() and html.with_suffix(".pdf").read_bytes().startswith(b"%PDF")
    report_id = int(done.stdout.split()[1].rstrip(":"))
    period = atqc("report", "period", "--period", "2001Q1", "--out", str(tmp_path / "a"),
                  url=url)
    assert "period-2001Q1-en.html" in period.stdout
    listed = json.loads(atqc("reports", "--json", url=url).stdout)
    ours = next(r for r in listed if r["id"] == report_id)
    assert (ours["kind"], ours["language"], ours["run_ids"]) == ("block", "pl", [1])
    atqc("report", "show", str(report_id), "--out", str(tmp_path / "b"), url=url)
    back = tmp_path / "b" / html.name
    assert back.read_bytes() == html.read_bytes()
    assert back.with_suffix(".pdf").read_bytes() == html.with_suffix(".pdf").read_bytes()


@pytest.mark.parametrize(("args", "message"), [
    (["block", "nowhere"], "no archived block 'nowhere'"),
    (["block", "east", "--run", "2"], "run 2 is not a succeeded run of this block"),
    (["block", "east", "--spec", "SPEC"], "bad.toml: [limits]: unknown key(s): sigma"),
    (["block", "east", "--lang", "de"], "--lang takes en or pl"),
    (["period"], "give --period, or both --from and --to"),
    (["period", "--period", "autumn"], "period 'autumn' not understood"),
    (["period", "--from", "2026-02-30", "--to", "2026-03-01"], "--from takes a date"),
])
def test_bad_input_gets_a_clear_error(reported: Any, tmp_path: Path, args: list[str],
                                      message: str) -> None:
    spec = tmp_path / "bad.toml"
    spec.write_text("[limits]\nsigma = 1\n")
    out = tmp_path / "out"
    done = atqc("report", *[str(spec) if a == "SPEC" else a for a in args], "--out", str(out),
                url=reported[0], check=False)
    assert done.returncode != 0
    assert message in " ".join((done.stdout + done.stderr).split())
    assert not out.exists() or not any(out.iterdir())


def test_archived_reports_are_immutable_and_checked_against_their_hashes(
        reported: Any, tmp_path: Path) -> None:
    import psycopg

    from qc.database.connection import conninfo

    url = reported[0]
    done = atqc("report", "block", "east", "--out", str(tmp_path / "a"), url=url)
    report_id = int(done.stdout.split()[1].rstrip(":"))
    listed = {r["id"]: r for r in json.loads(atqc("reports", "--json", url=url).stdout)}
    assert len(listed[report_id]["html_sha256"]) == 64
    with psycopg.connect(conninfo(url), autocommit=True) as c:
        for statement in ("UPDATE atqc.report SET title = 'x' WHERE id = %(id)s",
                          "DELETE FROM atqc.report WHERE id = %(id)s"):
            try:
                c.execute(statement, {"id": report_id})
            except psycopg.Error as exc:
                assert "archived reports are immutable" in str(exc)
            else:
                raise AssertionError(f"{statement} was allowed")
        try:
            c.execute("INSERT INTO atqc.report (kind, title, parameters, language, spec, "
                      "block_ids, run_ids, html_sha256, html, pdf, pdf_sha256) "
                      "SELECT kind, title, parameters, language, spec, block_ids, run_ids, "
                      "html_sha256, html || '\\x20'::bytea, pdf, pdf_sha256 "
                      "FROM atqc.report WHERE id = %(id)s", {"id": report_id})
        except psycopg.Error as exc:
            assert "does not match its SHA-256" in str(exc)
        else:
            raise AssertionError("a report whose HTML does not match its hash was archived")
        # an altered row (as the owner, triggers off: what a restore from a bad backup does)
        c.execute("ALTER TABLE atqc.report DISABLE TRIGGER USER")
        try:
            c.execute("UPDATE atqc.report SET pdf = pdf || '\\x00'::bytea WHERE id = %(id)s",
                      {"id": report_id})
        finally:
            c.execute("ALTER TABLE atqc.report ENABLE TRIGGER USER")
    shown = atqc("report", "show", str(report_id), "--out", str(tmp_path / "b"), url=url,
                 check=False)
    assert shown.returncode == 1 and "its PDF does not match its SHA-256" in shown.stderr
    assert not (tmp_path / "b").exists() or not any((tmp_path / "b").iterdir())
