"""GNSS profile check: its cost against the length of the profile.

Simulated UAV blocks (:func:`solver.simulation.uav.uav_design`: one serpentine RTK profile
over the whole block, few image points per photo so that the photo-only adjustment stays
cheap) of about 300, 581, 2,000 and 5,000 centres. Per block it prints the seconds of the
photo-only adjustment (with its final normal system) and of the check alone (the check
with the adjustment's result passed in), the findings and the seconds per 1,000 centres,
whose ratio to the smallest block's is the growth beyond linear.

    .venv/bin/python benchmarks/gnss_check_scale.py [--sizes 6x50 7x83 20x100 50x100]
        [--points 40] [--optimism 1.0] [--seed 1]
"""

from __future__ import annotations

import argparse
import time
import warnings
from unittest import mock

from solver.reliability import gnss_check
from solver.simulation.simulate import simulate
from solver.simulation.uav import uav_design


def one(strips: int, per_strip: int, points: float, optimism: float, seed: int
        ) -> tuple[int, float, float, str]:
    """(centres, seconds of the photo-only adjustment, seconds of the check, findings)."""
    block = simulate(uav_design(strips=strips, photos_per_strip=per_strip,
                                image_points_per_photo=points, rays=4,
                                apriori_optimism=optimism, seed=seed)).block
    t = time.perf_counter()
    res = gnss_check.photo_only_adjustment(block)
    _ = res.normal  # its final normal system and factor, built on first use
    adjusted = time.perf_counter() - t
    with mock.patch.object(gnss_check, "photo_only_adjustment", return_value=res):
        t = time.perf_counter()
        result = gnss_check.check_gnss_profiles(block)
        checked = time.perf_counter() - t
    (p,) = result.profiles
    found = f"{len(p.gross_errors)} gross, {len(p.splits)} splits, {p.recommended}"
    return len(p.photos), adjusted, checked, found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", default=["6x50", "7x83", "20x100", "50x100"],
                        help="strips x photos per strip")
    parser.add_argument("--points", type=float, default=40.0, help="image points per photo")
    parser.add_argument("--optimism", type=float, default=1.0,
                        help="a-priori sigmas too optimistic by this factor")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    one(3, 8, args.points, args.optimism, args.seed)  # compiles the numba kernels
    print(f"{'centres':>8} {'adjust s':>9} {'check s':>8} {'s/1000':>7} {'growth':>7}  findings")
    base = None
    for size in args.sizes:
        strips, per_strip = (int(x) for x in size.split("x"))
        n, adjusted, checked, found = one(strips, per_strip, args.points, args.optimism,
                                          args.seed)
        per = checked / n * 1000.0
        base = base or per
        print(f"{n:8d} {adjusted:9.2f} {checked:8.2f} {per:7.3f} {per / base:7.2f}  {found}")


if __name__ == "__main__":
    main()
