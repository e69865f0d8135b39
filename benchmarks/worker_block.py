"""Worker benchmark: queue -> claim -> load -> solve -> write for a simulated 1:13 000 block.

Prints each phase's time and the rows written; the database is a scratch one on the server of
``ATQC_DATABASE_URL`` (or the private cluster), dropped afterwards.

    .venv/bin/python benchmarks/worker_block.py [--strips 34 --photos-per-strip 100]
        [--no-vce] [--no-snooping] [--single]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import psycopg

sys.path.insert(0, str(Path(__file__).resolve().parent))

from import_block import scratch_database

from qc.archive.store import archive_block
from qc.database import cluster
from qc.database.connection import connect, conninfo
from qc.exchange.convert import from_solver_block
from qc.runs import queue
from qc.runs.config import RunConfig
from qc.runs.process import load_run_block, outcome, run_quality_control, solver_version
from qc.runs.store import store
from qc.schema import migrate
from solver.simulation.simulate import design_for_scale, simulate


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--strips", type=int, default=34)
    p.add_argument("--photos-per-strip", type=int, default=100)
    p.add_argument("--no-vce", action="store_true")
    p.add_argument("--no-snooping", action="store_true")
    p.add_argument("--single", action="store_true",
                   help="snooping rejects one observation per round (default: several that "
                        "share no photo or point)")
    args = p.parse_args()
    sim = simulate(design_for_scale(13000, strips=args.strips,
                                    photos_per_strip=args.photos_per_strip, seed=1))
    config = RunConfig.from_dict({"vce": {"enabled": not args.no_vce},
                                  "snooping": {"enabled": not args.no_snooping,
                                               "multiple": not args.single}})
    url, name = scratch_database()
    migrate.upgrade(url)
    try:
        with connect(url) as conn:
            block_id = archive_block(conn, from_solver_block(sim.block, sim.photo_strip)).block_id
        t = {}
        t0 = time.perf_counter()
        with connect(url) as conn:
            queue.enqueue(conn, block_id, config.to_json())
        t1 = time.perf_counter()
        with connect(url) as conn:
            claim = queue.claim(conn, "bench", 600)
        assert claim is not None
        t2 = time.perf_counter()
        with connect(url) as conn:
            block, ids = load_run_block(conn, block_id)
        t3 = time.perf_counter()
        qc = run_quality_control(block, config)
        t4 = time.perf_counter()
        out = outcome(block, qc, {})
        with connect(url) as conn:
            counts = store(conn, claim, ids, out)
            queue.succeed(conn, claim, solver_version(), out.summary, {})
        t5 = time.perf_counter()
        t = {"queue": t1 - t0, "claim": t2 - t1, "load": t3 - t2, "solve": t4 - t3,
             "write": t5 - t4}
        print(f"block: {block.n_photos} photos, {len(block.image.photo)} image measurements, "
              f"{block.n_points} points; adjustments {qc.adjustments}, "
              f"rejected {int((qc.rejected_round >= 0).sum())}")
        for phase, seconds in t.items():
            print(f"{phase:6} {seconds:8.2f} s")
        rows = sum(counts.values())
        print(f"rows written {rows:,} ({counts['run_observation']:,} observations): "
              f"{rows / t['write']:,.0f} rows/s")
        print(f"load + write {t['load'] + t['write']:.2f} s")
        print("solver timings:", {k: round(v, 2) for k, v in qc.timings.items()})
    finally:
        with psycopg.connect(conninfo(cluster.database_url(create=True)), autocommit=True) as admin:
            admin.execute(f"DROP DATABASE IF EXISTS {name} WITH (FORCE)")


if __name__ == "__main__":
    main()
