"""HTML of the reports (Jinja2 templates in ``reports/templates``, the style sheet inlined, the
plots as inline SVG: one self-contained file) and the PDF of the same HTML (headless
Chromium's print-to-PDF: what a browser shows is what the PDF holds)."""

from __future__ import annotations

import os
import pwd
import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import jinja2
from markupsafe import Markup

from qc.errors import AtqcError
from reports.archive import sha256_hex
from reports.labels import Language


@dataclass(frozen=True)
class Table:
    """A table of a report: ``id`` (the HTML element id), caption, header cells, rows of
    cells already formatted for the language, and per-column alignment (numbers right)."""

    id: str
    caption: str
    header: list[str]
    rows: list[list[str]]
    numeric: list[bool] = field(default_factory=list)
    footer: list[list[str]] = field(default_factory=list)
    row_classes: list[str] = field(default_factory=list)


@dataclass(frozen=True)
class Plot:
    """A plot of a report: ``id``, caption and the SVG element."""

    id: str
    caption: str
    svg: str

    @property
    def markup(self) -> Markup:
        return Markup(self.svg)


def _environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.PackageLoader("reports", "templates"),
        autoescape=jinja2.select_autoescape(["html"]),
        undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
        keep_trailing_newline=True)


def render_html(template: str, lang: Language, **context: Any) -> str:
    """The report ``template`` rendered with ``context``; no date or time goes in, so the
    same archive state gives the same bytes."""
    css = resources.files("reports").joinpath("templates", "report.css").read_text()
    return _environment().get_template(template).render(lang=lang, t=lang.t, css=Markup(css),
                                                        **context)


def sha256(html: str) -> str:
    """The SHA-256 (hex) of a report's HTML as stored (UTF-8)."""
    return sha256_hex(html.encode())


class PdfError(AtqcError):
    """The PDF of a report could not be made (no browser, or the browser failed)."""


def browser() -> str:
    """The headless browser that prints the PDFs: ``ATQC_CHROMIUM``, else ``chromium``."""
    found = os.environ.get("ATQC_CHROMIUM") or shutil.which("chromium") or \
        shutil.which("chromium-browser")
    if not found:
        raise PdfError("no chromium to print the PDF with: install the Debian package "
                       "chromium (`make setup` does) or set ATQC_CHROMIUM")
    return found


@contextmanager
def browser_workdir() -> Iterator[Path]:
    """A temporary folder for the browser's page, profile and output. As root it is made
    under /tmp and handed to the unprivileged system account the browser runs as."""
    root = os.geteuid() == 0
    with tempfile.TemporaryDirectory(prefix="atqc-pdf-", dir="/tmp" if root else None) as tmp:
        if root:
            owner = pwd.getpwnam(_browser_account())
            os.chown(tmp, owner.pw_uid, owner.pw_gid)
        yield Path(tmp)


def _browser_account() -> str:
    from qc.database.cluster import service_account

    return service_account()


def browser_command(workdir: Path, url: str, *action: str) -> list[str]:
    """A headless Chromium command line for ``url`` with its sandbox, a user-data directory
    of its own in ``workdir`` (:func:`browser_workdir`) so runs share no state; as root it
    runs as an unprivileged system account (Chromium's sandbox refuses root)."""
    command = [browser(), "--headless", "--disable-gpu", "--no-first-run",
               "--disable-extensions", "--hide-scrollbars", f"--user-data-dir={workdir}/profile",
               *action, url]
    if os.geteuid() == 0:
        command = ["runuser", "-u", _browser_account(), "--", "env", f"HOME={workdir}",
                   *command]
    return command


def html_to_pdf(html: str, timeout: float = 120.0) -> bytes:
    """The PDF of a report's HTML: headless Chromium's print-to-PDF (A4 from the style
    sheet, no header or footer; the SVG plots stay vectors)."""
    with browser_workdir() as tmp:
        page, pdf = tmp / "report.html", tmp / "report.pdf"
        page.write_text(html, encoding="utf-8")
        os.chmod(page, 0o644)
        command = browser_command(tmp, page.as_uri(), "--no-pdf-header-footer",
                                  f"--print-to-pdf={pdf}")
        try:
            done = subprocess.run(command, capture_output=True, text=True, timeout=timeout,
                                  stdin=subprocess.DEVNULL)
        except subprocess.TimeoutExpired:
            raise PdfError(f"chromium did not print the PDF within {timeout:.0f} s") from None
        if not pdf.is_file() or pdf.stat().st_size == 0:
            raise PdfError(f"chromium printed no PDF (exit {done.returncode}): "
                           f"{done.stderr.strip()[-500:]}")
        return pdf.read_bytes()
