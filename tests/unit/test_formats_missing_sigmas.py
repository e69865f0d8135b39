"""A delivery without a-priori sigmas is refused with one error that names every group
lacking one and the option that gives it, whatever the format."""

from __future__ import annotations

import pytest

from qc.formats import read_format
from qc.formats.options import ImportOptions, MissingOptionError, MissingSigmaError
from tests.unit.test_formats_bingo import FIXTURE


def test_every_missing_group_is_named_at_once() -> None:
    with pytest.raises(MissingOptionError) as caught:
        read_format(FIXTURE, "bingo", ImportOptions(crs="2180", photo_scale=13000))
    message = str(caught.value)
    for option in ("--sigma image=S (um)", "--sigma control=H,V", "--sigma gnss=S (m)",
                   "--sigma imu=S"):
        assert option in message
    assert "image, control, gnss, imu observations" in message


def test_the_groups_given_are_not_named_and_one_missing_keeps_its_own_error() -> None:
    given = {"image": (4.5,), "control": (0.05, 0.1), "gnss": (0.1,)}
    with pytest.raises(MissingSigmaError) as caught:
        read_format(FIXTURE, "bingo", ImportOptions(crs="2180", photo_scale=13000,
                                                    sigmas=given))
    assert caught.value.kind == "imu" and "--sigma image" not in str(caught.value)
    block, _ = read_format(FIXTURE, "bingo", ImportOptions(
        crs="2180", photo_scale=13000, sigmas={**given, "imu": (0.003,)}))
    assert {g.kind for g in block.groups} == {"image", "control", "gnss", "imu"}
