"""Random corruptions of a block: the reader either reads it or names file and problem."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

from hypothesis import given, settings

from qc.errors import FormatError
from qc.exchange.reader import read_block
from tests.corruption import apply, corruption

SAMPLE = Path(__file__).resolve().parents[2] / "examples" / "sample-block"


@settings(max_examples=300, deadline=None)
@given(edits=corruption().flatmap(lambda e: corruption().map(lambda f: (e, f))))
def test_corrupted_blocks_are_read_or_refused_cleanly(edits: tuple) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp) / "b"
        shutil.copytree(SAMPLE, d)
        for e in edits:
            apply(d, e)
        try:
            block = read_block(d)
        except FormatError as exc:
            assert exc.file and str(exc).startswith(exc.file)
            return
        assert block.photos and block.image_points
