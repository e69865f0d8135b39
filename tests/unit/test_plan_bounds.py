"""``atqc plan`` sizes a plan before laying it out and refuses it beyond its bounds; every
bad area GeoJSON is a clear refusal (no traceback)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from qc.errors import AtqcError
from qc.plan.inputs import read_area, read_options
from qc.plan.limits import PlanLimitError, check_plan
from solver.plan.design import PlanArea
from solver.simulation.simulate import CAMERAS
from tests.acceptance.cli import atqc

POLY = '{"type": "Polygon", "coordinates": %s}'
SQUARE = "[[[20, 50], [20.1, 50], [20.1, 50.1], [20, 50.1], [20, 50]]]"
PUWG = '"crs": {"type": "name", "properties": {"name": "EPSG:2180"}}'


def _square_km(km: float) -> str:
    k = km * 1000
    return ('{"type": "Polygon", ' + PUWG + ', "coordinates": [[[500000, 400000], '
            f'[{500000 + k}, 400000], [{500000 + k}, {400000 + k}], [500000, {400000 + k}], '
            '[500000, 400000]]]}')


BAD = {
    "self-intersecting": (POLY % "[[[20, 50], [20.1, 50.1], [20.1, 50], [20, 50.1], [20, 50]]]",
                          "not a valid polygon: Self-intersection"),
    "NaN": (POLY % "[[[20, 50], [NaN, 50], [20.1, 50.1], [20, 50]]]", "NaN is not a number"),
    "infinite": (POLY % "[[[20, 50], [1e999, 50], [20.1, 50.1], [20, 50]]]", "is not finite"),
    "metres without a crs": (POLY % "[[[630000, 480000], [652000, 480000], [652000, 488000], "
                             "[630000, 480000]]]", "are not longitude/latitude"),
    "unknown crs": ('{"type": "Polygon", "crs": {"type": "name", "properties": {"name": '
                    '"EPSG:999999"}}, "coordinates": ' + SQUARE + "}", "crs 'EPSG:999999'"),
    "crs not an object": ('{"type": "Polygon", "crs": "EPSG:2180", "coordinates": '
                          + SQUARE + "}", "the crs member must be"),
    "deeply nested": ("[" * 100_000 + "]" * 100_000, "nest too deeply"),
    "deeply nested coordinates": (POLY % ("[" * 50 + "]" * 50), "coordinates"),
    "a point": ('{"type": "Point", "coordinates": [20, 50]}', "is a Point"),
    "empty polygon": (POLY % "[]", "is empty"),
    "empty collection": ('{"type": "FeatureCollection", "features": []}', "no polygon"),
    "features not an array": ('{"type": "FeatureCollection", "features": 5}', "an array"),
    "null geometry": ('{"type": "Feature", "geometry": null}', "not a GeoJSON geometry"),
    "text coordinates": (POLY % '[[["a", "b"], [1, 2], [3, 4], ["a", "b"]]]', "2 or 3 numbers"),
    "too few points": (POLY % "[[[20, 50], [20.1, 50], [20, 50]]]", "not a valid polygon"),
    "no area": (POLY % "[[[20, 50], [20.1, 50], [20.2, 50], [20, 50]]]", "not a valid polygon"),
    "not an object": ("[1, 2]", "not a GeoJSON object"),
    "not JSON": ("{", "not JSON"),
    "polar": (POLY % "[[[20, 89.9], [21, 89.9], [21, 90], [20, 90], [20, 89.9]]]",
              "no UTM zone"),
    "across the antimeridian": (POLY % "[[[179.9, 50], [-179.9, 50], [-179.9, 50.1], "
                                "[179.9, 50.1], [179.9, 50]]]", "180 degrees of longitude"),
    "too large": (_square_km(2000), "ATQC_MAX_PLAN_AREA_KM2"),
    "too many vertices": (POLY % json.dumps([[[20 + 0.1 * k / 200_000, 50] for k in
                                               range(200_000)] + [[20, 50.1], [20, 50]]]),
                          "ATQC_MAX_PLAN_VERTICES"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_area_is_refused_with_a_clear_message(case: str, tmp_path: Path) -> None:
    text, message = BAD[case]
    path = tmp_path / "area.geojson"
    path.write_text(text)
    with pytest.raises(AtqcError) as exc:
        read_area(path, None)
    assert message in str(exc.value), str(exc.value)


def test_a_file_not_utf8_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "area.geojson"
    path.write_bytes(b"\xff\xfe{}")
    with pytest.raises(AtqcError, match="not UTF-8"):
        read_area(path, None)


def _plan(tmp_path: Path, km: float, toml: str = "") -> None:
    path, options = tmp_path / "area.geojson", tmp_path / "plan.toml"
    path.write_text(_square_km(km))
    options.write_text(toml)
    area, srid, _ = read_area(path, None)
    check_plan(PlanArea(area, (0.0, 0.0), CAMERAS["film-153"], 26000.0, srid),
               read_options(options))


def test_a_plan_within_the_bounds_passes(tmp_path: Path) -> None:
    _plan(tmp_path, 40.0)


@pytest.mark.parametrize(("km", "toml", "bound"), [
    (500.0, "", "ATQC_MAX_PLAN_PHOTOS"),
    (40.0, "[design]\ncross_strips = 1000000000\n", "ATQC_MAX_PLAN_PHOTOS"),
    (40.0, "[design]\ngcp_spacing = 10.0\n", "ATQC_MAX_PLAN_GCPS"),
    (100.0, "[design]\ntie_points_per_photo = 5000\n", "ATQC_MAX_PLAN_MEMORY_MB"),
])
def test_a_plan_over_a_bound_is_refused_naming_it(tmp_path: Path, km: float, toml: str,
                                                  bound: str) -> None:
    with pytest.raises(PlanLimitError, match=f"more than the bound .*set {bound} to raise"):
        _plan(tmp_path, km, toml)


def test_the_bounds_can_be_raised(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(PlanLimitError, match="ATQC_MAX_PLAN_GCPS"):
        _plan(tmp_path, 40.0, "[design]\ngcp_spacing = 300.0\n")
    monkeypatch.setenv("ATQC_MAX_PLAN_GCPS", "100000")
    _plan(tmp_path, 40.0, "[design]\ngcp_spacing = 300.0\n")


def test_the_cli_refuses_without_a_traceback(tmp_path: Path) -> None:
    path = tmp_path / "area.geojson"
    for text, message in (BAD["self-intersecting"], BAD["too large"]):
        path.write_text(text)
        r = atqc("plan", "--area", str(path), "--scale", "26000", "--camera", "film-153",
                 check=False)
        assert r.returncode == 1, r.stderr
        assert "Traceback" not in r.stderr and message in r.stderr, r.stderr
