"""Pix4D deliveries: a project's ``params`` folder, read into the exchange model.

The camera comes from ``*_pix4d_calibrated_internal_camera_parameters.cam`` in Pix4D's own
normalised lens model, kept exactly as the exchange format's ``pix4d`` distortion model
(``docs/camera-models.md``); the image measurements from ``*_tp_pix4d.txt`` (pixels) or
``*_tp_bingo.txt`` (mm); Pix4D's adjusted orientations (``*_calibrated_external_camera_
parameters.txt``) become the approximate exterior orientation and the contractor's reported
one, with the sigmas and GNSS input centres of ``..._error.txt``; GCPs from
``*_measured_gcps_position.txt``, labelled by ``*_measured_estimated_gcps_position.txt``
(a GCP written ``0 0 0`` has no coordinates and stays a tie point), Pix4D's estimated GCP
positions as reported points.
What the folder lacks (name, photo scale, CRS, image and GCP sigmas, the pixel size without
``*_calibrated_camera_parameters.txt``) comes from :class:`~qc.formats.options.ImportOptions`.
See ``docs/formats.md``.
"""

from __future__ import annotations

import statistics
from pathlib import PurePosixPath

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
    ReportedPointRow,
)
from qc.formats.check import Origins, check_block
from qc.formats.options import ImportOptions, MissingOptionError
from qc.formats.pix4d_files import (
    Gcp,
    Measured,
    Pix4dCamera,
    Table,
    read_camera_file,
    read_external,
    read_gcps,
    read_image_sizes,
    read_offset,
    read_points,
    read_positions,
    read_table,
    read_tie_points,
)
from qc.formats.records import Record
from qc.formats.source import Delivery

NAME = "Pix4D"
CAMERA = "_pix4d_calibrated_internal_camera_parameters.cam"
INPHO_CAMERA = "_calibrated_internal_camera_parameters.cam"
EXTERNAL = "_calibrated_external_camera_parameters.txt"
ERRORS = "_calibrated_external_camera_parameters_error.txt"
TP_PIX4D, TP_BINGO = "_tp_pix4d.txt", "_tp_bingo.txt"
GCPS = "_measured_gcps_position.txt"
ESTIMATED = "_estimated_gcps_position.txt"
MEASURED_ESTIMATED = "_measured_estimated_gcps_position.txt"
POSITIONS = "_calibrated_images_position.txt"
OFFSET = "_offset.xyz"
IMAGE_SIZES = "_calibrated_camera_parameters.txt"
SIGMA_COLUMNS = ("x_uncertainty", "y_uncertainty", "z_uncertainty", "omega_uncertainty",
                 "phi_uncertainty", "kappa_uncertainty")
"""The reported sigmas of Pix4D's adjusted EO in ``..._error.txt`` (m, degrees)."""
GNSS_COLUMNS = ("x_gps", "y_gps", "z_gps")
ACCURACY_COLUMNS = ("x_acc", "y_acc", "z_acc")
"""The accuracies [m] of the GNSS input centres in ``..._error.txt``."""
GCP_PREFIX = "GCP_"
"""How the tie-point files name a GCP: ``GCP_<label>`` (``_tp_bingo.txt``: ``GCP_GCP26``)."""
SENSOR_TOLERANCE = 1e-4
"""Largest difference [mm] between the sensor size of a ``_tp_bingo.txt`` image line (five
decimals) and the camera file's."""
POSITION_TOLERANCE = 1e-3
"""Largest difference [m] between a centre of the external file and of the images-position
file (both are Pix4D's adjusted centres)."""


def is_pix4d(delivery: Delivery) -> bool:
    return any(n.lower().endswith(INPHO_CAMERA) for n in delivery.names)


def find(delivery: Delivery, suffix: str, longer: tuple[str, ...] = ()) -> str | None:
    """The one delivered file whose name ends with ``suffix`` (not with one of ``longer``)."""
    found = [n for n in delivery.names if n.lower().endswith(suffix)
             and not any(n.lower().endswith(s) for s in longer)]
    if len(found) > 1:
        raise FormatError(str(delivery.path), None, f"several *{suffix} files: "
                          f"{', '.join(sorted(found))} (deliver one Pix4D project)")
    return found[0] if found else None


def read_pix4d(delivery: Delivery, options: ImportOptions) -> BlockFile:
    """Read and check a Pix4D ``params`` folder into the exchange model."""
    camera_file = find(delivery, CAMERA)
    if camera_file is None:
        raise FormatError(str(delivery.path / f"*{CAMERA}"), None, "missing: the Pix4D camera "
                          f"file (the *{INPHO_CAMERA} of the Inpho form is not read)")
    external_file = find(delivery, EXTERNAL)
    if external_file is None:
        raise FormatError(str(delivery.path / f"*{EXTERNAL}"), None,
                          "missing: the calibrated external camera parameters")
    tp_file = find(delivery, TP_PIX4D) or find(delivery, TP_BINGO)
    if tp_file is None:
        raise FormatError(str(delivery.path / f"*{TP_PIX4D}"), None,
                          f"missing: the tie points (*{TP_PIX4D} or *{TP_BINGO})")
    builder = _Builder(delivery, options, camera_file, external_file, tp_file)
    return builder.block()


class _Builder:
    """Joins the parsed files into exchange-model rows, remembering their origins."""

    def __init__(self, delivery: Delivery, options: ImportOptions, camera_file: str,
                 external_file: str, tp_file: str) -> None:
        self.delivery, self.options = delivery, options
        self.used = [camera_file, external_file, tp_file]
        self.origins = Origins(str(delivery.path))
        self.camera = self._camera(read_camera_file(camera_file, delivery.data(camera_file)))
        self.external = read_external(external_file, delivery.data(external_file))
        self.photo_of = _image_names([o.image for o in self.external])
        self.pixels = tp_file.lower().endswith(TP_PIX4D)
        self.measured = read_tie_points(tp_file, delivery.data(tp_file), not self.pixels)

    def _file(self, suffix: str, longer: tuple[str, ...] = ()) -> tuple[str, bytes] | None:
        name = find(self.delivery, suffix, longer)
        if name is None:
            return None
        self.used.append(name)
        return name, self.delivery.data(name)

    def block(self) -> BlockFile:
        errors = self._file(ERRORS)
        table = read_table(*errors) if errors else None
        photos = self._photos()
        gcps = self._gcps()
        image = self._image({g.label for g in gcps})
        control = self._control([g for g in gcps if g.xyz is not None],
                                {r.point for r in image})
        gnss = self._gnss(table) if table else ()
        if gnss:
            photos = tuple(p._replace(gnss_profile="gnss") for p in photos)
        self._check_positions()
        report = self._report(table, image)
        offset = self._file(OFFSET)
        notes = ["offset {:.3f} {:.3f} {:.3f}".format(*read_offset(*offset))] if offset else []
        notes += _uncoordinated_note(gcps, {r.point for r in image})
        profiles = (ProfileSpec("gnss", self.options.gnss_model),) if gnss else ()
        block = BlockFile(self._meta(notes), (self.camera,), self._groups(control, gnss),
                          profiles, photos, (), image, control, gnss, report=report,
                          source_hash=self.delivery.hash(self.used))
        check_block(block, self.origins)
        return block

    def _meta(self, notes: list[str]) -> BlockMeta:
        frame = self.options.frame(NAME)
        return BlockMeta(
            name=self.options.name or self.delivery.path.stem,
            photo_scale=self.options.scale(NAME),
            description="; ".join([f"delivered as a Pix4D params folder "
                                   f"({', '.join(self.used)})", *notes]),
            horizontal_epsg=frame.horizontal_epsg, vertical_epsg=frame.vertical_epsg,
            height_type=frame.height_type, local=frame.local, angle_unit="deg",
            image_unit="px" if self.pixels else "mm",
            image_origin="corner" if self.pixels else "centre",
            image_y_axis="down" if self.pixels else "up", files=dict(DEFAULT_FILES))

    def _groups(self, control: tuple[ControlRow, ...], gnss: tuple[GnssRow, ...]
                ) -> tuple[GroupSpec, ...]:
        groups = [self.options.group("image", NAME)]
        if control:
            groups.append(self.options.group("control", NAME))
        if gnss:
            groups.append(self._gnss_group([g.sigma_x for g in gnss]))
        return tuple(groups)

    def _camera(self, cam: Pix4dCamera) -> CameraSpec:
        assert cam.sensor_mm is not None
        width, height = self._image_size(cam)
        pixel = cam.sensor_mm[0] / width
        w, h = width * pixel, height * pixel
        self.origins.add("cameras", 0, cam.header.file, cam.header.line)
        return CameraSpec(
            name="pix4d", principal_distance=cam.value("F"),
            principal_point=(cam.value("Px") - w / 2, h / 2 - cam.value("Py")),
            format=(w, h), pixel_size=pixel, pixels=(width, height),
            distortion_model="pix4d",
            distortion={"r1": cam.value("K1"), "r2": cam.value("K2"), "r3": cam.value("K3"),
                        "t1": cam.value("T1"), "t2": cam.value("T2")})

    def _image_size(self, cam: Pix4dCamera) -> tuple[int, int]:
        """Image width and height [pixels]: the calibrated camera parameters' (one size
        for every image), else the sensor size over ``--pixel-size``."""
        assert cam.sensor_mm is not None
        found = self._file(IMAGE_SIZES)
        if found is None:
            size = self.options.pixel_size
            if size is None:
                raise MissingOptionError(
                    f"a Pix4D delivery without *{IMAGE_SIZES} does not say the image size in "
                    "pixels: give --pixel-size MM (or deliver that file)")
            return round(cam.sensor_mm[0] / size), round(cam.sensor_mm[1] / size)
        sizes = read_image_sizes(*found)
        if len(sizes) != 1:
            where = list(sizes.values())[1] if sizes else None
            message = "images of different sizes: atqc reads one-camera Pix4D projects" \
                if sizes else "no 'fileName imageWidth imageHeight' line"
            raise FormatError(found[0], where.line if where else None, message)
        (width, height), r = next(iter(sizes.items()))
        w_mm, h_mm = cam.sensor_mm
        if abs(h_mm / height - w_mm / width) > 1e-6 * w_mm / width:
            r.fail(f"image {width} x {height} pixels and sensor {w_mm} x {h_mm} mm "
                   f"({cam.header.file}) give pixels that are not square")
        return width, height

    def _photos(self) -> tuple[PhotoRow, ...]:
        rows = []
        for i, o in enumerate(self.external):
            self.origins.add("photos", i, o.record.file, o.record.line)
            rows.append(PhotoRow(o.image, self.camera.name, None, None, None, *o.eo))
        return tuple(rows)

    def _photo(self, name: str, r: Record, what: str) -> str:
        photo = self.photo_of.get(name)
        if photo is None:
            r.fail(f"{what} {name!r} is not in the calibrated external camera parameters")
        return photo

    def _gcps(self) -> list[Gcp]:
        """The GCPs: labelled by ``_measured_estimated_gcps_position.txt``, the coordinates of
        ``_measured_gcps_position.txt`` (its lines in the same order); none without the
        former (the measured file alone does not name its points)."""
        both = self._file(MEASURED_ESTIMATED)
        measured = self._file(GCPS)
        if both is None:
            if measured is not None:
                raise FormatError(measured[0], None, "the GCPs have no labels: they are in "
                                  f"*{MEASURED_ESTIMATED}, which is missing")
            return []
        return read_gcps(both, measured)

    def _image(self, gcps: set[str]) -> tuple[ImageRow, ...]:
        rows: list[ImageRow] = []
        cam = self.camera
        ps = cam.pixel_size or 1.0
        w, h = cam.format
        for m in self.measured:
            photo = self._photo(m.image, m.record, "image")
            self._check_sensor(m)
            points = [(_point_label(p, gcps), x, y, line) for p, x, y, line in m.points]
            seen: set[str] = set()
            for point, _, _, line in points:
                if point in seen:
                    raise FormatError(m.record.file, line, f"point {point!r} measured twice "
                                      f"in image {m.image!r}")
                seen.add(point)
            self.origins.extend("image_points", len(rows), m.record.file,
                                [p[3] for p in points])
            if self.pixels:
                rows += [ImageRow(photo, point, x, y, x * ps - w / 2, h / 2 - y * ps, None,
                                  "image") for point, x, y, _ in points]
            else:
                rows += [ImageRow(photo, point, x, y, x, y, None, "image")
                         for point, x, y, _ in points]
        if not rows:
            raise FormatError(self.measured[0].record.file, None, "no image measurements")
        return tuple(rows)

    def _check_sensor(self, m: Measured) -> None:
        """A ``_tp_bingo.txt`` image line's sensor size must be the camera's."""
        if m.sensor is None:
            return
        w, h = self.camera.format
        if max(abs(m.sensor[0] - w), abs(m.sensor[1] - h)) > SENSOR_TOLERANCE:
            m.record.fail(f"image {m.image!r}: sensor {m.sensor[0]} x {m.sensor[1]} mm, the "
                          f"camera's is {w:.5f} x {h:.5f} mm (atqc reads one-camera Pix4D "
                          "projects)")

    def _control(self, gcps: list[Gcp], measured: set[str]) -> tuple[ControlRow, ...]:
        """The GCPs with coordinates, each measured in an image; their sigmas are
        ``--sigma control=H,V`` (the params folder has no GCP accuracies)."""
        rows = []
        for i, g in enumerate(gcps):
            if g.label not in measured:
                g.record.fail(f"GCP {g.label!r} is measured in no image of the tie points")
            assert g.xyz is not None
            self.origins.add("control", i, g.record.file, g.record.line)
            rows.append(ControlRow(g.label, "control", *g.xyz, "full", None, None, None,
                                   "control"))
        return tuple(rows)

    def _gnss(self, table: Table) -> tuple[GnssRow, ...]:
        _require(table, ("imagename",))
        if not set(GNSS_COLUMNS) <= {c.lower() for c in table.columns}:
            return ()
        _require(table, ACCURACY_COLUMNS)
        rows = []
        for i, (r, v) in enumerate(table.rows):
            photo = self._photo(v["imagename"], r, "image")
            x, y, z = (_required(r, v, c) for c in GNSS_COLUMNS)
            sx, sy, sz = (_positive(r, v, c) for c in ACCURACY_COLUMNS)
            self.origins.add("gnss", i, r.file, r.line)
            rows.append(GnssRow(photo, x, y, z, sx, sy, sz, "gnss"))
        return tuple(rows)

    def _gnss_group(self, accuracies: list[float | None]) -> GroupSpec:
        """The GNSS group's sigma from ``--sigma gnss=S``, else the median of the delivered
        ``X_acc`` (every row must have one; the rows keep their own X, Y, Z accuracies)."""
        given = [s for s in accuracies if s is not None]
        if "gnss" in self.options.sigmas or not given or len(given) < len(accuracies):
            return self.options.group("gnss", NAME)
        return GroupSpec("gnss", "gnss", sigma=statistics.median(given))

    def _check_positions(self) -> None:
        found = self._file(POSITIONS)
        if found is None:
            return
        eo = {o.image: o.eo for o in self.external}
        for image, (xyz, r) in read_positions(*found).items():
            self._photo(image, r, "image")
            d = max(abs(a - b) for a, b in zip(xyz, eo[self.photo_of[image]], strict=False))
            if d > POSITION_TOLERANCE:
                r.fail(f"image {image!r}: the centre differs by {d:.3f} m from the calibrated "
                       "external camera parameters' (both are Pix4D's adjusted centres)")

    def _report(self, table: Table | None, image: tuple[ImageRow, ...]
                ) -> ContractorReportSpec:
        sigmas: dict[str, tuple[float | None, ...]] = {}
        if table is not None and set(SIGMA_COLUMNS) & {c.lower() for c in table.columns}:
            for r, v in table.rows:
                photo = self._photo(v["imagename"], r, "image")
                sigmas[photo] = tuple(_positive(r, v, c) for c in SIGMA_COLUMNS)
        photos = tuple(ReportedPhotoRow(o.image, *o.eo, *sigmas.get(o.image, (None,) * 6))
                       for o in self.external)
        estimated = self._file(ESTIMATED, (MEASURED_ESTIMATED,))
        points = []
        if estimated:
            known = {r.point for r in image}
            for p in read_points(*estimated):
                if p.label not in known:
                    p.record.fail(f"GCP {p.label!r} is measured in no image of the tie points")
                points.append(ReportedPointRow(p.label, *p.xyz))
        return ContractorReportSpec(software=NAME, photos=photos, points=tuple(points))


def _image_names(images: list[str]) -> dict[str, str]:
    """Photo by name as the tie-point and other files may write it: the external file's
    image name, or that name without its extension (when no two images share it)."""
    by_name = {n: n for n in images}
    stems: dict[str, list[str]] = {}
    for n in images:
        stems.setdefault(PurePosixPath(n).stem, []).append(n)
    for stem, names in stems.items():
        if len(names) == 1 and stem not in by_name:
            by_name[stem] = names[0]
    return by_name


def _point_label(point: str, gcps: set[str]) -> str:
    """A tie-point file's point id as the block names it: ``GCP_<label>`` is the GCP
    ``<label>``; any other id (a tie point's number, or a GCP's bare label) is kept."""
    label = point.removeprefix(GCP_PREFIX)
    return label if label != point and label in gcps else point


def _uncoordinated_note(gcps: list[Gcp], measured: set[str]) -> list[str]:
    """The block description's note on the GCPs without coordinates (``0 0 0``): not
    control points; tie points where measured in images."""
    none = [g.label for g in gcps if g.xyz is None]
    if not none:
        return []
    tie = [n for n in none if n in measured]
    return [f"GCP(s) without measured coordinates (0 0 0 in *{GCPS}), not control points: "
            f"{', '.join(none)}, of which tie points (measured in images): "
            f"{', '.join(tie) or 'none'}"]


def _require(table: Table, columns: tuple[str, ...]) -> None:
    have = {c.lower() for c in table.columns}
    missing = [c for c in columns if c not in have]
    if missing:
        raise FormatError(table.file, 1, f"missing column(s): {', '.join(missing)} (the "
                          f"header has {', '.join(table.columns)})")


def _number(r: Record, v: dict[str, str], column: str) -> float | None:
    text = v.get(column)
    if text is None or text == "":
        return None
    return Record(r.file, r.line, (text,)).number(0, column)


def _required(r: Record, v: dict[str, str], column: str) -> float:
    value = _number(r, v, column)
    if value is None:
        r.fail(f"'{column}' is empty")
    return value


def _positive(r: Record, v: dict[str, str], column: str) -> float | None:
    value = _number(r, v, column)
    if value is not None and not value > 0:
        r.fail(f"'{column}' must be > 0, got {value}")
    return value
