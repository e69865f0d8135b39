"""Matplotlib figures as inline SVG, byte for byte the same for the same data.

The SVG carries no date and its element ids come from a fixed salt, so a report rendered
again from the same archive state has the same bytes; text is drawn as paths, so the SVG
needs no font where it is viewed.
"""

from __future__ import annotations

import io
import re
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
from matplotlib.figure import Figure

STYLE: Any = {
    "svg.hashsalt": "atqc-report",
    "svg.fonttype": "path",
    "font.family": "DejaVu Sans",
    "font.size": 8.0,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "figure.dpi": 100,
    "text.parse_math": False,  # names as delivered ("$G1$") are text, not mathtext
}

CLASS_COLOURS = {"good": "#1a9850", "fair": "#fdae61", "insufficient": "#d73027",
                 None: "#9e9e9e"}
"""Colours of the reliability classes (and of no class)."""


@contextmanager
def figure(width: float = 7.0, height: float = 4.5, **subplots: Any) -> Iterator[
        tuple[Figure, Any]]:
    """A figure with axes in the report's style, closed afterwards."""
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(figsize=(width, height), **subplots)
        try:
            yield fig, axes
        finally:
            plt.close(fig)


_XML_HEAD = re.compile(r"^<\?xml[^>]*>\s*(<!DOCTYPE[^>]*>\s*)?", re.DOTALL)


def to_svg(fig: Figure, title: str) -> str:
    """The figure as an ``<svg>`` element for inline use, with ``title`` as its accessible
    name."""
    buf = io.StringIO()
    with plt.rc_context(STYLE):
        fig.savefig(buf, format="svg", bbox_inches="tight", metadata={"Date": None})
    svg = _XML_HEAD.sub("", buf.getvalue())
    return svg.replace("<svg ", f'<svg role="img" aria-label="{_attr(title)}" ', 1)


def _attr(text: str) -> str:
    return (text.replace("&", "&amp;").replace('"', "&quot;").replace("<", "&lt;")
            .replace(">", "&gt;"))
