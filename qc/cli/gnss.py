"""``atqc gnss-check``: the GNSS profiles checked against a photo-only adjustment, before
the QC run (see :mod:`solver.reliability.gnss_check`)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from qc.cli.output import err, out, print_json, print_table, reports_errors
from qc.errors import AtqcError

if TYPE_CHECKING:
    from qc.exchange.model import BlockFile
    from qc.runs.config import RunConfig
    from solver.block import Block
    from solver.reliability.gnss_check import GnssCheckResult, ModelTest, ProfileCheck

AXES = ("x", "y", "z")


class GnssCheckError(AtqcError):
    """A block whose GNSS profiles cannot be checked (the message says why)."""


def register(app: typer.Typer) -> None:
    app.command("gnss-check")(gnss_check)


@reports_errors
def gnss_check(block: str = typer.Argument(..., help="Block folder or .zip (exchange format), "
                                           "or an archived block: name, name@version or #id"),
               config: Path | None = typer.Option(
                   None, "--config", help="qc.toml: its [adjustment] for the photo-only run, "
                   "its [gnss_check] critical values"),
               apply: bool = typer.Option(
                   False, "--apply", help="A folder: write the recommended models into the "
                   "--config file's [adjustment.gnss.profiles] (created if missing); an "
                   "archived block: archive a new version with the profiles split and the "
                   "gross centres left out"),
               as_json: bool = typer.Option(False, "--json")) -> None:
    """Check the GNSS profiles before the adjustment: shift, drift and gross errors of the
    GNSS centres against a photo-only adjustment; recommends a model per profile."""
    from qc.runs.config import RunConfig
    from qc.runs.process import photo_only_config
    from solver.errors import SolverError
    from solver.reliability.gnss_check import check_gnss_profiles

    archived = not Path(block).exists()
    if archived and ("/" in block or block.lower().endswith(".zip")):
        raise typer.BadParameter(f"{block}: no such folder or file")
    if apply and config is None and not archived:
        raise typer.BadParameter("--apply writes into the --config file: give --config")
    settings = read_config(config) if config is not None and config.exists() else {}
    run_config = RunConfig.from_dict(settings)
    source, block_id = _source(block)
    solver_block = _solver_block(source)
    g = run_config.gnss_check
    try:
        result = check_gnss_profiles(solver_block, photo_only_config(run_config),
                                     w_critical=g.critical_w, neighbour_critical=g.critical)
    except SolverError as exc:
        raise GnssCheckError(f"GNSS check of block {solver_block.name}: {exc}") from None
    summary = check_summary(solver_block, result)
    if as_json:
        print_json(summary)
    else:
        _print(summary)
    if apply and block_id is not None:
        _archive_checked(source, block_id, solver_block, result, run_config)
    elif apply and config is not None:
        _apply(config, settings, summary)


def read_config(path: Path) -> dict[str, Any]:
    """The TOML of a qc.toml, checked as a QC configuration."""
    import tomllib

    from qc.runs.config import RunConfig

    try:
        text = path.read_text()
        RunConfig.from_toml(text)
    except OSError as exc:
        raise GnssCheckError(f"{path}: {exc.strerror}") from None
    except AtqcError as exc:
        raise GnssCheckError(f"{path}: {exc}") from None
    return tomllib.loads(text)


def with_profile_models(settings: dict[str, Any], models: dict[str, str]) -> dict[str, Any]:
    """``settings`` (a qc.toml) with ``models`` in ``[adjustment.gnss.profiles]``."""
    adjustment = dict(settings.get("adjustment", {}))
    gnss = dict(adjustment.get("gnss", {}))
    gnss["profiles"] = {**gnss.get("profiles", {}), **models}
    adjustment["gnss"] = gnss
    return {"version": 1, **settings, "adjustment": adjustment}


def _apply(path: Path, settings: dict[str, Any], summary: dict[str, Any]) -> None:
    import tomli_w

    from qc.runs.config import RunConfig

    models = {p["profile"]: p["recommended"] for p in summary["profiles"]}
    updated = with_profile_models(settings, models)
    RunConfig.from_dict(updated)
    try:
        path.write_text(tomli_w.dumps(updated))
    except OSError as exc:
        raise GnssCheckError(f"{path}: {exc.strerror}") from None
    err.print(f"wrote the models of {len(models)} profile(s) to {path} "
              "[adjustment.gnss.profiles]", highlight=False, soft_wrap=True)
    for p in summary["profiles"]:
        if p["splits"]:
            where = ", ".join(x["photo"] for x in p["splits"])
            err.print(f"warning: profile {p['profile']} changes its shift before {where}: "
                      "split it in the block (not done by --apply)", highlight=False,
                      soft_wrap=True)


def _source(ref: str) -> tuple[BlockFile, int | None]:
    """The block of a folder or .zip, else the archived block ``ref`` and its id."""
    path = Path(ref)
    if path.exists():
        from qc.exchange.reader import read_block

        return read_block(path), None
    from qc.archive.load import find_block, load_block_file
    from qc.cli.actions import database
    from qc.database.connection import connect

    with connect(database()) as conn:
        block_id = find_block(conn, ref)
        return load_block_file(conn, block_id), block_id


def _solver_block(block_file: BlockFile) -> Block:
    from qc.exchange.convert import to_solver_block
    from qc.runs.process import with_initial_values

    return with_initial_values(to_solver_block(block_file))


def load(ref: str) -> Block:
    """The solver block of a folder or .zip, else of the archived block ``ref``."""
    return _solver_block(_source(ref)[0])


def _archive_checked(source: BlockFile, block_id: int, block: Block,
                     result: GnssCheckResult, config: RunConfig) -> None:
    """Archive the checked version of archived block ``block_id`` (one transaction)."""
    from qc.archive.gnss_checked import checked_version, correction
    from qc.archive.load import block_version
    from qc.archive.store import archive_block
    from qc.cli.actions import database
    from qc.database.connection import connect
    from solver.reliability.gnss_stage import corrected_block

    checked, _, _, parts = corrected_block(block, config.adjustment_config, result)
    ids = block.photo_ids
    left_out = tuple(ids[e.photo] for p in result.profiles for e in p.gross_errors)
    fix = correction(checked, parts, left_out)
    if fix.empty:
        err.print(f"block {block.name}: no profile to split, no centre to leave out: no "
                  "version archived", highlight=False, soft_wrap=True)
        return
    said = [f"profile {p.profile} split at photo {ids[p.first_photo]} ({p.name} from there "
            f"on, model {p.model})" for p in parts if p.name != p.profile]
    said += [f"GNSS centre {photo} left out as a gross error" for photo in left_out]
    with connect(database()) as conn:
        version = block_version(conn, block_id)
        stored = archive_block(conn, checked_version(source, version, fix, "; ".join(said)),
                               new_version=True)
    out.print(f"archived {stored.name} version {stored.version} (GNSS-checked from version "
              f"{version}): " + "; ".join(said) + f"; version {version} keeps the block as "
              "delivered", highlight=False, soft_wrap=True)


def _xyz(values: Any) -> dict[str, float]:
    return {a: float(v) for a, v in zip(AXES, values, strict=True)}


def _test(t: ModelTest | None) -> dict[str, Any] | None:
    if t is None:
        return None
    return {"value": _xyz(t.value), "sigma": _xyz(t.sigma), "t": _xyz(t.t),
            "statistic": t.statistic,
            "critical": t.critical, "significant": t.significant}


def _profile(block: Block, p: ProfileCheck) -> dict[str, Any]:
    ids = block.photo_ids
    return {
        "profile": p.name, "model": p.model, "recommended": p.recommended,
        "centres": len(p.photos), "shift": _test(p.shift), "drift": _test(p.drift),
        "gross_errors": [{"photo": ids[e.photo], "component": AXES[e.component], "w": e.w,
                          "offset": _xyz(e.offset)} for e in p.gross_errors],
        "splits": [{"photo": ids[x.photo], "component": AXES[x.component], "w": x.w,
                    "jump": _xyz(x.jump), "sigma": _xyz(x.sigma)} for x in p.splits],
        "neighbours_flagged": [{"photos": [ids[a] for a in n.photos],
                                "difference": n.difference, "sigma": n.sigma,
                                "ratio": n.ratio} for n in p.neighbours if n.flagged],
        "vector_neighbours_flagged": [{"photos": [ids[a] for a in v.photos],
                                       "difference": _xyz(v.difference), "w": _xyz(v.w),
                                       "chi2": v.chi2, "chi2_critical": v.chi2_critical}
                                      for v in p.vectors if v.flagged],
        "neighbour_findings": [{"kind": f.kind, "photo": ids[f.photo],
                                "component": AXES[f.component], "w": f.w,
                                "size": _xyz(f.size)} for f in p.vector_findings],
        "variance_factor": p.variance_factor,
        "chosen": p.chosen, "reason": p.reason,
        "latency_s": _motion(p.latency), "lever_arm_m": _motion(p.lever_arm),
        "alternating_steps": None if p.alternating is None else p.alternating.text,
    }


def _motion(t: ModelTest | None) -> dict[str, Any] | None:
    """A time offset (one value, s) or lever arm (x, y, z in the camera frame, m)."""
    if t is None:
        return None
    if len(t.value) == 1:
        return {"value": float(t.value[0]), "sigma": float(t.sigma[0])}
    return {"value": _xyz(t.value), "sigma": _xyz(t.sigma)}


def check_summary(block: Block, result: GnssCheckResult) -> dict[str, Any]:
    """The JSON of ``atqc gnss-check`` (units: m, drift m/s)."""
    return {"block": block.name, "sigma0_photo_only": result.sigma0, "alpha": result.alpha,
            "w_critical": result.w_critical, "neighbour_critical": result.neighbour_critical,
            "profiles": [_profile(block, p) for p in result.profiles],
            "warnings": list(result.warnings)}


def _triple(t: dict[str, Any] | None, key: str, scale: float, digits: int) -> str:
    if t is None:
        return "-"
    return " ".join(f"{t[key][a] * scale:+.{digits}f}" for a in AXES).replace(
        "+", "" if key == "sigma" else "+")


def _print(s: dict[str, Any]) -> None:
    out.print(f"block {s['block']}: GNSS centres against a photo-only adjustment "
              f"(sigma0 {s['sigma0_photo_only']:.3f}), tests at alpha {s['alpha']:g}; snooping at "
              f"w {s['w_critical']:g} decides, the neighbour test at {s['neighbour_critical']:g} "
              "sigma is reported",
              highlight=False)
    rows = [{"profile": p["profile"], "centres": p["centres"], "model": p["model"],
             "recommended": p["recommended"],
             "shift X Y Z [m]": _triple(p["shift"], "value", 1.0, 3),
             "sigma [m]": _triple(p["shift"], "sigma", 1.0, 3),
             "max |t|": round(p["shift"]["statistic"], 1),
             "drift X Y Z [mm/s]": _triple(p["drift"], "value", 1000.0, 1),
             "sigma [mm/s]": _triple(p["drift"], "sigma", 1000.0, 1),
             "max |t| ": round(p["drift"]["statistic"], 1) if p["drift"] else None,
             "gross errors": ", ".join(e["photo"] for e in p["gross_errors"]),
             "split before": ", ".join(x["photo"] for x in p["splits"]),
             "neighbour test": "; ".join(f"{f['kind']} {f['photo']}"
                                         for f in p["neighbour_findings"])}
            for p in s["profiles"]]
    print_table(rows, title="GNSS profiles")
    for p in s["profiles"]:
        out.print(f"profile {p['profile']}: model {p['chosen']}: {p['reason']}",
                  highlight=False, soft_wrap=True)
        if p["alternating_steps"]:
            out.print(f"profile {p['profile']}: {p['alternating_steps']}", highlight=False,
                      soft_wrap=True)
    for w in s["warnings"]:
        err.print(f"warning: {w}", highlight=False, soft_wrap=True)
