"""``atqc plan``: predicted reliability and precision of AT designs over an area."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from qc.cli.output import err, out, print_json, print_table, reports_errors
from qc.errors import AtqcError, FormatError


class PlanError(AtqcError):
    """A plan that cannot be predicted (the message says why)."""


def register(app: typer.Typer) -> None:
    app.command("plan")(plan)


def _area(area: Path, crs: str | None, scale: int, camera: str, options: Any,
          options_path: Path | None) -> Any:
    import numpy as np
    from shapely.affinity import translate

    from qc.plan.inputs import read_area, read_camera, read_gcps
    from solver.plan.design import PlanArea

    geom, srid, notes = read_area(area, crs)
    centre = geom.centroid
    origin = (float(round(centre.x)), float(round(centre.y)))
    ids: tuple[str, ...] = ()
    xy = None
    gcp_file = options.design.gcp_file
    if any(v.design.gcp_file not in (None, gcp_file) for v in options.variants):
        raise typer.BadParameter("all variants must use the same gcp_file")
    if gcp_file is not None:
        ids, xy = read_gcps(options_path.parent / gcp_file if options_path else Path(gcp_file))
        xy = xy - np.asarray(origin)
    return PlanArea(translate(geom, -origin[0], -origin[1]), origin, read_camera(camera),
                    float(scale), srid, ids, xy), notes


def _print(s: dict[str, Any]) -> None:
    a = s["area"]
    out.print(f"predicted (design only) for an area of {a['area_km2']:g} km2 in EPSG:{a['epsg']}"
              f" at 1:{s['photo_scale']:g}, camera {s['camera']['name']}", highlight=False)
    for k, v in s["sigmas"].items():
        out.print(f"  sigma {k}: {v['value']:g} {v['unit']} ({v['source']})", highlight=False)
    for note in s["notes"]:
        out.print(f"  {note}", highlight=False)
    rows = []
    for v in s["variants"]:
        g, c = v["groups"].get("gnss", {}), v["groups"].get("control", {})
        r, cr = g.get("global_redundancy", {}), c.get("global_redundancy", {})
        mdb, sig = g.get("mean_mdb", {}), v["tie_point_sigma"]["mean"]
        rows.append({"variant": v["name"], "photos": v["photos"], "strips": v["strips"],
                     "cross": v["cross_strips"], "GCPs": v["gcps"],
                     "GNSS r X/Y/Z": _triple(r, 3), "control r X/Y/Z": _triple(cr),
                     "GNSS MDB X/Y/Z m": _triple(mdb),
                     "worst": _worst(g.get("worst_mdb", {})),
                     "tie sigma X/Y/Z m": _triple(sig),
                     "target": "meets" if v["meets_target"] else ""})
    print_table(rows, title="Predicted reliability and precision per variant")
    t = s["target"]
    out.print(f"target: GNSS horizontal redundancy >= {t['gnss_horizontal_redundancy']}"
              + (f", height >= {t['gnss_height_redundancy']}"
                 if t["gnss_height_redundancy"] is not None else ""), highlight=False)
    common = set.intersection(*(set(v["notes"]) for v in s["variants"]))
    for note in s["variants"][0]["notes"]:
        if note in common:
            out.print(f"  {note}", highlight=False)
    for v in s["variants"]:
        for note in v["notes"]:
            if note not in common:
                out.print(f"  {v['name']}: {note}", highlight=False)


def _triple(d: dict[str, Any], digits: int = 2) -> str:
    if not d:
        return "-"
    return " / ".join("-" if d.get(c) is None else f"{d[c]:.{digits}f}" for c in "xyz")


def _worst(d: dict[str, Any]) -> str:
    values = [x for x in d.values() if x is not None]
    return f"{max(values):.2f}" if values else "-"


def _chosen(predictions: list[Any], name: str | None) -> Any:
    if name is not None:
        for p in predictions:
            if p.name == name:
                return p
        raise typer.BadParameter(f"no variant {name!r}: "
                                 f"{', '.join(p.name for p in predictions)}")
    return next((p for p in predictions if p.meets_target), predictions[0])


@reports_errors
def plan(
    area: Path = typer.Option(..., "--area", help="Area to cover: GeoJSON polygon(s)"),
    scale: int = typer.Option(..., "--scale", help="Photo scale denominator"),
    camera: str = typer.Option(..., "--camera", help="camera.toml (or a preset: film-153, "
                               "digital-100)"),
    crs: str | None = typer.Option(None, "--crs", help="Planning CRS, projected, e.g. 2180 "
                                   "(default: the area's, or its UTM zone)"),
    options: Path | None = typer.Option(None, "--options", help="plan.toml: design, variants, "
                                        "sigmas, target"),
    as_json: bool = typer.Option(False, "--json", help="JSON on stdout"),
    map_path: Path | None = typer.Option(None, "--map", help="Write a GeoPackage of the "
                                         "predicted per-photo and per-point redundancy"),
    block_out: Path | None = typer.Option(None, "--write-block", help="Write the chosen "
                                          "variant as a simulated block (exchange format)"),
    variant: str | None = typer.Option(None, "--variant", help="The variant to write "
                                       "(default: the first meeting the target, else base)"),
    seed: int = typer.Option(0, help="Seed of the simulated block"),
) -> None:
    """Lay out strips, photos and GCPs over an area and predict each variant's reliability.

    The plan is sized first and refused beyond the ATQC_MAX_PLAN_* bounds (docs/plan.md)."""
    from qc.plan.inputs import plan_summary, read_options
    from qc.plan.limits import check_plan
    from solver.errors import ConfigError, SolverError
    from solver.plan.predict import predict_plan

    opts = read_options(options)
    pa, notes = _area(area, crs, scale, camera, opts, options)
    try:
        check_plan(pa, opts)
        predictions, sigmas = predict_plan(pa, opts)
    except ConfigError as exc:
        raise FormatError(str(options or "plan options"), None, str(exc)) from None
    except SolverError as exc:
        raise PlanError(f"a variant cannot be predicted: {exc} (too little control, or too "
                        "few tie points per photo, for this design?)") from None
    summary = plan_summary(pa.area, pa.origin, pa.srid, pa.scale, pa.camera, opts, sigmas,
                           predictions, notes)
    if as_json:
        print_json(summary)
    else:
        _print(summary)
    if map_path is not None:
        from qc.plan.geopackage import write_plan_map

        write_plan_map(map_path, predictions, pa.srid, pa.origin)
        err.print(f"wrote {map_path}", highlight=False)
    if block_out is not None:
        _write_block(pa, opts, sigmas, _chosen(predictions, variant), block_out, seed)


def _write_block(pa: Any, opts: Any, sigmas: Any, chosen: Any, out_dir: Path,
                 seed: int) -> None:
    from qc.exchange.convert import from_solver_block
    from qc.exchange.truth import write_truth
    from qc.exchange.writer import write_block
    from solver.plan.block import planned_block

    variant = next(v for v in opts.all_variants if v.name == chosen.name)
    sim = planned_block(pa, variant, sigmas, seed)
    desc = (f"simulated from a plan: variant {chosen.name}, 1:{pa.scale:g}, "
            f"planning CRS EPSG:{pa.srid} (local frame), seed {seed}")
    write_block(from_solver_block(sim.block, sim.photo_strip, description=desc), out_dir)
    write_truth(sim, out_dir)
    err.print(f"wrote variant {chosen.name!r} as block {sim.block.name!r} to {out_dir}: "
              f"{sim.block.n_photos} photos", highlight=False)
