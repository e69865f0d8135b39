"""``atqc gis``: QGIS projects of the GIS layers and the archive-wide display CRS."""

from __future__ import annotations

from pathlib import Path

import typer

from qc.cli.output import out, print_json, reports_errors
from qc.errors import AtqcError

gis_app = typer.Typer(help="GIS layers: QGIS projects, the display CRS.", no_args_is_help=True)


@gis_app.command("project")
@reports_errors
def gis_project(block: str = typer.Argument(None, help="Block name, name@version or #id"),
                all_blocks: bool = typer.Option(False, "--all", help="Every archived block"),
                output: Path = typer.Option(..., "--out", help="The project file (.qgz)"),
                as_json: bool = typer.Option(False, "--json")) -> None:
    """Write a QGIS project with the block's (or the archive's) layers, styled by
    reliability class and w-test."""
    from qc.cli.actions import database
    from qc.gis.project import check_target, write_project

    if (block is None) == (not all_blocks):
        raise AtqcError("give a BLOCK or --all (not both)")
    check_target(output)
    written = write_project(None if all_blocks else block, output, database())
    crs = f"EPSG:{written.crs_srid}" if written.crs_srid else "local frame"
    if as_json:
        print_json({"path": str(written.path), "crs": crs, "groups": list(written.groups),
                    "layers": written.layers, "service": written.service,
                    "service_file": str(written.service_file)})
        return
    out.print(f"wrote {written.path}: {written.layers} layers in {len(written.groups)} "
              f"group(s), project CRS {crs}; it connects through the PostgreSQL service "
              f"{written.service!r} of {written.service_file} (start QGIS with "
              f"PGSERVICEFILE={written.service_file}, or copy the entry into "
              "~/.pg_service.conf)", highlight=False, soft_wrap=True)


@gis_app.command("crs")
@reports_errors
def gis_crs(set_: str = typer.Option(None, "--set", help="EPSG:CODE (or CODE) of the new "
                                                         "display CRS")) -> None:
    """The archive-wide CRS of the layers' display geometry; --set changes it (admin)."""
    from qc.cli.actions import database
    from qc.database.connection import connect
    from qc.gis.project import display_srid, set_display_srid

    with connect(database()) as conn:
        if set_ is None:
            srid = display_srid(conn)
        else:
            code = set_.upper().removeprefix("EPSG:")
            if not code.isdigit():
                raise AtqcError(f"--set {set_}: give an EPSG code, e.g. EPSG:2180")
            srid = set_display_srid(conn, int(code))
    out.print(f"EPSG:{srid}", highlight=False)
