"""Block acceptance reports of simulated blocks adjusted by a real worker: the numbers in the
HTML tables are those of the views and run tables, the verdict follows the specification,
English and Polish carry the same numbers, the PDF holds every page and plot, a browser
renders the HTML, and the archive gives a report back byte for byte."""

from __future__ import annotations

import os
import shutil
import subprocess
import uuid
from collections.abc import Iterator
from dataclasses import replace
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import psycopg
import pytest
from psycopg.rows import dict_row
from sqlalchemy.engine import make_url

from qc.archive.store import archive_block
from qc.database.connection import connect, url_with
from qc.exchange.convert import from_solver_block
from qc.queries.views import accept_run
from qc.runs import queue
from qc.runs.config import GnssCheckConfig, RunConfig
from reports.generate import block_report, show, snapshot
from reports.labels import DASH, Language
from reports.render import sha256
from reports.spec import default_spec, parse_spec
from solver.simulation.simulate import Blunder, design_for_scale, simulate
from tests.acceptance.cli import ATQC

pytestmark = pytest.mark.integration

EPSG_CENTRE = (500_000.0, 300_000.0)


class Tables(HTMLParser):
    """Every ``<table>`` of an HTML page by id: header cells, body rows, footer rows."""

    def __init__(self, html: str) -> None:
        super().__init__()
        self.tables: dict[str, dict[str, list[Any]]] = {}
        self.texts: dict[str, str] = {}
        self._table: str | None = None
        self._part = "rows"
        self._row: list[str] | None = None
        self._cell: list[str] | None = None
        self._ids: list[tuple[str, str]] = []
        self.feed(html)

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if a.get("id"):
            self._ids.append((tag, a["id"] or ""))
            self.texts.setdefault(a["id"] or "", "")
        if tag == "table":
            self._table = a.get("id") or f"table-{len(self.tables)}"
            self.tables[self._table] = {"header": [], "rows": [], "footer": []}
        elif tag in ("thead", "tbody", "tfoot"):
            self._part = {"thead": "header", "tbody": "rows", "tfoot": "footer"}[tag]
        elif tag == "tr":
            self._row = []
        elif tag in ("td", "th"):
            self._cell = []

    def handle_endtag(self, tag: str) -> None:
        if tag in ("td", "th") and self._row is not None and self._cell is not None:
            self._row.append("".join(self._cell).strip())
            self._cell = None
        elif tag == "tr" and self._table and self._row is not None:
            part = self.tables[self._table]
            if self._part == "header":
                part["header"] = self._row
            else:
                part[self._part].append(self._row)
            self._row = None
        elif tag == "table":
            self._table, self._part = None, "rows"
        if self._ids and self._ids[-1][0] == tag:
            self._ids.pop()

    def handle_data(self, data: str) -> None:
        if self._cell is not None:
            self._cell.append(data)
        for _tag, i in self._ids:
            self.texts[i] += data

    def rows(self, table: str) -> dict[str, list[str]]:
        """Body rows of ``table`` by their first cell."""
        return {r[0]: r for r in self.tables[table]["rows"]}

    def column(self, table: str, label: str) -> int:
        return self.tables[table]["header"].index(label)


def number(cell: str, lang: str = "en") -> float | None:
    """A number as a report shows it (decimal comma in Polish; a dash for none)."""
    if cell in (DASH, ""):
        return None
    return float(cell.replace(",", ".") if lang == "pl" else cell)


def shown(value: float | None, digits: int) -> float | None:
    """``value`` as rounded in a table (to compare a parsed cell with a view's value)."""
    return None if value is None else round(value, digits)


def assert_cell(cell: str, value: float | None, digits: int, lang: str = "en") -> None:
    got = number(cell, lang)
    if value is None:
        assert got is None
    else:
        assert got == pytest.approx(value, abs=0.51 * 10.0**-digits), (cell, value)


def simulated(name: str, seed: int, contractor: str, **design: Any) -> Any:
    sim = simulate(design_for_scale(13000, strips=2, photos_per_strip=7, seed=seed,
                                    epsg_centre=EPSG_CENTRE, **design))
    bf = from_solver_block(sim.block, sim.photo_strip)
    return replace(bf, meta=replace(bf.meta, name=name, contractor=contractor),
                   source_hash=f"report-test-{name}")


@pytest.fixture(scope="session")
def reported(server_url: str, template_url: str) -> Iterator[tuple[str, dict[str, int]]]:
    """A database with two simulated 1:13 000 blocks adjusted by a worker: ``east`` (two
    check points, a GNSS blunder, contractor Aero A; its accepted run 1 and a later run 3
    without data snooping) and ``west`` (shift + drift, Aero B; run 2)."""
    name = f"atqc_test_reports_{uuid.uuid4().hex[:8]}"
    with psycopg.connect(server_url.replace("+psycopg", ""), autocommit=True) as admin:
        admin.execute(f"CREATE DATABASE {name} TEMPLATE {make_url(template_url).database}")
    url = url_with(server_url, database=name)
    blocks = {
        "east": simulated("east", 5, "Aero A", check_points=2,
                          blunders=(Blunder("gnss", index=4, size=30.0, component=0),)),
        "west": simulated("west", 6, "Aero B", gnss_model="shift+drift")}
    ids = {}
    # the GNSS blunder is for the data snooping to reject and the report to show: without
    # the GNSS check, which would leave its centre out of the run before the snooping
    config = RunConfig(gnss_check=GnssCheckConfig(enabled=False))
    with connect(url) as conn:
        for k, bf in blocks.items():
            ids[k] = archive_block(conn, bf).block_id
            queue.enqueue(conn, ids[k], config.to_json())
        # a later run of east without data snooping, not the accepted one (run 3)
        queue.enqueue(conn, ids["east"], replace(
            config, snooping=replace(config.snooping, enabled=False)).to_json())
    done = subprocess.run([ATQC, "worker", "--drain"], capture_output=True, text=True,
                          env={**os.environ, "ATQC_DATABASE_URL": url},
                          stdin=subprocess.DEVNULL, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    with connect(url) as conn:
        accept_run(conn, 1)
    yield url, ids
    with psycopg.connect(server_url.replace("+psycopg", ""), autocommit=True) as admin:
        admin.execute(f"DROP DATABASE IF EXISTS {name} WITH (FORCE)")


def rows(url: str, query: str, *args: Any) -> list[dict[str, Any]]:
    with psycopg.connect(url.replace("+psycopg", "")) as c, c.cursor(row_factory=dict_row) as cur:
        return list(cur.execute(query, args).fetchall())


def make_block_report(url: str, block: str, lang: str = "en", spec: Any = None,
                      run: int | None = None) -> Any:
    with connect(url) as conn:
        snapshot(conn)
        return block_report(conn, block, run, spec or default_spec(), Language(lang))


@pytest.fixture(scope="module")
def east_en(reported: tuple[str, dict[str, int]]) -> Any:
    return make_block_report(reported[0], "east")


def test_group_table_equals_the_group_result_view(reported: Any, east_en: Any) -> None:
    url, ids = reported
    page = Tables(east_en.html)
    groups = page.rows("groups")
    view = rows(url, "SELECT * FROM atqc.group_result WHERE block_id = %s", ids["east"])
    assert {g["group_name"] for g in view} == set(groups)
    header = page.tables["groups"]["header"]
    for g in view:
        cells = groups[g["group_name"]]
        f = 100.0 if g["unit"] == "m" else 1.0
        assert int(cells[header.index("n")]) == g["n_observations"]
        assert_cell(cells[header.index("verified sigma")], g["sigma_verified"] * f, 2)
        for a in "xyz":
            assert_cell(cells[header.index(f"global redundancy {a.upper()}")],
                        g[f"global_redundancy_{a}"], 2)
            rms = g[f"rms_{a}"]
            assert_cell(cells[header.index(f"RMS {a.upper()}")],
                        None if rms is None else rms * f, 2)


def test_check_points_and_rejections_equal_the_run_tables(reported: Any, east_en: Any) -> None:
    url, ids = reported
    page = Tables(east_en.html)
    (run,) = rows(url, "SELECT run_id FROM atqc.accepted_run WHERE block_id = %s", ids["east"])
    checks = rows(url, "SELECT o.name, c.* FROM atqc.run_check_point c JOIN atqc.object_point "
                  "o ON o.id = c.point_id AND o.block_id = %s WHERE c.run_id = %s",
                  ids["east"], run["run_id"])
    shown_checks = page.rows("check-points")
    assert len(checks) == 2 and {c["name"] for c in checks} == set(shown_checks)
    for c in checks:
        for k, a in enumerate("xyz", start=1):
            assert_cell(shown_checks[c["name"]][k], c[f"d{a}"] * 100, 1)
    rmse_x = (sum(c["dx"] ** 2 for c in checks) / 2) ** 0.5
    assert_cell(page.tables["check-points"]["footer"][0][1], rmse_x * 100, 1)
    stored = rows(url, "SELECT photo, component_name FROM atqc.observation_detail WHERE "
                  "block_id = %s AND rejected_round IS NOT NULL", ids["east"])
    rejected = page.tables["rejected"]["rows"]
    assert sorted((r[3], r[5]) for r in rejected) == sorted(
        (s["photo"], s["component_name"]) for s in stored)
    w_at_rejection = rows(url, "SELECT rejection_w FROM atqc.run_observation WHERE run_id = %s "
                          "AND rejected_round IS NOT NULL ORDER BY rejection_w", run["run_id"])
    assert all(w["rejection_w"] is not None for w in w_at_rejection)
    assert max(abs(w["rejection_w"]) for w in w_at_rejection) > 3.29
    for r, w in zip(sorted(rejected, key=lambda r: number(r[9], "en")), w_at_rejection,
                    strict=True):
        assert_cell(r[9], w["rejection_w"], 2)
    # the GNSS blunder's centre is among them, all three components
    assert {("S01-005", a) for a in "xyz"} <= {(r[3], r[5]) for r in rejected}


def test_control_parameters_and_claims_equal_the_views(reported: Any, east_en: Any) -> None:
    url, ids = reported
    page = Tables(east_en.html)
    control = rows(url, "SELECT * FROM atqc.control_point_reliability WHERE block_id = %s "
                   "ORDER BY max_mdb DESC NULLS FIRST, point", ids["east"])
    shown_control = page.tables["control"]["rows"]
    assert [r[0] for r in shown_control] == [c["point"] for c in control][:len(shown_control)]
    for r, c in zip(shown_control, control, strict=False):
        assert_cell(r[8], c["max_mdb"] * 100, 1)
        assert_cell(r[2], c["redundancy_x"], 2)
    profiles = rows(url, "SELECT * FROM atqc.gnss_profile_result WHERE block_id = %s",
                    ids["east"])
    params = page.rows("parameters")
    for p in profiles:
        cells = params[f"gnss_shift[{p['profile']}].X"]
        assert_cell(cells[2], p["shift_x"], 5)
        assert_cell(cells[3], p["sigma_shift_x"], 5)
    claims = {c["run_group"]: c for c in rows(url, "SELECT * FROM atqc.contractor_claim WHERE "
                                              "block_id = %s", ids["east"])}
    shown_claims = page.rows("claims")
    assert set(claims) == set(shown_claims)
    for g, c in claims.items():
        assert_cell(shown_claims[g][5], c["verified_to_claimed"], 2)


def test_default_spec_verdict_and_a_failing_criterion(reported: Any, east_en: Any) -> None:
    url, ids = reported
    page = Tables(east_en.html)
    criteria = page.rows("criteria")
    (run,) = rows(url, "SELECT r.summary FROM atqc.adjustment_run r JOIN atqc.accepted_run a "
                  "ON a.run_id = r.id WHERE a.block_id = %s", ids["east"])
    assert_cell(criteria["sigma0 a posteriori"][1], run["summary"]["sigma0"], 3)
    assert criteria["sigma0 a posteriori"][3] == "PASS"
    strict = parse_spec("[limits]\nsigma0_max = 0.5\nimage_sigma_max = 100.0\n", "strict.toml")
    failed = Tables(make_block_report(url, "east", spec=strict).html)
    assert failed.rows("criteria")["sigma0 a posteriori"][3] == "FAIL"
    assert failed.rows("criteria")["sigma0 a posteriori"][2] == "≤ 0.500"
    assert failed.rows("criteria")["image-coordinate sigma [um]"][3] == "PASS"
    assert failed.rows("criteria")["check-point RMSE X [cm]"][3] == "n/a"
    assert "overall: FAIL" in failed.texts["overall"]


def test_polish_and_english_carry_the_same_numbers(reported: Any, east_en: Any) -> None:
    pl = Tables(make_block_report(reported[0], "east", "pl").html)
    en = Tables(east_en.html)
    assert set(pl.tables) == set(en.tables)
    compared = 0
    for table, parts in en.tables.items():
        for part in ("rows", "footer"):
            for r_en, r_pl in zip(parts[part], pl.tables[table][part], strict=True):
                for a, b in zip(r_en, r_pl, strict=True):
                    try:
                        value = float(a)
                    except ValueError:
                        continue
                    assert number(b, "pl") == value
                    compared += 1
    assert compared > 100
    assert "," in pl.rows("groups")["gnss"][5] and "." in en.rows("groups")["gnss"][5]


def test_same_archive_state_gives_the_same_html(reported: Any, east_en: Any) -> None:
    again = make_block_report(reported[0], "east")
    assert again.html == east_en.html
    assert sha256(again.html) == sha256(east_en.html)


def pdf_text(pdf: Path) -> str:
    return subprocess.run(["pdftotext", "-layout", str(pdf), "-"], capture_output=True,
                          text=True, check=True).stdout


def page_count(pdf: Path) -> int:
    info = subprocess.run(["pdfinfo", str(pdf)], capture_output=True, text=True, check=True)
    return int(next(line.split()[-1] for line in info.stdout.splitlines()
                    if line.startswith("Pages:")))


def ink(png: Path) -> float:
    """Share of pixels of a PNG that are not white."""
    import matplotlib.image

    img = matplotlib.image.imread(str(png))[..., :3]
    return float((img.min(axis=2) < 0.9).mean())


def test_pdf_has_the_pages_and_every_plot(tmp_path: Path, east_en: Any) -> None:
    if not _has("pdftotext") or not _has("pdftoppm"):
        pytest.skip("poppler-utils (pdftotext, pdftoppm) are not installed: `make setup`")
    pdf = tmp_path / "r.pdf"
    pdf.write_bytes(east_en.pdf)
    text = pdf_text(pdf)
    page = Tables(east_en.html)
    for caption in ("Acceptance", "Block and delivery", "Observation groups", "Check points",
                    "Rejected observations", "Weakest ground control"):
        assert caption in text
    plots = [i for i in page.texts if i.startswith("plot-")]
    assert len(plots) == 5
    for plot in plots:
        caption = page.texts[plot].strip().split("\n")[0][:40]
        assert " ".join(caption.split()[:4]) in " ".join(text.split()), caption
    n = page_count(pdf)
    assert n >= 3
    subprocess.run(["pdftoppm", "-r", "30", "-png", str(pdf), str(tmp_path / "p")], check=True)
    pngs = sorted(tmp_path.glob("p-*.png"))
    assert len(pngs) == n and all(ink(p) > 0.005 for p in pngs)


def _has(tool: str) -> bool:
    import shutil

    return shutil.which(tool) is not None


def screenshot(html: str, tmp_path: Path) -> Path:
    """A headless Chromium screenshot of ``html`` (skips where Chromium is not installed)."""
    from reports.render import PdfError, browser, browser_command, browser_workdir

    try:
        browser()
    except PdfError as exc:
        pytest.skip(f"no Chromium to render the report: {exc}")
    with browser_workdir() as work:
        page, shot = work / "report.html", work / "shot.png"
        page.write_text(html, encoding="utf-8")
        page.chmod(0o644)
        command = browser_command(work, page.as_uri(), "--window-size=1200,2400",
                                  f"--screenshot={shot}")
        subprocess.run(command, capture_output=True, timeout=120, stdin=subprocess.DEVNULL)
        assert shot.is_file(), "chromium took no screenshot"
        kept = tmp_path / "shot.png"
        shutil.copyfile(shot, kept)
    return kept


def test_html_renders_in_a_browser(tmp_path: Path, east_en: Any) -> None:
    shot = screenshot(east_en.html, tmp_path)
    assert ink(shot) > 0.05


def test_archived_report_comes_back_byte_for_byte(reported: Any, tmp_path: Path) -> None:
    from reports.generate import archive_and_write

    url, _ids = reported
    report = make_block_report(url, "west", "pl")
    with connect(url) as conn:
        report_id, html, pdf = archive_and_write(conn, report, tmp_path / "first")
    with connect(url) as conn:
        (stored,) = rows(url, "SELECT * FROM atqc.report WHERE id = %s", report_id)
        back_html, back_pdf = show(conn, report_id, tmp_path / "back")
    assert back_html.read_bytes() == html.read_bytes() == report.html.encode()
    assert back_pdf.read_bytes() == pdf.read_bytes() == report.pdf
    assert stored["html_sha256"] == sha256(report.html)
    assert (stored["kind"], stored["language"]) == ("block", "pl")
    assert stored["run_ids"] == report.run_ids and stored["spec"]["reliability"]["good"] == 0.5


def test_a_run_other_than_the_accepted_one(reported: Any, east_en: Any) -> None:
    url, _ids = reported
    assert east_en.run_ids == [1]
    later = make_block_report(url, "east", run=3)
    assert later.run_ids == [3] and later.file_stem == "block-east-v1-run3-en"
    page = Tables(later.html)
    facts = {r[0]: r[1] for r in page.tables["adjustment-facts"]["rows"]}
    assert facts["QC run"] == "3"  # not marked accepted
    groups = page.rows("groups")
    for g in rows(url, "SELECT * FROM atqc.run_group WHERE run_id = 3"):
        assert_cell(groups[g["name"]][5], g["sigma_verified"] * (100 if g["unit"] == "m" else 1),
                    2)
    assert page.tables["rejected"]["rows"] == []  # that run did not snoop
    assert Tables(east_en.html).tables["rejected"]["rows"]


def test_a_delivered_block_with_imu_and_control_known_only_by_its_measurements(
        db_url: str, sample_block: Path) -> None:
    from qc.exchange.reader import read_block

    with connect(db_url) as conn:
        block_id = archive_block(conn, read_block(sample_block)).block_id
        queue.enqueue(conn, block_id, RunConfig().to_json())
    done = subprocess.run([ATQC, "worker", "--drain"], capture_output=True, text=True,
                          env={**os.environ, "ATQC_DATABASE_URL": db_url},
                          stdin=subprocess.DEVNULL, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    report = make_block_report(db_url, "sample-13000")
    page = Tables(report.html)
    view = rows(db_url, "SELECT point, ST_X(geom) AS x FROM atqc.control_point_reliability "
                "ORDER BY max_mdb DESC NULLS FIRST, point")
    assert [r[0] for r in page.tables["control"]["rows"]] == [v["point"] for v in view]
    assert all(v["x"] is not None for v in view)
    assert "imu" in page.rows("groups")
    assert {i for i in page.texts if i.startswith("plot-")} == {
        "plot-centres", "plot-image-redundancy", "plot-w", "plot-r", "plot-gnss"}
