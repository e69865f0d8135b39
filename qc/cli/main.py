"""The ``atqc`` command line: parses arguments, calls :mod:`qc.cli.actions`, prints results."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

import typer

from qc.cli import actions
from qc.cli.gis import gis_app
from qc.cli.gnss import register as register_gnss
from qc.cli.output import (
    ProgressDisplay,
    err,
    limited,
    out,
    print_json,
    print_rows,
    reports_errors,
    show_warnings_briefly,
    warn,
)
from qc.cli.plan import register as register_plan
from qc.cli.progress import working
from qc.cli.queries import qc_app
from qc.cli.report import register as register_reports
from qc.cli.results import print_run, print_summary
from qc.cli.simulate import register as register_simulate
from qc.errors import AdjustmentError, AlreadyArchivedError

app = typer.Typer(help="Quality control of aerial-triangulation blocks.", no_args_is_help=True,
                  add_completion=False, pretty_exceptions_enable=False)
db_app = typer.Typer(help="The database: private cluster or ATQC_DATABASE_URL.",
                     no_args_is_help=True)
app.add_typer(db_app, name="db")
app.add_typer(qc_app, name="qc")
register_reports(app)
register_plan(app)
register_gnss(app)
register_simulate(app)
app.add_typer(gis_app, name="gis")
show_warnings_briefly()


def _version(value: bool) -> None:
    if value:
        from importlib.metadata import version

        out.print(f"atqc {version('atqc')}", highlight=False)
        raise typer.Exit()


@app.callback()
def main_options(show_version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True,
        help="Print the version and exit"),
        start: bool = typer.Option(False, "--start", help="Start this user's private "
                                   "cluster when it is stopped")) -> None:
    """Quality control of aerial-triangulation blocks."""
    if start:
        from qc.database.cluster import START_ON_DEMAND

        os.environ[START_ON_DEMAND] = "1"  # worker processes of a pool inherit it


@db_app.command("init")
@reports_errors
def db_init() -> None:
    """Make this user's private cluster (when missing), start and migrate it; prints its URL."""
    out.print(actions.db_init(), highlight=False)


@db_app.command("start")
@reports_errors
def db_start() -> None:
    """Start this user's private cluster (made by `atqc db init`) and migrate it; prints its
    URL."""
    out.print(actions.db_start(), highlight=False)


@db_app.command("stop")
@reports_errors
def db_stop() -> None:
    """Stop the private cluster."""
    from qc.database import cluster

    out.print("stopped" if cluster.stop() else "not running")


@db_app.command("status")
@reports_errors
def db_status(as_json: bool = typer.Option(False, "--json")) -> None:
    """Where the database is, whether it runs, and its schema revision."""
    s = actions.db_status()
    data = {"url": s.url, "private": s.private, "home": s.home, "running": s.running,
            "revision": s.revision, "head": s.head, "error": s.error,
            "warnings": list(s.warnings)}
    if as_json:
        print_json(data)
        return
    for k, v in data.items():
        if v is not None and k != "warnings":
            out.print(f"{k:9} {v}", highlight=False, soft_wrap=True)
    for w in s.warnings:
        warn(w)


@db_app.command("upgrade")
@reports_errors
def db_upgrade(revision: str = typer.Argument("head")) -> None:
    """Migrate the schema (to the newest revision by default)."""
    out.print(f"schema at revision {actions.db_upgrade(revision)}")


@db_app.command("url")
@reports_errors
def db_url(libpq: bool = typer.Option(False, "--libpq", help="The postgresql:// form psql, "
                                       "libpq and GDAL take")) -> None:
    """Print the database URL (starting the private cluster when needed): SQLAlchemy's
    postgresql+psycopg:// form, or with --libpq the postgresql:// form."""
    from qc.database.connection import libpq_url

    url = actions.database()
    out.print(libpq_url(url) if libpq else url, highlight=False, soft_wrap=True)


@app.command("import")
@reports_errors
def import_(path: Path = typer.Argument(..., help="Block folder or .zip"),
            new_version: bool = typer.Option(False, "--new-version",
                                             help="Archive as a new version of the block"),
            skip_archived: bool = typer.Option(False, "--skip-archived",
                                               help="Not an error when this source is archived"),
            fmt: str | None = typer.Option(None, "--format", help="exchange, bingo, "
                                           "photomodeler, text, colmap, pix4d or metashape "
                                           "(detected when unambiguous)"),
            crs: str | None = typer.Option(None, help="local, EPSG or EPSG+EPSG"),
            name: str | None = typer.Option(None, help="Block name"),
            scale: float | None = typer.Option(None, help="Photo scale denominator"),
            sigma: list[str] | None = typer.Option(None, help="KIND=SIGMA a-priori sigma "
                                                   "(image um, control m H,V, gnss m, imu)"),
            pixel_size: float | None = typer.Option(None, help="Pixel size, mm (COLMAP, "
                                                    "Metashape; Pix4D without its image sizes)"),
            preset: list[str] | None = typer.Option(
                None, help="NAME[=FILE] a text export's known layout, so atqc-text.toml needs no "
                "file table for it (metashape-reference=FILE, odm-gcp, odm-geo; implies "
                "--format text)"),
            gnss_model: str | None = typer.Option(
                None, help="none, shift or shift+drift: the GNSS profiles' model where the "
                "delivery does not state it (default shift)"),
            contractor: str | None = typer.Option(None, help="Who delivered the block, where "
                                                  "the delivery does not say"),
            project: str | None = typer.Option(None, help="The project (contract) it was "
                                               "delivered for, where the delivery does not say"),
            flown: str | None = typer.Option(None, help="The date it was flown, YYYY-MM-DD, "
                                             "where the delivery does not say")
            ) -> None:
    """Archive a delivered block (exchange format or a contractor's format), one transaction."""
    from qc.cli.format_actions import import_delivery, import_options
    from qc.formats.options import Provenance

    with working(f"importing {path.name}"):
        imported = import_delivery(path, fmt,
                                   import_options(name, scale, crs, sigma, pixel_size,
                                                  preset, gnss_model,
                                                  Provenance.parse(contractor, project, flown)),
                                   new_version=new_version, skip_archived=skip_archived)
    if imported.detected:
        err.print(f"format: {imported.format} (detected)", highlight=False)
    a = imported.archived
    if isinstance(a, AlreadyArchivedError):
        out.print(f"already archived as block {a.name!r} version {a.version}", highlight=False)
        return
    counts = ", ".join(f"{v} {k.replace('_', ' ')}" for k, v in a.counts.items())
    out.print(f"archived block {a.name!r} version {a.version} (id {a.block_id}): {counts} "
              f"in {a.seconds:.2f} s", highlight=False)
    if a.reading is not None:
        out.print(a.reading.summary(), highlight=False)
        loud = a.reading.warning()
        if loud:
            warn(loud)


@app.command("export")
@reports_errors
def export(block: str = typer.Argument(..., help="Block name, name@version or #id"),
           path: Path = typer.Argument(..., help="Output folder; - writes a tar stream of "
                                       "the folder's files to stdout"),
           fmt: str = typer.Option("exchange", "--format", help="exchange, bingo or colmap")
           ) -> None:
    """Write an archived block in the exchange format (as delivered), as BINGO or COLMAP."""
    from qc.cli.format_actions import export_delivery, export_tar

    if str(path) == "-":
        if sys.stdout.isatty():
            raise typer.BadParameter("export to - writes a tar stream: pipe it (e.g. "
                                     "| tar -x -C DIR) or give a folder")
        notes, files = export_tar(block, fmt, sys.stdout.buffer)
        sys.stdout.flush()
        written = f"{files} files as a tar stream to stdout"
    else:
        folder, notes = export_delivery(block, path, fmt)
        written = str(folder)
    for note in notes:
        err.print(f"note: {note}", highlight=False, soft_wrap=True)
    (err if str(path) == "-" else out).print(f"wrote {written}", highlight=False)


@app.command("blocks")
@reports_errors
def blocks(as_json: bool = typer.Option(False, "--json"),
           as_csv: bool = typer.Option(False, "--csv")) -> None:
    """List archived blocks with their photo, point and measurement counts."""
    print_rows(actions.blocks(), as_json, as_csv, "Archived blocks")


def _load_config(path: Path | None) -> Any:
    from qc.runs.config import RunConfig

    if path is None:
        return RunConfig()
    try:
        return RunConfig.from_toml(path.read_text())
    except OSError as exc:
        raise typer.BadParameter(f"{path}: {exc.strerror}") from None


@app.command("run")
@reports_errors
def run(block: str = typer.Argument(..., help="Block name, name@version or #id"),
        config: Path | None = typer.Option(None, "--config", help="qc.toml"),
        priority: int = typer.Option(0),
        wait: bool = typer.Option(False, "--wait", help="Show progress until the run ends")
        ) -> None:
    """Queue a QC adjustment run of an archived block."""
    run_id = actions.queue_run(block, _load_config(config), priority)
    out.print(f"queued run {run_id}", highlight=False)
    if wait:
        _follow(run_id)


def _follow(run_id: int, poll: float = 0.5) -> None:
    """Show the run's progress on stderr until it ends, then the run; exit 1 unless it
    succeeded. A queued run that no live worker claims is said so (once)."""
    import time

    display = ProgressDisplay(f"run {run_id}")
    told: str | None = None
    with display:
        while True:
            r = actions.run_status(run_id)
            if r["status"] in ("succeeded", "failed", "cancelled"):
                break
            if r["status"] == "queued":
                notice = actions.waiting_notice(run_id)
                if notice and notice != told:
                    told = notice
                    err.print(f"atqc: {notice} (still waiting)", highlight=False,
                              soft_wrap=True)
                display.say("queued")
            else:
                display({"status": r["status"], **(r["progress"] or {})})
            time.sleep(poll)
    _print_run(r)
    if r["status"] != "succeeded":
        raise typer.Exit(1)


def _print_run(r: dict[str, Any]) -> None:
    details = actions.run_details(r["id"]) if r["summary"] else None
    notice = actions.waiting_notice(r["id"]) if r["status"] == "queued" else None
    print_run(r, details, notice)


@app.command("adjust")
@reports_errors
def adjust(path: Path = typer.Argument(..., help="Block folder or .zip (exchange format)"),
           config: Path | None = typer.Option(None, "--config", help="qc.toml"),
           as_json: bool = typer.Option(False, "--json"),
           observations: Path | None = typer.Option(
               None, "--observations", help="CSV file: one row per observation component"),
           eo: Path | None = typer.Option(
               None, "--eo", help="adjusted orientations with sigmas (CSV, or .gpkg)"),
           points: Path | None = typer.Option(
               None, "--points", help="adjusted points with sigmas (CSV, or .gpkg)"),
           ) -> None:
    """QC-adjust a block from its files, without any database, and print the summary.
    Exits 1 with a message when the block cannot be adjusted or did not converge."""
    with ProgressDisplay(f"adjusting {path.name}") as progress:
        result = actions.adjust_folder(path, _load_config(config), progress)
    if observations is not None:
        n = actions.write_observations(result, observations)
        err.print(f"wrote {n} observation rows to {observations}", highlight=False)
    for line in actions.write_adjusted(result, eo, points):
        err.print(line, highlight=False)
    if as_json:
        print_json(result.summary)
    else:
        details = actions.adjusted_details(result)
        print_summary(result.summary, details["rejected"], details["check_points"])
    if not result.summary["converged"]:
        raise AdjustmentError(f"{path}: the final adjustment did not converge (see its "
                              "warnings); its values are not a solution")


@app.command("runs")
@reports_errors
def runs(block: str | None = typer.Argument(None), limit: int = typer.Option(50),
         as_json: bool = typer.Option(False, "--json"),
         as_csv: bool = typer.Option(False, "--csv")) -> None:
    """List QC runs (newest first) with their status."""
    if limit < 1:
        raise typer.BadParameter(f"--limit must be at least 1, not {limit}")
    print_rows(limited(actions.list_runs(block, limit + 1), limit), as_json, as_csv, "QC runs")


@app.command("status")
@reports_errors
def status(run_id: int = typer.Argument(...), as_json: bool = typer.Option(False, "--json"),
           wait: bool = typer.Option(False, "--wait")) -> None:
    """Show a run: status, progress, error and summary."""
    if wait:
        _follow(run_id)
        return
    r = actions.run_status(run_id)
    if as_json:
        print_json(r)
    else:
        _print_run(r)


@app.command("worker")
@reports_errors
def worker(concurrency: int = typer.Option(1, help="Worker processes"),
           once: bool = typer.Option(False, "--once", help="Stop after one run (exit status 1 "
                                     "when it did not succeed)"),
           drain: bool = typer.Option(False, "--drain", help="Stop when the queue is empty"),
           lease: float = typer.Option(60.0, help="Lease in seconds"),
           retry_delay: float = typer.Option(30.0, help="Seconds before a failed attempt is "
                                             "claimed again (doubled for each attempt)")
           ) -> None:
    """Claim queued QC runs and process them (any number of workers may share a database)."""
    options: dict[str, Any] = {"once": once, "drain": drain, "lease_seconds": lease,
                               "retry_seconds": retry_delay}
    if concurrency <= 1:
        if actions.work(**options) == 0 and once:
            raise typer.Exit(1)
        return
    _supervise(concurrency, options)


def _supervise(concurrency: int, options: dict[str, Any]) -> None:
    """Run worker processes; SIGTERM or SIGINT is passed on to them (each gives its run back
    to the queue) and they are waited for. A child also stops when this process dies."""
    import multiprocessing
    import signal

    ctx = multiprocessing.get_context("spawn")
    procs = [ctx.Process(target=_child_work, kwargs=options) for _ in range(concurrency)]

    def forward(signum: int, frame: object) -> None:
        for p in procs:
            if p.pid is not None and p.is_alive():
                os.kill(p.pid, signal.SIGTERM)

    previous = {s: signal.signal(s, forward) for s in (signal.SIGTERM, signal.SIGINT)}
    try:
        for p in procs:
            p.start()
        for p in procs:
            p.join()
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _child_work(**options: Any) -> None:
    import ctypes
    import signal

    pr_set_pdeathsig = 1  # Linux: SIGTERM to this process when its parent dies
    ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, signal.SIGTERM)
    # Ctrl-C reaches the pool as the parent's SIGTERM; until the worker installs its own
    # handlers, a SIGINT would only print a traceback
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    actions.work(**options)


@app.command("cancel")
@reports_errors
def cancel(run_id: int = typer.Argument(..., help="A queued or running run")) -> None:
    """Cancel a run (admins): a queued run is not claimed, a running one's results are
    discarded."""
    was = actions.cancel_run(run_id)
    out.print(f"run {run_id} cancelled (was {was})")


@app.command("requeue")
@reports_errors
def requeue(run_id: int = typer.Argument(..., help="A failed or cancelled run")) -> None:
    """Queue a failed or cancelled run again, with all its attempts (admins)."""
    was = actions.requeue_run(run_id)
    out.print(f"run {run_id} queued again (was {was})")


def main() -> None:
    app()


if __name__ == "__main__":
    main()
