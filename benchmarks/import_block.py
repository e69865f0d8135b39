"""Import benchmark: a simulated 3,400-photo 1:13 000 block archived through the exchange format,
and the same block delivered as BINGO files (``--formats exchange,bingo``, the default).

Prints the time of each phase and the rows per second of the bulk load. Uses the database of
``ATQC_DATABASE_URL`` or the private cluster; the blocks are archived in a scratch database
that is dropped afterwards.

    .venv/bin/python benchmarks/import_block.py [--strips 34 --photos-per-strip 100]
                                                [--formats exchange,bingo]
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
import uuid
from collections.abc import Callable
from pathlib import Path

import psycopg

from qc.archive.store import archive_block
from qc.database import cluster
from qc.database.connection import connect, conninfo, url_with
from qc.exchange.convert import from_solver_block
from qc.exchange.model import BlockFile
from qc.exchange.reader import read_block
from qc.exchange.writer import write_block
from qc.formats import read_format
from qc.formats.bingo_write import write_bingo
from qc.formats.options import ImportOptions
from qc.schema import migrate
from solver.simulation.simulate import design_for_scale, simulate


def scratch_database() -> tuple[str, str]:
    url = cluster.database_url(create=True)
    name = f"atqc_bench_{uuid.uuid4().hex[:8]}"
    with psycopg.connect(conninfo(url), autocommit=True) as admin:
        admin.execute(f"CREATE DATABASE {name}")
    return url_with(url, database=name), name


def bingo_options(block: BlockFile) -> ImportOptions:
    """What BINGO files lack, as ``atqc import`` takes it (the export's notes)."""
    g = {x.kind: x for x in block.groups}
    sigmas = {k: (v.sigma_horizontal, v.sigma_vertical) if k == "control" else
              ((v.sigma or 0.0) * (200 / math.pi if k == "imu" else 1.0),)
              for k, v in g.items()}
    return ImportOptions(name=f"{block.meta.name}-bingo", photo_scale=block.meta.photo_scale,
                         crs="local", sigmas=sigmas)  # type: ignore[arg-type]


def timed_import(label: str, url: str, read: Callable[[], BlockFile]) -> None:
    """Read (and check) a delivery, archive it, and print the phases."""
    t = time.perf_counter()
    block = read()
    t_read = time.perf_counter() - t
    t = time.perf_counter()
    with connect(url) as conn:
        archived = archive_block(conn, block)
    t_store = time.perf_counter() - t
    rows = sum(archived.counts.values())
    c = archived.counts
    print(f"{label}: photos {c['photos']}, image measurements {c['image_points']}, "
          f"points {c['points']}, GNSS {c['gnss']}, IMU {c['imu']}, control {c['control']}")
    print(f"{label}: read + check files {t_read:7.2f} s")
    print(f"{label}: store (COPY, commit) {t_store:5.2f} s   {rows / t_store:,.0f} rows/s")
    print(f"{label}: import total       {t_read + t_store:7.2f} s")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--strips", type=int, default=34)
    p.add_argument("--photos-per-strip", type=int, default=100)
    p.add_argument("--formats", default="exchange,bingo")
    args = p.parse_args()
    t = time.perf_counter()
    sim = simulate(design_for_scale(13000, strips=args.strips,
                                    photos_per_strip=args.photos_per_strip, imu=True))
    print(f"simulate           {time.perf_counter() - t:7.2f} s")
    block = from_solver_block(sim.block, sim.photo_strip)
    url, name = scratch_database()
    migrate.upgrade(url)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for fmt in args.formats.split(","):
                folder = Path(tmp) / fmt
                if fmt == "exchange":
                    write_block(block, folder)
                    timed_import(fmt, url, lambda d=folder: read_block(d))  # type: ignore[misc]
                elif fmt == "bingo":
                    write_bingo(block, folder)
                    timed_import(fmt, url, lambda d=folder: read_format(  # type: ignore[misc]
                        d, "bingo", bingo_options(block))[0])
                else:
                    raise SystemExit(f"--formats: exchange or bingo, not {fmt!r}")
    finally:
        with psycopg.connect(conninfo(cluster.database_url(create=True)), autocommit=True) as admin:
            admin.execute(f"DROP DATABASE IF EXISTS {name} WITH (FORCE)")


if __name__ == "__main__":
    main()
