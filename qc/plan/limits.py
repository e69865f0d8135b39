"""The bounds of ``atqc plan``: area, vertices, photos, GCPs and estimated memory.

A plan is sized before anything is laid out (:mod:`solver.plan.size`) and refused beyond a
bound, the refusal naming the bound and the ``ATQC_MAX_PLAN_*`` variable that raises it.
The defaults keep a plan within about 4 GB of memory (docs/plan.md).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import shapely

from qc.errors import AtqcError, FormatError
from solver.plan.design import PlanArea
from solver.plan.options import PlanOptions
from solver.plan.size import BASE_MB, variant_size

LIMITS = {
    "ATQC_MAX_PLAN_AREA_KM2": 250_000,
    "ATQC_MAX_PLAN_VERTICES": 100_000,
    "ATQC_MAX_PLAN_PHOTOS": 20_000,
    "ATQC_MAX_PLAN_GCPS": 10_000,
    "ATQC_MAX_PLAN_MEMORY_MB": 4_096,
}
BYTES_PER_VERTEX = 200
"""The area file may hold this many bytes per vertex of the bound (pretty-printed JSON)."""


class PlanLimitError(AtqcError):
    """A plan larger than one of the bounds of ``atqc plan``."""


def limit(name: str) -> int:
    """The bound ``name`` (one of :data:`LIMITS`), from the environment or its default."""
    raw = os.environ.get(name)
    if raw is None:
        return LIMITS[name]
    try:
        value = int(raw)
    except ValueError:
        value = 0
    if value <= 0:
        raise FormatError(name, None, f"must be a whole number > 0, not {raw!r}")
    return value


def refuse(what: str, name: str, hint: str = "") -> PlanLimitError:
    """The refusal of a plan over bound ``name``: ``what`` says by how much, ``hint`` what
    makes it smaller."""
    fix = f"{hint}, or set {name} to raise it" if hint else f"set {name} to raise it"
    return PlanLimitError(f"{what}, more than the bound of {limit(name):,} ({name}): {fix}")


def max_area_file_bytes() -> int:
    """The size bound of an area file: a few hundred bytes per vertex of the bound."""
    return max(2**20, BYTES_PER_VERTEX * limit("ATQC_MAX_PLAN_VERTICES"))


@dataclass(frozen=True)
class Sized:
    """One variant's name and estimated size (see :class:`solver.plan.size.VariantSize`)."""

    name: str
    photos: int
    exact: bool
    gcps: int
    memory_mb: float


def check_sizes(sizes: list[Sized], base_mb: float) -> None:
    """Refuse the plan when all variants' photos, a variant's GCPs or the estimated peak
    memory is over its bound."""
    photos = sum(s.photos for s in sizes)
    about = "" if all(s.exact for s in sizes) else "up to "
    per = ", ".join(f"{s.name} {s.photos:,}" for s in sizes)
    if photos > limit("ATQC_MAX_PLAN_PHOTOS"):
        raise refuse(f"the plan lays out {about}{photos:,} photos in all ({per})",
                     "ATQC_MAX_PLAN_PHOTOS", "a smaller area, a larger --scale denominator, "
                     "less overlap or fewer variants need fewer")
    for s in sizes:
        if s.gcps > limit("ATQC_MAX_PLAN_GCPS"):
            raise refuse(f"variant {s.name!r} lays out up to {s.gcps:,} GCPs (the area's "
                         "corners and a grid)", "ATQC_MAX_PLAN_GCPS",
                         "a larger gcp_spacing gives fewer")
    memory = base_mb + sum(s.memory_mb for s in sizes)
    if memory > limit("ATQC_MAX_PLAN_MEMORY_MB"):
        raise refuse(f"the plan needs an estimated {memory:,.0f} MB of memory ({photos:,} "
                     "photos)", "ATQC_MAX_PLAN_MEMORY_MB",
                     "fewer tie points per photo, fewer photos or fewer variants need less")


def check_plan(pa: PlanArea, options: PlanOptions) -> None:
    """Size every variant of the plan over area ``pa`` and refuse it beyond the bounds,
    before anything is laid out."""
    if not pa.scale > 0:
        raise FormatError("--scale", None, f"must be > 0, not {pa.scale:g}")
    cap = limit("ATQC_MAX_PLAN_PHOTOS")
    corners = int(shapely.get_num_coordinates(pa.area))
    sizes = []
    for v in options.all_variants:
        s = variant_size(pa.area, pa.camera, pa.scale, v.design, corners, len(pa.gcp_ids), cap)
        sizes.append(Sized(v.name, s.photos, s.exact, s.gcps, s.memory_mb))
    check_sizes(sizes, BASE_MB)
