"""Views benchmark: the QC views and queries over an archive of 25 simulated blocks.

The archive has the method's 25 blocks (photo scales and block sizes of its Tables 2-4: 136 to
3,402 photos, about 31,000 in all, ~90 % with a GNSS centre), each archived and adjusted by a
real QC run (``qc.runs.process.process`` through :class:`qc.runs.worker.Worker`), so
``run_observation`` holds millions of rows. Then each view and each ``atqc qc`` query is timed
(best of ``--repeat``) and its plan printed with ``--plans``. Target: each under 0.5 s.

The archive is built once in database ``--database`` (default ``atqc_bench_views``) on the
server of ``ATQC_DATABASE_URL`` or the private cluster, and reused by later runs; ``--scale``
shrinks every block (photos x scale) when building the full archive takes too long;
``--rebuild`` drops it first.

    .venv/bin/python benchmarks/views_archive.py [--scale 1.0] [--plans] [--rebuild]
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace
from typing import Any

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
from solver.simulation.simulate import design_for_scale, simulate

# (block, photo scale, GNSS centres) of the method's Tables 2-4; photos = centres / 0.9
PAPER_BLOCKS: tuple[tuple[str, int, int], ...] = (
    ("1-68", 13000, 1924), ("3-68", 13000, 1623), ("4-68", 13000, 1549),
    ("5A-68", 13000, 846), ("5B-68", 13000, 1011), ("7-68", 13000, 2006),
    ("8-68", 13000, 1923), ("9-68", 13000, 2249), ("10-30", 13000, 1392),
    ("13-30", 13000, 1033), ("C-16", 19000, 268), ("G-1", 19000, 303), ("G-2", 19000, 136),
    ("J-20", 19000, 359), ("2-1", 26000, 331), ("2-2", 26000, 314), ("2-a", 26000, 769),
    ("2-b", 26000, 1510), ("2-c", 26000, 1211), ("3-3", 26000, 2996), ("4-7", 26000, 270),
    ("4-a", 26000, 1261), ("4-b", 26000, 2088), ("4-c2", 26000, 313), ("4-d", 26000, 932),
)
CONTRACTORS = ("Geodezja Kraków", "MGGP Aero", "OPGK Olsztyn")


def block_shape(photos: int) -> tuple[int, int]:
    """Strips and photos per strip of a rectangular block of about ``photos`` photos."""
    strips = max(2, round(math.sqrt(photos / 3.0)))
    return strips, max(4, round(photos / strips))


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


def archived(url: str) -> set[str]:
    with connect(url) as conn:
        return {r[0] for r in conn.execute("SELECT name FROM atqc.block").fetchall()}


def build(url: str, scale: float) -> None:
    """Archive and adjust the blocks that are not archived yet, printing progress."""
    done = archived(url)
    config = RunConfig().to_json()
    for k, (name, photo_scale, centres) in enumerate(PAPER_BLOCKS):
        if name in done:
            continue
        strips, per_strip = block_shape(max(12, round(centres / 0.9 * scale)))
        t = time.perf_counter()
        sim = simulate(design_for_scale(photo_scale, strips=strips, photos_per_strip=per_strip,
                                        seed=100 + k, check_points=2,
                                        gnss_model="shift+drift" if k % 2 else "shift"))
        bf = from_solver_block(sim.block, sim.photo_strip)
        meta = replace(bf.meta, name=name, contractor=CONTRACTORS[k % 3])
        bf = replace(bf, meta=meta, source_hash=f"bench-{name}")
        with connect(url) as conn:
            block_id = archive_block(conn, bf).block_id
            queue.enqueue(conn, block_id, config)
        t_archive = time.perf_counter() - t
        Worker(worker_url(url), process, lease_seconds=600, log=lambda _: None).run(once=True)
        print(f"[{k + 1:2}/25] {name:6} 1:{photo_scale} {sim.block.n_photos:5} photos "
              f"({strips} x {per_strip}): archived {t_archive:6.1f} s, QC run "
              f"{time.perf_counter() - t - t_archive:6.1f} s", flush=True)


def sizes(url: str) -> dict[str, Any]:
    with connect(url) as conn:
        row = conn.execute(
            "SELECT (SELECT count(*) FROM atqc.block), (SELECT count(*) FROM atqc.photo), "
            "(SELECT count(*) FROM atqc.image_measurement), "
            "(SELECT count(*) FROM atqc.adjustment_run WHERE status = 'succeeded'), "
            "(SELECT count(*) FROM atqc.run_observation)").fetchone()
    assert row is not None
    return dict(zip(("blocks", "photos", "image measurements", "succeeded runs",
                     "observation rows"), row, strict=True))


VIEWS = ("block_info", "accepted_run", "group_result", "block_characteristics",
         "block_gnss_reliability", "scale_summary", "gnss_precision_sample",
         "group_scale_summary", "group_precision_sample", "gnss_centre_reliability",
         "control_point_reliability", "gnss_profile_result", "contractor_claim")


def queries(conn: psycopg.Connection) -> list[tuple[str, str, dict[str, Any]]]:
    """(label, SQL, parameters) of every view and ``atqc qc`` query, as the CLI runs them."""
    from qc.database.connection import sql
    from qc.queries.views import BlockFilter, selected_blocks, thresholds

    every = selected_blocks(conn, BlockFilter())
    row = conn.execute("SELECT block_id FROM atqc.accepted_run ORDER BY block_id DESC "
                       "LIMIT 1").fetchone()
    one = [row[0]] if row else []
    place = {"within": None, "edge": None, "limit": 1000, **thresholds(conn)}
    out: list[tuple[str, str, dict[str, Any]]] = [
        (f"view {v}", f"SELECT * FROM atqc.{v}", {}) for v in VIEWS]
    out += [
        ("view observation_detail, one block",
         "SELECT * FROM atqc.observation_detail WHERE block_id = %(b)s AND kind = 'gnss'",
         {"b": one[0] if one else None}),
    ]
    for name in ("characteristics", "gnss", "scales", "precision", "groups", "group_scales",
                 "group_precision", "profiles"):
        out.append((f"qc {name}", sql(f"qc/{name}.sql"), {"block_ids": every}))
    out.append(("qc claims", sql("qc/claims.sql"), {"block_ids": every, "overclaimed": False}))
    for name in ("suspect", "weak"):
        out.append((f"qc {name}", sql(f"qc/{name}.sql"),
                    {"block_ids": every, "kind": None, **place}))
        out.append((f"qc {name} --kind gnss", sql(f"qc/{name}.sql"),
                    {"block_ids": every, "kind": "gnss", **place}))
        out.append((f"qc {name} --block (one)", sql(f"qc/{name}.sql"),
                    {"block_ids": one, "kind": None, **place}))
    for name in ("control", "centres"):
        out.append((f"qc {name}", sql(f"qc/{name}.sql"),
                    {"block_ids": every, "weak": False, **place, "limit": 100000}))
        out.append((f"qc {name} --weak", sql(f"qc/{name}.sql"),
                    {"block_ids": every, "weak": True, **place, "limit": 100000}))
    out.append(("qc centres --edge 500", sql("qc/centres.sql"),
                {"block_ids": every, "weak": False, **place, "edge": 500.0,
                 "limit": 100000}))
    out.append(("qc suspect --within", sql("qc/suspect.sql"),
                {"block_ids": every, "kind": None, **place,
                 "within": "POLYGON((-5000 -5000, 5000 -5000, 5000 5000, -5000 5000, "
                           "-5000 -5000))"}))
    return out


def time_queries(url: str, repeat: int, plans: bool, jit: bool) -> None:
    """Best-of-``repeat`` time of each query, rows returned; plans with ``plans``. The
    queries run as ``atqc_reader`` (as QGIS and the reports do; JIT off for that role)."""
    with psycopg.connect(conninfo(url), autocommit=True) as conn:
        conn.execute("VACUUM (ANALYZE)")  # a settled archive, as autovacuum leaves it
    scheme, rest = url.split("://", 1)
    reader = f"{scheme}://atqc_reader@{rest.rsplit('@', 1)[-1]}"
    with psycopg.connect(conninfo(reader), autocommit=True) as conn:
        if jit:
            conn.execute("SET jit = on")
        slow = []
        for label, query, params in queries(conn):
            best, n = math.inf, 0
            for _ in range(repeat):
                t = time.perf_counter()
                n = len(conn.execute(query, params).fetchall())
                best = min(best, time.perf_counter() - t)
            flag = "" if best < 0.5 else "  > 0.5 s"
            print(f"{label:42} {best * 1000:9.1f} ms  {n:7} rows{flag}", flush=True)
            if best >= 0.5:
                slow.append(label)
            if plans:
                plan = conn.execute("EXPLAIN (ANALYZE, BUFFERS) " + query, params).fetchall()
                print("\n".join("    " + r[0] for r in plan), flush=True)
        print(f"slower than 0.5 s: {', '.join(slow) or 'none'}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--database", default="atqc_bench_views")
    p.add_argument("--scale", type=float, default=1.0, help="photos per block x this")
    p.add_argument("--rebuild", action="store_true", help="drop the archive and build it anew")
    p.add_argument("--build-only", action="store_true")
    p.add_argument("--time-only", action="store_true", help="time the archive as it is")
    p.add_argument("--plans", action="store_true", help="print each query plan")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--jit", action="store_true", help="SET jit = on for the queries")
    args = p.parse_args()
    url = database(args.database, args.rebuild)
    if not args.time_only:
        build(url, args.scale)
    print(", ".join(f"{k} {v:,}" for k, v in sizes(url).items()), flush=True)
    if args.build_only:
        return
    time_queries(url, args.repeat, args.plans, jit=args.jit)


if __name__ == "__main__":
    main()
