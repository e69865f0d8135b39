"""Random corruptions of a Pix4D params folder: each is refused with the file it is in (or the
delivery), or it reads to a block that exchange export and import reproduce row for row."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from qc.errors import FormatError
from qc.exchange.reader import read_block
from qc.exchange.writer import write_block
from qc.formats import read_format
from qc.formats.options import MissingOptionError
from tests.unit.test_formats_bingo_fuzz import corrupt
from tests.unit.test_formats_pix4d import FIXTURE, OPTIONS, PARAMS

SUFFIXES = ("_pix4d_calibrated_internal_camera_parameters.cam",
            "_calibrated_external_camera_parameters.txt",
            "_calibrated_external_camera_parameters_error.txt", "_tp_bingo.txt",
            "_measured_gcps_position.txt", "_measured_estimated_gcps_position.txt",
            "_estimated_gcps_position.txt", "_calibrated_images_position.txt", "_offset.xyz",
            "_calibrated_camera_parameters.txt")
FILES = tuple(f"{PARAMS}{s}" for s in SUFFIXES)
TEXT = st.sampled_from(["", " ", "\n", "-99", "-99\n", "x", "1e400", "nan", "0", "-0.5", ",",
                        ", ", "K1", "F 0", "Pix4D camera calibration file 1\n", "#", "\t",
                        "\x00", "é", "DSC_0101", "DSC_0102.JPG", "gcp1", "2 ", "\r\n",
                        "9" * 40, "imageName", "GCP_gcp1", "GCP_", "H_23.4_15.6", "H_",
                        "0  0  0", "0, 0, 0", "gcp2, ", "X_acc"])


@st.composite
def corruption(draw: st.DrawFn) -> tuple[str, str, int, int, str]:
    return (draw(st.sampled_from(FILES)),
            draw(st.sampled_from(["replace", "insert", "delete", "drop_line",
                                  "duplicate_line", "truncate"])),
            draw(st.integers(0, 10**5)), draw(st.integers(1, 30)), draw(TEXT))


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(edits=st.lists(corruption(), min_size=1, max_size=3))
def test_corrupted_folders_are_refused_or_reproduced(edits: list[tuple[str, str, int, int,
                                                                        str]]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(shutil.copytree(FIXTURE, Path(tmp) / "d"))
        for edit in edits:
            corrupt(folder, edit)
        try:
            block, _ = read_format(folder, "pix4d", OPTIONS)
        except MissingOptionError as exc:
            assert "--" in str(exc)  # a deleted file or value asked for by option
            return
        except FormatError as exc:
            assert exc.file in FILES or exc.file.startswith(str(folder))
            assert exc.line is None or exc.line >= 1
            assert exc.message
            return
        write_block(block, Path(tmp) / "again")
        back = read_block(Path(tmp) / "again")
        assert (back.photos, back.image_points, back.control, back.gnss, back.cameras,
                back.report) == (block.photos, block.image_points, block.control,
                                 block.gnss, block.cameras, block.report)
