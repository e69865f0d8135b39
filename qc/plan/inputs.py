"""The inputs of ``atqc plan`` (area GeoJSON, camera and plan TOML, GCP CSV) and its
JSON-ready summary. Every refusal names the file (and line where there is one)."""

from __future__ import annotations

import csv
import json
import math
import os
import tomllib
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from pyproj import CRS, Transformer
from pyproj.aoi import AreaOfInterest
from pyproj.database import query_utm_crs_info
from shapely.geometry import shape
from shapely.geometry.base import BaseGeometry

from qc.errors import FormatError
from qc.plan.limits import PlanLimitError, limit, max_area_file_bytes, refuse
from solver.block import Camera
from solver.errors import ConfigError
from solver.plan.camera import camera_from_mapping
from solver.plan.options import PlanOptions, ResolvedSigmas, plan_options
from solver.plan.predict import VariantPrediction

UNITS = {"image": "um", "control": "m", "gnss": "m", "imu": "deg"}


POLYGON_DEPTH = {"Polygon": 3, "MultiPolygon": 4}
"""How deep a geometry's coordinates nest (rings of positions; polygons of rings)."""
GEOGRAPHIC_NOTE = ("a GeoJSON without a crs member is WGS 84 longitude/latitude (RFC 7946): "
                   "give the crs member, e.g. urn:ogc:def:crs:EPSG::2180")


def _refuse(path: Path, message: str) -> FormatError:
    return FormatError(str(path), None, message)


def _load(path: Path) -> Any:
    """The JSON of ``path``, bounded in size; NaN, Infinity and deep nesting refused."""
    bound = max_area_file_bytes()
    try:
        with path.open("rb") as f:
            if os.fstat(f.fileno()).st_size > bound:
                raise _refuse(path, f"is larger than {bound / 2**20:g} MiB, the bound of an "
                              "area file (ATQC_MAX_PLAN_VERTICES): set ATQC_MAX_PLAN_VERTICES "
                              "to raise it")
            raw = f.read(bound + 1)
    except OSError as exc:
        raise _refuse(path, exc.strerror or str(exc)) from None
    if len(raw) > bound:
        raise _refuse(path, f"is larger than {bound / 2**20:g} MiB, the bound of an area file: "
                      "set ATQC_MAX_PLAN_VERTICES to raise it")
    try:
        return json.loads(raw.decode("utf-8-sig"), parse_constant=_no_constant)
    except UnicodeDecodeError as exc:
        raise _refuse(path, f"not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except json.JSONDecodeError as exc:
        raise FormatError(str(path), exc.lineno, f"not JSON: {exc.msg}") from None
    except ValueError as exc:
        raise _refuse(path, str(exc)) from None
    except RecursionError:
        raise _refuse(path, "not a GeoJSON area: its arrays or objects nest too deeply"
                      ) from None


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a number in JSON: coordinates must be finite numbers")


def _geometries(path: Path, data: Any) -> list[Any]:
    if not isinstance(data, dict) or not isinstance(data.get("type"), str):
        raise _refuse(path, "not a GeoJSON object (no \"type\" member)")
    if data["type"] == "FeatureCollection":
        features = data.get("features")
        if not isinstance(features, list):
            raise _refuse(path, "a FeatureCollection's \"features\" must be an array")
        return [f.get("geometry") if isinstance(f, dict) else f for f in features]
    if data["type"] == "Feature":
        return [data.get("geometry")]
    return [data]


def _positions(where: str, coords: Any, depth: int, count: list[int]) -> None:
    """Check the nesting of ``coords`` (``depth`` levels down to positions) and that every
    position is two or three finite numbers; count the vertices in ``count[0]``, at most
    ``count[1]``."""
    if not isinstance(coords, list):
        raise ValueError(f"{where}: coordinates must be nested arrays")
    if depth == 1:
        if len(coords) not in (2, 3) or not all(
                isinstance(c, int | float) and not isinstance(c, bool) for c in coords):
            raise ValueError(f"{where}: a position must be 2 or 3 numbers, got {coords!r:.60}")
        if not all(math.isfinite(c) for c in coords):
            raise ValueError(f"{where}: position {coords} is not finite")
        count[0] += 1
        if count[0] > count[1]:
            raise PlanLimitError(f"the area has more than {count[1]:,} vertices, the bound "
                                 "(ATQC_MAX_PLAN_VERTICES): set ATQC_MAX_PLAN_VERTICES to "
                                 "raise it")
        return
    for k, c in enumerate(coords):
        _positions(f"{where}[{k}]", c, depth - 1, count)


def _polygon(path: Path, i: int, g: Any, count: list[int]) -> BaseGeometry:
    """Geometry ``i`` (1-based) of the file as a valid, non-empty polygon(s)."""
    kind = g.get("type") if isinstance(g, dict) else None
    if kind not in POLYGON_DEPTH:
        what = f"a {kind}" if isinstance(kind, str) else "not a GeoJSON geometry"
        raise _refuse(path, f"geometry {i} is {what}: the area must be polygons")
    try:
        _positions("coordinates", g.get("coordinates"), POLYGON_DEPTH[kind], count)
        geom = shape({"type": kind, "coordinates": g["coordinates"]})
    except (ValueError, TypeError, shapely.errors.GEOSException) as exc:
        raise _refuse(path, f"geometry {i}: {exc}") from None
    except PlanLimitError as exc:
        raise PlanLimitError(f"{path}: {exc}") from None
    if geom.is_empty:
        raise _refuse(path, f"geometry {i} is empty: the area must be polygons")
    if not geom.is_valid:
        raise _refuse(path, f"geometry {i} is not a valid polygon: "
                      f"{shapely.is_valid_reason(geom)} (fix it in a GIS, e.g. with "
                      "make_valid)")
    if not geom.area > 0:
        raise _refuse(path, f"geometry {i} has no area")
    return geom


def _polygons(path: Path, data: Any) -> BaseGeometry:
    count = [0, limit("ATQC_MAX_PLAN_VERTICES")]
    polys = [_polygon(path, i, g, count)
             for i, g in enumerate(_geometries(path, data), start=1)]
    if not polys:
        raise _refuse(path, "no polygon in the file")
    try:
        area = shapely.union_all(polys)
    except shapely.errors.GEOSException as exc:
        raise _refuse(path, f"the polygons cannot be united: {exc}") from None
    if area.is_empty or not area.area > 0:
        raise _refuse(path, "the polygons have no area")
    return area


def _source_crs(path: Path, data: dict[str, Any]) -> CRS:
    member = data.get("crs")
    if member is None:
        return CRS.from_epsg(4326)
    props = member.get("properties") if isinstance(member, dict) else None
    name = props.get("name") if isinstance(props, dict) else None
    if not isinstance(name, str) or not name:
        raise _refuse(path, 'the crs member must be {"type": "name", "properties": {"name": '
                      '"urn:ogc:def:crs:EPSG::2180"}}, got ' f"{json.dumps(member)[:80]}")
    try:
        crs = CRS.from_user_input(name)
    except Exception as exc:  # pyproj raises CRSError and others for bad names
        raise _refuse(path, f"crs {name!r}: {exc}") from None
    if not (crs.is_geographic or crs.is_projected):
        raise _refuse(path, f"crs {name!r} ({crs.name}) is neither geographic nor projected: "
                      "the area needs horizontal coordinates")
    return crs


def _check_geographic(path: Path, area: BaseGeometry) -> None:
    """Longitude/latitude in range, the area not across the antimeridian."""
    x0, y0, x1, y1 = area.bounds
    if not (-180 <= x0 <= x1 <= 180 and -90 <= y0 <= y1 <= 90):
        raise _refuse(path, f"coordinates ({x0:g}, {y0:g}) .. ({x1:g}, {y1:g}) are not "
                      f"longitude/latitude in degrees: {GEOGRAPHIC_NOTE}")
    if x1 - x0 > 180:
        raise _refuse(path, "the area spans more than 180 degrees of longitude (across the "
                      "antimeridian?): give it in a projected CRS")


def _utm(path: Path, area: BaseGeometry) -> tuple[CRS, str]:
    lon, lat = area.centroid.x, area.centroid.y
    info = query_utm_crs_info("WGS 84", AreaOfInterest(lon, lat, lon, lat))
    if not info:
        raise _refuse(path, f"no UTM zone covers the area's centre ({lon:g}, {lat:g}): give "
                      "--crs with a projected EPSG code")
    target = CRS.from_epsg(int(info[0].code))
    return target, f"planning CRS {target.name} (EPSG:{info[0].code}): the UTM zone of the area"


def _planning_crs(path: Path, source: CRS, area: BaseGeometry, crs: str | None
                  ) -> tuple[CRS, str | None]:
    if crs is not None:
        code = f"EPSG:{crs}" if crs.isdigit() else crs
        try:
            target = CRS.from_user_input(code)
        except Exception as exc:
            raise FormatError("--crs", None, f"{crs!r}: {exc}") from None
        note = None
    elif source.is_projected:
        target, note = source, None
    else:
        target, note = _utm(path, area)
    if not target.is_projected or target.axis_info[0].unit_name != "metre":
        raise FormatError(str(path), None, f"planning CRS {target.name} is not projected in "
                          "metres: give --crs with a projected EPSG code")
    return target, note


def _transformed(path: Path, area: BaseGeometry, source: CRS, target: CRS) -> BaseGeometry:
    """``area`` in the planning CRS, still finite and valid."""
    tr = Transformer.from_crs(source, target, always_xy=True)
    try:
        out = shapely.transform(area, lambda xy: np.column_stack(tr.transform(xy[:, 0],
                                                                             xy[:, 1])))
    except Exception as exc:  # pyproj's ProjError and others
        raise _refuse(path, f"the area cannot be projected to {target.name}: {exc}") from None
    if not np.isfinite(shapely.get_coordinates(out)).all():
        raise _refuse(path, f"the area lies outside where {target.name} is defined (its "
                      "coordinates do not project): check the crs member or --crs")
    if not out.is_valid:
        raise _refuse(path, f"the area is not a valid polygon in {target.name}: "
                      f"{shapely.is_valid_reason(out)}")
    return out


def read_area(path: Path, crs: str | None) -> tuple[BaseGeometry, int, list[str]]:
    """The area in the planning CRS (metres), its EPSG code and what was assumed; refused
    beyond ``ATQC_MAX_PLAN_VERTICES`` vertices and ``ATQC_MAX_PLAN_AREA_KM2``."""
    data = _load(path)
    area = _polygons(path, data)
    source = _source_crs(path, data)
    if source.is_geographic:
        _check_geographic(path, area)
    target, note = _planning_crs(path, source, area, crs)
    notes = [note] if note else []
    if source != target:
        area = _transformed(path, area, source, target)
    srid = target.to_epsg()
    if srid is None:
        raise FormatError(str(path), None, f"planning CRS {target.name} has no EPSG code")
    km2 = area.area / 1e6
    if km2 > limit("ATQC_MAX_PLAN_AREA_KM2"):
        raise refuse(f"{path}: the area is {km2:,.0f} km2", "ATQC_MAX_PLAN_AREA_KM2",
                     "plan a smaller area")
    return area, srid, notes


def _toml(path: Path) -> dict[str, Any]:
    try:
        return tomllib.loads(path.read_text())
    except OSError as exc:
        raise FormatError(str(path), None, exc.strerror or str(exc)) from None
    except tomllib.TOMLDecodeError as exc:
        raise FormatError(str(path), None, str(exc)) from None


def read_camera(path_or_preset: str) -> Camera:
    """The camera of ``camera.toml`` (keys in :mod:`solver.plan.camera`) or a preset name."""
    from solver.simulation.simulate import CAMERAS

    path = Path(path_or_preset)
    if not path.exists() and path_or_preset in CAMERAS:
        return CAMERAS[path_or_preset]
    try:
        return camera_from_mapping(_toml(path))
    except ConfigError as exc:
        raise FormatError(str(path), None, str(exc)) from None


def read_options(path: Path | None) -> PlanOptions:
    """Checked ``plan.toml`` (the defaults without a file)."""
    if path is None:
        return PlanOptions()
    try:
        return plan_options(_toml(path))
    except ConfigError as exc:
        raise FormatError(str(path), None, str(exc)) from None


def read_gcps(path: Path) -> tuple[tuple[str, ...], np.ndarray]:
    """GCPs of a CSV file with columns ``point,x,y`` (planning CRS; more columns ignored)."""
    try:
        with path.open(newline="") as f:
            rows = list(csv.reader(f))
    except OSError as exc:
        raise FormatError(str(path), None, exc.strerror or str(exc)) from None
    if not rows or rows[0][:3] != ["point", "x", "y"]:
        raise FormatError(str(path), 1, "the header must start with point,x,y")
    ids, xy = [], []
    for line, row in enumerate(rows[1:], start=2):
        try:
            x, y = float(row[1]), float(row[2])
        except (IndexError, ValueError):
            raise FormatError(str(path), line, f"expected point,x,y, got {row}") from None
        if not (row[0] and math.isfinite(x) and math.isfinite(y)):
            raise FormatError(str(path), line, f"empty point id or non-finite x, y: {row}")
        if row[0] in ids:
            raise FormatError(str(path), line, f"point {row[0]!r} given twice")
        ids.append(row[0])
        xy.append((x, y))
    if not ids:
        raise FormatError(str(path), None, "no GCP in the file")
    return tuple(ids), np.array(xy, dtype=np.float64)


def _num(v: float) -> float | None:
    return round(float(v), 6) if math.isfinite(v) else None


def variant_summary(v: VariantPrediction) -> dict[str, Any]:
    """One variant's figures (JSON-ready; documented in docs/plan.md)."""
    b, d, res = v.sim.block, v.design, v.result
    groups = {}
    for kind, g in v.groups.items():
        groups[kind] = {"unit": UNITS[kind], "n": g.n,
                        "global_redundancy": {c: _num(x) for c, x in g.global_redundancy.items()},
                        "mean_mdb": {c: _num(x) for c, x in g.mean_mdb.items()},
                        "worst_mdb": {c: _num(x) for c, x in g.worst_mdb.items()},
                        "untestable": g.untestable}
    o = v.choices
    return {
        "name": v.name, "meets_target": v.meets_target,
        "photos": b.n_photos, "strips": d.strips,
        "cross_strips": sum(1 for line in v.layout.lines if line[3].startswith("X")),
        "gcps": int(sum(k == "control" for k in b.point_kind)),
        "tie_points": int(sum(k == "tie" for k in b.point_kind)),
        "image_observations": len(b.image.photo),
        "n_observations": res.n_observations, "n_unknowns": res.n_unknowns,
        "redundancy": res.redundancy,
        "design": {"forward_overlap": d.forward_overlap, "side_overlap": d.side_overlap,
                   "flight_direction_deg": round(o.azimuth_deg, 3),
                   "gcp_spacing_m": None if o.gcp_spacing is None else round(o.gcp_spacing, 1),
                   "tie_points_per_photo": o.tie_points_per_photo,
                   "gnss": d.gnss_model if d.gnss else "none", "imu": d.imu},
        "groups": groups,
        "tie_point_sigma": {"mean": {c: _num(x) for c, x in v.tie_sigma_mean.items()},
                            "worst": {c: _num(x) for c, x in v.tie_sigma_worst.items()}},
        "notes": list(o.notes),
    }


def plan_summary(area: BaseGeometry, origin: tuple[float, float], srid: int, scale: float,
                 camera: Camera,
                 options: PlanOptions, sigmas: ResolvedSigmas,
                 predictions: list[VariantPrediction], notes: list[str]) -> dict[str, Any]:
    """The whole plan (JSON-ready; documented in docs/plan.md)."""
    s = asdict(sigmas)
    source = s.pop("source")
    return {
        "predicted": True,
        "area": {"epsg": srid, "area_km2": round(area.area / 1e6, 3),
                 "bounds": [round(x + origin[i % 2], 2) for i, x in enumerate(area.bounds)]},
        "photo_scale": scale,
        "camera": {"name": camera.name, "principal_distance_mm": camera.principal_distance,
                   "format_mm": list(camera.format_mm)},
        "sigmas": {k: {"value": val, "unit": "um" if k == "image_um" else
                       ("deg" if k == "imu_deg" else "m"), "source": source[k]}
                   for k, val in s.items()},
        "target": asdict(options.target),
        "notes": notes,
        "variants": [variant_summary(v) for v in predictions],
    }
