"""A test-side Pix4D writer: an exchange block (one ``pix4d`` camera, image points in mm)
written as a Pix4D project's ``params`` folder in the layout of a real Pix4Dmapper delivery
(phisan-chula/UAV_Research at 3dd0e0b, not committed: no licence; ``docs/formats.md``,
Pix4D): the same headers, separators and conventions (``GCP_<label>`` in the tie points,
``NAME H_<w>_<h>`` image lines, unlabelled measured GCPs, ``0 0 0`` for a GCP without
coordinates). The numbers are written in full (``repr``), not rounded as Pix4D does, so that
the block adjusts to the same result as its exchange form."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from qc.exchange.model import ANGLE_TO_RAD, BlockFile

ERROR_HEADER = ("imageName, cameraIndex, cameraName, X_opt, Y_opt, Z_opt, X_gps, Y_gps, Z_gps, "
                "X_acc, Y_acc, Z_acc, Omega, Phi, Kappa, X_uncertainty, Y_uncertainty, "
                "Z_uncertainty, Omega_uncertainty, Phi_uncertainty, Kappa_uncertainty, "
                "inlierProb")
GCP_HEADER = ("GCP label, GCP measured X, GCP measured Y, GCP measured Z, GCP estimated X, "
              "GCP estimated Y, GCP estimated Z, GCP weight, GCP visible in # images")


@dataclass(frozen=True)
class Extras:
    """What the writer adds besides the block: reported sigmas, estimated GCP shifts."""

    eo_sigmas: tuple[float, ...] = (0.011, 0.012, 0.021, 0.0021, 0.0022, 0.0011)
    estimated_shift: tuple[float, float, float] = (0.004, -0.006, 0.009)
    offset: bool = True
    image_sizes: bool = True
    uncoordinated: tuple[tuple[str, tuple[float, float, float]], ...] = ()
    """Tie points written as GCPs without measured coordinates (``0 0 0``, as Pix4D writes
    a GCP it has none for), with their estimated positions."""


def _r(v: float | None) -> str:
    assert v is not None
    return repr(float(v))


def write_pix4d(block: BlockFile, out: Path, project: str = "lot7",
                extras: Extras = Extras()) -> Path:
    """Write ``block`` into ``out/1_initial/params``; returns that folder."""
    params = out / "1_initial" / "params"
    params.mkdir(parents=True)
    (cam,) = block.cameras
    assert cam.distortion_model in ("pix4d", "none") and cam.pixel_size is not None
    ps = cam.pixel_size
    pixels = cam.pixels or (round(cam.format[0] / ps), round(cam.format[1] / ps))
    w, h = pixels[0] * ps, pixels[1] * ps

    def write(suffix: str, lines: list[str]) -> None:
        (params / f"{project}{suffix}").write_text("\n".join(lines) + "\n")

    d = {k: cam.distortion.get(k, 0.0) for k in ("r1", "r2", "r3", "t1", "t2")}
    write("_pix4d_calibrated_internal_camera_parameters.cam", [
        "Pix4D camera calibration file 0",
        f"#Focal Length mm assuming a sensor width of {_r(w)}x{_r(h)}mm",
        f"F {_r(cam.principal_distance)}", "#Principal Point mm",
        f"Px {_r(cam.principal_point[0] + w / 2)}", f"Py {_r(h / 2 - cam.principal_point[1])}",
        "#Symmetrical Lens Distortion Coeffs", f"K1 {_r(d['r1'])}", f"K2 {_r(d['r2'])}",
        f"K3 {_r(d['r3'])}", "#Tangential Lens Distortion Coeffs", f"T1 {_r(d['t1'])}",
        f"T2 {_r(d['t2'])}", "", ""])
    write("_calibrated_internal_camera_parameters.cam", [
        "camera_calibration_file 0",
        f"#Focal Length (mm) assuming a sensor width of {_r(w)}x{_r(h)}mm",
        f"#Image size {pixels[0]:.20f}x{pixels[1]:.20f} pixel",
        f"FOCAL {_r(cam.principal_distance)}"])
    if extras.image_sizes:
        write("_calibrated_camera_parameters.txt", _image_sizes(block, pixels))
    k = ANGLE_TO_RAD[block.meta.angle_unit] * 180.0 / math.pi
    eo = {p.photo: [_r(v) for v in (p.x0, p.y0, p.z0)] + [  # type: ignore[operator]
        _r(a * k) for a in (p.omega, p.phi, p.kappa)] for p in block.photos}  # type: ignore[operator]
    write("_calibrated_external_camera_parameters.txt", ["imageName X Y Z Omega Phi Kappa"] + [
        " ".join([photo, *v]) for photo, v in eo.items()])
    write("_calibrated_external_camera_parameters_error.txt",
          [ERROR_HEADER, *_errors(block, eo, extras, pixels)])
    write("_calibrated_images_position.txt",
          [",".join([photo, *v[:3]]) for photo, v in eo.items()])
    gcps = {c.point for c in block.control} | {n for n, _ in extras.uncoordinated}
    write("_tp_bingo.txt", _tie_points(block, w, h, gcps))
    _write_gcps(block, extras, write)
    if extras.offset:
        p = block.photos[0]
        (params / f"{project}_offset.xyz").write_text(
            f"{round(p.x0 or 0)}.000 {round(p.y0 or 0)}.000 {round(p.z0 or 0)}.000")
    return params


def _errors(block: BlockFile, eo: dict[str, list[str]], extras: Extras,
            pixels: tuple[int, int]) -> list[str]:
    """The rows of ``_error.txt``: the adjusted EO, the GNSS centre and its X, Y, Z
    accuracies, the EO's uncertainties."""
    gnss = {g.photo: g for g in block.gnss}
    default = {g.kind: g for g in block.groups}["gnss"].sigma
    (cam,) = block.cameras
    name = f"simulated_{cam.principal_distance:.1f}_{pixels[0]}x{pixels[1]} (RGB)(1)"
    rows = []
    for photo, v in eo.items():
        g = gnss[photo]
        acc = [_r(s if s is not None else default) for s in (g.sigma_x, g.sigma_y, g.sigma_z)]
        rows.append(", ".join([photo, "0", name, *v[:3],
                               _r(g.x), _r(g.y), _r(g.z), *acc, *v[3:],
                               *map(_r, extras.eo_sigmas), "1.000000"]))
    return rows


def _write_gcps(block: BlockFile, extras: Extras,
                write: Callable[[str, list[str]], None]) -> None:
    """The measured (``X  Y  Z``, no labels), estimated (``label, X, Y, Z``) and
    measured/estimated (header-named, the labels) GCP files, in one order."""
    s = extras.estimated_shift
    measured = [(c.point, (c.x, c.y, c.z), (c.x + s[0], c.y + s[1], c.z + s[2]))  # type: ignore[operator]
                for c in block.control]
    measured += [(n, (0.0, 0.0, 0.0), xyz) for n, xyz in extras.uncoordinated]
    images: dict[str, int] = {}
    for r in block.image_points:
        images[r.point] = images.get(r.point, 0) + 1
    write("_measured_gcps_position.txt",
          ["  ".join(f"{v:.20f}" for v in m) for _, m, _ in measured])
    write("_estimated_gcps_position.txt",
          [", ".join([n, *(f"{v:.20f}" for v in e)]) for n, _, e in measured])
    write("_measured_estimated_gcps_position.txt", [GCP_HEADER] + [
        ", ".join([n, *(f"{v:.20f}" for v in (*m, *e)), f"{1.0:.20f}", str(images.get(n, 0))])
        for n, m, e in measured])


def _image_sizes(block: BlockFile, pixels: tuple[int, int]) -> list[str]:
    lines = ["fileName imageWidth imageHeight ", "camera matrix K [3x3]",
             "radial distortion [3x1]", "tangential distortion [2x1]", "camera position t [3x1]",
             "camera rotation R [3x3]", "camera model m = K [R|-Rt] X", ""]
    for p in block.photos:
        lines += [f"{p.photo} {pixels[0]} {pixels[1]}", "1 0 0", "0 1 0", "0 0 1", "0 0 0",
                  "0 0", "0 0 0", "1 0 0", "0 1 0", "0 0 1"]
    return lines


def _tie_points(block: BlockFile, w: float, h: float, gcps: set[str]) -> list[str]:
    """``_tp_bingo.txt``: per image ``NAME H_<w>_<h>`` (the name without its extension),
    ``id x y`` in mm from the image centre, y up (a GCP's id ``GCP_<label>``), ``-99``."""
    by_photo: dict[str, list[str]] = {p.photo: [] for p in block.photos}
    for r in block.image_points:
        name = f"GCP_{r.point}" if r.point in gcps else r.point
        by_photo[r.photo].append(f"{name} {_r(r.x_mm)} {_r(r.y_mm)}")
    lines = []
    for photo, points in by_photo.items():
        lines += [f"{photo.rsplit('.', 1)[0]} H_{w:.5f}_{h:.5f}", *points, "-99"]
    return lines
