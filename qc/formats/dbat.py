"""PhotoModeler / DBAT deliveries: a DBAT script (``*.xml``) and the text files it names.

DBAT (the Damped Bundle Adjustment Toolbox) reads PhotoModeler exports. Its script names the
control and check points (``<ctrl_pts>`` / ``<check_pts>``, with ``<filter>``), the images,
the image measurements (``<image_pts>`` with their sigma ``sxy`` in pixels) and the camera
(mm, principal point from the upper-left corner, y down). The text files are comma-separated
with the columns the script's ``format`` attribute gives. Image coordinates are pixels from the
upper-left corner, y down. DBAT's result file, when the script names one, gives the
contractor's sigma0 and its reported orientations and control and check points
(:mod:`qc.formats.dbat_report`). See ``docs/formats.md``.
"""

from __future__ import annotations

import math
import re
import statistics
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import PurePosixPath

from qc.errors import FormatError
from qc.exchange.model import (
    DEFAULT_FILES,
    BlockFile,
    BlockMeta,
    CameraSpec,
    ContractorReportSpec,
    ControlRow,
    GroupSpec,
    ImageRow,
    PhotoRow,
)
from qc.formats.check import Origins, check_block
from qc.formats.dbat_report import read_result
from qc.formats.options import ImportOptions
from qc.formats.records import Record, decode
from qc.formats.source import Delivery

NAME = "DBAT"
SCRIPT_MARK = b"dbat_script_version"
CAMERA_MARK = "dbat_camera_version"
EO_COLUMNS = {"id", "x", "y", "z", "omega", "phi", "kappa"}
ANGLE_UNITS = {"radian": 1.0, "degrees": math.pi / 180, "gon": math.pi / 200}
"""DBAT's ``units`` of ``<prior_eo><file>`` (code/script/parseprioreo.m)."""
BROWN_MODEL = 3
"""DBAT's lens model 3 (res_euler_brown_1): Brown about the principal point, y up, K/P as
stored, which is atqc's ``brown`` with k1..k3 = K, p1, p2 = P (docs/formats.md)."""
POINT_COLUMNS = {"id", "label", "x", "y", "z", "sx", "sy", "sz"}
MEASUREMENT_COLUMNS = {"id", "im", "x", "y"}


def is_dbat(delivery: Delivery) -> bool:
    """Whether the delivery's top level holds a DBAT script."""
    return bool(scripts(delivery))


def scripts(delivery: Delivery) -> list[str]:
    return [n for n in delivery.top_level(".xml") if SCRIPT_MARK in delivery.data(n)[:4096]]


@dataclass(frozen=True)
class Camera:
    """The camera of the script: mm, principal point from the upper-left corner, y down."""

    spec: CameraSpec
    sensor: tuple[float, float]
    pixel_size: float

    def to_mm(self, x: float, y: float) -> tuple[float, float]:
        """Pixels (upper-left corner, y down) -> mm in the fiducial system (centre, y up)."""
        w, h = self.sensor
        return x * self.pixel_size - w / 2, h / 2 - y * self.pixel_size


def _csv(delivery: Delivery, name: str, columns: list[str]
         ) -> list[tuple[Record, dict[str, str]]]:
    """Rows of a DBAT text file: comma-separated, ``#`` comments, columns from the script."""
    data = delivery.data(delivery.require(name, "DBAT"))
    out = []
    for number, text in enumerate(decode(name, data).splitlines(), start=1):
        if not text.strip() or text.lstrip().startswith("#"):
            continue
        r = Record(name, number, tuple(v.strip() for v in text.split(",")))
        if len(r.fields) != len(columns):
            r.fail(f"{len(r.fields)} fields, the script's format has {len(columns)} "
                   f"({','.join(columns)})")
        out.append((r, dict(zip(columns, r.fields, strict=True))))
    return out


class _Script:
    """The parts of a DBAT script atqc reads; everything else is refused or irrelevant."""

    def __init__(self, delivery: Delivery, name: str) -> None:
        self.delivery, self.name = delivery, name
        try:
            self.root = ET.fromstring(delivery.data(name))
        except ET.ParseError as exc:
            raise FormatError(name, exc.position[0], f"not valid XML: {exc}") from None
        except LookupError as exc:  # the XML declaration names an encoding Python lacks
            raise FormatError(name, 1, f"not valid XML: {exc}") from None
        self.input = self._find(self.root, "input")
        base = self.input.get("base_dir")
        if base is not None and base.strip().rstrip("/\\") != "$HERE":
            # DBAT resolves the input files against base_dir ($HERE: the script's folder;
            # $DBAT, $HOME or a folder: outside the delivery).
            raise FormatError(name, None, f"<input base_dir={base!r}>: atqc reads files "
                              "relative to the script ($HERE) only")

    def _find(self, node: ET.Element, path: str) -> ET.Element:
        found = node.find(path)
        if found is None:
            raise FormatError(self.name, None, f"no <{path}> in the DBAT script")
        return found

    def path(self, node: ET.Element) -> str:
        """A file the script names, relative to the script's folder."""
        text = (node.text or "").strip()
        base = PurePosixPath(self.name).parent
        if not text or text.startswith("/") or ".." in PurePosixPath(text).parts:
            raise FormatError(self.name, None, f"file {text!r}: give a path inside the delivery")
        return str(base / text)

    def columns(self, node: ET.Element, allowed: set[str], required: set[str]) -> list[str]:
        columns = [c.strip() for c in node.get("format", "").split(",")]
        if not required <= set(columns) or not set(columns) <= allowed:
            raise FormatError(self.name, None, f"format {node.get('format')!r}: columns must "
                              f"include {sorted(required)} and be among {sorted(allowed)}")
        return columns

    def _camera_nodes(self) -> list[ET.Element]:
        """``<cameras><camera>`` in the script, or the cameras of ``<cameras><file>``."""
        node = self._find(self.input, "cameras")
        cams, files = node.findall("camera"), node.findall("file")
        if cams and files:
            raise FormatError(self.name, None, "<cameras> holds both <camera> and <file>")
        for file in files:
            name = self.delivery.require(self.path(file), "DBAT")
            try:
                root = ET.fromstring(self.delivery.data(name))
            except ET.ParseError as exc:
                raise FormatError(name, exc.position[0], f"not valid XML: {exc}") from None
            if root.get(CAMERA_MARK) is None:
                raise FormatError(name, None, f"not a DBAT camera file (no {CAMERA_MARK})")
            cams += root.findall("cameras/camera")
        return cams

    def camera_files(self) -> list[str]:
        return [self.delivery.require(self.path(f), "DBAT")
                for f in self._find(self.input, "cameras").findall("file")]

    def camera(self) -> Camera:
        cams = self._camera_nodes()
        if len(cams) != 1:
            raise FormatError(self.name, None, f"{len(cams)} cameras; atqc reads DBAT scripts "
                              "with one camera")
        cam = cams[0]
        if (cam.findtext("unit") or "").strip() != "mm":
            raise FormatError(self.name, None, "camera unit must be mm")
        pixels = self._numbers(cam, "image", 2)
        if self._numbers(cam, "skew", 1, 0.0) != [0.0] or self._numbers(
                cam, "aspect", 1, 1.0) != [1.0]:
            raise FormatError(self.name, None, "camera skew / aspect other than 0 / 1 cannot "
                              "be represented")
        sensor_text = (cam.findtext("sensor") or "").split(",")
        if len(sensor_text) == 2 and sensor_text[0].strip() == "auto":
            # parsedbatxmlcamstruct.m: width = aspect * height * image width / image height
            h = self._numbers(cam, "sensor", 1, text=sensor_text[1])[0]
            w = h * pixels[0] / pixels[1]
        else:
            w, h = self._numbers(cam, "sensor", 2)
        pp, c = self._numbers(cam, "pp", 2), self._numbers(cam, "cc", 1)[0]
        k = self._numbers(cam, "K", None, 0.0)
        p = self._numbers(cam, "P", None, 0.0)
        if len(k) > 3 or len(p) > 2:
            raise FormatError(self.name, None, f"camera K {k} / P {p}: atqc's brown model has "
                              "K1..K3 and P1, P2")
        model = cam.findtext("model")
        distortion: dict[str, float] = {}
        if any(k) or any(p):
            if model is None or model.strip() != str(BROWN_MODEL):
                raise FormatError(self.name, None, f"camera lens model {model!r} with non-zero "
                                  f"K/P: atqc maps DBAT's backward model {BROWN_MODEL} only")
            k, p = [*k, 0.0, 0.0, 0.0][:3], [*p, 0.0, 0.0][:2]
            distortion = {"k1": k[0], "k2": k[1], "k3": k[2], "p1": p[0], "p2": p[1]}
        spec = CameraSpec(name=(cam.findtext("name") or "camera").strip(),
                          principal_distance=c, principal_point=(pp[0] - w / 2, h / 2 - pp[1]),
                          format=(w, h), pixel_size=w / pixels[0],
                          pixels=(int(pixels[0]), int(pixels[1])),
                          distortion_model="brown" if distortion else "none",
                          distortion=distortion)
        return Camera(spec, (w, h), w / pixels[0])

    def _numbers(self, node: ET.Element, tag: str, n: int | None,
                 default: float | None = None, text: str | None = None) -> list[float]:
        """``n`` comma-separated numbers of ``<tag>`` (``None``: any count)."""
        if text is None:
            text = node.findtext(tag)
        if text is None and default is not None:
            return [default] * (n or 0)
        try:
            values = [float(v) for v in (text or "").split(",")]
        except ValueError:
            values = []
        if (n is None and not values) or (n is not None and len(values) != n):
            raise FormatError(self.name, None, f"camera <{tag}> must hold {n} numbers")
        return values


def _filter(script: _Script, node: ET.Element) -> tuple[set[str], str] | None:
    f = node.find("filter")
    if f is None:
        return None
    action = (f.text or "").strip()
    if action not in ("keep", "remove"):
        raise FormatError(script.name, None, f"filter action {action!r} (keep or remove)")
    return {v.strip() for v in f.get("id", "").split(",") if v.strip()}, action


def _points(script: _Script, tag: str, kind: str
            ) -> list[tuple[Record, dict[str, str], str]]:
    node = script.input.find(tag)
    if node is None:
        return []
    selected = _filter(script, node)
    out = []
    for file in node.findall("file"):
        columns = script.columns(file, POINT_COLUMNS, {"id", "x", "y", "z"})
        for r, row in _csv(script.delivery, script.path(file), columns):
            if selected is None or (row["id"] in selected[0]) == (selected[1] == "keep"):
                out.append((r, row, kind))
    return out


def read_dbat(delivery: Delivery, options: ImportOptions) -> BlockFile:
    """Read and check a DBAT delivery (its one script) into the exchange model."""
    found = scripts(delivery)
    if len(found) != 1:
        raise FormatError(str(delivery.path), None, f"{len(found)} DBAT scripts; expected one")
    script = _Script(delivery, found[0])
    camera = script.camera()
    origins = Origins(found[0])
    photos = _photos(script, camera, origins)
    image = _image(script, camera, origins)
    control = _control(script, origins)
    groups = _groups(image, control, options)
    frame = options.frame(NAME)
    meta = BlockMeta(
        name=options.name or delivery.path.stem, photo_scale=options.scale(NAME),
        description=f"delivered as a DBAT script ({found[0]})",
        horizontal_epsg=frame.horizontal_epsg, vertical_epsg=frame.vertical_epsg,
        height_type=frame.height_type, local=frame.local, angle_unit="rad", image_unit="px",
        image_origin="corner", image_y_axis="down", files=dict(DEFAULT_FILES))
    used = [found[0], *_used_files(script)]
    block = BlockFile(meta, (camera.spec,), groups, (), photos, (), image, control,
                      report=_report(script, control), source_hash=delivery.hash(used))
    check_block(block, origins)
    return block


def _used_files(script: _Script) -> list[str]:
    """The delivery files the script's input names (the result file is not part of it)."""
    files = [f for tag in ("ctrl_pts", "check_pts", "images", "image_pts", "prior_eo")
             for f in script.input.findall(f"{tag}/file")]
    return sorted({*(script.delivery.require(script.path(f), "DBAT") for f in files),
                   *script.camera_files()})


def _prior_eo(script: _Script) -> dict[str, tuple[float | None, ...]]:
    """``<prior_eo>``: approximate X0, Y0, Z0, omega, phi, kappa (rad) by photo id."""
    out: dict[str, tuple[float | None, ...]] = {}
    for file in script.input.findall("prior_eo/file"):
        columns = script.columns(file, EO_COLUMNS, {"id"})
        units = file.get("units")
        has_angles = bool({"omega", "phi", "kappa"} & set(columns))
        if has_angles and units not in ANGLE_UNITS:
            raise FormatError(script.name, None, f"<prior_eo> units {units!r}: one of "
                              f"{', '.join(ANGLE_UNITS)} (DBAT refuses angles without units)")
        scale = ANGLE_UNITS.get(units or "radian", 1.0)
        for r, row in _csv(script.delivery, script.path(file), columns):
            if row["id"] in out:
                r.fail(f"photo {row['id']!r} has a prior EO already")
            out[row["id"]] = tuple(
                None if c not in row else r.number(columns.index(c), c)
                * (scale if c in ("omega", "phi", "kappa") else 1.0)
                for c in ("x", "y", "z", "omega", "phi", "kappa"))
    return out


def _photos(script: _Script, camera: Camera, origins: Origins) -> tuple[PhotoRow, ...]:
    files = script.input.findall("images/file")
    if not files:
        raise FormatError(script.name, None, "no <images><file> in the DBAT script")
    rows: list[PhotoRow] = []
    prior = _prior_eo(script)
    for file in files:
        columns = script.columns(file, {"id", "path"}, {"id"})
        for r, row in _csv(script.delivery, script.path(file), columns):
            origins.add("photos", len(rows), r.file, r.line)
            eo = prior.pop(row["id"], (None,) * 6)
            rows.append(PhotoRow(row["id"], camera.spec.name, None, None, None, *eo))
    if prior:
        raise FormatError(script.name, None, f"<prior_eo> names photos that are not images "
                          f"of the script: {sorted(prior)[:5]}")
    return tuple(rows)


def _image(script: _Script, camera: Camera, origins: Origins) -> tuple[ImageRow, ...]:
    rows: list[ImageRow] = []
    for file in script.input.findall("image_pts/file"):
        columns = script.columns(file, MEASUREMENT_COLUMNS, MEASUREMENT_COLUMNS)
        sxy = file.get("sxy")
        try:
            sigma = float(sxy) * camera.pixel_size * 1000 if sxy is not None else None
        except ValueError:
            raise FormatError(script.name, None, f"sxy {sxy!r} is not a number") from None
        for r, row in _csv(script.delivery, script.path(file), columns):
            x, y = r.number(columns.index("x"), "x"), r.number(columns.index("y"), "y")
            origins.add("image_points", len(rows), r.file, r.line)
            rows.append(ImageRow(row["im"], row["id"], x, y, *camera.to_mm(x, y), sigma,
                                 "image"))
    return tuple(rows)


def _control(script: _Script, origins: Origins) -> tuple[ControlRow, ...]:
    rows: list[ControlRow] = []
    points = [*_points(script, "ctrl_pts", "control"), *_points(script, "check_pts", "check")]
    for r, row, kind in points:
        columns = list(row)
        xyz = [r.number(columns.index(c), c.upper()) for c in "xyz"]
        sig = [r.number(columns.index(c), c) if c in row else None for c in ("sx", "sy", "sz")]
        origins.add("control", len(rows), r.file, r.line)
        rows.append(ControlRow(row["id"], kind, xyz[0], xyz[1], xyz[2], "full", sig[0], sig[1],
                               sig[2], "control"))
    return tuple(rows)


def _groups(image: tuple[ImageRow, ...], control: tuple[ControlRow, ...],
            options: ImportOptions) -> tuple[GroupSpec, ...]:
    """The image and control groups: sigmas from ``--sigma`` or else the delivered ones."""
    groups = []
    own = [r.sigma for r in image if r.sigma is not None]
    if "image" in options.sigmas or len(own) < len(image):
        groups.append(options.group("image", NAME))
    else:
        groups.append(GroupSpec("image", "image", sigma=statistics.median(own)))
    if control:
        h = [s for c in control for s in (c.sigma_x, c.sigma_y) if s is not None]
        v = [c.sigma_z for c in control if c.sigma_z is not None]
        if "control" in options.sigmas or len(v) < len(control):
            groups.append(options.group("control", NAME))
        else:
            groups.append(GroupSpec("control", "control", sigma_horizontal=statistics.median(h),
                                    sigma_vertical=statistics.median(v)))
    return tuple(groups)


def _report(script: _Script, control: tuple[ControlRow, ...]) -> ContractorReportSpec | None:
    node = script.root.find("output/files/report/file")
    if node is None:
        return None
    name = script.delivery.find(script.path(node))
    if name is None:
        return None
    data = script.delivery.data(name)
    text = decode(name, data)
    sigma0 = re.search(r"^\s*Sigma0:\s*([0-9.eE+-]+)\s*$", text, re.M)
    version = re.search(r"^\s*DBAT version:\s*(\S+)", text, re.M)
    photos, points = read_result(name, data, _image_names(script), {c.point for c in control})
    return ContractorReportSpec(sigma0=float(sigma0.group(1)) if sigma0 else None,
                                software=f"DBAT {version.group(1)}" if version else NAME,
                                photos=photos, points=points)


def _image_names(script: _Script) -> dict[str, str]:
    """Photo id by the names the result file may give an image: its id, its file name."""
    out: dict[str, str] = {}
    for file in script.input.findall("images/file"):
        columns = script.columns(file, {"id", "path"}, {"id"})
        for _, row in _csv(script.delivery, script.path(file), columns):
            out[row["id"]] = row["id"]
            if row.get("path"):
                out.setdefault(PurePosixPath(row["path"].replace("\\", "/")).name, row["id"])
    return out
