"""Random corruptions of a block's files, for property-based tests of the importer."""

from __future__ import annotations

from pathlib import Path

from hypothesis import strategies as st

FILES = ("block.toml", "photos.csv", "image_points.csv", "control.csv", "gnss.csv", "imu.csv")
GARBAGE = st.sampled_from(["", ",", "\n", "\"", "x", "-1", "0", "nan", "1e400", "é", "\x00",
                           "1001", "1000", " ", "=", "[", "]", "gon", "\r\n", "9" * 30])


@st.composite
def corruption(draw: st.DrawFn) -> tuple[str, str, int, int, str]:
    """(file, kind, position, length, text): a byte-level edit of one file."""
    file = draw(st.sampled_from(FILES))
    kind = draw(st.sampled_from(["replace", "delete", "insert", "duplicate_line",
                                 "drop_line", "truncate"]))
    return (file, kind, draw(st.integers(0, 10**6)), draw(st.integers(1, 40)), draw(GARBAGE))


def apply(folder: Path, edit: tuple[str, str, int, int, str]) -> None:
    """Apply one corruption to the block in ``folder`` (in place)."""
    file, kind, pos, length, text = edit
    path = folder / file
    data = path.read_text(encoding="utf-8")
    lines = data.splitlines(keepends=True)
    pos %= max(len(data), 1)
    line = pos % max(len(lines), 1)
    if kind == "replace":
        data = data[:pos] + text + data[pos + length:]
    elif kind == "delete":
        data = data[:pos] + data[pos + length:]
    elif kind == "insert":
        data = data[:pos] + text + data[pos:]
    elif kind == "duplicate_line":
        data = "".join(lines[:line + 1] + lines[line:])
    elif kind == "drop_line":
        data = "".join(lines[:line] + lines[line + 1:])
    else:
        data = data[:pos]
    path.write_bytes(data.encode("utf-8", errors="surrogatepass"))
