"""The files of a Pix4D project's ``params`` folder, each parsed with its file and line.

See ``docs/formats.md`` (Pix4D) for each layout, where it was confirmed and what was not.
The parsers check the layout only; :mod:`qc.formats.pix4d` joins the files into a block.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

from qc.errors import FormatError
from qc.formats.records import Record, decode, records

CAMERA_HEADER = "pix4d camera calibration file"
SENSOR = re.compile(r"sensor width of\s+([0-9.eE+-]+)\s*x\s*([0-9.eE+-]+)\s*mm", re.IGNORECASE)
CAMERA_KEYS = ("F", "Px", "Py", "K1", "K2", "K3", "T1", "T2")
END_OF_IMAGE = "-99"
SENSOR_WORD = re.compile(r"H_([0-9.eE+-]+)_([0-9.eE+-]+)")
"""The second word of a ``_tp_bingo.txt`` image line: the sensor size in mm."""
HEADER_WORDS = ("filename", "camera", "radial", "tangential")


@dataclass
class Pix4dCamera:
    """One ``Pix4D camera calibration file N`` section: mm, the normalised lens model."""

    header: Record
    sensor_mm: tuple[float, float] | None = None
    values: dict[str, float] = field(default_factory=dict)

    def value(self, key: str) -> float:
        if key not in self.values:
            self.header.fail(f"camera {self.header.fields[-1]}: no '{key}' line (a camera "
                             f"gives {', '.join(CAMERA_KEYS)})")
        return self.values[key]


def read_camera_file(file: str, data: bytes) -> Pix4dCamera:
    """The one camera of ``*_pix4d_calibrated_internal_camera_parameters.cam``."""
    camera: Pix4dCamera | None = None
    for number, text in enumerate(decode(file, data).splitlines(), start=1):
        line = text.strip()
        if not line:
            continue
        r = Record(file, number, tuple(line.split()))
        if line.lower().startswith(CAMERA_HEADER):
            if camera is not None:
                r.fail("a second camera: atqc reads Pix4D projects of one camera (a rig's "
                       "images, split by the cameraIndex of *_error.txt, are not read)")
            camera = Pix4dCamera(r)
        elif camera is None:
            r.fail(f"expected the first line 'Pix4D camera calibration file 0', got {line!r}")
        elif line.startswith("#"):
            _sensor(camera, r, line)
        else:
            _camera_value(camera, r)
    if camera is None:
        raise FormatError(file, None, "empty file: no 'Pix4D camera calibration file' header")
    if camera.sensor_mm is None:
        camera.header.fail("no '#Focal Length mm assuming a sensor width of WxHmm' line: the "
                           "sensor size is needed to convert the camera to the image format")
    for key in CAMERA_KEYS:
        camera.value(key)
    return camera


def _sensor(camera: Pix4dCamera, r: Record, line: str) -> None:
    m = SENSOR.search(line)
    if line.lower().startswith("#focal") and m is None:
        r.fail("expected '#Focal Length mm assuming a sensor width of WxHmm'")
    if m is not None:
        w, h = (_finite(r, v, "sensor size") for v in m.groups())
        if not (w > 0 and h > 0):
            r.fail(f"sensor size {w} x {h} mm must be > 0")
        camera.sensor_mm = (w, h)


def _camera_value(camera: Pix4dCamera, r: Record) -> None:
    r.expect((2,), "'KEY value'")
    key = {k.lower(): k for k in CAMERA_KEYS}.get(r.key.lower())
    if key is None:
        r.fail(f"key {r.key!r} is not of Pix4D's perspective lens model ({', '.join(CAMERA_KEYS)}"
               "): a fisheye or other distortion model atqc cannot represent")
    if key in camera.values:
        r.fail(f"'{key}' given twice")
    camera.values[key] = r.number(1, key)


def _finite(r: Record, text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        r.fail(f"{what}: {text!r} is not a number")
    if not math.isfinite(value):
        r.fail(f"{what}: {text!r} is not a finite number")
    return value


@dataclass(frozen=True)
class Orientation:
    """A line of ``*_calibrated_external_camera_parameters.txt`` (m, degrees)."""

    image: str
    eo: tuple[float, ...]
    record: Record


def read_external(file: str, data: bytes) -> list[Orientation]:
    """``imageName X Y Z Omega Phi Kappa``: the header, then one line per image (an image
    name may hold spaces: the last six fields are the numbers)."""
    out: list[Orientation] = []
    seen: set[str] = set()
    for r in records(file, data, ("#",)):
        if not out and r.key.lower() == "imagename":
            continue
        if len(r.fields) < 7:
            r.fail(f"{len(r.fields)} fields, expected 'imageName X Y Z Omega Phi Kappa'")
        image = " ".join(r.fields[:-6])
        if image in seen:
            r.fail(f"image {image!r} has a second orientation")
        seen.add(image)
        n = len(r.fields) - 6
        out.append(Orientation(image, r.numbers(n, ("X", "Y", "Z", "Omega", "Phi", "Kappa")),
                               r))
    if not out:
        raise FormatError(file, None, "no image orientations")
    return out


@dataclass(frozen=True)
class Table:
    """A header-named table (comma- or whitespace-separated): the rows by column name."""

    file: str
    columns: tuple[str, ...]
    rows: tuple[tuple[Record, dict[str, str]], ...]


def read_table(file: str, data: bytes) -> Table:
    """A table whose first line names its columns; every row has as many fields."""
    lines = [(n, t.strip()) for n, t in enumerate(decode(file, data).splitlines(), start=1)
             if t.strip()]
    if not lines:
        raise FormatError(file, None, "empty file: a header line is required")
    sep = "," if "," in lines[0][1] else None
    header = tuple(_split(lines[0][1], sep))
    rows = []
    for number, text in lines[1:]:
        r = Record(file, number, tuple(_split(text, sep)))
        if len(r.fields) != len(header):
            r.fail(f"{len(r.fields)} fields, the header has {len(header)}")
        rows.append((r, dict(zip((h.lower() for h in header), r.fields, strict=True))))
    return Table(file, header, tuple(rows))


def _split(text: str, sep: str | None) -> list[str]:
    return [f.strip() for f in text.split(sep)]


@dataclass(frozen=True)
class Point:
    """A line ``label, X, Y, Z`` of ``*_estimated_gcps_position.txt`` (m)."""

    label: str
    xyz: tuple[float, float, float]
    record: Record


def read_points(file: str, data: bytes) -> list[Point]:
    """``label, X, Y, Z`` per line, comma-separated, no header."""
    out: list[Point] = []
    seen: set[str] = set()
    for number, text in enumerate(decode(file, data).splitlines(), start=1):
        if not text.strip():
            continue
        r = Record(file, number, tuple(_split(text.strip(), ",")))
        r.expect((4,), "'label, X, Y, Z'")
        if r.key in seen:
            r.fail(f"point {r.key!r} given twice")
        seen.add(r.key)
        x, y, z = r.numbers(1, ("X", "Y", "Z"))
        out.append(Point(r.key, (x, y, z), r))
    return out


@dataclass(frozen=True)
class Gcp:
    """A GCP: its label (``*_measured_estimated_gcps_position.txt``) and its measured
    coordinates (m; ``None`` when Pix4D writes them ``0 0 0``: the GCP has none), with the
    line they were read from."""

    label: str
    xyz: tuple[float, float, float] | None
    record: Record


GCP_COLUMNS = ("gcp label", "gcp measured x", "gcp measured y", "gcp measured z")
"""The columns of ``*_measured_estimated_gcps_position.txt`` that are read (by name, any
case); the estimated position, weight and image count are not."""
SAME_XYZ = 1e-6
"""Largest difference [m] between a GCP's line of the measured file and its row of the
measured/estimated file (Pix4D writes both from the same numbers)."""


def read_gcps(both: tuple[str, bytes], measured: tuple[str, bytes] | None) -> list[Gcp]:
    """The GCPs of ``*_measured_estimated_gcps_position.txt`` (``both``: the labels, in
    order) joined line by line with ``*_measured_gcps_position.txt`` (``measured``: ``X  Y  Z``
    per line, no label, no header, the same order), whose coordinates must be the measured
    ones of the table."""
    table = read_table(*both)
    have = {c.lower() for c in table.columns}
    missing = [c for c in GCP_COLUMNS if c not in have]
    if missing:
        raise FormatError(table.file, 1, f"missing column(s): {', '.join(missing)} (the "
                          f"header has {', '.join(table.columns)})")
    lines = read_xyz(*measured) if measured is not None else None
    name = measured[0] if measured is not None else ""
    if lines is not None and len(lines) > len(table.rows):
        lines[len(table.rows)][1].fail(
            f"{len(lines)} lines, but {table.file} names {len(table.rows)} GCPs (the measured "
            "file has no labels: its lines are the GCPs of that file, in the same order)")
    out: list[Gcp] = []
    seen: set[str] = set()
    for i, (r, v) in enumerate(table.rows):
        label = v[GCP_COLUMNS[0]]
        if label in seen:
            r.fail(f"GCP {label!r} given twice")
        seen.add(label)
        xyz = Record(r.file, r.line, tuple(v[c] for c in GCP_COLUMNS[1:])).numbers(
            0, ("GCP measured X", "GCP measured Y", "GCP measured Z"))
        record = r
        if lines is not None:
            if i >= len(lines):
                r.fail(f"GCP {label!r} has no line in {name} ({len(lines)} lines; "
                       "it lists the GCPs of this file in the same order, without labels)")
            xyz_line, record = lines[i]
            if max(abs(a - b) for a, b in zip(xyz, xyz_line, strict=True)) > SAME_XYZ:
                record.fail(f"X Y Z differ from the measured ones of GCP {label!r} "
                            f"({r.file}:{r.line}): the lines are not in the same order")
        out.append(Gcp(label, None if xyz == (0.0, 0.0, 0.0) else (xyz[0], xyz[1], xyz[2]),
                       record))
    return out


def read_xyz(file: str, data: bytes) -> list[tuple[tuple[float, ...], Record]]:
    """``X  Y  Z`` per line, whitespace-separated (``*_measured_gcps_position.txt``)."""
    out = []
    for r in records(file, data, ()):
        r.expect((3,), "'X  Y  Z' (the GCPs' labels are in the measured/estimated file)")
        out.append((r.numbers(0, ("X", "Y", "Z")), r))
    return out


def _is_number(fields: tuple[str, ...]) -> bool:
    try:
        return bool(fields) and math.isfinite(float(fields[0]))
    except ValueError:
        return False


def read_positions(file: str, data: bytes) -> dict[str, tuple[tuple[float, ...], Record]]:
    """``imageName,X,Y,Z`` per line (``*_calibrated_images_position.txt``)."""
    out: dict[str, tuple[tuple[float, ...], Record]] = {}
    for number, text in enumerate(decode(file, data).splitlines(), start=1):
        if not text.strip():
            continue
        r = Record(file, number, tuple(_split(text.strip(), ",")))
        r.expect((4,), "'imageName,X,Y,Z'")
        if r.key in out:
            r.fail(f"image {r.key!r} has a second position")
        out[r.key] = (r.numbers(1, ("X", "Y", "Z")), r)
    return out


def read_offset(file: str, data: bytes) -> tuple[float, float, float]:
    """The one line ``X Y Z`` of ``*_offset.xyz``."""
    found = list(records(file, data, ("#",)))
    if len(found) != 1:
        raise FormatError(file, found[1].line if len(found) > 1 else None,
                          "expected one line 'X Y Z'")
    r = found[0]
    r.expect((3,), "'X Y Z'")
    x, y, z = r.numbers(0, ("X", "Y", "Z"))
    return x, y, z


@dataclass
class Measured:
    """The image block of one image in a tie-point file: its points and their lines, and
    the sensor size [mm] its image line gives (``_tp_bingo.txt``)."""

    image: str
    record: Record
    points: list[tuple[str, float, float, int]] = field(default_factory=list)
    sensor: tuple[float, float] | None = None


def read_tie_points(file: str, data: bytes, bingo: bool) -> list[Measured]:
    """``*_tp_pix4d.txt`` (``id x y [scale]``, pixels; the image line is the image's name)
    or ``*_tp_bingo.txt`` (``bingo``: ``id x y``, mm; the image line is ``NAME H_<w>_<h>``,
    the sensor's width and height in mm): per image its line, its points, then ``-99``."""
    out: list[Measured] = []
    names: set[str] = set()
    current: Measured | None = None
    fields = (3,) if bingo else (3, 4)
    layout = "'id x y'" if bingo else "'id x y [scale]'"
    for number, text in enumerate(decode(file, data).splitlines(), start=1):
        line = text.strip()
        if not line or line.startswith("#"):
            continue
        words = line.split()
        if current is None or "\x00" in line:
            r = Record(file, number, tuple(words))
            if "\x00" in line:
                r.fail("NUL byte in a text file")
            current = _bingo_image(r) if bingo else Measured(" ".join(words), r)
            if current.image in names:
                r.fail(f"image {current.image!r} has a second block of points")
            names.add(current.image)
            out.append(current)
        elif words == [END_OF_IMAGE]:
            current = None
        else:
            try:
                x, y = float(words[1]), float(words[2])
            except (ValueError, IndexError):
                x = y = math.nan
            if len(words) in fields and math.isfinite(x) and math.isfinite(y):
                current.points.append((words[0], x, y, number))
            else:
                _refuse_point(file, number, words, fields, layout)
    if current is not None:
        current.record.fail(f"image {current.image!r}: its points do not end with -99 (a "
                            "truncated file?)")
    if not out:
        raise FormatError(file, None, "no images")
    return out


def _bingo_image(r: Record) -> Measured:
    """An image line of ``*_tp_bingo.txt``: ``NAME H_<width>_<height>`` (the name may hold
    spaces; the sensor size in mm)."""
    m = SENSOR_WORD.fullmatch(r.fields[-1])
    if len(r.fields) < 2 or m is None:
        r.fail(f"expected an image line 'NAME H_<width>_<height>' (the sensor in mm), got "
               f"{' '.join(r.fields)!r}")
    w, h = (_finite(r, v, "sensor size") for v in m.groups())
    return Measured(" ".join(r.fields[:-1]), r, sensor=(w, h))


def _refuse_point(file: str, number: int, words: list[str], fields: tuple[int, ...],
                  layout: str) -> None:
    """Refuse a point line that is not ``id x y [scale]`` with finite numbers."""
    r = Record(file, number, tuple(words))
    r.expect(fields, f"{layout} (then -99 ends the image)")
    r.numbers(1, ("x", "y"))


def read_image_sizes(file: str, data: bytes) -> dict[tuple[int, int], Record]:
    """The image sizes of ``*_calibrated_camera_parameters.txt``: the ``fileName imageWidth
    imageHeight`` line heading each image's block (the matrices that follow are not read)."""
    sizes: dict[tuple[int, int], Record] = {}
    for number, text in enumerate(decode(file, data).splitlines(), start=1):
        words = text.split()
        if len(words) < 3 or not (words[-1].isdigit() and words[-2].isdigit()):
            continue
        if _is_number(tuple(words[:1])) or words[0].lower() in HEADER_WORDS:
            continue
        w, h = int(words[-2]), int(words[-1])
        if w > 0 and h > 0 and (w, h) not in sizes:
            sizes[w, h] = Record(file, number, tuple(words))
    return sizes
