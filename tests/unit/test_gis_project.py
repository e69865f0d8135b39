"""QGIS project documents of the GIS layers, without a database."""

from __future__ import annotations

import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from qc.gis.layers import LAYERS
from qc.gis.project import GisBlock, layer_groups
from qc.gis.qgis import datasource, project_xml, quote, write_qgz

CONNECTION = {"host": "db.example", "port": "5432", "dbname": "at'qc", "user": "qc",
              "password": "secret"}
THRESHOLDS = {"redundancy_good": 0.5, "redundancy_insufficient": 0.25, "w_critical": 3.29}
BLOCKS = [GisBlock(1, "4-a", 1, 2180), GisBlock(2, "lab", 2, 0)]


def test_connection_values_are_quoted_and_the_password_left_out() -> None:
    (group,) = layer_groups(BLOCKS[:1], 2180, whole_archive=False)
    source = datasource(CONNECTION, group.layers[0])
    assert "dbname='at\\'qc'" in source and "secret" not in source
    assert quote("a\\b") == "'a\\\\b'"
    assert source.endswith('table="atqc_gis"."gis_block" (geom) sql="block_id" = 1')


def test_a_local_block_reads_its_own_column_without_crs() -> None:
    (group,) = layer_groups(BLOCKS[1:], 2180, whole_archive=False)
    assert group.name == "lab@2 (local frame)"
    assert {(s.column, s.srid) for s in group.layers} == {("geom_local", 0)}


def test_the_archive_has_a_display_group_and_one_per_local_block() -> None:
    groups = layer_groups(BLOCKS, 2177, whole_archive=True)
    assert [g.name for g in groups] == ["archive (EPSG:2177)", "lab@2 (local frame)"]
    assert {(s.column, s.srid, s.sql) for s in groups[0].layers} == {("geom", 2177, "")}
    ids = [s.layer_id for g in groups for s in g.layers]
    assert len(ids) == len(set(ids)) == 2 * len(LAYERS)


def test_reliability_layers_get_class_and_w_test_rules(tmp_path: Path) -> None:
    document = project_xml("t", 2180, layer_groups(BLOCKS, 2180, True), CONNECTION, THRESHOLDS)
    path = tmp_path / "t.qgz"
    write_qgz(path, document)
    with zipfile.ZipFile(path) as qgz:
        assert qgz.namelist() == ["t.qgs"]
        root = ET.fromstring(qgz.read("t.qgs"))
    assert root.findtext("projectCrs/spatialrefsys/authid") == "EPSG:2180"
    centres = [m for m in root.findall("projectlayers/maplayer")
               if m.findtext("layername") == "GNSS centres"]
    assert len(centres) == 2
    rules = centres[0].findall("renderer-v2/rules/rule")
    assert [r.get("filter") for r in rules] == [
        "\"class_horizontal\" = 'good'", "\"class_horizontal\" = 'fair'",
        "\"class_horizontal\" = 'insufficient'", '"max_abs_w" > 3.29']
    footprints = [m for m in root.findall("projectlayers/maplayer")
                  if m.findtext("layername") == "Photo footprints"]
    assert footprints[0].find("renderer-v2").get("type") == "singleSymbol"  # type: ignore[union-attr]
    assert not list(tmp_path.glob("*.partial"))


def test_the_service_file_holds_no_secret_and_connects_as_the_gis_role(tmp_path: Path) -> None:
    from qc.gis.project import write_service

    url = ("postgresql://qc:s3cret@db.example:5433/atqc?sslmode=verify-full"
           "&sslpassword=phrase&sslkey=/home/qc/.postgresql/qc.key&sslrootcert=/etc/ca.pem")
    name, path = write_service(tmp_path / "p.qgz", url)
    text = path.read_text()
    assert name == "atqc-atqc" and path == tmp_path / "pg_service.conf"
    assert "[atqc-atqc]" in text and "user=atqc_gis" in text and "host=db.example" in text
    assert "sslmode=verify-full" in text and "sslrootcert=/etc/ca.pem" in text
    for secret in ("s3cret", "phrase", "qc.key", "sslpassword", "sslkey", "password"):
        assert secret not in text
