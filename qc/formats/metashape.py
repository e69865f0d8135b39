"""Agisoft Metashape deliveries: the cameras XML plus the tie points of its COLMAP export.

The cameras XML (``qc.formats.metashape_xml``) gives the sensors and their calibration,
the cameras' poses and GNSS references, the markers (control and check points) and their
projections, the chunk's CRS and transform. It holds no tie point projections, so a
Metashape delivery also holds the COLMAP text files Metashape writes (``cameras.txt``,
``images.txt``, ``points3D.txt``): their image points are carried through the COLMAP
camera's ray into the sensor's own (measured) image coordinates. The sensor becomes an
exact ``metashape`` camera; the poses are the approximate EO and the contractor's reported
EO. Layout, units and conventions, and what could not be confirmed: ``docs/formats.md``.
"""

from __future__ import annotations

import statistics
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from pyproj import CRS, Transformer
from pyproj.exceptions import CRSError

from qc.errors import FormatError
from qc.exchange.model import (
    DEFAULT_FILES,
    BlockFile,
    BlockMeta,
    CameraSpec,
    ContractorReportSpec,
    ControlRow,
    GnssRow,
    GroupSpec,
    ImageRow,
    PhotoRow,
    ProfileSpec,
    ReportedPhotoRow,
)
from qc.formats import colmap
from qc.formats.check import Origins, check_block
from qc.formats.metashape_sensor import Sensor, read_sensors
from qc.formats.metashape_xml import Node, Transform, parse, settings, transform
from qc.formats.options import Frame, ImportOptions, MissingOptionError, OptionError, parse_crs
from qc.formats.records import Record
from qc.formats.source import Delivery
from solver.adjustment.distortion import ideal_coordinates, measured_coordinates
from solver.geometry import angles_from_matrix

NAME = "Metashape"
FLIP = np.diag([1.0, -1.0, -1.0])  # camera axes (y down, z forward) -> image space (y up)
TIE_FILES = (colmap.CAMERAS, colmap.IMAGES, colmap.POINTS)
ToCrs = Callable[[np.ndarray], np.ndarray]


def find_cameras_xml(delivery: Delivery) -> list[str]:
    """The top-level XML files that are Metashape cameras XML."""
    out = []
    for name in delivery.top_level(".xml"):
        head = delivery.data(name)[:65536]
        if b"<chunk" in head and b"<sensors" in head and b"dbat_script_version" not in head:
            out.append(name)
    return out


@dataclass
class Camera:
    """One ``<camera>`` of the chunk."""

    node: Node
    label: str
    sensor: Sensor
    pose: np.ndarray | None  # camera -> world (4 x 4), scale removed
    reference: tuple[float, float, float, float | None, float | None, float | None] | None


@dataclass
class Marker:
    node: Node
    label: str
    reference: Node | None
    projections: list[tuple[Camera, float, float, Node]] = field(default_factory=list)


def read_metashape(delivery: Delivery, options: ImportOptions) -> BlockFile:
    """Read and check a Metashape delivery (cameras XML + COLMAP tie points)."""
    found = find_cameras_xml(delivery)
    if len(found) != 1:
        raise FormatError(str(delivery.path), None, f"{len(found)} Metashape cameras XML files "
                          f"at the top level ({', '.join(found)}); one is read")
    name = found[0]
    doc = parse(name, delivery.data(name))
    chunks = doc.all("chunk")
    if len(chunks) != 1:
        raise FormatError(name, doc.line, f"{len(chunks)} <chunk> elements: export one chunk")
    ties = [delivery.find(n) for n in TIE_FILES]
    if not all(ties):
        raise FormatError(str(delivery.path / colmap.IMAGES), None, "missing: a Metashape "
                          "cameras XML holds no tie point projections; export the COLMAP text "
                          "files (cameras.txt, images.txt, points3D.txt) beside it")
    return _Builder(delivery, options, name, chunks[0]).block([name, *ties])  # type: ignore[list-item]


class _Builder:
    def __init__(self, delivery: Delivery, options: ImportOptions, file: str,
                 chunk: Node) -> None:
        self.delivery, self.options, self.file, self.chunk = delivery, options, file, chunk
        self.origins = Origins(file)
        self.settings = settings(chunk)
        self.frame, self.to_crs = _frame(chunk, options)
        self.sensors = read_sensors(chunk, options.pixel_size)
        self.cameras = self._cameras()
        self.markers = self._markers()

    def block(self, used: list[str]) -> BlockFile:
        ties = self._ties()
        image = self._image(ties)
        measured = {r.photo for r in image}
        cameras = [c for c in self.cameras.values() if c.label in measured]
        gnss = self._gnss(cameras)
        control = self._control()
        photos, reported = self._photos(cameras, bool(gnss))
        f = self.frame
        meta = BlockMeta(
            name=self.options.name or self.delivery.path.stem,
            photo_scale=self.options.scale(NAME),
            description=f"delivered by Agisoft Metashape ({', '.join(used)})",
            horizontal_epsg=f.horizontal_epsg, vertical_epsg=f.vertical_epsg,
            height_type=f.height_type, local=f.local, angle_unit="rad", image_unit="px",
            image_origin="corner", image_y_axis="down", files=dict(DEFAULT_FILES))
        version = self.chunk.attrib.get("version") or ""
        block = BlockFile(
            meta=meta, cameras=tuple(s.spec for s in self._used_sensors(cameras)),
            groups=self._groups(image, control, gnss),
            profiles=(ProfileSpec("gnss", self.options.gnss_model),) if gnss else (),
            photos=photos, points=(), image_points=image, control=control, gnss=gnss,
            report=ContractorReportSpec(software=f"Agisoft Metashape {version}".strip(),
                                        photos=reported),
            source_hash=self.delivery.hash(used))
        check_block(block, self.origins)
        return block

    # -- cameras and markers of the XML ------------------------------------------------

    def _cameras(self) -> dict[str, Camera]:
        node = self.chunk.find("cameras")
        if node is None:
            self.chunk.fail("no <cameras>")
        components = {c.attrib.get("id", ""): transform(c.find("transform"))
                      for c in (self.chunk.find("components") or _EMPTY).all("component")}
        chunk_t = transform(self.chunk.find("transform"))
        out: dict[str, Camera] = {}
        labels: dict[str, int] = {}
        for c in node.iter("camera"):
            cam_id, label = c.attrib.get("id"), c.attrib.get("label")
            if cam_id is None or not label:
                c.fail("a camera needs an id and a label")
            if cam_id in out or label in labels:
                c.fail(f"camera {label!r} (id {cam_id}) appears twice")
            sensor = self.sensors.get(c.attrib.get("sensor_id", ""))
            if sensor is None:
                c.fail(f"camera {label!r}: unknown sensor_id {c.attrib.get('sensor_id')!r}")
            labels[label] = c.line
            component = components.get(c.attrib.get("component_id", ""), Transform())
            out[cam_id] = Camera(c, label, sensor, _pose(c, component, chunk_t),
                                 _reference(c))
        return out

    def _markers(self) -> dict[str, Marker]:
        out: dict[str, Marker] = {}
        labels: set[str] = set()
        for m in (self.chunk.find("markers") or _EMPTY).iter("marker"):
            marker_id, label = m.attrib.get("id"), m.attrib.get("label")
            if marker_id is None or not label:
                m.fail("a marker needs an id and a label")
            if marker_id in out or label in labels:
                m.fail(f"marker {label!r} (id {marker_id}) appears twice")
            labels.add(label)
            out[marker_id] = Marker(m, label, m.find("reference"))
            self._projections(out[marker_id], m)
        for frame in (self.chunk.find("frames") or _EMPTY).all("frame"):
            for m in (frame.find("markers") or _EMPTY).all("marker"):
                marker = out.get(m.attrib.get("marker_id", ""))
                if marker is None:
                    m.fail(f"unknown marker_id {m.attrib.get('marker_id')!r}")
                self._projections(marker, m)
        return out

    def _projections(self, marker: Marker, node: Node) -> None:
        for loc in node.all("location"):
            cam = self.cameras.get(loc.attrib.get("camera_id", ""))
            if cam is None:
                loc.fail(f"marker {marker.label!r}: unknown camera_id "
                         f"{loc.attrib.get('camera_id')!r}")
            if any(p[0] is cam for p in marker.projections):
                loc.fail(f"marker {marker.label!r} measured twice in camera {cam.label!r}")
            marker.projections.append((cam, loc.number("x"), loc.number("y"), loc))

    # -- rows ------------------------------------------------------------------------------

    def _ties(self) -> list[tuple[Camera, str, float, float, int]]:
        """The COLMAP export's image points, in the sensors' measured pixel coordinates."""
        names = [self.delivery.find(n) or n for n in TIE_FILES]
        cams = colmap.read_cameras(names[0], self.delivery.data(names[0]), 1.0)
        images = colmap.read_images(names[1], self.delivery.data(names[1]), cams)
        points = colmap.read_points(names[2], self.delivery.data(names[2]))
        by_label = {c.label: c for c in self.cameras.values()}
        markers = {m.label for m in self.markers.values()}
        out: list[tuple[Camera, str, float, float, int]] = []
        for head, _, measured in images:
            image = head.fields[9]
            cam = by_label.get(image) or by_label.get(image.rsplit(".", 1)[0])
            if cam is None:
                head.fail(f"image {image!r} is no camera label of {self.file}")
            xy = _through_ray(cams[head.fields[8]], cam.sensor, measured, head)
            for (u, v), (_, _, point) in zip(xy, measured, strict=True):
                if point not in points:
                    head.fail(f"image {image!r}: POINT3D_ID {point} is not in {colmap.POINTS}")
                if point in markers:
                    head.fail(f"tie point {point!r} has the label of a marker: export the "
                              "COLMAP files without markers (they come from the XML)")
                out.append((cam, point, float(u), float(v), head.line + 1))
        return out

    def _image(self, ties: list[tuple[Camera, str, float, float, int]]) -> tuple[ImageRow, ...]:
        rows: list[ImageRow] = []
        mark_px = self.settings.get("accuracy_projections")
        for m in self.markers.values():
            for cam, u, v, loc in m.projections:
                sigma = None if mark_px is None else mark_px * cam.sensor.pixel_size * 1000
                self.origins.add("image_points", len(rows), loc.file, loc.line)
                rows.append(_image_row(cam, m.label, u, v, sigma))
        lines = [t[4] for t in ties]
        if ties:
            self.origins.extend("image_points", len(rows), self.delivery.find(colmap.IMAGES)
                                or colmap.IMAGES, lines)  # type: ignore[arg-type]
        rows += [_image_row(cam, point, u, v, None) for cam, point, u, v, _ in ties]
        return tuple(rows)

    def _control(self) -> tuple[ControlRow, ...]:
        rows: list[ControlRow] = []
        for m in self.markers.values():
            r = m.reference
            if r is None or not {"x", "y", "z"} <= set(r.attrib):
                continue
            kind = "control" if r.flag("enabled", True) else "check"
            self.origins.add("control", len(rows), r.file, r.line)
            rows.append(ControlRow(m.label, kind, r.number("x"), r.number("y"), r.number("z"),
                                   "full", *_accuracies(r), "control"))
        return tuple(rows)

    def _gnss(self, cameras: list[Camera]) -> tuple[GnssRow, ...]:
        rows: list[GnssRow] = []
        for c in cameras:
            if c.reference is not None:
                ref = c.node.find("reference")
                self.origins.add("gnss", len(rows), c.node.file, (ref or c.node).line)
                rows.append(GnssRow(c.label, *c.reference, "gnss"))  # type: ignore[misc]
        return tuple(rows)

    def _photos(self, cameras: list[Camera], gnss: bool
                ) -> tuple[tuple[PhotoRow, ...], tuple[ReportedPhotoRow, ...]]:
        photos: list[PhotoRow] = []
        reported: list[ReportedPhotoRow] = []
        for c in cameras:
            eo = _eo(c.pose, self.to_crs) if c.pose is not None else None
            self.origins.add("photos", len(photos), c.node.file, c.node.line)
            photos.append(PhotoRow(c.label, c.sensor.spec.name, None,
                                   "gnss" if gnss and c.reference else None, None,
                                   *(eo or (None,) * 6)))
            if eo is not None:
                reported.append(ReportedPhotoRow(c.label, *eo))
        return tuple(photos), tuple(reported)

    def _used_sensors(self, cameras: list[Camera]) -> list[Sensor]:
        used = {c.sensor.sensor_id for c in cameras}
        return [s for s in self.sensors.values() if s.sensor_id in used]

    def _groups(self, image: tuple[ImageRow, ...], control: tuple[ControlRow, ...],
                gnss: tuple[GnssRow, ...]) -> tuple[GroupSpec, ...]:
        pixel_sizes = {s.pixel_size for s in self.sensors.values()}
        tie = self.settings.get("accuracy_tiepoints")  # px: one pixel size makes it um
        tie_um = (tie * pixel_sizes.pop() * 1000 if tie is not None and len(pixel_sizes) == 1
                  else None)
        out = [self._group("image", [], tie_um)]
        if control:
            out.append(self._group("control", [c.sigma_x for c in control],
                                   self.settings.get("accuracy_markers"),
                                   [c.sigma_z for c in control]))
        if gnss:
            out.append(self._group("gnss", [g.sigma_x for g in gnss],
                                   self.settings.get("accuracy_cameras")))
        return tuple(out)

    def _group(self, kind: str, rows: list[float | None], setting: float | None,
               vertical: list[float | None] | None = None) -> GroupSpec:
        """``--sigma``; else the median of the per-row accuracies (all given); else the
        chunk's accuracy setting."""
        if kind in self.options.sigmas:
            return self.options.group(kind, NAME)
        every = [*rows, *(vertical or [])]
        if every and all(s is not None for s in every):
            h = statistics.median(rows)  # type: ignore[type-var]
            v = statistics.median(vertical) if vertical else h  # type: ignore[type-var]
        elif setting is not None:
            h = v = setting
        else:
            return self.options.group(kind, NAME)
        if kind == "control":
            return GroupSpec(kind, kind, sigma_horizontal=h, sigma_vertical=v)
        return GroupSpec(kind, kind, sigma=h)


_EMPTY = Node("", "", {}, 0)


def _image_row(cam: Camera, point: str, u: float, v: float, sigma: float | None) -> ImageRow:
    s = cam.sensor
    w, h = s.spec.pixels  # type: ignore[misc]
    return ImageRow(cam.label, point, u, v, (u - w / 2) * s.pixel_size,
                    (h / 2 - v) * s.pixel_size, sigma, "image")


def _reference(c: Node) -> tuple[float, float, float, float | None, float | None,
                                 float | None] | None:
    """The camera's GNSS reference position (when enabled and complete)."""
    r = c.find("reference")
    if r is None or not r.flag("enabled", True) or not {"x", "y", "z"} <= set(r.attrib):
        return None
    return (r.number("x"), r.number("y"), r.number("z"), *_accuracies(r))


def _accuracies(r: Node) -> tuple[float | None, float | None, float | None]:
    """The X, Y, Z accuracies of a ``<reference>``: ``sx``, ``sy``, ``sz``, or the shared
    ``sxy`` (X and Y) and ``sxyz`` (all three) that Metashape writes when they are equal."""
    def first(*keys: str) -> float | None:
        return next((r.number(k) for k in keys if k in r.attrib), None)

    return first("sx", "sxy", "sxyz"), first("sy", "sxy", "sxyz"), first("sz", "sxyz")


def _similarity(t: Transform) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = t.scale * np.asarray(t.rotation).reshape(3, 3)
    m[:3, 3] = t.translation
    return m


def _pose(c: Node, component: Transform, chunk: Transform) -> np.ndarray | None:
    """Camera -> world (the chunk's CRS frame, or geocentric), rotation without scale."""
    node = c.find("transform")
    if node is None:
        return None  # not aligned
    m = np.asarray(node.numbers(16, "transform")).reshape(4, 4)
    rot = m[:3, :3]
    if not np.allclose(rot.T @ rot, np.eye(3), atol=1e-6) or np.linalg.det(rot) < 0:
        node.fail("the camera's rotation is not a rotation matrix")
    world = _similarity(chunk) @ _similarity(component) @ m
    scale = np.cbrt(np.linalg.det(world[:3, :3]))
    world[:3, :3] /= scale
    return world


def _eo(pose: np.ndarray, to_crs: ToCrs | None) -> list[float]:
    """X0, Y0, Z0, omega, phi, kappa [rad] in the block's CRS from a camera -> world pose."""
    centre, rot = pose[:3, 3], pose[:3, :3]
    if to_crs is not None:
        centre, local = _geocentric_to_crs(to_crs, centre)
        rot = local @ rot
    return [*map(float, centre), *map(float, angles_from_matrix(rot @ FLIP))]


def _geocentric_to_crs(f: ToCrs, xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The CRS coordinates of geocentric ``xyz`` and the rotation geocentric -> the CRS's
    local (easting, northing, height) axes there (its Jacobian, made orthonormal)."""
    step = 1.0
    jac = np.column_stack([(f(xyz + step * e) - f(xyz - step * e)) / (2 * step)
                           for e in np.eye(3)])
    u, _, vt = np.linalg.svd(jac)
    return f(xyz), u @ vt


def _frame(chunk: Node, options: ImportOptions) -> tuple[Frame, ToCrs | None]:
    """The block's CRS (the chunk's ``<reference>``, checked against ``--crs``) and the
    transformer geocentric -> CRS (``None`` for a local frame)."""
    node = chunk.find("reference")
    wkt = node.text.strip() if node is not None else ""
    if not wkt:
        return options.frame(NAME), None if options.frame(NAME).local else _no_wkt(chunk)
    if wkt.startswith("LOCAL_CS"):
        stated = Frame(local=True)
    else:
        try:
            crs = CRS.from_wkt(wkt) if not wkt.upper().startswith("EPSG:") else CRS(wkt)
        except CRSError as exc:
            node.fail(f"the CRS cannot be read: {exc}")  # type: ignore[union-attr]
        stated = _stated(node, crs)  # type: ignore[arg-type]
    if options.crs is not None and parse_crs(options.crs) != stated:
        raise OptionError(f"--crs {options.crs} differs from the chunk's CRS "
                          f"({_crs_text(stated)})")
    if stated.local:
        return stated, None
    return stated, _geocentric_to(CRS.from_epsg(stated.horizontal_epsg))  # type: ignore[arg-type]


def _geocentric_to(crs: CRS) -> ToCrs:
    """Geocentric coordinates on the CRS's own ellipsoid (Metashape's world of a
    georeferenced chunk) -> the CRS: geodetic, then projected (no datum change)."""
    e = crs.ellipsoid
    if e is None:
        raise OptionError(f"CRS {crs.name!r} has no ellipsoid")
    rf = e.inverse_flattening or 0.0
    shape = f"+a={e.semi_major_metre!r} " + (f"+rf={rf!r}" if rf else f"+b={e.semi_minor_metre!r}")
    geodetic = Transformer.from_pipeline(f"+proj=pipeline +step +inv +proj=cart {shape} "
                                         "+step +proj=unitconvert +xy_in=rad +xy_out=deg")
    projected = Transformer.from_crs(crs.geodetic_crs, crs, always_xy=True)

    def to_crs(xyz: np.ndarray) -> np.ndarray:
        lon, lat, h = geodetic.transform(*xyz)
        return np.array([*projected.transform(lon, lat), h], dtype=np.float64)

    return to_crs


def _no_wkt(chunk: Node) -> ToCrs:
    raise MissingOptionError("the chunk has no <reference> CRS and a georeferenced --crs "
                             "cannot be used without it (the chunk transform is geocentric): "
                             "give --crs local, or export the cameras with their CRS")


def _stated(node: Node, crs: CRS) -> Frame:
    if crs.is_compound or crs.is_geographic or not crs.is_projected:
        node.fail(f"CRS {crs.name!r}: atqc reads a Metashape chunk in a projected CRS "
                  "(ellipsoidal heights) or a local frame; a geographic or compound CRS is "
                  "not converted")
    code = crs.to_epsg()
    if code is None:
        node.fail(f"CRS {crs.name!r} has no EPSG code")
    return Frame(local=False, horizontal_epsg=code)


def _crs_text(f: Frame) -> str:
    return "local" if f.local else str(f.horizontal_epsg)


def _through_ray(cam: CameraSpec, sensor: Sensor, measured: colmap.Points2D,
                 head: Record) -> np.ndarray:
    """COLMAP pixels (corner, y down) of camera ``cam`` -> the same rays' measured pixels
    in Metashape's sensor (both cameras: x right, y down, z forward)."""
    if not measured:
        return np.empty((0, 2))
    spec = sensor.spec
    w, h = spec.pixels  # type: ignore[misc]
    if cam.pixels != (w, h):
        head.fail(f"COLMAP camera {cam.name!r} is {cam.pixels[0]} x {cam.pixels[1]} "  # type: ignore[index]
                  f"pixels, the sensor {w} x {h}")
    uv = np.array([(x, y) for x, y, _ in measured])
    centred = np.column_stack([uv[:, 0] - w / 2, h / 2 - uv[:, 1]])  # pixels, y up
    try:
        ideal = ideal_coordinates(cam.distortion_model, centred, cam.distortion,
                                  cam.principal_point, cam.principal_distance)
    except ValueError as exc:
        head.fail(f"image {head.fields[9]!r}: {exc}")
    ps = sensor.pixel_size
    c, pp = spec.principal_distance / ps, (spec.principal_point[0] / ps,
                                            spec.principal_point[1] / ps)
    ray = (ideal - np.asarray(cam.principal_point)) * (c / cam.principal_distance) + pp
    out = measured_coordinates(spec.distortion_model, ray, spec.distortion, pp, c)
    return np.column_stack([out[:, 0] + w / 2, h / 2 - out[:, 1]])
