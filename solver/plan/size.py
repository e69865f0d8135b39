"""The size of a plan before it is laid out: photos, observations, GCPs and memory.

Every count comes from the area's extent along and across the strips (the bounding box of
the rotated area), the footprint, the overlaps and the options, with arithmetic only; the
photo count is then made exact with :func:`~solver.plan.layout.flight_lines` when that is
cheap (a bounded number of strips and photos). The memory figure is an empirical fit of
``atqc plan``'s peak resident memory (docs/plan.md): a base for the imports and, per
variant (all are held until the summary), a share per photo and per image observation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from shapely.affinity import rotate
from shapely.geometry.base import BaseGeometry

from solver.block import Camera
from solver.plan.layout import default_azimuth, default_gcp_spacing, flight_lines, footprint
from solver.plan.options import DesignOptions, nearest_table1_scale
from solver.simulation.simulate import design_for_scale

BASE_MB = 320.0
"""Resident memory of ``atqc plan`` before a variant is laid out (imports, PROJ, GEOS)."""
PHOTO_MB = 0.06
"""Per photo of a variant: its unknowns, reduced normal blocks and map arrays."""
OBSERVATION_MB = 0.003
"""Per image observation of a variant: its rows, Jacobian, redundancy and MDB figures."""
GRID_NODE_MB = 64e-6
"""Per node of the tie-point grid laid over the tie region's extent (before clipping)."""
EXACT_STRIPS = 5_000
"""Photos are counted exactly (strip by strip) up to this many strips."""


@dataclass(frozen=True)
class VariantSize:
    """The estimated size of one variant: photos (``exact``: counted strip by strip, else
    an upper bound from the extent), image observations, GCPs and tie-grid nodes."""

    photos: int
    exact: bool
    observations: int
    gcps: int
    grid_nodes: int

    @property
    def memory_mb(self) -> float:
        """This variant's share of the peak resident memory [MB]."""
        return (PHOTO_MB * self.photos + OBSERVATION_MB * self.observations
                + GRID_NODE_MB * self.grid_nodes)


def _extent(area: BaseGeometry, azimuth_deg: float) -> tuple[float, float]:
    """Extent of ``area`` along and across strips flown at ``azimuth_deg`` [m]."""
    alpha = np.radians(90.0 - azimuth_deg)
    u0, v0, u1, v1 = rotate(area, -alpha, origin=(0.0, 0.0), use_radians=True).bounds
    return u1 - u0, v1 - v0


def _photo_bound(length: float, width: float, base: float, spacing: float,
                 cross: int) -> tuple[int, int]:
    """(photos at most, strips): the strips and cross strips of layout.py over the extent."""
    strips = math.ceil(width / spacing) + 1
    per_strip = math.ceil(length / base) + 2
    per_cross = math.ceil(width / base) + 2
    return strips * per_strip + cross * per_cross, strips


def _tie_per_photo(o: DesignOptions, scale: float) -> float:
    if o.tie_points_per_photo is not None:
        return o.tie_points_per_photo
    return design_for_scale(nearest_table1_scale(scale)).tie_points_per_photo


def _gcps(o: DesignOptions, camera: Camera, scale: float, length: float, width: float,
          corners: int, from_file: int) -> int:
    """GCPs at most: the corners plus the grid nodes over the extent (or the file's)."""
    if o.gcp_file is not None:
        return from_file
    spacing = o.gcp_spacing
    if spacing is None:
        per_gcp = design_for_scale(nearest_table1_scale(scale)).photos_per_gcp
        spacing = default_gcp_spacing(camera, scale, o.forward_overlap, o.side_overlap,
                                      per_gcp)
    nodes = (math.ceil(length / spacing) + 1) * (math.ceil(width / spacing) + 1)
    return corners + nodes


def _grid_nodes(length: float, width: float, camera: Camera, scale: float,
                per_photo: float) -> int:
    """Nodes of the tie-point grid over the tie region's extent (layout.tie_points)."""
    along, across = footprint(camera, scale)
    margin = float(max(along, across))
    step = 1.0 / math.sqrt(per_photo / (along * across * 0.8 ** 2))
    return math.ceil((length + margin) / step) * math.ceil((width + margin) / step)


def variant_size(area: BaseGeometry, camera: Camera, scale: float, o: DesignOptions,
                 corners: int, from_file: int, photo_cap: int) -> VariantSize:
    """The size of design ``o`` over ``area`` (local frame, metres); photos are counted
    exactly when the bound is at most 20 x ``photo_cap`` and there are few strips."""
    azimuth = o.flight_direction if o.flight_direction is not None else default_azimuth(area)
    length, width = _extent(area, azimuth)
    along, across = footprint(camera, scale)
    base, spacing = along * (1 - o.forward_overlap), across * (1 - o.side_overlap)
    photos, strips = _photo_bound(length, width, base, spacing, o.cross_strips)
    exact = photos <= 20 * photo_cap and strips <= EXACT_STRIPS
    if exact:
        lines = flight_lines(area, camera, scale, o.forward_overlap, o.side_overlap, azimuth,
                             o.cross_strips)
        photos = sum(len(line[0]) for line in lines)
    tie = _tie_per_photo(o, scale)
    return VariantSize(photos, exact, math.ceil(photos * tie),
                       _gcps(o, camera, scale, length, width, corners, from_file),
                       _grid_nodes(length, width, camera, scale, tie))
