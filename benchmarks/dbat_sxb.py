"""Convert the DBAT Strasbourg (sxb) aerial block into the atqc exchange format.

The source folder holds DBAT's script ``sxb.xml``, ``images/images.txt`` (id, path),
``measurements/markpts.txt`` and ``smartpts.txt`` (id, image, x, y in pixels, origin at the
upper-left corner, y down), ``reference/sxb-control.txt`` (id, label, X, Y, Z, sigmas) and
DBAT's own result in ``result/report.txt``. Control points 351 and 410 are check points (the
script's filter); marked points have an a-priori sigma of 0.5 px, smart points 1.0 px. The
camera comes from ``sxb.xml``: principal distance ``cc``, principal point ``pp`` in mm from the
upper-left corner with y down (converted to the fiducial system by the format's corner rule),
sensor and image size.

DBAT's reference result: sigma0 1.1786 (0.589 px, relative to those a-priori sigmas),
redundancy 1261 (2392 image coordinates + 42 control coordinates - 1173 parameters),
check-point RMS 0.421 m.

Usage: ``python benchmarks/dbat_sxb.py ../shared/data/dbat-sxb OUT_DIR``
"""

from __future__ import annotations

import argparse
import csv
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

CHECK_POINTS = ("351", "410")
SIGMA_PX = {"markpts.txt": 0.5, "smartpts.txt": 1.0}
PHOTO_SCALE = 14300  # (Z0 ~ 1915 m - terrain ~ 139 m) / c 123.94 mm


@dataclass(frozen=True)
class SxbCamera:
    """The camera of sxb.xml: mm, principal point from the upper-left corner, y down."""

    name: str
    principal_distance: float
    principal_point_corner: tuple[float, float]
    sensor_mm: tuple[float, float]
    pixels: tuple[int, int]

    @property
    def pixel_size(self) -> float:
        return self.sensor_mm[0] / self.pixels[0]

    @property
    def principal_point(self) -> tuple[float, float]:
        """Principal point in the fiducial system (format centre, y up), mm."""
        px, py = self.principal_point_corner
        w, h = self.sensor_mm
        return (px - w / 2, h / 2 - py)


def _floats(text: str | None) -> list[float]:
    return [float(v) for v in (text or "").split(",")]


def read_camera(xml_path: Path) -> SxbCamera:
    """The (single) camera declared in DBAT's script."""
    cam = ET.parse(xml_path).getroot().find("input/cameras/camera")
    if cam is None:
        raise ValueError(f"{xml_path}: no input/cameras/camera")
    unit = cam.findtext("unit")
    if unit != "mm":
        raise ValueError(f"{xml_path}: camera unit {unit!r}, expected mm")
    sensor = _floats(cam.findtext("sensor"))
    pixels = [int(v) for v in _floats(cam.findtext("image"))]
    pp = _floats(cam.findtext("pp"))
    return SxbCamera(
        name=cam.findtext("name") or "camera",
        principal_distance=float(cam.findtext("cc") or "nan"),
        principal_point_corner=(pp[0], pp[1]),
        sensor_mm=(sensor[0], sensor[1]),
        pixels=(pixels[0], pixels[1]),
    )


def _rows(path: Path) -> list[list[str]]:
    """Comma-separated rows of a DBAT text file, without comments and blank lines."""
    out = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.strip() and not line.lstrip().startswith("#"):
            out.append([v.strip() for v in line.split(",")])
    return out


def _toml_camera(cam: SxbCamera) -> str:
    pp = cam.principal_point
    return (
        "[[camera]]\n"
        f'name = "{cam.name}"\n'
        f"principal_distance = {cam.principal_distance!r}\n"
        f"principal_point = [{pp[0]:.6f}, {pp[1]:.6f}]\n"
        f"format = [{cam.sensor_mm[0]!r}, {cam.sensor_mm[1]!r}]\n"
        f"pixel_size = {cam.pixel_size:.9f}\n"
        f"pixels = [{cam.pixels[0]}, {cam.pixels[1]}]\n"
        "lever_arm = [0.0, 0.0, 0.0]\n"
        'distortion_model = "none"\n'
    )


def _block_toml(cam: SxbCamera, photos: list[list[str]]) -> str:
    names = ", ".join(f"{pid} = {Path(path).stem}" for pid, path in photos)
    return (
        'format = "atqc-block"\nversion = 1\n\n'
        "[block]\n"
        'name = "dbat-sxb"\n'
        f"photo_scale = {PHOTO_SCALE}\n"
        f'description = "DBAT demo block over Strasbourg (photos {names}); '
        'reference: DBAT 0.9.2 sigma0 1.1786, redundancy 1261, check RMS 0.421 m"\n'
        'project = "Strasbourg (DBAT sxb)"\n\n'
        "[crs]\nlocal = true\n\n"
        '[units]\nlength = "m"\nangle = "deg"\n\n'
        '[image]\nunit = "px"\norigin = "corner"\ny_axis = "down"\n\n'
        + _toml_camera(cam)
        + '\n[[group]]\nname = "image"\nkind = "image"\n'
        f"sigma = {SIGMA_PX['smartpts.txt'] * cam.pixel_size * 1000:.6g}\n\n"
        '[[group]]\nname = "control"\nkind = "control"\n'
        "sigma_horizontal = 0.02\nsigma_vertical = 0.04\n"
    )


def _write_csv(path: Path, header: list[str], rows: list[list[str]]) -> None:
    with path.open("w", encoding="utf-8", newline="") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(rows)


def _image_rows(source: Path, pixel_size_mm: float) -> list[list[str]]:
    rows = []
    for name, sigma_px in SIGMA_PX.items():
        sigma_um = f"{sigma_px * pixel_size_mm * 1000:.6g}"
        for pid, image, x, y in _rows(source / "measurements" / name):
            rows.append([image, pid, x, y, sigma_um])
    return rows


def _control_rows(source: Path) -> list[list[str]]:
    rows = []
    for pid, _label, x, y, z, sx, sy, sz in _rows(source / "reference" / "sxb-control.txt"):
        kind = "check" if pid in CHECK_POINTS else "control"
        rows.append([pid, kind, x, y, z, sx, sy, sz])
    return rows


def convert(shared_dir: Path, out_dir: Path) -> Path:
    """Write the sxb block from DBAT's folder ``shared_dir`` as an exchange-format folder
    ``out_dir`` (created if needed); returns ``out_dir``."""
    source = Path(shared_dir)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cam = read_camera(source / "sxb.xml")
    photos = _rows(source / "images" / "images.txt")
    (out / "block.toml").write_text(_block_toml(cam, photos), encoding="utf-8")
    _write_csv(out / "photos.csv", ["photo", "camera"], [[pid, cam.name] for pid, _ in photos])
    _write_csv(out / "image_points.csv", ["photo", "point", "x", "y", "sigma"],
               _image_rows(source, cam.pixel_size))
    _write_csv(out / "control.csv",
               ["point", "kind", "X", "Y", "Z", "sigma_x", "sigma_y", "sigma_z"],
               _control_rows(source))
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("source", type=Path, help="DBAT sxb folder (with sxb.xml)")
    parser.add_argument("out", type=Path, help="exchange-format folder to write")
    args = parser.parse_args(argv)
    print(convert(args.source, args.out))


if __name__ == "__main__":
    main()
