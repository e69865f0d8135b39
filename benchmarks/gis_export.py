"""GIS export benchmark: ``ogr2ogr -f GPKG`` of ``observation_detail`` (and ``gis_observation``)
for a simulated 1:13 000 block with a QC run, against ``COPY`` of the same view (the floor).

GDAL reads PostgreSQL layers through a cursor; revision 0006 sets ``cursor_tuple_fraction =
1.0`` for ``atqc_reader`` so such cursors are planned for every row, as COPY is. ``--before``
also times the first ``--before-rows`` features with the server default (0.1) for comparison.
Every read runs as ``atqc_reader``. The database (``--database``, on the server of
``ATQC_DATABASE_URL`` or the private cluster) is built once and kept; ``--rebuild`` builds it
anew.

    .venv/bin/python benchmarks/gis_export.py [--strips 34 --photos-per-strip 100]
        [--before] [--no-analyze] [--display EPSG] [--rebuild]
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psycopg
from psycopg.conninfo import conninfo_to_dict

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from qc.archive.store import archive_block
from qc.database import cluster
from qc.database.connection import connect, conninfo, url_with
from qc.exchange.convert import from_solver_block
from qc.runs import queue
from qc.runs.config import RunConfig
from qc.runs.process import load_run_block, outcome, run_quality_control, solver_version
from qc.runs.store import store
from qc.schema import migrate
from solver.simulation.simulate import design_for_scale, simulate


def database(name: str, rebuild: bool) -> tuple[str, bool]:
    """URL of database ``name`` and whether it must be built (new or ``rebuild``)."""
    url = cluster.database_url(create=True)
    with psycopg.connect(conninfo(url), autocommit=True) as admin:
        if rebuild:
            admin.execute(f"DROP DATABASE IF EXISTS {name} WITH (FORCE)")
        exists = admin.execute("SELECT 1 FROM pg_database WHERE datname = %s",
                               (name,)).fetchone()
        if not exists:
            admin.execute(f"CREATE DATABASE {name}")
    return url_with(url, database=name), not exists


def build(url: str, strips: int, photos_per_strip: int, analyze: bool) -> None:
    """Archive a simulated block (in EPSG:2180) and store a QC run of it (as a worker does);
    ``analyze``: then gather the planner's statistics (else the reads follow the worker at
    once, before autovacuum has analyzed the new partitions)."""
    migrate.upgrade(url)
    sim = simulate(design_for_scale(13000, strips=strips, photos_per_strip=photos_per_strip,
                                    imu=True, seed=1, epsg_centre=(500_000.0, 300_000.0)))
    config = RunConfig()
    with connect(url) as conn:
        block_id = archive_block(conn, from_solver_block(sim.block, sim.photo_strip)).block_id
        queue.enqueue(conn, block_id, config.to_json())
    with connect(url) as conn:
        claim = queue.claim(conn, "bench", 3600)
    assert claim is not None
    with connect(url) as conn:
        block, ids = load_run_block(conn, block_id)
    t = time.perf_counter()
    qc = run_quality_control(block, config)
    print(f"block: {block.n_photos} photos, {len(block.image.photo)} image measurements; "
          f"QC run {time.perf_counter() - t:.1f} s", flush=True)
    out = outcome(block, qc, {})
    with connect(url) as conn:
        store(conn, claim, ids, out)
        queue.succeed(conn, claim, solver_version(), out.summary, {})
    if analyze:
        with psycopg.connect(conninfo(url), autocommit=True) as conn:
            conn.execute("VACUUM (ANALYZE)")


def reader(url: str) -> dict[str, str]:
    """libpq parameters of ``url`` as role ``atqc_reader``."""
    params = {k: str(v) for k, v in conninfo_to_dict(conninfo(url)).items() if k != "password"}
    return {**params, "user": "atqc_reader"}


def qualified(view: str) -> str:
    """The schema-qualified name of ``view``: the GIS layers are in ``atqc_gis``."""
    return f"atqc_gis.{view}" if view.startswith("gis_") else f"atqc.{view}"


def time_copy(params: dict[str, str], view: str) -> tuple[float, int]:
    """Seconds and bytes of ``COPY (SELECT * FROM view) TO STDOUT`` (what psql \\copy does)."""
    t = time.perf_counter()
    size = 0
    with psycopg.connect(**params) as conn, conn.cursor() as cur:
        with cur.copy(f"COPY (SELECT * FROM {qualified(view)}) TO STDOUT") as copy:
            for chunk in copy:
                size += len(chunk)
    return time.perf_counter() - t, size


def time_ogr2ogr(params: dict[str, str], view: str, options: str = "",
                 limit: int | None = None) -> float:
    """Seconds of ``ogr2ogr -f GPKG`` of layer ``atqc.view`` (``options``: libpq options)."""
    source = " ".join(f"{k}='{v}'" for k, v in params.items())
    if options:
        source += f" options='{options}'"
    with tempfile.TemporaryDirectory() as tmp:
        command = ["ogr2ogr", "-f", "GPKG", str(Path(tmp) / "out.gpkg"), f"PG:{source}",
                   qualified(view)]
        if limit is not None:
            command += ["-limit", str(limit)]
        t = time.perf_counter()
        subprocess.run(command, check=True, capture_output=True, text=True)
        return time.perf_counter() - t


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--database", default="atqc_bench_gis")
    p.add_argument("--strips", type=int, default=34)
    p.add_argument("--photos-per-strip", type=int, default=100)
    p.add_argument("--rebuild", action="store_true")
    p.add_argument("--before", action="store_true",
                   help="also time --before-rows features with cursor_tuple_fraction = 0.1")
    p.add_argument("--before-rows", type=int, default=5000)
    p.add_argument("--display", type=int, default=2180,
                   help="display CRS (EPSG code) of the GIS layers for the reads")
    p.add_argument("--no-analyze", action="store_true",
                   help="read right after the run is stored, without ANALYZE")
    args = p.parse_args()
    if shutil.which("ogr2ogr") is None:
        sys.exit("gis_export: ogr2ogr is not installed (Debian gdal-bin)")
    url, new = database(args.database, args.rebuild)
    if new:
        build(url, args.strips, args.photos_per_strip, not args.no_analyze)
    else:
        migrate.upgrade(url)
    with connect(url) as conn:
        conn.execute("UPDATE atqc.qc_setting SET value = %s WHERE name = 'display_srid'",
                     (args.display,))
    params = reader(url)
    with psycopg.connect(**params) as conn:
        (rows,) = conn.execute("SELECT count(*) FROM atqc.observation_detail").fetchone() or (0,)
        fraction = conn.execute("SHOW cursor_tuple_fraction").fetchone()
    print(f"observation_detail: {rows:,} rows; atqc_reader cursor_tuple_fraction = "
          f"{fraction[0] if fraction else '?'}; display CRS EPSG:{args.display}", flush=True)
    if args.before:
        n = args.before_rows
        slow = time_ogr2ogr(params, "observation_detail", "-c cursor_tuple_fraction=0.1", n)
        fast = time_ogr2ogr(params, "observation_detail", "", n)
        print(f"ogr2ogr first {n:,} features of observation_detail: {slow:.2f} s with "
              f"cursor_tuple_fraction = 0.1, {fast:.2f} s with 1.0", flush=True)
    for view in ("observation_detail", "gis_observation"):
        seconds, size = time_copy(params, view)
        print(f"COPY {view:20} {seconds:7.2f} s  ({size / 1e6:.0f} MB of text)", flush=True)
        print(f"ogr2ogr -f GPKG {view:9} {time_ogr2ogr(params, view):7.2f} s", flush=True)


if __name__ == "__main__":
    main()
