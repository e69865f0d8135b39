"""Import benchmark of the delivery formats: a simulated 3,400-photo 1:13 000 block written
as a BINGO delivery (film camera), as a COLMAP model (digital camera) and as a Pix4D params
folder (the digital camera with a Pix4D lens model, written by the tests' Pix4D writer), then
read, checked and archived, each with the exchange-format figure of the same block beside it.

Prints the time of each phase. Uses the database of ``ATQC_DATABASE_URL`` or the private
cluster; the blocks are archived in a scratch database that is dropped afterwards.

    .venv/bin/python benchmarks/import_formats.py [--strips 34 --photos-per-strip 100]
        [--formats bingo,colmap,pix4d]
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import psycopg

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(1, str(Path(__file__).resolve().parent.parent))  # the tests' Pix4D writer

from import_block import scratch_database

from qc.archive.store import archive_block
from qc.database import cluster
from qc.database.connection import connect, conninfo
from qc.exchange.convert import from_solver_block
from qc.exchange.model import BlockFile
from qc.exchange.reader import read_block
from qc.exchange.writer import write_block
from qc.formats import read_format
from qc.formats.bingo_write import write_bingo
from qc.formats.colmap_write import write_colmap
from qc.formats.options import ImportOptions
from qc.schema import migrate
from solver.block import Camera
from solver.simulation.simulate import CAMERAS, design_for_scale, simulate
from tests.unit.pix4d_delivery import write_pix4d

PIX4D_CAMERA = replace(CAMERAS["digital-100"], name="digital-100-pix4d",
                       distortion_model="pix4d",
                       distortion={"r1": -0.021, "r2": 0.004, "r3": -0.0003, "t1": 0.0002,
                                   "t2": -0.0001})
FORMATS: tuple[tuple[str, Camera, bool], ...] = (
    ("bingo", CAMERAS["film-153"], True), ("colmap", CAMERAS["digital-100"], False),
    ("pix4d", PIX4D_CAMERA, False))
WRITERS = {"bingo": write_bingo, "colmap": write_colmap, "pix4d": write_pix4d}


def options_for(block: BlockFile, fmt: str) -> ImportOptions:
    g = {x.kind: x for x in block.groups}
    sigmas = {k: (v.sigma_horizontal, v.sigma_vertical) if k == "control" else
              ((v.sigma or 0.0) * (200 / math.pi if k == "imu" else 1.0),)
              for k, v in g.items()}
    return ImportOptions(name=f"{block.meta.name}-{fmt}", photo_scale=block.meta.photo_scale,
                         crs="local", sigmas=sigmas,  # type: ignore[arg-type]
                         pixel_size=block.cameras[0].pixel_size)


def timed(label: str, url: str, read: Callable[[], BlockFile]) -> None:
    t = time.perf_counter()
    block = read()
    t_read = time.perf_counter() - t
    t = time.perf_counter()
    with connect(url) as conn:
        archived = archive_block(conn, block)
    t_store = time.perf_counter() - t
    c = archived.counts
    print(f"{label:9} photos {c['photos']}, image measurements {c['image_points']}, "
          f"GNSS {c['gnss']}, IMU {c['imu']}, control {c['control']}")
    print(f"{label:9} read + check {t_read:6.2f} s, store {t_store:6.2f} s, "
          f"import total {t_read + t_store:6.2f} s")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--strips", type=int, default=34)
    p.add_argument("--photos-per-strip", type=int, default=100)
    p.add_argument("--formats", default="bingo,colmap,pix4d")
    args = p.parse_args()
    chosen = args.formats.split(",")
    url, name = scratch_database()
    migrate.upgrade(url)
    try:
        for fmt, camera, imu in (f for f in FORMATS if f[0] in chosen):
            sim = simulate(design_for_scale(13000, strips=args.strips, imu=imu,
                                            photos_per_strip=args.photos_per_strip,
                                            camera=camera))
            block = from_solver_block(sim.block, sim.photo_strip)
            with tempfile.TemporaryDirectory() as tmp:
                exchange, delivery = Path(tmp) / "exchange", Path(tmp) / fmt
                write_block(replace(block, meta=replace(block.meta, name=f"{fmt}-exchange")),
                            exchange)
                WRITERS[fmt](block, delivery)
                timed("exchange", url, lambda d=exchange: read_block(d))  # type: ignore[misc]
                timed(fmt, url, lambda d=delivery, f=fmt, b=block: read_format(  # type: ignore[misc]
                    d, f, options_for(b, f))[0])
    finally:
        with psycopg.connect(conninfo(cluster.database_url(create=True)), autocommit=True) as admin:
            admin.execute(f"DROP DATABASE IF EXISTS {name} WITH (FORCE)")


if __name__ == "__main__":
    main()
