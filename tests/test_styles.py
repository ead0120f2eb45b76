"""Outputs that open styled (docs/gis.md): a .qml beside every GeoTIFF, styles inside the GeoPackages,
a QGIS project beside each map, a self-contained HTML report. QGIS itself reads and renders them in
tests/test_qgis.py; here the files are checked as XML, SQLite and HTML."""

import json
import re
import sqlite3
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from runout import styles
from runout.io import write_geotiff
from runout.terrain import Grid

pytest.importorskip("pyogrio")


def qml_items(qml: Path):
    root = ET.fromstring(qml.read_text().split("\n", 1)[1])
    shader = root.find("pipe/rasterrenderer/rastershader/colorrampshader")
    return root, [(float(i.get("value")), i.get("label")) for i in shader.findall("item")]


def test_nice_ceiling_is_the_next_1_2_5_step():
    assert [styles.nice_ceiling(v) for v in (0.3, 1.0, 1.01, 2.0, 3.7, 12.0, 63.0, 7e4)] == [0.5, 1.0, 2.0, 2.0, 5.0, 20.0, 100.0, 1e5]
    assert styles.nice_ceiling(0.0) == styles.nice_ceiling(float("nan")) == 1.0


def test_every_geotiff_gets_a_qml_from_its_unit(tmp_path):
    """A fraction: a ramp over 0 to 1 without unit labels; a speed: 0 to the next 1-2-5 step above its maximum, in m/s; both transparent at 0."""
    g = Grid(np.zeros((3, 4)), 0.0, 30.0, 10.0, 10.0, None, "test grid")
    p = np.array([[0.0, 0.2, 0.7, 1.0]] * 3)
    v = np.array([[0.0, 3.0, 13.0, np.nan]] * 3)
    write_geotiff(tmp_path / "p_reach.tif", p, g, "1", "fraction")
    write_geotiff(tmp_path / "v_max.tif", v, g, "m/s", "speed")
    root, items = qml_items(tmp_path / "p_reach.qml")
    assert [x for x, _ in items] == [0.0, 0.25, 0.5, 0.75, 1.0] and items[-1][1] == "1"
    entry = root.find("pipe/rasterrenderer/rasterTransparency/singleValuePixelList/pixelListEntry")
    assert (entry.get("min"), entry.get("max"), entry.get("percentTransparent")) == ("0", "0", "100")
    _, items = qml_items(tmp_path / "v_max.qml")
    assert items[0][0] == 0.0 and items[-1][0] == 20.0 and all(label.endswith(" m/s") for _, label in items)


def _map(tmp_path):
    """A small routed map on the synthetic site of test_site (20 members)."""
    import sys

    sys.path.insert(0, str(Path(__file__).parent))
    from test_site import RELEASE, write_dem, write_layer

    from runout.maps import MapRun, run_map
    from runout.site import SiteRequest, write_site

    dem = write_dem(tmp_path / "dem.tif")
    write_layer(tmp_path / "r.gpkg", [RELEASE], [10.0])
    write_site(SiteRequest(str(dem), str(tmp_path / "r.gpkg"), thickness_field="thick"), tmp_path / "site")
    run_map(MapRun(str(tmp_path / "site" / "case.toml"), "coulomb", n=20, seed=0), tmp_path / "map", progress=False, workers=1)
    return tmp_path / "map"


def test_a_map_folder_opens_styled(tmp_path):
    """The zones' style in layer_styles (the default), map.qgz with the layers top to bottom, report.html self-contained."""
    out = _map(tmp_path)
    for tif in out.glob("*.tif"):
        assert tif.with_suffix(".qml").is_file()
    with sqlite3.connect(out / "zones.gpkg") as db:
        rows = db.execute("SELECT f_table_name, useAsDefault, styleQML FROM layer_styles").fetchall()
    assert [(r[0], r[1]) for r in rows] == [("zones", 1)]
    renderer = ET.fromstring(rows[0][2].split("\n", 1)[1]).find("renderer-v2")
    levels = [float(c.get("value")) for c in renderer.find("categories")]
    assert renderer.get("attr") == "p_reach_min" and levels == [0.1, 0.5, 0.9]
    with zipfile.ZipFile(out / "map.qgz") as z:
        qgs = ET.fromstring(z.read("map.qgs").decode().split("\n", 1)[1])
    tree = [n.get("name") for n in qgs.find("layer-tree-group").findall("layer-tree-layer")]
    assert tree[:3] == ["zones", "paths", "p_reach"] and tree[-1] == "hillshade"
    sources = {m.findtext("layername"): m.findtext("datasource") for m in qgs.find("projectlayers")}
    assert sources["p_reach"] == "./p_reach.tif" and sources["zones"] == "./zones.gpkg|layername=zones"
    assert sources["hillshade"] == str((tmp_path / "dem.tif").resolve())
    page = (out / "report.html").read_text()
    assert re.findall(r'(?:src|href)="([^"]*)"', page) and all(u.startswith("data:image/png;base64,") for u in re.findall(r'(?:src|href)="([^"]*)"', page))
    info = json.loads((out / "map.json").read_text())
    assert f"<th>members_run</th><td>{info['members_run']}</td>" in page and "<h2>Provenance</h2>" in page
    # the routed map's settings, as the flow map's (one report builder: runout.maps.outputs.styled_outputs)
    assert "<h2>Settings</h2>" in page and all(f"<th>{k}</th>" in page for k in info["settings"])


def test_the_plugin_zip_holds_the_plugin_folder(tmp_path):
    """qgis/build_zip.py: the folder runout_processing/ with its metadata and every module, no caches."""
    import runpy

    root = Path(__file__).resolve().parents[1]
    out = runpy.run_path(str(root / "qgis" / "build_zip.py"))["build"](tmp_path / "p.zip")
    with zipfile.ZipFile(out) as z:
        names = set(z.namelist())
    want = {f"runout_processing/{p.name}" for p in (root / "qgis" / "runout_processing").iterdir() if p.is_file() and p.suffix in (".py", ".txt")}
    assert "runout_processing/metadata.txt" in names and want <= names and not any("__pycache__" in n for n in names)
