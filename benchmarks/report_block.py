"""Block report benchmark: the acceptance report (HTML + PDF) of a 3,400-photo block.

The block (1:13 000, 34 strips x 100 photos, two check points, GNSS shift + drift) is archived
and adjusted by a real QC run once, in database ``--database`` (default
``atqc_bench_report_block``) on the server of ``ATQC_DATABASE_URL`` or the private cluster,
and reused by later runs (``--rebuild`` drops it first; ``--block`` reports another block of
that database instead). Then the report is generated ``--repeat`` times and each phase timed:
reading the database, rendering the HTML with its plots, printing the PDF. Target: under 10 s.

    .venv/bin/python benchmarks/report_block.py [--strips 34 --photos-per-strip 100]
        [--lang en] [--repeat 3] [--rebuild]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import psycopg

from qc.archive.store import archive_block
from qc.database import cluster
from qc.database.connection import connect, conninfo, url_with
from qc.exchange.convert import from_solver_block
from qc.runs import queue
from qc.runs.config import RunConfig
from qc.runs.process import process
from qc.runs.worker import Worker, worker_url
from qc.schema import migrate
from reports.block import block_report_html
from reports.block_data import load_block_report
from reports.labels import Language
from reports.render import html_to_pdf
from reports.spec import default_spec
from solver.simulation.simulate import design_for_scale, simulate


def database(name: str, rebuild: bool) -> str:
    server = cluster.database_url(create=True)
    with psycopg.connect(conninfo(server), autocommit=True) as admin:
        if rebuild:
            admin.execute(f"DROP DATABASE IF EXISTS {name} WITH (FORCE)")
        if admin.execute("SELECT 1 FROM pg_database WHERE datname = %s", (name,)).fetchone() \
                is None:
            admin.execute(f"CREATE DATABASE {name}")
    url = url_with(server, database=name)
    migrate.upgrade(url)
    return url


def build(url: str, name: str, strips: int, per_strip: int) -> None:
    """Archive the simulated block and adjust it, unless it is archived already."""
    with connect(url) as conn:
        if conn.execute("SELECT 1 FROM atqc.block WHERE name = %s", (name,)).fetchone():
            return
    t = time.perf_counter()
    sim = simulate(design_for_scale(13000, strips=strips, photos_per_strip=per_strip, seed=7,
                                    check_points=2, gnss_model="shift+drift",
                                    epsg_centre=(500_000.0, 300_000.0)))
    bf = from_solver_block(sim.block, sim.photo_strip)
    bf = replace(bf, meta=replace(bf.meta, name=name, contractor="Bench Aero"),
                 source_hash=f"bench-report-{name}")
    with connect(url) as conn:
        queue.enqueue(conn, archive_block(conn, bf).block_id, RunConfig().to_json())
    Worker(worker_url(url), process, lease_seconds=1200, log=lambda _: None).run(once=True)
    print(f"built {name}: {sim.block.n_photos} photos, archived and adjusted in "
          f"{time.perf_counter() - t:.1f} s", flush=True)


def sizes(url: str, name: str) -> str:
    with connect(url) as conn:
        row = conn.execute(
            "SELECT (SELECT count(*) FROM atqc.photo p WHERE p.block_id = b.id), "
            "(SELECT count(*) FROM atqc.image_measurement m WHERE m.block_id = b.id), "
            "(SELECT count(*) FROM atqc.run_observation o JOIN atqc.accepted_run a "
            "ON a.run_id = o.run_id WHERE a.block_id = b.id) "
            "FROM atqc.block b WHERE b.name = %s ORDER BY b.version DESC LIMIT 1",
            (name,)).fetchone()
    assert row is not None
    return f"{row[0]:,} photos, {row[1]:,} image measurements, {row[2]:,} observation rows"


def time_report(url: str, name: str, lang: Language) -> tuple[float, float, float, int, int]:
    t0 = time.perf_counter()
    with connect(url) as conn:
        conn.execute("SET TRANSACTION ISOLATION LEVEL REPEATABLE READ READ ONLY")
        data = load_block_report(conn, name, None)
    t1 = time.perf_counter()
    html = block_report_html(data, default_spec(), lang)
    t2 = time.perf_counter()
    pdf = html_to_pdf(html)
    t3 = time.perf_counter()
    return t1 - t0, t2 - t1, t3 - t2, len(html.encode()), len(pdf)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--database", default="atqc_bench_report_block")
    p.add_argument("--block", default=None, help="report this archived block instead")
    p.add_argument("--strips", type=int, default=34)
    p.add_argument("--photos-per-strip", type=int, default=100)
    p.add_argument("--lang", default="en")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--rebuild", action="store_true")
    a = p.parse_args()
    url = database(a.database, a.rebuild)
    name = a.block or f"bench-{a.strips}x{a.photos_per_strip}"
    if a.block is None:
        build(url, name, a.strips, a.photos_per_strip)
    print(f"block {name}: {sizes(url, name)}")
    best = None
    for k in range(a.repeat):
        read, html, pdf, html_bytes, pdf_bytes = time_report(url, name, Language(a.lang))
        total = read + html + pdf
        print(f"[{k + 1}] read {read:5.2f} s, HTML + plots {html:5.2f} s, PDF {pdf:5.2f} s, "
              f"total {total:5.2f} s (HTML {html_bytes / 1e6:.2f} MB, PDF {pdf_bytes / 1e6:.2f} "
              "MB)", flush=True)
        best = total if best is None else min(best, total)
    print(f"best total {best:.2f} s (target < 10 s)")


if __name__ == "__main__":
    main()
