"""The checks every delivery format shares, on the exchange model it was read into.

A reader records where each row came from (:class:`Origins`), so a refusal found here still
names the delivered file and line. The exchange format's own reader makes the same checks on
its CSV files; these make them on the rows, whatever the format was.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Iterable

import numpy as np

from qc.errors import FormatError
from qc.exchange.metadata import GROUP_KINDS, MAX_PIXELS, PROFILE_MODELS
from qc.exchange.model import DISTORTION_KEYS, BlockFile
from qc.exchange.tables import CONTROL, MAX_HEIGHT, MAX_PLANAR, check_name, physical


class Origins:
    """Where each row of a :class:`BlockFile` was read: (table, index) -> (file, line)."""

    def __init__(self, default: str) -> None:
        self.default = default
        self._spans: dict[str, list[tuple[int, str]]] = {}
        self._lines: dict[str, list[int | None]] = {}

    def add(self, table: str, index: int, file: str, line: int | None) -> None:
        """Row ``index`` of ``table`` (rows are added in order) is ``file:line``."""
        self.extend(table, index, file, [line])

    def extend(self, table: str, start: int, file: str, lines: list[int | None]) -> None:
        """Rows ``start``, ``start + 1``, ... of ``table`` are the ``lines`` of ``file``."""
        held = self._lines.setdefault(table, [])
        if start != len(held):
            raise ValueError(f"origins of {table} are added in row order")
        spans = self._spans.setdefault(table, [])
        if not spans or spans[-1][1] != file:
            spans.append((start, file))
        held.extend(lines)

    def fail(self, table: str, index: int, message: str) -> FormatError:
        lines = self._lines.get(table, [])
        if index >= len(lines):
            return FormatError(self.default, None, message)
        spans = self._spans[table]
        k = bisect.bisect_right(spans, index, key=lambda span: span[0]) - 1
        return FormatError(spans[k][1], lines[index], message)


def check_block(block: BlockFile, origins: Origins) -> None:
    """Refuse a block whose rows do not hold together (raises :class:`FormatError`)."""
    groups = _check_metadata(block, origins)
    photos = _check_photos(block, origins)
    _check_image(block, origins, photos, groups)
    _check_control(block, origins, groups)
    for table in ("gnss", "imu"):
        _check_per_photo(block, origins, table, photos, groups)
    _unique(origins, "points", [p.point for p in block.points], "point")
    _check_bounds(block, origins)


def _check_bounds(block: BlockFile, origins: Origins) -> None:
    """Ground coordinates within physical bounds (|X|, |Y| <= 1e8 m, |Z| <= 1e5 m)."""
    tables: dict[str, list[tuple[float | None, ...]]] = {
              "photos": [(p.x0, p.y0, p.z0) for p in block.photos],
              "points": [(p.x, p.y, p.z) for p in block.points],
              "control": [(c.x, c.y, c.z) for c in block.control],
              "gnss": [(g.x, g.y, g.z) for g in block.gnss]}
    if block.report is not None:
        tables["report_photos"] = [(p.x0, p.y0, p.z0) for p in block.report.photos]
        tables["report_points"] = [(p.x, p.y, p.z) for p in block.report.points]
    for table, xyz in tables.items():
        for i, row in enumerate(xyz):
            for value, bound, what in zip(row, (MAX_PLANAR, MAX_PLANAR, MAX_HEIGHT),
                                          ("X, Y", "X, Y", "heights"), strict=True):
                if value is None:
                    continue
                try:
                    physical(value, bound, what)
                except ValueError as exc:
                    raise origins.fail(table, i, str(exc)) from None


def _check_metadata(block: BlockFile, origins: Origins) -> dict[str, str]:
    if not block.meta.name.strip():
        raise origins.fail("meta", 0, "the block has no name (give --name)")
    if block.meta.photo_scale is not None and not block.meta.photo_scale > 0:
        raise origins.fail("meta", 0, "the photo scale must be > 0")
    _unique(origins, "cameras", [c.name for c in block.cameras], "camera")
    for i, c in enumerate(block.cameras):
        if not (c.principal_distance > 0 and min(c.format) > 0):
            raise origins.fail("cameras", i, f"camera {c.name!r}: principal distance and "
                               "format must be > 0")
        if c.pixels is not None and not all(1 <= int(n) <= MAX_PIXELS for n in c.pixels):
            raise origins.fail("cameras", i, f"camera {c.name!r}: image size {c.pixels} px "
                               f"(each side from 1 to {MAX_PIXELS})")
        if c.distortion_model not in DISTORTION_KEYS or set(c.distortion) - set(
                DISTORTION_KEYS[c.distortion_model]):
            raise origins.fail("cameras", i, f"camera {c.name!r}: distortion model "
                               f"{c.distortion_model!r} {sorted(c.distortion)} is not one "
                               "atqc can represent")
    _unique(origins, "groups", [g.name for g in block.groups], "group")
    for i, g in enumerate(block.groups):
        sigmas = (g.sigma_horizontal, g.sigma_vertical) if g.kind == "control" else (g.sigma,)
        if g.kind not in GROUP_KINDS or not all(_positive(s) for s in sigmas):
            raise origins.fail("groups", i, f"group {g.name!r}: kind {g.kind!r} with sigma "
                               f"{sigmas} (a kind of {', '.join(GROUP_KINDS)}, sigmas > 0)")
    for i, p in enumerate(block.profiles):
        if p.model not in PROFILE_MODELS:
            raise origins.fail("profiles", i, f"GNSS profile model {p.model!r}")
    return {g.name: g.kind for g in block.groups}


def _positive(value: float | None) -> bool:
    return value is not None and math.isfinite(value) and value > 0


def _unique(origins: Origins, table: str, names: Iterable[str], what: str) -> None:
    seen: set[str] = set()
    for i, name in enumerate(names):
        if not name or name != name.strip():
            raise origins.fail(table, i, f"{what} id {name!r} is empty or has spaces around it")
        _printable(origins, table, i, name, what)
        if name in seen:
            raise origins.fail(table, i, f"duplicate {what} {name!r}")
        seen.add(name)


def _printable(origins: Origins, table: str, i: int, name: str, what: str) -> None:
    """A name without control, invisible or bidirectional characters."""
    try:
        check_name(name, f"{what} id")
    except ValueError as exc:
        raise origins.fail(table, i, str(exc)) from None


def _check_photos(block: BlockFile, origins: Origins) -> set[str]:
    if not block.photos:
        raise origins.fail("meta", 0, "no photos")
    _unique(origins, "photos", [p.photo for p in block.photos], "photo")
    cameras = {c.name for c in block.cameras}
    profiles = {p.name for p in block.profiles}
    for i, p in enumerate(block.photos):
        if p.camera not in cameras:
            raise origins.fail("photos", i, f"photo {p.photo!r}: unknown camera {p.camera!r}")
        if p.gnss_profile is not None and p.gnss_profile not in profiles:
            raise origins.fail("photos", i, f"photo {p.photo!r}: unknown GNSS profile "
                               f"{p.gnss_profile!r}")
    return {p.photo for p in block.photos}


def _group(origins: Origins, table: str, i: int, groups: dict[str, str], name: str,
           kind: str) -> None:
    if groups.get(name) != kind:
        raise origins.fail(table, i, f"unknown {kind} group {name!r}")


def _check_image(block: BlockFile, origins: Origins, photos: set[str],
                 groups: dict[str, str]) -> None:
    rows = block.image_points
    if not rows:
        raise origins.fail("meta", 0, "no image measurements")
    photo, point, *coords, sigma, group = zip(*rows, strict=True)

    def first(bad: Callable[[int], bool], message: Callable[[int], str]) -> None:
        i = next((i for i in range(len(rows)) if bad(i)), None)
        if i is not None:
            raise origins.fail("image_points", i, message(i))

    if not set(photo) <= photos:
        first(lambda i: photo[i] not in photos, lambda i: f"unknown photo {photo[i]!r}")
    if any(not p or p != p.strip() for p in set(point)):
        first(lambda i: not point[i] or point[i] != point[i].strip(),
              lambda i: f"point id {point[i]!r} is empty or has spaces around it")
    unprintable = {p for p in set(point) if CONTROL.search(p)}
    if unprintable:
        i = next(i for i in range(len(rows)) if point[i] in unprintable)
        _printable(origins, "image_points", i, point[i], "point")
    if len(set(zip(photo, point, strict=True))) != len(rows):
        first_row: dict[tuple[str, str], int] = {}
        first(lambda i: first_row.setdefault((photo[i], point[i]), i) != i,
              lambda i: f"point {point[i]!r} measured twice in photo {photo[i]!r}")
    finite: np.ndarray = np.all(np.isfinite(np.array(coords, dtype=np.float64)), axis=0)
    if not finite.all():
        first(lambda i: not finite[i], lambda i: "image coordinates must be finite")
    if not all(s is None or _positive(s) for s in set(sigma)):
        first(lambda i: not (sigma[i] is None or _positive(sigma[i])),
              lambda i: f"sigma must be > 0, got {sigma[i]}")
    for name in set(group):
        if groups.get(name) != "image":
            first(lambda i, n=name: group[i] == n,  # type: ignore[misc]
                  lambda i: f"unknown image group {group[i]!r}")


def _check_control(block: BlockFile, origins: Origins, groups: dict[str, str]) -> None:
    _unique(origins, "control", [c.point for c in block.control], "control point")
    needed = {"full": "xyz", "horizontal": "xy", "vertical": "z"}
    for i, c in enumerate(block.control):
        if c.kind not in ("control", "check") or c.use not in needed:
            raise origins.fail("control", i, f"point {c.point!r}: kind {c.kind!r} use "
                               f"{c.use!r}")
        for axis in needed[c.use]:
            value = getattr(c, axis)
            if value is None or not math.isfinite(value):
                raise origins.fail("control", i, f"point {c.point!r}: {axis.upper()} missing")
        for s in (c.sigma_x, c.sigma_y, c.sigma_z):
            if s is not None and not _positive(s):
                raise origins.fail("control", i, f"point {c.point!r}: sigma must be > 0")
        _group(origins, "control", i, groups, c.group, "control")


def _check_per_photo(block: BlockFile, origins: Origins, table: str, photos: set[str],
                     groups: dict[str, str]) -> None:
    seen: set[str] = set()
    for i, r in enumerate(getattr(block, table)):
        if r.photo not in photos:
            raise origins.fail(table, i, f"unknown photo {r.photo!r}")
        if r.photo in seen:
            raise origins.fail(table, i, f"photo {r.photo!r} has two {table.upper()} rows")
        seen.add(r.photo)
        if not all(math.isfinite(v) for v in r[1:4]):
            raise origins.fail(table, i, f"photo {r.photo!r}: values must be finite")
        if not all(s is None or _positive(s) for s in r[4:7]):
            raise origins.fail(table, i, f"photo {r.photo!r}: sigmas must be > 0")
        _group(origins, table, i, groups, r.group, table)
