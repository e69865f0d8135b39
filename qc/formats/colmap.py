"""COLMAP text models: ``cameras.txt``, ``images.txt``, ``points3D.txt``.

COLMAP's cameras are pixels with the origin at the upper-left corner of the image and y
down (the centre of the first pixel is at 0.5, 0.5: the exchange format's ``corner``
convention), its poses world-to-camera (x right, y down, z forward). COLMAP's distortion
(SIMPLE_RADIAL, RADIAL, OPENCV, FULL_OPENCV) is OpenCV's forward model on normalised
coordinates; it is read as the exchange format's ``opencv`` model, coefficient for
coefficient, never converted to a backward model. Cameras with two focal lengths (fx != fy)
and the fisheye or other models are refused with that reason. GNSS priors
and control come from ``gnss.csv`` / ``control.csv`` beside the model, in the exchange
format's CSV layout. See ``docs/formats.md``.
"""

from __future__ import annotations

import math
from array import array
from collections.abc import Iterator

import numpy as np

from qc.errors import FormatError
from qc.exchange.metadata import MAX_PIXELS
from qc.exchange.model import (
    DEFAULT_FILES,
    BlockFile,
    BlockMeta,
    CameraSpec,
    ContractorReportSpec,
    ControlRow,
    GnssRow,
    ImageRow,
    PhotoRow,
    PointRow,
    ProfileSpec,
    ReportedPhotoRow,
)
from qc.exchange.tables import Column, number, positive, rows, text
from qc.formats.check import Origins, check_block
from qc.formats.options import ImportOptions, MissingOptionError
from qc.formats.records import Record, records, text_lines
from qc.formats.source import Delivery
from solver.geometry import angles_from_matrix

NAME = "COLMAP"
CAMERAS, IMAGES, POINTS, GNSS, CONTROL = ("cameras.txt", "images.txt", "points3D.txt",
                                          "gnss.csv", "control.csv")
# COLMAP model -> number of parameters, and the indices of f (or fx, fy), cx, cy.
MODELS = {"SIMPLE_PINHOLE": 3, "PINHOLE": 4, "SIMPLE_RADIAL": 4, "RADIAL": 5, "OPENCV": 8,
          "FULL_OPENCV": 12}
# The distortion parameters of each model, by their OpenCV names.
OPENCV_NAMES: dict[str, tuple[str, ...]] = {
    "SIMPLE_PINHOLE": (), "PINHOLE": (), "SIMPLE_RADIAL": ("k1",), "RADIAL": ("k1", "k2"),
    "OPENCV": ("k1", "k2", "p1", "p2"),
    "FULL_OPENCV": ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")}
FLIP = np.diag([1.0, -1.0, -1.0])  # COLMAP camera axes -> photogrammetric (y up, z back)


def _camera(r: Record, pixel_size: float) -> CameraSpec:
    layout = "CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]"
    if len(r.fields) < 4:
        r.fail(f"{len(r.fields)} fields, expected {layout}")
    model = r.fields[1]
    if model in MODELS:
        r.expect((4 + MODELS[model],), f"{layout} with {MODELS[model]} parameters for {model}")
    if model not in MODELS:
        r.fail(f"camera model {model} cannot be represented exactly in atqc's camera model "
               f"(atqc reads {', '.join(MODELS)})")
    width, height = (int(r.number(i, n)) for i, n in ((2, "WIDTH"), (3, "HEIGHT")))
    if not (0 < width <= MAX_PIXELS and 0 < height <= MAX_PIXELS):
        r.fail(f"WIDTH and HEIGHT must be from 1 to {MAX_PIXELS}, got {width} x {height}")
    p = r.numbers(4, tuple(f"param {i}" for i in range(MODELS[model])))
    fx, fy, cx, cy = (p[0], p[0], p[1], p[2]) if model in ("SIMPLE_PINHOLE", "SIMPLE_RADIAL",
                                                            "RADIAL") else p[:4]
    distortion = p[3:] if model in ("SIMPLE_RADIAL", "RADIAL") else p[4:]
    if fx != fy:
        r.fail(f"{model} with fx {fx} != fy {fy}: atqc's camera has one principal distance")
    coefficients = {k: float(v) for k, v in zip(OPENCV_NAMES[model], distortion, strict=True)
                    if v != 0.0}
    w, h = width * pixel_size, height * pixel_size
    return CameraSpec(name=r.fields[0], principal_distance=fx * pixel_size,
                      principal_point=(cx * pixel_size - w / 2, h / 2 - cy * pixel_size),
                      format=(w, h), pixel_size=pixel_size, pixels=(width, height),
                      distortion_model="opencv" if coefficients else "none",
                      distortion=coefficients)


def read_cameras(file: str, data: bytes, pixel_size: float) -> dict[str, CameraSpec]:
    cams: dict[str, CameraSpec] = {}
    for r in records(file, data, ("#",)):
        if r.fields[0] in cams:
            r.fail(f"camera {r.fields[0]!r} defined twice")
        cams[r.fields[0]] = _camera(r, pixel_size)
    return cams


def eo_from_pose(q: tuple[float, ...], t: tuple[float, ...]) -> list[float]:
    """X0, Y0, Z0, omega, phi, kappa [rad] from a COLMAP pose (world-to-camera)."""
    w, x, y, z = np.asarray(q) / np.linalg.norm(q)
    rc = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                   [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                   [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    centre = -rc.T @ np.asarray(t)
    return [*map(float, centre), *map(float, angles_from_matrix(rc.T @ FLIP))]


class Points2D:
    """The measured points of one image with a 3D point, compactly: x and y as arrays of
    doubles, the point ids shared between the images; iterates (x, y, point)."""

    __slots__ = ("ids", "xs", "ys")

    def __init__(self) -> None:
        self.xs, self.ys, self.ids = array("d"), array("d"), list[str]()

    def __iter__(self) -> Iterator[tuple[float, float, str]]:
        return zip(self.xs, self.ys, self.ids, strict=True)

    def __len__(self) -> int:
        return len(self.ids)


Image = tuple[Record, list[float], Points2D]


def read_images(file: str, data: bytes, cameras: dict[str, CameraSpec]) -> list[Image]:
    """Per image: its pose line, EO, and the measured (x, y, point) with a 3D point. Read
    line by line; an image with no 2D points has an empty second line."""
    out: list[Image] = []
    ids: dict[str, str] = {}
    head: tuple[Record, tuple[float, ...]] | None = None
    for n, line in text_lines(file, data):
        words = line.split()
        if head is not None and n == head[0].line + 1:
            if words and words[0].startswith("#"):
                head[0].fail("the image has no POINTS2D line after it")
            points = _points2d(Record(file, n, tuple(words)), ids) if words else Points2D()
            out.append((head[0], eo_from_pose(head[1][:4], head[1][4:]), points))
            head = None
        elif words and not words[0].startswith("#"):
            head = _image_head(Record(file, n, tuple(words)), cameras)
    if head is not None:
        head[0].fail("the image has no POINTS2D line after it")
    return out


def _image_head(head: Record, cameras: dict[str, CameraSpec]
                ) -> tuple[Record, tuple[float, ...]]:
    """The pose line of an image and its quaternion and translation, checked."""
    head.expect((10,), "IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME")
    if head.fields[8] not in cameras:
        head.fail(f"unknown camera {head.fields[8]!r}")
    values = head.numbers(1, ("QW", "QX", "QY", "QZ", "TX", "TY", "TZ"))
    if not 1e-6 < float(np.linalg.norm(values[:4])) < 1e6:
        head.fail(f"quaternion {values[:4]} is not a rotation")
    return head, values


def _points2d(r: Record, ids: dict[str, str]) -> Points2D:
    """The triples of a POINTS2D line with a 3D point (not -1); ``ids`` shares the ids."""
    f = r.fields
    if len(f) % 3:
        r.fail(f"{len(f)} fields: POINTS2D are triples X Y POINT3D_ID")
    try:
        xs, ys = array("d", map(float, f[0::3])), array("d", map(float, f[1::3]))
        finite = all(map(math.isfinite, xs)) and all(map(math.isfinite, ys))
    except ValueError:
        finite = False
    if not finite:  # name the field that is not a finite number
        xs = array("d", [r.number(k, "X") for k in range(0, len(f), 3)])
        ys = array("d", [r.number(k + 1, "Y") for k in range(0, len(f), 3)])
    out = Points2D()
    for x, y, p in zip(xs, ys, f[2::3], strict=True):
        if p != "-1":
            out.xs.append(x)
            out.ys.append(y)
            out.ids.append(ids.setdefault(p, p))
    return out


def read_points(file: str, data: bytes) -> dict[str, tuple[Record, tuple[float, ...]]]:
    pts: dict[str, tuple[Record, tuple[float, ...]]] = {}
    for r in records(file, data, ("#",)):
        if len(r.fields) < 8 or (len(r.fields) - 8) % 2:
            r.fail(f"{len(r.fields)} fields: POINT3D_ID X Y Z R G B ERROR TRACK[]")
        if r.fields[0] in pts:
            r.fail(f"point {r.fields[0]!r} defined twice")
        xyz = r.numbers(1, ("X", "Y", "Z"))
        pts[r.fields[0]] = (r._replace(fields=r.fields[:4]), xyz)  # not the track
    return pts


def read_colmap(delivery: Delivery, options: ImportOptions) -> BlockFile:
    """Read and check a COLMAP text model (and its GNSS / control CSV files)."""
    if options.pixel_size is None:
        raise MissingOptionError("a COLMAP model is in pixels and does not say the pixel size: "
                                 "give --pixel-size MM")
    names = [delivery.require(n, f"COLMAP {n}") for n in (CAMERAS, IMAGES, POINTS)]
    cameras = read_cameras(names[0], delivery.data(names[0]), options.pixel_size)
    images = read_images(names[1], delivery.data(names[1]), cameras)
    points = read_points(names[2], delivery.data(names[2]))
    origins = Origins(names[1])
    photos, image, repeated = _photos_and_image(images, cameras, points, origins)
    gnss_file, control_file = delivery.find(GNSS), delivery.find(CONTROL)
    gnss, profiles = _gnss(delivery, gnss_file, origins, options) if gnss_file else ((), {})
    photos = tuple(p._replace(gnss_profile=profiles.get(p.photo)) for p in photos)
    control = _control(delivery, control_file, origins) if control_file else ()
    frame = options.frame(NAME)
    meta = BlockMeta(
        name=options.name or delivery.path.stem, photo_scale=options.scale(NAME),
        description=f"delivered as a COLMAP text model ({', '.join(names)})"
        + _repeated_note(repeated),
        horizontal_epsg=frame.horizontal_epsg, vertical_epsg=frame.vertical_epsg,
        height_type=frame.height_type, local=frame.local, angle_unit="rad", image_unit="px",
        image_origin="corner", image_y_axis="down", files=dict(DEFAULT_FILES))
    groups = [options.group(kind, NAME) for kind, rows_ in
              (("image", image), ("gnss", gnss), ("control", control)) if rows_]
    used = [*names, *(f for f in (gnss_file, control_file) if f)]
    block = BlockFile(meta, tuple(cameras.values()), tuple(groups),
                      tuple(ProfileSpec(n, options.gnss_model)
                            for n in dict.fromkeys(profiles.values())),
                      photos, tuple(PointRow(n, *xyz) for n, (_, xyz) in points.items()),
                      image, control, gnss, report=_report(photos),
                      source_hash=delivery.hash(used))
    check_block(block, origins)
    return block


def _report(photos: tuple[PhotoRow, ...]) -> ContractorReportSpec:
    """COLMAP's poses are its own adjusted result: also the contractor's reported
    orientations (checked at import by reprojection, compared with atqc's by a QC run)."""
    return ContractorReportSpec(software="COLMAP", photos=tuple(
        ReportedPhotoRow(p.photo, p.x0, p.y0, p.z0, p.omega, p.phi, p.kappa) for p in photos))


def _photos_and_image(images: list[Image],
                      cameras: dict[str, CameraSpec],
                      points: dict[str, tuple[Record, tuple[float, ...]]], origins: Origins
                      ) -> tuple[tuple[PhotoRow, ...], tuple[ImageRow, ...], list[str]]:
    """The photos and their image points; a point that COLMAP's track holds twice in one
    image (two keypoints merged into one track, a fraction of a pixel apart) keeps its
    first observation, and the repeats are returned as ``file:line (point)``."""
    photos: list[PhotoRow] = []
    image: list[ImageRow] = []
    repeated: list[str] = []
    for head, eo, measured in images:
        cam = cameras[head.fields[8]]
        origins.add("photos", len(photos), head.file, head.line)
        photos.append(PhotoRow(head.fields[9], cam.name, None, None, None, *eo))
        ps = cam.pixel_size or 1.0
        w, h = cam.format
        seen: set[str] = set()
        for x, y, point in measured:
            if point not in points:
                head.fail(f"image {head.fields[9]!r}: POINT3D_ID {point} is not in {POINTS}")
            if point in seen:
                repeated.append(f"{head.file}:{head.line + 1} (point {point})")
                continue
            seen.add(point)
            origins.add("image_points", len(image), head.file, head.line + 1)
            image.append(ImageRow(head.fields[9], point, x, y, x * ps - w / 2, h / 2 - y * ps,
                                  None, "image"))
    return tuple(photos), tuple(image), repeated


def _repeated_note(repeated: list[str]) -> str:
    """What the block's description says of the repeated observations left out."""
    if not repeated:
        return ""
    more = f" and {len(repeated) - 5} more" if len(repeated) > 5 else ""
    return (f"; {len(repeated)} repeated observation(s) of a point in one image left out, "
            f"the first kept: {', '.join(repeated[:5])}{more}")


def _gnss(delivery: Delivery, name: str, origins: Origins, options: ImportOptions
          ) -> tuple[tuple[GnssRow, ...], dict[str, str]]:
    cols = [Column("photo", text, True), *[Column(c, number, True, False) for c in "XYZ"],
            *[Column(f"sigma_{c}", positive) for c in "xyz"], Column("gnss_profile", text)]
    out: list[GnssRow] = []
    profiles: dict[str, str] = {}
    for line, v in rows(name, delivery.data(name), cols):
        origins.add("gnss", len(out), name, line)
        profiles[v["photo"]] = v["gnss_profile"] or "gnss"
        out.append(GnssRow(v["photo"], v["X"], v["Y"], v["Z"], v["sigma_x"], v["sigma_y"],
                           v["sigma_z"], "gnss"))
    return tuple(out), profiles


def _control(delivery: Delivery, name: str, origins: Origins) -> tuple[ControlRow, ...]:
    cols = [Column("point", text, True), Column("kind", text, True),
            *[Column(c, number, True) for c in "XYZ"], Column("use", text),
            *[Column(f"sigma_{c}", positive) for c in "xyz"]]
    out: list[ControlRow] = []
    for line, v in rows(name, delivery.data(name), cols):
        if v["kind"] not in ("control", "check"):
            raise FormatError(name, line, f"kind must be control or check, got {v['kind']!r}")
        origins.add("control", len(out), name, line)
        out.append(ControlRow(v["point"], v["kind"], v["X"], v["Y"], v["Z"], v["use"] or "full",
                              v["sigma_x"], v["sigma_y"], v["sigma_z"], "control"))
    return tuple(out)



