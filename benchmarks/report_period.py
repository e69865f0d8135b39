"""Period report benchmark: the reliability report (HTML + PDF) over the 25-block archive.

Reads the archive that ``benchmarks/views_archive.py`` builds (the method's 25 blocks as
simulated blocks, each adjusted by a real QC run; ``--database`` as there, default
``atqc_bench_views``; build it first, with its ``--scale`` for a smaller archive) and
times the report of the period that holds every block (``--period``, default the current
quarter) ``--repeat`` times: reading the views, rendering the HTML with its plots, printing
the PDF. Target: under 30 s.

    .venv/bin/python benchmarks/views_archive.py --build-only [--scale 1.0]
    .venv/bin/python benchmarks/report_period.py [--database atqc_bench_views] [--repeat 3]
"""

from __future__ import annotations

import argparse
import datetime as dt
import time
from typing import Any

from qc.database import cluster
from qc.database.connection import connect, url_with
from qc.schema import migrate
from reports.labels import Language
from reports.period import period_report_html
from reports.period_data import PeriodFilter, load_period_report
from reports.periods import parse_period, quarter
from reports.render import html_to_pdf
from reports.spec import default_spec


def sizes(url: str, block_ids: list[int]) -> str:
    with connect(url) as conn:
        row = conn.execute(
            "SELECT (SELECT count(*) FROM atqc.photo WHERE block_id = ANY (%(b)s)), "
            "(SELECT count(*) FROM atqc.image_measurement WHERE block_id = ANY (%(b)s)), "
            "(SELECT count(*) FROM atqc.run_observation)", {"b": block_ids}).fetchone()
    assert row is not None
    return (f"{len(block_ids)} blocks, {row[0]:,} photos, {row[1]:,} image measurements, "
            f"{row[2]:,} observation rows")


def time_report(url: str, where: PeriodFilter, lang: Language) -> tuple[Any, ...]:
    spec = default_spec()
    t0 = time.perf_counter()
    with connect(url) as conn:
        conn.execute("SET TRANSACTION ISOLATION LEVEL REPEATABLE READ READ ONLY")
        data = load_period_report(conn, where, spec.reliability.insufficient)
    t1 = time.perf_counter()
    html = period_report_html(data, spec, lang)
    t2 = time.perf_counter()
    pdf = html_to_pdf(html)
    t3 = time.perf_counter()
    return data.block_ids, t1 - t0, t2 - t1, t3 - t2, len(html.encode()), len(pdf)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--database", default="atqc_bench_views")
    today = dt.datetime.now(dt.UTC).date()
    p.add_argument("--period", default=quarter(today.year, (today.month - 1) // 3 + 1).name)
    p.add_argument("--lang", default="en")
    p.add_argument("--repeat", type=int, default=3)
    a = p.parse_args()
    url = url_with(cluster.database_url(create=True), database=a.database)
    migrate.upgrade(url)
    where = PeriodFilter(parse_period(a.period))
    best = None
    for k in range(a.repeat):
        ids, read, html, pdf, html_bytes, pdf_bytes = time_report(url, where, Language(a.lang))
        if k == 0:
            print(f"period {a.period}: {sizes(url, ids)}")
        total = read + html + pdf
        print(f"[{k + 1}] read {read:5.2f} s, HTML + plots {html:5.2f} s, PDF {pdf:5.2f} s, "
              f"total {total:5.2f} s (HTML {html_bytes / 1e6:.2f} MB, PDF {pdf_bytes / 1e6:.2f} "
              "MB)", flush=True)
        best = total if best is None else min(best, total)
    print(f"best total {best:.2f} s (target < 30 s)")


if __name__ == "__main__":
    main()
