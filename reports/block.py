"""The per-block acceptance report: the verdict against the specification, the block and its
delivery, the adjustment, claims against verified precision, global parameters, check points,
rejected observations, weakest control, and the plots."""

from __future__ import annotations

from typing import Any

from reports import block_plots
from reports.acceptance import Criterion, criteria, overall
from reports.block_data import BlockReportData
from reports.labels import DASH, Language
from reports.render import Plot, Table, render_html
from reports.spec import AcceptanceSpec, Reliability

CM = 100.0
WEAKEST_CONTROL = 10


def _unit_factor(unit: str) -> tuple[float, str]:
    """Lengths are shown in cm (the method's tables), other units as stored."""
    return (CM, "cm") if unit == "m" else (1.0, "µm" if unit == "um" else unit)


def _criteria_table(items: list[Criterion], lang: Language) -> Table:
    rows = [[lang.t(c.key), lang.num(c.measured, c.digits),
             ("≥ " if c.at_least else "≤ ") + lang.num(c.limit, c.digits)
             if c.limit is not None else DASH, lang.t(c.status)] for c in items]
    return Table("criteria", lang.t("verdict"),
                 [lang.t("criterion"), lang.t("measured"), lang.t("limit"), lang.t("result")],
                 rows, [False, True, True, False],
                 row_classes=[f"status-{c.status}" for c in items])


def _crs(b: dict[str, Any]) -> str:
    if b["local_frame"]:
        return f"local frame ({b['height_type']})"
    vertical = f" + EPSG:{b['vertical_epsg']}" if b["vertical_epsg"] else ""
    return f"EPSG:{b['horizontal_epsg']}{vertical} ({b['height_type']})"


def _delivery(d: BlockReportData, lang: Language) -> list[tuple[str, str]]:
    b = d.block
    counts = ("photos", "tie_points", "control_points", "check_point_count",
              "image_measurements", "gnss_measurements", "imu_measurements")
    return [(lang.t("block"), f"{b['block']} ({lang.t('version')} {b['version']})"),
            (lang.t("contractor"), b["contractor"] or DASH),
            (lang.t("project"), b["project"] or DASH), (lang.t("camera"), b["camera"] or DASH),
            (lang.t("photo_scale"), lang.scale(b["photo_scale"])),
            (lang.t("flown"), str(b["flown"] or DASH)),
            (lang.t("archived_at"), b["archived_at"].strftime("%Y-%m-%d")),
            (lang.t("crs"), _crs(b)), (lang.t("source_hash"), b["source_hash"])] + [
            (lang.t(k), str(b[k])) for k in counts] + _reading_check(b, lang)


def _reading_check(b: dict[str, Any], lang: Language) -> list[tuple[str, str]]:
    """The import's reading check: the delivery's tie points reprojected from its own
    orientations and camera (none for a delivery without them)."""
    if b.get("reading_observations") is None:
        return []
    px = "" if b["reading_rms_px"] is None else f"{lang.num(b['reading_rms_px'], 2)} px, "
    um = "µm" if lang.code == "pl" else "um"
    text = (f"{px}{lang.num(b['reading_rms_um'], 2)} {um} ({b['reading_observations']} "
            f"{lang.t('image_measurements')})")
    if b["reading_flagged"]:
        text += f" - {lang.t('reading_flagged')}"
    return [(lang.t("reading_check"), text)]


def _adjustment(d: BlockReportData, lang: Language) -> list[tuple[str, str]]:
    s, r = d.summary, d.run
    finished = r["finished_at"].strftime("%Y-%m-%d %H:%M") if r["finished_at"] else DASH
    return [(lang.t("run"), f"{r['run_id']}" + (f" ({lang.t('accepted')})"
                                                   if r["is_accepted_run"] else "")),
            (lang.t("finished_at"), finished),
            (lang.t("solver_version"), r["solver_version"] or DASH),
            (lang.t("sigma0"), lang.num(s.get("sigma0"), 4)),
            (lang.t("n_observations"), str(s.get("n_observations", DASH))),
            (lang.t("n_unknowns"), str(s.get("n_unknowns", DASH))),
            (lang.t("redundancy"), str(s.get("redundancy", DASH))),
            (lang.t("iterations"), str(s.get("iterations", DASH))),
            (lang.t("converged"), lang.yes_no(s.get("converged")))]


def _groups(d: BlockReportData, lang: Language, rel: Reliability) -> Table:
    rows = []
    for g in d.groups:
        f, unit = _unit_factor(g["unit"])
        rs = [g[f"global_redundancy_{a}"] for a in "xyz"]
        rms = [None if g[f"rms_{a}"] is None else g[f"rms_{a}"] * f for a in "xyz"]
        classes = "/".join(lang.t(c) for c in map(rel.classify, rs) if c)
        rows.append([g["name"], g["kind"], unit, str(g["n"]),
                     lang.num(_mul(g["sigma_apriori"], f), 2),
                     lang.num(_mul(g["sigma_verified"], f), 2),
                     *(lang.num(x, 2) for x in rs), *(lang.num(x, 2) for x in rms), classes])
    header = ["group", "kind", "unit", "n", "sigma_apriori", "sigma_verified", "r_x", "r_y",
              "r_z", "rms_x", "rms_y", "rms_z", "class"]
    return Table("groups", lang.t("groups"), [lang.t(h) for h in header], rows,
                 [False] * 3 + [True] * 9 + [False])


def _mul(x: float | None, f: float) -> float | None:
    return None if x is None else x * f


def _claims(d: BlockReportData, lang: Language) -> Table:
    rows = []
    for c in d.claims:
        f, unit = _unit_factor(c["unit"])
        rows.append([c["run_group"], unit, lang.num(_mul(c["claimed_sigma"], f), 2),
                     c["claim_source"] or DASH, lang.num(_mul(c["verified_sigma"], f), 2),
                     lang.num(c["verified_to_claimed"], 2), lang.yes_no(c["overclaimed"])])
    header = ["group", "unit", "claimed_sigma", "claim_source", "sigma_verified",
              "verified_to_claimed", "overclaimed"]
    return Table("claims", lang.t("claims"), [lang.t(h) for h in header], rows,
                 [False, False, True, False, True, True, False])


def _parameters(d: BlockReportData, lang: Language) -> Table:
    rows = [[p["name"], p["kind"], lang.num(p["value"], 5), lang.num(p["sigma"], 5),
             lang.num(p["t"], 2), lang.yes_no(p["significant"])] for p in d.parameters]
    header = ["parameter", "kind", "value", "sigma", "t", "significant"]
    return Table("parameters", lang.t("parameters"), [lang.t(h) for h in header], rows,
                 [False, False, True, True, True, False])


def _check_points(d: BlockReportData, lang: Language) -> Table:
    from reports.acceptance import check_rmse

    rows = [[c["point"], *(lang.num(_mul(c[f"d{a}"], CM), 1) for a in "xyz")]
            for c in d.check_points]
    footer = [[lang.t("rmse"), *(lang.num(_mul(check_rmse(d, a), CM), 1) for a in "xyz")]] \
        if rows else []
    return Table("check-points", lang.t("check_points"),
                 [lang.t(h) for h in ("point", "dx", "dy", "dz")], rows,
                 [False, True, True, True], footer)


def _rejected(d: BlockReportData, lang: Language) -> Table:
    rows = []
    for o in d.rejected:
        f, unit = _unit_factor("m" if o["kind"] in ("gnss", "control") else
                               ("um" if o["kind"] == "image" else "deg"))
        rows.append([str(o["rejected_round"]), o["kind"], o["group_name"] or DASH,
                     o["photo"] or DASH, o["point"] or DASH, o["component"], unit,
                     lang.num(_mul(o["residual"], f), 2), lang.num(_mul(o["sigma"], f), 2),
                     lang.num(o["rejection_w"], 2)])
    header = ["round", "kind", "group", "photo", "point", "component", "unit", "residual",
              "sigma", "rejection_w"]
    return Table("rejected", lang.t("rejected"), [lang.t(h) for h in header], rows,
                 [True] + [False] * 6 + [True] * 3)


def _control(d: BlockReportData, lang: Language) -> Table:
    rows = [[c["point"], c["use"], *(lang.num(c[f"redundancy_{a}"], 2) for a in "xyz"),
             *(lang.num(_mul(c[f"mdb_{a}"], CM), 1) for a in "xyz"),
             lang.num(_mul(c["max_mdb"], CM), 1), lang.num(c["max_abs_w"], 2)]
            for c in d.control[:WEAKEST_CONTROL]]
    header = [lang.t("point"), lang.t("use"), lang.t("r_x"), lang.t("r_y"), lang.t("r_z"),
              "MDB X [cm]", "MDB Y [cm]", "MDB Z [cm]", lang.t("max_mdb_cm"), "|w| max"]
    return Table("control", lang.t("weakest_control"), header, rows, [False] * 2 + [True] * 8)


def _plots(d: BlockReportData, lang: Language, spec: AcceptanceSpec) -> list[Plot]:
    rel = spec.reliability
    plots = [Plot("plot-centres", lang.t("map_centres"), block_plots.map_centres(d, lang, rel))]
    if len(d.image_redundancy):
        plots.append(Plot("plot-image-redundancy", lang.t("map_image_redundancy"),
                          block_plots.map_image_redundancy(d, lang)))
    if d.w_histograms:
        plots.append(Plot("plot-w", lang.t("w_histograms"),
                          block_plots.w_histograms(d.w_histograms, lang, rel.w_critical)))
    if d.r_histograms:
        plots.append(Plot("plot-r", lang.t("r_histograms"),
                          block_plots.r_histograms(d.r_histograms, lang, rel)))
    if d.centres:
        plots.append(Plot("plot-gnss", lang.t("gnss_profiles"),
                          block_plots.gnss_profiles(d, lang)))
    return plots


def block_report_html(d: BlockReportData, spec: AcceptanceSpec, lang: Language) -> str:
    """The HTML of the acceptance report of the block and run of ``d``."""
    b = d.block
    items = criteria(d, spec.limits_for(b["block"], b["photo_scale"]))
    verdict = overall(items)
    return render_html(
        "block.html", lang, title=f"{lang.t('block_report')} {b['block']}",
        spec_source=spec.source, verdict_key=verdict, verdict=lang.t(verdict),
        criteria=_criteria_table(items, lang), delivery=_delivery(d, lang),
        adjustment=_adjustment(d, lang), groups=_groups(d, lang, spec.reliability),
        claims=_claims(d, lang), parameters=_parameters(d, lang),
        check_points=_check_points(d, lang), rejected=_rejected(d, lang),
        rejected_note=any(o["rejection_w"] is None for o in d.rejected),
        control=_control(d, lang), plots=_plots(d, lang, spec))
