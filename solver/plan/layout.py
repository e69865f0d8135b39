"""Strips, photos and ground control laid over an area (planning CRS, metres).

The strips run along the flight direction, spaced by the across-track footprint times
(1 - side overlap), the outermost ones on or beyond the area's edges; along each strip the
photos, one base (along-track footprint times (1 - forward overlap)) apart, cover the
strip's band over the area from half a base before it to half a base after it (stereo
to the edge: the forward overlap is at least 50 %). Strips
fly serpentine. Cross strips run across the others, at both ends of the block (more of
them: evenly between the ends). GCPs lie at the area's corners and on a grid at the given
spacing inside the area (or come from a file). Tie points lie on a jittered grid over the
area widened by half a footprint.

Everything is computed in a local frame centred on the area (``origin``), axes along
the planning CRS's easting and northing.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
from scipy.spatial import cKDTree
from shapely.affinity import rotate
from shapely.geometry.base import BaseGeometry

from solver.block import Camera, FloatArray
from solver.errors import ConfigError
from solver.simulation.flight_plan import along_across
from solver.simulation.simulate import BlockDesign

Line = tuple[FloatArray, FloatArray, float, str]


@dataclass(frozen=True, eq=False)
class AreaLayout:
    """The flight lines (x, y, heading, name), GCPs and tie-point region of a plan, local
    frame (planning CRS minus ``origin``)."""

    lines: tuple[Line, ...]
    control_xy: FloatArray
    control_ids: tuple[str, ...]
    tie_region: BaseGeometry
    origin: tuple[float, float]
    azimuth_deg: float


@dataclass(frozen=True)
class AreaDesign(BlockDesign):
    """A :class:`BlockDesign` whose flight and control come from an :class:`AreaLayout`
    (see :func:`solver.simulation.flight_plan.fly`)."""

    layout: AreaLayout | None = field(default=None, compare=False)


def footprint(camera: Camera, scale: float) -> tuple[float, float]:
    """Ground footprint along and across track [m] (shorter format side along track)."""
    along, across, _ = along_across(camera)
    return along / 1000.0 * scale, across / 1000.0 * scale


def default_azimuth(area: BaseGeometry) -> float:
    """Azimuth [deg from grid north] of the longer side of the area's minimum rectangle."""
    rect = np.asarray(area.minimum_rotated_rectangle.exterior.coords)[:4]
    sides = np.diff(np.vstack([rect, rect[:1]]), axis=0)[:2]
    dx, dy = sides[int(np.argmax(np.hypot(sides[:, 0], sides[:, 1])))]
    return float(np.degrees(np.arctan2(dx, dy)) % 180.0)


def _photos_along(lo: float, hi: float, base: float) -> FloatArray:
    n = int(np.ceil((hi - lo) / base)) + 2
    return np.asarray((np.arange(n) - (n - 1) / 2) * base + 0.5 * (lo + hi), dtype=np.float64)


def _band_range(area: BaseGeometry, v: float, half: float, axis: int) -> tuple[float, float] | None:
    """Extent along ``axis`` (0: u, 1: v) of the area inside the band |other - v| <= half."""
    lo, hi = np.asarray(area.bounds[:2]), np.asarray(area.bounds[2:])
    box = shapely.box(lo[0], v - half, hi[0], v + half) if axis == 0 else \
        shapely.box(v - half, lo[1], v + half, hi[1])
    part = area.intersection(box)
    if part.is_empty:
        return None
    b = part.bounds
    return (b[0], b[2]) if axis == 0 else (b[1], b[3])


def _strip_lines(area_r: BaseGeometry, camera: Camera, scale: float, forward: float,
                 side: float) -> list[tuple[FloatArray, FloatArray, bool, str]]:
    along, across = footprint(camera, scale)
    base, spacing = along * (1 - forward), across * (1 - side)
    _u0, v0, _u1, v1 = area_r.bounds
    n = int(np.ceil((v1 - v0) / spacing)) + 1
    lines: list[tuple[FloatArray, FloatArray, bool, str]] = []
    for k, v in enumerate((np.arange(n) - (n - 1) / 2) * spacing + 0.5 * (v0 + v1)):
        extent = _band_range(area_r, float(v), 0.5 * across, 0)
        if extent is None:
            continue
        u = _photos_along(*extent, base)
        back = len(lines) % 2 == 1
        lines.append((u[::-1] if back else u, np.full(len(u), v), back, f"S{k + 1:02d}"))
    return lines


def _cross_lines(area_r: BaseGeometry, camera: Camera, scale: float, forward: float,
                 count: int) -> list[tuple[FloatArray, FloatArray, bool, str]]:
    along, across = footprint(camera, scale)
    base = along * (1 - forward)
    u0, _, u1, _ = area_r.bounds
    lines = []
    for k, u in enumerate(np.linspace(u0, u1, count) if count > 1 else [0.5 * (u0 + u1)]
                          if count else []):
        extent = _band_range(area_r, float(u), 0.5 * across, 1)
        if extent is None:
            continue
        v = _photos_along(*extent, base)
        back = k % 2 == 1
        lines.append((np.full(len(v), float(u)), v[::-1] if back else v, back, f"X{k + 1:02d}"))
    return lines


def _to_plan(u: FloatArray, v: FloatArray, alpha: float) -> tuple[FloatArray, FloatArray]:
    c, s = np.cos(alpha), np.sin(alpha)
    return c * u - s * v, s * u + c * v


def flight_lines(area: BaseGeometry, camera: Camera, scale: float, forward: float,
                 side: float, azimuth_deg: float, cross: int) -> tuple[Line, ...]:
    """Strips (then cross strips) over ``area`` (local frame): (x, y, heading, name)."""
    alpha = np.radians(90.0 - azimuth_deg)
    area_r = rotate(area, -alpha, origin=(0.0, 0.0), use_radians=True)
    out: list[Line] = []
    for lines, turn in ((_strip_lines(area_r, camera, scale, forward, side), 0.0),
                        (_cross_lines(area_r, camera, scale, forward, cross), np.pi / 2)):
        for u, v, back, name in lines:
            x, y = _to_plan(u, v, alpha)
            heading = float(np.arctan2(np.sin(alpha + turn + np.pi * back),
                                       np.cos(alpha + turn + np.pi * back)))
            out.append((x, y, heading, name))
    if not out:
        raise ConfigError("the area is empty: no strip crosses it")
    return tuple(out)


def _grid_lines(lo: float, hi: float, spacing: float) -> FloatArray:
    lines = np.arange(lo, hi - 0.25 * spacing, spacing)
    return np.append(lines, hi)


def control_grid(area: BaseGeometry, spacing: float, azimuth_deg: float) -> FloatArray:
    """GCPs at the corners of the area and on a grid of ``spacing`` (aligned with the
    strips, from the lower-left of the area's extent, plus its far edges) inside it; grid
    nodes closer than half a spacing to a corner are dropped. A spacing that divides
    another gives a superset of its GCPs, so denser control only adds observations."""
    alpha = np.radians(90.0 - azimuth_deg)
    area_r = rotate(area, -alpha, origin=(0.0, 0.0), use_radians=True)
    u0, v0, u1, v1 = area_r.bounds
    gu, gv = np.meshgrid(_grid_lines(u0, u1, spacing), _grid_lines(v0, v1, spacing),
                         indexing="ij")
    grid = np.column_stack([gu.ravel(), gv.ravel()])
    grid = grid[shapely.contains_xy(area_r.buffer(1e-6 * spacing), grid[:, 0], grid[:, 1])]
    corners = _corners(area_r)
    if len(corners) and len(grid):  # a tree, not a grid x corners matrix of distances
        d, _ = cKDTree(corners).query(grid)
        grid = grid[d >= 0.5 * spacing]
    uv = np.vstack([corners, grid])
    return np.column_stack(_to_plan(uv[:, 0], uv[:, 1], alpha))


def _corners(area: BaseGeometry, angle_deg: float = 150.0) -> FloatArray:
    """Vertices of the exterior rings where the boundary turns by more than 30 degrees."""
    polys = getattr(area, "geoms", [area])
    out = []
    for poly in polys:
        ring = np.asarray(poly.exterior.coords)[:-1]
        prev, nxt = np.roll(ring, 1, axis=0) - ring, np.roll(ring, -1, axis=0) - ring
        cos = np.einsum("ij,ij->i", prev, nxt) / (np.linalg.norm(prev, axis=1)
                                                  * np.linalg.norm(nxt, axis=1))
        out.append(ring[cos > np.cos(np.radians(angle_deg))])
    return np.vstack(out) if out else np.zeros((0, 2))


def default_gcp_spacing(camera: Camera, scale: float, forward: float, side: float,
                        photos_per_gcp: float) -> float:
    """The spacing that gives ``photos_per_gcp`` photos per GCP: sqrt(n base x strip gap)."""
    along, across = footprint(camera, scale)
    return float(np.sqrt(photos_per_gcp * along * (1 - forward) * across * (1 - side)))


def tie_points(region: BaseGeometry, camera: Camera, scale: float, per_photo: float,
               margin: float, rng: np.random.Generator) -> FloatArray:
    """Jittered-grid tie points inside ``region``, dense enough for ``per_photo`` points in
    the usable format of one photo."""
    along, across = footprint(camera, scale)
    inner = (1.0 - 2 * margin) ** 2
    step = 1.0 / np.sqrt(per_photo / (along * across * inner))
    x0, y0, x1, y1 = region.bounds
    gx, gy = np.meshgrid(np.arange(x0, x1, step), np.arange(y0, y1, step), indexing="ij")
    xy = np.column_stack([gx.ravel(), gy.ravel()]) + rng.uniform(0.0, step, (gx.size, 2))
    return xy[shapely.contains_xy(region, xy[:, 0], xy[:, 1])]
