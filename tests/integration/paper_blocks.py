"""The 25 blocks of the method's Tables 2-4 as archived blocks with contractor-reported results.

Values transcribed from the paper (``../shared/seed``, Tables 2-4): block, photo scale, GNSS
centre measurements, verified a-priori sigma of a centre coordinate [cm], global redundancy
X / Y / Z, RMS residual X / Y / Z [cm]; and each table's printed "average" row.
"""

from __future__ import annotations

from qc.exchange.model import (
    BlockFile,
    BlockMeta,
    CameraSpec,
    ContractorGroupSpec,
    ContractorReportSpec,
    GnssRow,
    GroupSpec,
    PhotoRow,
)

# block, scale, centres, sigma [cm], r X, r Y, r Z, RMS X, RMS Y, RMS Z [cm]
PAPER_BLOCKS: tuple[tuple[str, int, int, float, float, float, float, float, float, float], ...] = (
    ("1-68", 13000, 1924, 13.3, 0.53, 0.54, 0.85, 11.5, 11.3, 9.8),
    ("3-68", 13000, 1623, 15.6, 0.76, 0.75, 0.85, 15.5, 13.7, 12.5),
    ("4-68", 13000, 1549, 8.1, 0.42, 0.41, 0.76, 5.1, 7.1, 5.1),
    ("5A-68", 13000, 846, 5.2, 0.51, 0.49, 0.80, 3.6, 3.7, 3.6),
    ("5B-68", 13000, 1011, 9.2, 0.53, 0.50, 0.83, 7.7, 7.9, 5.8),
    ("7-68", 13000, 2006, 5.8, 0.40, 0.38, 0.76, 3.9, 3.8, 4.0),
    ("8-68", 13000, 1923, 8.1, 0.42, 0.41, 0.77, 5.8, 5.9, 5.0),
    ("9-68", 13000, 2249, 6.4, 0.42, 0.39, 0.72, 4.6, 4.4, 4.0),
    ("10-30", 13000, 1392, 20.2, 0.49, 0.44, 0.70, 15.4, 17.6, 11.8),
    ("13-30", 13000, 1033, 10.4, 0.47, 0.45, 0.77, 7.1, 7.9, 7.9),
    ("C-16", 19000, 268, 20.3, 0.27, 0.27, 0.64, 10.6, 11.9, 14.4),
    ("G-1", 19000, 303, 11.5, 0.44, 0.43, 0.75, 8.7, 8.0, 8.8),
    ("G-2", 19000, 136, 7.8, 0.26, 0.29, 0.66, 4.2, 4.5, 6.3),
    ("J-20", 19000, 359, 7.9, 0.13, 0.12, 0.50, 3.3, 3.3, 5.0),
    ("2-1", 26000, 331, 8.1, 0.16, 0.14, 0.56, 3.4, 3.4, 5.3),
    ("2-2", 26000, 314, 6.9, 0.15, 0.13, 0.54, 2.8, 2.8, 4.7),
    ("2-a", 26000, 769, 10.4, 0.23, 0.21, 0.64, 5.3, 5.4, 6.9),
    ("2-b", 26000, 1510, 10.4, 0.22, 0.20, 0.63, 5.4, 5.5, 7.1),
    ("2-c", 26000, 1211, 8.7, 0.18, 0.16, 0.57, 4.1, 4.2, 5.9),
    ("3-3", 26000, 2996, 13.3, 0.51, 0.50, 0.78, 10.5, 10.1, 9.7),
    ("4-7", 26000, 270, 7.5, 0.17, 0.18, 0.60, 3.0, 3.3, 5.9),
    ("4-a", 26000, 1261, 16.7, 0.37, 0.34, 0.71, 10.8, 12.6, 10.1),
    ("4-b", 26000, 2088, 10.4, 0.22, 0.20, 0.61, 5.4, 5.6, 6.7),
    ("4-c2", 26000, 313, 11.5, 0.22, 0.20, 0.60, 6.5, 5.7, 7.5),
    ("4-d", 26000, 932, 12.7, 0.26, 0.25, 0.66, 7.2, 7.9, 7.8),
)

# the printed "average" rows: sigma [cm], r X, r Y, r Z, RMS X, RMS Y, RMS Z [cm]
PAPER_AVERAGES: dict[int, tuple[float, float, float, float, float, float, float]] = {
    13000: (10.2, 0.50, 0.48, 0.78, 8.0, 8.3, 7.0),
    19000: (11.9, 0.28, 0.28, 0.64, 6.7, 6.9, 8.6),
    26000: (10.6, 0.24, 0.23, 0.63, 5.9, 5.9, 7.0),
}

CONTRACTORS = ("Aero A", "Aero B")


def paper_block(k: int) -> BlockFile:
    """Block ``k`` of :data:`PAPER_BLOCKS`: one photo per GNSS centre on a line, no image
    points, and the contractor's report of the GNSS group (in metres)."""
    name, scale, centres, sigma, rx, ry, rz, mx, my, mz = PAPER_BLOCKS[k]
    meta = BlockMeta(name=name, photo_scale=float(scale), contractor=CONTRACTORS[k % 2])
    photos = tuple(PhotoRow(f"p{i}", "cam", None, None, None, 500.0 * i, 0.0, 2000.0,
                            None, None, None) for i in range(centres))
    gnss = tuple(GnssRow(f"p{i}", 500.0 * i, 0.0, 2000.0, None, None, None, "gnss")
                 for i in range(centres))
    report = ContractorReportSpec(groups=(ContractorGroupSpec(
        "gnss", sigma_apriori=0.10, sigma_verified=sigma / 100,
        rms=(mx / 100, my / 100, mz / 100), redundancy=(rx, ry, rz)),))
    return BlockFile(
        meta=meta, cameras=(CameraSpec("cam", 153.0),),
        groups=(GroupSpec("image", "image", sigma=5.0), GroupSpec("gnss", "gnss", sigma=0.10)),
        profiles=(), photos=photos, points=(), image_points=(), gnss=gnss, report=report,
        source_hash=f"paper-{name}")
