"""Hostile values a delivery may hold: names that print as other names, coordinates no place
on earth has, names that mathtext or rich markup would interpret. Each is refused with its
file and line, or rendered literally."""

from __future__ import annotations

import io
import shutil
from pathlib import Path

import pytest
from rich.console import Console

from qc.errors import FormatError
from qc.exchange.reader import read_block
from qc.formats import read_format
from tests.unit.test_formats_bingo import FIXTURE as BINGO
from tests.unit.test_formats_bingo import OPTIONS as BINGO_OPTIONS


def _edited(src: Path, dst: Path, file: str, old: str, new: str) -> Path:
    shutil.copytree(src, dst)
    text = (dst / file).read_text()
    assert old in text
    (dst / file).write_text(text.replace(old, new, 1))
    return dst


@pytest.mark.parametrize(("file", "old", "new", "message"), [
    ("image_points.csv", "1001,1000,", "1001,10\u202e00,",
     "image_points.csv:2: 'point': id '10\\\\u202e00' holds an invisible or bidirectional "
     "character U+202E"),
    ("control.csv", "1000,control,", "10\u200b00,control,",
     "control.csv:2: 'point': id '10\\\\u200b00' holds an invisible or bidirectional"),
    ("control.csv", "1000,control,636208.067,", "1000,control,1e300,",
     "control.csv:2: 'X': 1e+300 m is beyond any physical coordinate"),
    ("control.csv", "636208.067,485081.428,121.134", "636208.067,485081.428,2e5",
     "control.csv:2: 'Z': 200000 m is beyond any physical coordinate (heights"),
])
def test_the_exchange_reader_refuses_with_file_and_line(sample_block: Path, tmp_path: Path,
                                                        file: str, old: str, new: str,
                                                        message: str) -> None:
    d = _edited(sample_block, tmp_path / "b", file, old, new)
    with pytest.raises(FormatError) as exc:
        read_block(d)
    assert message in str(exc.value), str(exc.value)


@pytest.mark.parametrize(("old", "new", "message"), [
    ("CONT 1001 5000.000", "CONT 1001 5e300", "geoin.dat:6: 5e+300 m is beyond any physical"),
    ("CONT 1001", "CONT 10\u202e01", "holds an invisible or bidirectional character U+202E"),
])
def test_a_format_reader_refuses_with_file_and_line(tmp_path: Path, old: str, new: str,
                                                    message: str) -> None:
    d = _edited(BINGO, tmp_path / "b", "geoin.dat", old, new)
    with pytest.raises(FormatError) as exc:
        read_format(d, "bingo", BINGO_OPTIONS)
    assert message in str(exc.value), str(exc.value)


def test_the_progress_display_takes_paths_literally() -> None:
    from qc.cli.progress import spinner

    buffer = io.StringIO()
    console = Console(file=buffer, force_terminal=True, width=200)
    with spinner(console) as progress:
        progress.add_task("importing [red]x[/red] [link=file:///etc/passwd]y[/link]")
        progress.refresh()
    shown = buffer.getvalue()
    assert "[red]x[/red]" in shown and "[link=file:///etc/passwd]y[/link]" in shown
    assert "\x1b]8;" not in shown  # no OSC 8 hyperlink reached the terminal


def test_plots_render_names_literally(tmp_path: Path) -> None:
    from reports.svgplot import figure

    with figure() as (fig, ax):
        ax.plot([0, 1], [0, 1], label="$\\undefined{x}$ group")
        ax.set_title("$G1$ and $$ and $\\frac{1}{$")
        ax.legend()
        fig.savefig(tmp_path / "p.svg")
    assert (tmp_path / "p.svg").stat().st_size > 0


def test_terminal_text_loses_invisible_characters() -> None:
    from qc.cli.text import clean

    assert clean("G\u202e1\u200b0\u2066x") == "G\ufffd1\ufffd0\ufffdx"


def test_an_image_size_no_camera_has_is_refused_with_its_line(tmp_path: Path) -> None:
    from tests.unit.test_formats_colmap import FIXTURE as COLMAP
    from tests.unit.test_formats_colmap import OPTIONS as COLMAP_OPTIONS

    d = _edited(COLMAP, tmp_path / "c", "cameras.txt", "1 SIMPLE_PINHOLE 6000 4000",
                "1 SIMPLE_PINHOLE 12345678901234567890 4000")
    with pytest.raises(FormatError, match=r"cameras\.txt:\d+: WIDTH and HEIGHT must be from 1"):
        read_format(d, "colmap", COLMAP_OPTIONS)


def test_a_file_that_is_not_utf8_is_refused_with_its_line(sample_block: Path,
                                                          tmp_path: Path) -> None:
    d = _edited(sample_block, tmp_path / "b", "image_points.csv", "1001,1001,", "1001,1001,")
    data = (d / "image_points.csv").read_bytes().replace(b"1001,1001,", b"1001,10\xff01,", 1)
    (d / "image_points.csv").write_bytes(data)
    with pytest.raises(FormatError, match=r"image_points\.csv:3: not UTF-8 text \(invalid "
                       r"start byte at byte 8 of the line\)"):
        read_block(d)
    b = _edited(BINGO, tmp_path / "bingo", "image.dat", "1001 -10.250", "1001 -10.250")
    raw = (b / "image.dat").read_bytes().replace(b"1001 -10.250", b"1001 -10\xfe250", 1)
    (b / "image.dat").write_bytes(raw)
    with pytest.raises(FormatError, match=r"image\.dat:3: not UTF-8 text"):
        read_format(b, "bingo", BINGO_OPTIONS)
