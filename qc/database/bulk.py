"""Binary COPY (of Python rows, or of numpy columns with no Python loop over the rows) and
the partitions an import or a run loads into.

PostgreSQL's binary COPY gives every field a length (-1 for NULL) followed by its bytes, so a
row's width depends on which of its fields are NULL (and on the length of its text). Rows
are grouped by that shape; each group is one fixed-width numpy record array, and the groups'
bytes are sent one after another (row order does not matter to a table).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import psycopg
from psycopg import sql as pgsql

from qc.database.connection import sql

HEADER = b"PGCOPY\n\xff\r\n\x00" + bytes(8)
TRAILER = b"\xff\xff"
WIRE = {"i8": ">i8", "i4": ">i4", "i2": ">i2", "f8": ">f8", "b1": "?"}
FLOAT8 = "float8"
INT8 = "int8"
INT4 = "int4"
GEOM = "bytea"  # EWKB: PostGIS's binary input reads it


@dataclass(frozen=True)
class Column:
    """``values`` (int, float, bool, or str for text) and where they are NULL
    (``null``; default: NaN and infinite floats)."""

    name: str
    values: npt.NDArray[Any]
    null: npt.NDArray[np.bool_] | None = None

    def null_mask(self) -> npt.NDArray[np.bool_]:
        if self.null is not None:
            return np.asarray(self.null, dtype=bool)
        if self.values.dtype.kind == "f":
            return np.asarray(~np.isfinite(self.values), dtype=bool)
        return np.zeros(len(self.values), dtype=bool)

    def wire(self) -> tuple[npt.NDArray[Any], npt.NDArray[np.int64]]:
        """The values as sent, and each value's length in bytes."""
        if self.values.dtype.kind == "S":  # raw bytes of one width (e.g. EWKB points)
            width = self.values.dtype.itemsize
            return self.values.view(f"V{width}"), np.full(len(self.values), width,
                                                          dtype=np.int64)
        if self.values.dtype.kind in "UO":
            encoded = np.char.encode(self.values.astype(str), "utf-8")
            return encoded, np.char.str_len(encoded).astype(np.int64)
        v = self.values.astype(WIRE[self.values.dtype.str[1:]])
        return v, np.full(len(v), v.dtype.itemsize, dtype=np.int64)


def encode(columns: list[Column]) -> bytes:
    """The binary COPY stream (header, rows, trailer) of equal-length columns."""
    wired = [c.wire() for c in columns]
    lengths = np.column_stack([np.where(c.null_mask(), -1, n) for c, (_, n) in
                               zip(columns, wired, strict=True)])
    chunks = [HEADER]
    for rows in _groups_by_shape(lengths):
        shape = lengths[rows[0]]
        fields: list[tuple[str, Any]] = [("count", ">i2")]
        for j, ((values, _), size) in enumerate(zip(wired, shape, strict=True)):
            fields.append((f"n{j}", ">i4"))
            if size >= 0:
                kind = f"S{size}" if values.dtype.kind == "S" else values.dtype
                fields.append((f"v{j}", kind))
        rec = np.empty(len(rows), dtype=np.dtype(fields))
        rec["count"] = len(columns)
        for j, ((values, _), size) in enumerate(zip(wired, shape, strict=True)):
            rec[f"n{j}"] = size
            if size >= 0:
                rec[f"v{j}"] = values[rows]
        chunks.append(rec.tobytes())
    chunks.append(TRAILER)
    return b"".join(chunks)


def _groups_by_shape(lengths: npt.NDArray[np.int64]) -> list[npt.NDArray[np.intp]]:
    """Row indices grouped by equal rows of ``lengths`` (each column has few distinct
    values, so a mixed-radix code of per-column ranks is one integer key per row)."""
    key = np.zeros(len(lengths), dtype=np.int64)
    for j in range(lengths.shape[1]):
        values, rank = np.unique(lengths[:, j], return_inverse=True)
        key = key * len(values) + rank.ravel()
    order = np.argsort(key, kind="stable")
    bounds = np.flatnonzero(np.diff(key[order])) + 1
    return np.split(order, bounds)


def copy_statement(table: str, columns: Sequence[str]) -> pgsql.Composed:
    """``COPY table (columns) FROM STDIN (FORMAT BINARY)``; ``table`` may be qualified
    (``atqc.run_photo``), each part quoted as an identifier."""
    return pgsql.SQL(sql("database/copy_binary.sql")).format(
        table=pgsql.Identifier(*table.split(".")),
        columns=pgsql.SQL(", ").join(map(pgsql.Identifier, columns)))


def copy_columns(conn: psycopg.Connection, table: str, columns: list[Column]) -> int:
    """Binary COPY of ``columns`` into ``table``; returns the number of rows."""
    if not columns or len(columns[0].values) == 0:
        return 0
    with conn.cursor() as cur, cur.copy(copy_statement(table, [c.name for c in columns])
                                        ) as copy:
        copy.write(encode(columns))
    return len(columns[0].values)


def copy_rows(conn: psycopg.Connection, table: str, columns: Sequence[str],
              types: Sequence[str], rows: Iterable[Sequence[Any]]) -> None:
    """Binary COPY of ``rows`` (of PostgreSQL ``types``) into ``table``."""
    with conn.cursor() as cur, cur.copy(copy_statement(table, columns)) as copy:
        copy.set_types(list(types))
        for row in rows:
            copy.write_row(row)


def new_partition(conn: psycopg.Connection, table: str, key: int) -> str:
    """A bare table shaped like partitioned ``table`` for the rows of ``key`` (no indexes yet)."""
    row = conn.execute(sql("database/new_partition.sql"), {"table": table, "key": key}
                       ).fetchone()
    assert row is not None
    return str(row[0])


def attach_partition(conn: psycopg.Connection, table: str, key: int) -> None:
    """Attach the loaded partition: builds its indexes and checks its foreign keys, in bulk."""
    conn.execute(sql("database/attach_partition.sql"), {"table": table, "key": key})


def ewkb_points(xyz: npt.NDArray[np.float64], srid: int
                ) -> tuple[npt.NDArray[Any], npt.NDArray[np.bool_]]:
    """EWKB PointZ (with the SRID) of each row of ``xyz``, and which rows are finite."""
    import shapely

    ok: npt.NDArray[np.bool_] = np.asarray(np.isfinite(xyz).all(axis=1), dtype=bool)
    pts = shapely.set_srid(shapely.points(np.where(ok[:, None], xyz, 0.0)), srid)
    return shapely.to_wkb(pts, include_srid=True, output_dimension=3), ok


def points_ewkb(xyz: Sequence[Sequence[float | None]], srid: int) -> list[bytes | None]:
    """EWKB PointZ per row (None where a coordinate is missing)."""
    arr = np.array([[np.nan if v is None else v for v in r] for r in xyz], dtype=float)
    if arr.size == 0:
        return []
    wkb, ok = ewkb_points(arr, srid)
    return [bytes(w) if good else None for w, good in zip(wkb, ok, strict=True)]


def point_column(name: str, xyz: npt.NDArray[np.float64], srid: int) -> Column:
    """PointZ geometries of the rows of ``xyz``; NULL where a coordinate is not finite."""
    wkb, ok = ewkb_points(xyz, srid)
    width = max((len(w) for w in wkb), default=1)
    return Column(name, np.array(list(wkb), dtype=f"S{width}"), ~ok)
