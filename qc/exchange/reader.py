"""Read a block in the exchange format (a folder or a .zip) into a :class:`BlockFile`.

Every check names the file and line; nothing is half-read: the result is complete or an
:class:`~qc.errors.FormatError` is raised.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import replace
from pathlib import Path
from typing import Any

from qc.errors import FormatError
from qc.exchange.metadata import TOML, read_metadata
from qc.exchange.model import (
    BlockFile,
    BlockMeta,
    CameraSpec,
    ContractorReportSpec,
    ControlRow,
    GnssRow,
    GroupSpec,
    ImageRow,
    ImuRow,
    PhotoRow,
    PointRow,
    ReportedPhotoRow,
    ReportedPointRow,
)
from qc.exchange.source import Source
from qc.exchange.tables import Column, height, number, planar, positive, rows, text


def source_hash(files: dict[str, bytes], names: list[str]) -> str:
    """SHA-256 over the block's own files (names and contents), in name order."""
    h = hashlib.sha256()
    for name in sorted(names):
        h.update(name.encode() + b"\0" + hashlib.sha256(files[name]).digest())
    return h.hexdigest()


def read_block(path: Path) -> BlockFile:
    """Read and check the block at ``path`` (folder or .zip)."""
    with Source(Path(path)) as source:
        if TOML not in source:
            raise FormatError(str(path), None, f"no {TOML} in the block")
        try:
            toml_text = source.read(TOML).decode("utf-8-sig")
        except UnicodeDecodeError:
            raise FormatError(TOML, None, "not UTF-8 text") from None
        meta, cameras, groups, profiles, report = read_metadata(toml_text)
        source.check_names([TOML, *meta.files.values()])
        files = {TOML: source.read(TOML)}
        files.update({f: source.read(f) for f in meta.files.values() if f in source})
    for role in ("photos", "image_points"):
        if meta.files[role] not in files:
            raise FormatError(meta.files[role], None, "required file is missing")
    present = [TOML] + [f for f in meta.files.values() if f in files]
    ctx = _Context(meta, cameras, groups, {p.name for p in profiles})
    photos = ctx.photos(files[meta.files["photos"]])
    points = ctx.points(files.get(meta.files["points"]))
    control = ctx.control(files.get(meta.files["control"]))
    image = ctx.image_points(files[meta.files["image_points"]])
    gnss = ctx.gnss(files.get(meta.files["gnss"]))
    imu = ctx.imu(files.get(meta.files["imu"]))
    report = ctx.report(report, files.get(meta.files["report_photos"]),
                        files.get(meta.files["report_points"]))
    if report:
        for g in report.groups:
            if g.group not in ctx.groups:
                raise FormatError(TOML, None, f"contractor_report: unknown group {g.group!r}")
            if any(r is not None and not 0 <= r <= 1 for r in g.redundancy):
                raise FormatError(TOML, None, f"contractor_report: group {g.group!r}: "
                                  "redundancy must be between 0 and 1")
    return BlockFile(meta, cameras, groups, profiles, photos, points, image, control, gnss, imu,
                     report, source_hash(files, present))


def _xyz(*flags: bool) -> list[Column]:
    """The X, Y, Z columns of ground coordinates, bounded to physical values."""
    return [Column("X", planar, *flags), Column("Y", planar, *flags), Column("Z", height, *flags)]


class _Context:
    """What the CSV files are checked against, built up file by file."""

    def __init__(self, meta: BlockMeta, cameras: tuple[CameraSpec, ...],
                 groups: tuple[GroupSpec, ...], profiles: set[str]) -> None:
        self.meta = meta
        self.cameras = {c.name: c for c in cameras}
        self.groups = {g.name: g for g in groups}
        self.profiles = profiles
        self.photo_camera: dict[str, CameraSpec] = {}
        self.control_points: set[str] = set()
        self.point_names: set[str] = set()

    def group(self, file: str, line: int, kind: str, name: str | None) -> str:
        if name is None:
            of_kind = [g for g in self.groups.values() if g.kind == kind]
            if len(of_kind) != 1:
                why = "none is declared" if not of_kind else "several are declared"
                raise FormatError(file, line, f"needs a {kind} group: {why} in {TOML}"
                                  + (" (give a 'group' column)" if of_kind else ""))
            return of_kind[0].name
        g = self.groups.get(name)
        if g is None or g.kind != kind:
            raise FormatError(file, line, f"unknown {kind} group {name!r}")
        return name

    def photo(self, file: str, line: int, name: str) -> CameraSpec:
        cam = self.photo_camera.get(name)
        if cam is None:
            raise FormatError(file, line, f"unknown photo {name!r}")
        return cam

    def photos(self, data: bytes) -> tuple[PhotoRow, ...]:
        file = self.meta.files["photos"]
        cols = [Column("photo", text, True), Column("camera", text, len(self.cameras) > 1),
                Column("strip", text), Column("gnss_profile", text), Column("time", number),
                Column("X0", planar), Column("Y0", planar), Column("Z0", height),
                *[Column(c, number) for c in ("omega", "phi", "kappa")]]
        out = []
        for line, v in rows(file, data, cols):
            name = v["photo"]
            if name in self.photo_camera:
                raise FormatError(file, line, f"duplicate photo {name!r}")
            cam_name = v["camera"] or next(iter(self.cameras))
            if cam_name not in self.cameras:
                raise FormatError(file, line, f"unknown camera {cam_name!r}")
            if v["gnss_profile"] is not None and v["gnss_profile"] not in self.profiles:
                raise FormatError(file, line, f"unknown gnss_profile {v['gnss_profile']!r}")
            self.photo_camera[name] = self.cameras[cam_name]
            out.append(PhotoRow(name, cam_name, v["strip"], v["gnss_profile"], v["time"],
                                v["X0"], v["Y0"], v["Z0"], v["omega"], v["phi"], v["kappa"]))
        if not out:
            raise FormatError(file, None, "no photos")
        return tuple(out)

    def points(self, data: bytes | None) -> tuple[PointRow, ...]:
        if data is None:
            return ()
        file = self.meta.files["points"]
        cols = [Column("point", text, True), *_xyz(True)]
        seen: set[str] = set()
        out = []
        for line, v in rows(file, data, cols):
            if v["point"] in seen:
                raise FormatError(file, line, f"duplicate point {v['point']!r}")
            seen.add(v["point"])
            self.point_names.add(v["point"])
            out.append(PointRow(v["point"], v["X"], v["Y"], v["Z"]))
        return tuple(out)

    def control(self, data: bytes | None) -> tuple[ControlRow, ...]:
        if data is None:
            return ()
        file = self.meta.files["control"]
        cols = [Column("point", text, True), Column("kind", text, True),
                *_xyz(True), Column("use", text),
                *[Column(f"sigma_{c}", positive) for c in "xyz"], Column("group", text)]
        out = []
        for line, v in rows(file, data, cols):
            out.append(self._control_row(file, line, v))
        return tuple(out)

    def _control_row(self, file: str, line: int, v: dict[str, Any]) -> ControlRow:
        if v["point"] in self.control_points:
            raise FormatError(file, line, f"duplicate point {v['point']!r}")
        self.control_points.add(v["point"])
        if v["kind"] not in ("control", "check"):
            raise FormatError(file, line, f"kind must be control or check, got {v['kind']!r}")
        use = v["use"] or "full"
        if use not in ("full", "horizontal", "vertical"):
            raise FormatError(file, line, f"use must be full, horizontal or vertical, got {use!r}")
        needed = {"full": "XYZ", "horizontal": "XY", "vertical": "Z"}[use]
        for c in needed:
            if v[c] is None:
                raise FormatError(file, line, f"'{c}' is empty (use = {use})")
        group = self.group(file, line, "control", v["group"])
        return ControlRow(v["point"], v["kind"], v["X"], v["Y"], v["Z"], use,
                          v["sigma_x"], v["sigma_y"], v["sigma_z"], group)

    def image_points(self, data: bytes) -> tuple[ImageRow, ...]:
        file = self.meta.files["image_points"]
        cols = [Column("photo", text, True), Column("point", text, True),
                Column("x", number, True, False), Column("y", number, True, False),
                Column("sigma", positive), Column("group", text)]
        seen: set[tuple[str, str]] = set()
        default_group: str | None = None
        out = []
        for line, v in rows(file, data, cols):
            cam = self.photo(file, line, v["photo"])
            key = (v["photo"], v["point"])
            if key in seen:
                raise FormatError(file, line, f"point {v['point']!r} measured twice in photo "
                                  f"{v['photo']!r}")
            seen.add(key)
            self.point_names.add(v["point"])
            if v["group"] is None and default_group is not None:
                group = default_group
            else:
                group = self.group(file, line, "image", v["group"])
                default_group = group if v["group"] is None else default_group
            x_mm, y_mm = self.to_mm(file, line, cam, v["x"], v["y"])
            if not (math.isfinite(x_mm) and math.isfinite(y_mm)):
                raise FormatError(file, line, f"image coordinates ({v['x']:g}, {v['y']:g}) "
                                  "are out of range once converted to mm")
            out.append(ImageRow(v["photo"], v["point"], v["x"], v["y"], x_mm, y_mm,
                                v["sigma"], group))
        if not out:
            raise FormatError(file, None, "no image measurements")
        return tuple(out)

    def to_mm(self, file: str, line: int, cam: CameraSpec, x: float, y: float
              ) -> tuple[float, float]:
        """Delivered image coordinates -> mm in the fiducial system (centre, y up)."""
        if self.meta.image_unit == "px":
            if cam.pixel_size is None:
                raise FormatError(file, line, f"pixel coordinates need the pixel_size of "
                                  f"camera {cam.name!r}")
            x, y = x * cam.pixel_size, y * cam.pixel_size
        if self.meta.image_y_axis == "down":
            y = -y
        if self.meta.image_origin == "corner":
            w, h = _format_mm(cam)
            x -= w / 2
            y += h / 2 if self.meta.image_y_axis == "down" else -h / 2
        return x, y

    def gnss(self, data: bytes | None) -> tuple[GnssRow, ...]:
        if data is None:
            return ()
        file = self.meta.files["gnss"]
        cols = [Column("photo", text, True), *_xyz(True, False),
                *[Column(f"sigma_{c}", positive) for c in "xyz"], Column("group", text)]
        seen: set[str] = set()
        out = []
        for line, v in rows(file, data, cols):
            self.photo(file, line, v["photo"])
            if v["photo"] in seen:
                raise FormatError(file, line, f"photo {v['photo']!r} has two GNSS positions")
            seen.add(v["photo"])
            out.append(GnssRow(v["photo"], v["X"], v["Y"], v["Z"], v["sigma_x"], v["sigma_y"],
                               v["sigma_z"], self.group(file, line, "gnss", v["group"])))
        return tuple(out)

    def imu(self, data: bytes | None) -> tuple[ImuRow, ...]:
        if data is None:
            return ()
        file = self.meta.files["imu"]
        angles = ("omega", "phi", "kappa")
        cols = [Column("photo", text, True), *[Column(c, number, True, False) for c in angles],
                *[Column(f"sigma_{c}", positive) for c in angles], Column("group", text)]
        seen: set[str] = set()
        out = []
        for line, v in rows(file, data, cols):
            self.photo(file, line, v["photo"])
            if v["photo"] in seen:
                raise FormatError(file, line, f"photo {v['photo']!r} has two IMU attitudes")
            seen.add(v["photo"])
            out.append(ImuRow(v["photo"], v["omega"], v["phi"], v["kappa"], v["sigma_omega"],
                              v["sigma_phi"], v["sigma_kappa"],
                              self.group(file, line, "imu", v["group"])))
        return tuple(out)


    def report(self, report: ContractorReportSpec | None, photos: bytes | None,
               points: bytes | None) -> ContractorReportSpec | None:
        """The report of ``block.toml`` with its reported orientations and points."""
        given = [self.meta.files[r] for r, data in (("report_photos", photos),
                                                    ("report_points", points)) if data]
        if report is None:
            if given:
                raise FormatError(given[0], None, f"reported orientations or points need a "
                                  f"[contractor_report] table in {TOML}")
            return None
        return replace(report, photos=self.reported_photos(photos),
                       points=self.reported_points(points))

    def reported_photos(self, data: bytes | None) -> tuple[ReportedPhotoRow, ...]:
        if data is None:
            return ()
        file = self.meta.files["report_photos"]
        eo = ("X0", "Y0", "Z0", "omega", "phi", "kappa")
        cols = [Column("photo", text, True), *[Column(c, number, True) for c in eo],
                *[Column(f"sigma_{c}", positive) for c in REPORT_SIGMAS]]
        seen: set[str] = set()
        out = []
        for line, v in rows(file, data, cols):
            self.photo(file, line, v["photo"])
            if v["photo"] in seen:
                raise FormatError(file, line, f"photo {v['photo']!r} is reported twice")
            seen.add(v["photo"])
            out.append(ReportedPhotoRow(v["photo"], *(v[c] for c in eo),
                                        *(v[f"sigma_{c}"] for c in REPORT_SIGMAS)))
        return tuple(out)

    def reported_points(self, data: bytes | None) -> tuple[ReportedPointRow, ...]:
        if data is None:
            return ()
        file = self.meta.files["report_points"]
        cols = [Column("point", text, True), *_xyz(True),
                *[Column(f"sigma_{c}", positive) for c in "xyz"]]
        known = self.point_names | self.control_points
        seen: set[str] = set()
        out = []
        for line, v in rows(file, data, cols):
            if v["point"] not in known:
                raise FormatError(file, line, f"unknown point {v['point']!r} (neither measured "
                                  "nor a control or approximate point)")
            if v["point"] in seen:
                raise FormatError(file, line, f"point {v['point']!r} is reported twice")
            seen.add(v["point"])
            out.append(ReportedPointRow(v["point"], v["X"], v["Y"], v["Z"],
                                        v["sigma_x"], v["sigma_y"], v["sigma_z"]))
        return tuple(out)


REPORT_SIGMAS = ("x0", "y0", "z0", "omega", "phi", "kappa")


def _format_mm(cam: CameraSpec) -> tuple[float, float]:
    if cam.pixels is not None and cam.pixel_size is not None:
        return cam.pixels[0] * cam.pixel_size, cam.pixels[1] * cam.pixel_size
    return cam.format
