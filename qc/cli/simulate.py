"""``atqc simulate``: a block design, simulated and written in the exchange format, or its
reliability predicted; the arguments are checked against what ``atqc import`` accepts."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import typer

from qc.cli import actions
from qc.cli.output import err, out, print_json, reports_errors
from qc.cli.progress import working
from qc.cli.results import print_prediction
from qc.exchange.metadata import PROFILE_MODELS
from qc.exchange.tables import check_name

TABLE1_SCALES = (13000, 19000, 26000)


def check_arguments(scale: float, strips: int, photos_per_strip: int, cross_strips: int,
                    seed: int, gcp_every: float | None, check_points: int,
                    tie_points: float | None, gnss_model: str, name: str | None) -> None:
    """Refuse, naming the option, what the simulator cannot build or import would refuse."""
    def need(ok: bool, option: str, rule: str, value: object) -> None:
        if not ok:
            raise typer.BadParameter(f"{option} {rule}, not {value}")

    need(math.isfinite(scale) and scale >= 100, "--scale", "must be a photo scale "
         "denominator of at least 100", scale)
    need(strips >= 1, "--strips", "must be at least 1", strips)
    need(photos_per_strip >= 2, "--photos-per-strip", "must be at least 2", photos_per_strip)
    need(cross_strips >= 0, "--cross-strips", "must be 0 or more", cross_strips)
    need(check_points >= 0, "--check-points", "must be 0 or more", check_points)
    need(seed >= 0, "--seed", "must be 0 or more", seed)
    need(gcp_every is None or (math.isfinite(gcp_every) and gcp_every > 0), "--gcp-every",
         "must be a number of photos > 0", gcp_every)
    need(tie_points is None or (math.isfinite(tie_points) and tie_points > 0), "--tie-points",
         "must be a number of points per photo > 0", tie_points)
    need(gnss_model in PROFILE_MODELS, "--gnss-model",
         f"must be one of {', '.join(PROFILE_MODELS)}", repr(gnss_model))
    if name is not None:
        need(bool(name.strip()), "--name", "must not be empty", repr(name))
        try:
            check_name(name, "--name")
        except ValueError as exc:
            raise typer.BadParameter(str(exc)) from None


def check_out_dir(out_dir: Path, force: bool) -> None:
    """Refuse to write into a file or a non-empty folder unless ``force``."""
    if out_dir.exists() and not out_dir.is_dir():
        raise typer.BadParameter(f"--out {out_dir} is a file, not a folder")
    if out_dir.is_dir() and any(out_dir.iterdir()) and not force:
        raise typer.BadParameter(f"--out {out_dir} is not empty; give --force to write "
                                 "into it (files of the same names are replaced)")


def uav_block(strips: int, photos_per_strip: int, seed: int, flying_height: float,
              lever_arm: str | None, latency: float, placed: dict[str, Any]) -> Any:
    """The design of ``atqc simulate --uav`` (:func:`solver.simulation.uav.uav_design`)."""
    from solver.simulation.uav import UAV_PIX4D_CAMERA, uav_design

    if not 10.0 <= flying_height <= 1000.0:
        raise typer.BadParameter(f"--flying-height must be 10-1000 m, got {flying_height:g}")
    if not (math.isfinite(latency) and abs(latency) <= 5.0):
        raise typer.BadParameter(f"--latency must be within +-5 s, got {latency:g}")
    arm = (0.0, 0.0, 0.0)
    if lever_arm is not None:
        try:
            arm = tuple(float(v) for v in lever_arm.split(","))  # type: ignore[assignment]
        except ValueError:
            arm = ()  # type: ignore[assignment]
        if len(arm) != 3 or not all(math.isfinite(v) and abs(v) <= 10 for v in arm):
            raise typer.BadParameter(f"--lever-arm takes X,Y,Z in m (each within +-10), got "
                                     f"{lever_arm!r}")
    return uav_design(strips=strips, photos_per_strip=photos_per_strip, seed=seed,
                      flying_height=flying_height, camera=UAV_PIX4D_CAMERA, lever_arm=arm,
                      gnss_latency=latency, **placed)


def placement(crs: str) -> dict[str, Any]:
    """The design's placement for ``--crs``: none for ``local``; for a projected CRS its
    EPSG code and the centre of its area of use (easting, northing)."""
    from pyproj import CRS, Transformer
    from pyproj.exceptions import CRSError

    if crs.strip().lower() == "local":
        return {}
    try:
        code = int(crs.upper().removeprefix("EPSG:"))
        system = CRS.from_epsg(code)
    except (ValueError, CRSError):
        raise typer.BadParameter(f"--crs must be 'local' or an EPSG code, got {crs!r}") from None
    area = system.area_of_use
    if not system.is_projected or area is None:
        raise typer.BadParameter(f"--crs: EPSG:{code} is not a projected CRS with an area of "
                                 "use (the simulated block is placed in one)")
    to_crs = Transformer.from_crs(4326, system, always_xy=True)
    centre = to_crs.transform(0.5 * (area.west + area.east), 0.5 * (area.south + area.north))
    return {"epsg": code, "epsg_centre": (float(centre[0]), float(centre[1]))}


def simulate_into(design: Any, out_dir: Path, name: str | None,
                  provenance: Any = None) -> Any:
    """Simulate and write the block into ``out_dir``; into a non-empty folder (``--force``)
    the files are written beside it first, then replace those of the same names."""
    import shutil
    import tempfile

    if not (out_dir.is_dir() and any(out_dir.iterdir())):
        return actions.simulate_block(design, out_dir, name, provenance)
    with tempfile.TemporaryDirectory(prefix=".atqc-sim-", dir=out_dir.parent) as tmp:
        sim = actions.simulate_block(design, Path(tmp) / "block", name, provenance)
        for entry in sorted((Path(tmp) / "block").iterdir()):
            target = out_dir / entry.name
            if target.is_dir() and not target.is_symlink():
                shutil.rmtree(target)
            elif target.exists() or target.is_symlink():
                target.unlink()
            shutil.move(str(entry), target)
    return sim


def register(app: typer.Typer) -> None:
    """Add ``atqc simulate`` to ``app``."""
    app.command("simulate")(simulate)


@reports_errors
def simulate(
    out_dir: Path | None = typer.Option(None, "--out", help="Folder to write the block into"),
    force: bool = typer.Option(False, "--force", help="Write into a non-empty --out folder"),
    predict: bool = typer.Option(False, "--predict",
                                 help="Predict the design's reliability (no measurements)"),
    as_json: bool = typer.Option(False, "--json", help="With --predict: JSON output"),
    scale: int = typer.Option(13000, help="Photo scale denominator (13000, 19000 or 26000 "
                              "take the method's Table 1 defaults)"),
    strips: int = typer.Option(5), photos_per_strip: int = typer.Option(14),
    cross_strips: int = typer.Option(0), seed: int = typer.Option(0),
    gcp_every: float | None = typer.Option(None, help="Photos per ground control point"),
    check_points: int = typer.Option(0),
    tie_points: float | None = typer.Option(None, help="Tie points per photo"),
    gnss_model: str = typer.Option("shift", help="none, shift or shift+drift"),
    imu: bool = typer.Option(False, "--imu/--no-imu"),
    gnss: bool = typer.Option(True, "--gnss/--no-gnss"),
    camera: str = typer.Option("film-153", help="film-153 or a digital preset"),
    name: str | None = typer.Option(None, help="Block name (default sim-SCALE-SEED)"),
    crs: str = typer.Option("local", help="local, or the EPSG code of a projected CRS: the "
                            "block is placed at the centre of its area of use (ellipsoidal "
                            "heights)"),
    contractor: str | None = typer.Option(None, help="Contractor written into block.toml"),
    project: str | None = typer.Option(None, help="Project written into block.toml"),
    flown: str | None = typer.Option(None, help="Date flown, YYYY-MM-DD, for block.toml"),
    uav: bool = typer.Option(False, "--uav", help="An RTK UAV block: serpentine strips flown "
                             "as one GNSS profile with exposure times, 80/70 % overlap, a "
                             "Pix4D-calibrated 35 mm camera, 11 GCPs and 2 check points, "
                             "a-priori sigmas 2.5x optimistic (--scale and --camera unused)"),
    flying_height: float = typer.Option(100.0, help="With --uav: flying height above ground, m"),
    lever_arm: str | None = typer.Option(None, help="With --uav: the GNSS antenna's offset in "
                                         "the camera frame, X,Y,Z m"),
    latency: float = typer.Option(0.0, help="With --uav: camera-GNSS time offset, s (the GNSS "
                                  "centre is where the antenna was this long after exposure)"),
) -> None:
    """Simulate a block design and write it in the exchange format (truth beside it)."""
    from qc.formats.options import Provenance
    from solver.simulation.simulate import CAMERAS, BlockDesign, design_for_scale

    provenance = Provenance.parse(contractor, project, flown)
    placed = placement(crs)

    if camera not in CAMERAS:
        raise typer.BadParameter(f"--camera must be one of {', '.join(CAMERAS)}, not {camera!r}")
    check_arguments(scale, strips, photos_per_strip, cross_strips, seed, gcp_every,
                    check_points, tie_points, gnss_model, name)
    if out_dir is None and not predict:
        raise typer.BadParameter("give --out DIR (or --predict)")
    if out_dir is not None:
        check_out_dir(out_dir, force)
    overrides: dict[str, Any] = dict(strips=strips, photos_per_strip=photos_per_strip,
                                     cross_strips=cross_strips, seed=seed, imu=imu,
                                     check_points=check_points, gnss_model=gnss_model,
                                     gnss=gnss, camera=CAMERAS[camera], **placed)
    if gcp_every is not None:
        overrides["photos_per_gcp"] = gcp_every
    if tie_points is not None:
        overrides["tie_points_per_photo"] = tie_points
    if uav:
        design = uav_block(strips, photos_per_strip, seed, flying_height, lever_arm, latency,
                           placed)
    elif scale in TABLE1_SCALES:
        design = design_for_scale(scale, **overrides)
    else:
        design = BlockDesign(photo_scale=float(scale), **overrides)
    if predict:
        with working("predicting the design's reliability"):
            result = actions.predict_design(design)
        if as_json:
            print_json(result)
        else:
            print_prediction(result)
        if out_dir is None:
            return
    assert out_dir is not None
    with working(f"simulating {strips} x {photos_per_strip} photos"):
        sim = simulate_into(design, out_dir, name, provenance)
    b = sim.block
    (err if as_json else out).print(
        f"wrote {out_dir}: {b.n_photos} photos, {b.n_points} points, "
        f"{len(b.image.photo)} image measurements, {len(b.control.point)} control/check, "
        f"{len(b.gnss.photo)} GNSS, {len(b.imu.photo)} IMU", highlight=False)
