"""`runout site`: release polygons from the GIS become a case folder (docs/gis.md).

The DEM is a small synthetic GeoTIFF in UTM (a slope down to a valley and up the other side,
60 x 40 cells of 50 m), so that each test writes and traces a site in a second or two.
"""

import json

import numpy as np
import pytest

pytest.importorskip("pyogrio")
import rasterio  # noqa: E402
import shapely  # noqa: E402
from rasterio.transform import from_origin  # noqa: E402

from runout.cli import main  # noqa: E402
from runout.params import ParameterError  # noqa: E402
from runout.site import MIN_RELEASE_CELLS, SiteRequest, write_site  # noqa: E402

X0, Y0, CELL, NX, NY = 500000.0, 5100000.0, 50.0, 60, 40
CRS = "EPSG:32632"


def write_dem(path, crs=CRS, nodata_box=None, x0=X0, y0=Y0):
    """A slope down to a valley floor at 1500 m east and up a steepening side, tilted north [m]."""
    xc = (np.arange(NX) + 0.5) * CELL
    yc = (np.arange(NY) + 0.5) * CELL
    X, Y = np.meshgrid(xc, yc)
    Z = (0.4 * np.sqrt((X - 1500.0) ** 2 + 200.0 ** 2) + 4e-4 * np.maximum(X - 1500.0, 0.0) ** 2 + 0.02 * Y + 500.0).astype("float32")
    if nodata_box is not None:
        r0, r1, c0, c1 = nodata_box
        Z[r0:r1, c0:c1] = -9999.0
    with rasterio.open(path, "w", driver="GTiff", height=NY, width=NX, count=1, dtype="float32", crs=crs,
                       transform=from_origin(x0, y0, CELL, CELL), nodata=-9999.0) as ds:
        ds.write(Z, 1)
    return path


def write_layer(path, polys, values=None, field="thick", crs=CRS):
    """Polygons (and a field of values) as a GeoPackage layer."""
    from pyogrio.raw import write

    geoms = np.array(polys, dtype=object)
    fields = [np.asarray(values, dtype=float)] if values is not None else None
    write(path, shapely.to_wkb(geoms), fields, [field] if values is not None else None, geometry_type="Polygon", crs=crs, layer="release",
          driver="GPKG")
    return path


def quad(e0, n0, e1, n1):
    """A slightly skewed quadrilateral in DEM coordinates (offsets from the grid's north-west corner) [m]: no edge
    passes near a cell centre."""
    return shapely.Polygon([(X0 + e0, Y0 - n0), (X0 + e1 + 7, Y0 - n0 + 3), (X0 + e1, Y0 - n1), (X0 + e0 - 4, Y0 - n1 + 6)])


RELEASE = quad(310, 910, 520, 1110)


def centres_inside(poly):
    """The cells whose centre lies inside a polygon (the rasterising rule), counted with shapely."""
    E = X0 + (np.arange(NX) + 0.5) * CELL
    N = Y0 - (np.arange(NY) + 0.5) * CELL
    EE, NN = np.meshgrid(E, N)
    return shapely.contains_xy(poly, EE, NN)


N_RELEASE = int(centres_inside(RELEASE).sum())


@pytest.fixture()
def dem(tmp_path):
    return str(write_dem(tmp_path / "dem.tif"))


def release_grid(folder):
    with rasterio.open(folder / "release.tif") as ds:
        return ds.read(1), ds.crs


def test_a_polygon_in_another_crs_gives_the_same_raster(tmp_path, dem):
    """The release drawn in WGS84 (its vertices projected from the DEM's UTM, densified) burns the same cells."""
    from pyproj import Transformer

    tf = Transformer.from_crs(CRS, "EPSG:4326", always_xy=True)
    dense = shapely.segmentize(RELEASE, 5.0)
    wgs = shapely.transform(dense, lambda xy: np.stack(tf.transform(xy[:, 0], xy[:, 1]), axis=1))
    write_layer(tmp_path / "utm.gpkg", [RELEASE], [10.0])
    write_layer(tmp_path / "wgs.gpkg", [wgs], [10.0], crs="EPSG:4326")
    a = write_site(SiteRequest(dem, str(tmp_path / "utm.gpkg"), thickness_field="thick"), tmp_path / "a")
    b = write_site(SiteRequest(dem, str(tmp_path / "wgs.gpkg"), thickness_field="thick"), tmp_path / "b")
    ga, crs_a = release_grid(tmp_path / "a")
    gb, crs_b = release_grid(tmp_path / "b")
    assert np.array_equal(ga, gb) and np.array_equal(ga > 0, centres_inside(RELEASE))
    assert crs_a == crs_b == rasterio.crs.CRS.from_string(CRS)
    assert a["volume_m3"] == b["volume_m3"]


def test_volume_is_thickness_times_rasterised_area(tmp_path, dem):
    """Two polygons of 10 m and 4 m: V = sum of thickness x cells x cell area, and the run starts with it."""
    second = quad(310, 1310, 620, 1510)
    write_layer(tmp_path / "r.gpkg", [RELEASE, second], [10.0, 4.0])
    info = write_site(SiteRequest(dem, str(tmp_path / "r.gpkg"), thickness_field="thick"), tmp_path / "site")
    g, _ = release_grid(tmp_path / "site")
    n10, n4 = int(np.sum(g == 10.0)), int(np.sum(g == 4.0))
    assert n10 == N_RELEASE and n4 > 0 and n10 + n4 == int(np.sum(g > 0)) == info["cells"]
    assert info["volume_m3"] == pytest.approx((10.0 * n10 + 4.0 * n4) * CELL * CELL, rel=1e-12)
    from runout import simulate
    from runout.cases import resolve

    res = simulate(resolve(str(tmp_path / "site")), model="coulomb")  # the folder is a case
    assert res.summary["volume_final_m3"] == pytest.approx(info["volume_m3"], rel=1e-9)


def test_uniform_thickness_and_failure_surface(tmp_path, dem):
    """--thickness T burns T; --surface burns the DEM minus the surface inside the polygons (here 6 m)."""
    write_layer(tmp_path / "r.gpkg", [RELEASE])
    info = write_site(SiteRequest(dem, str(tmp_path / "r.gpkg"), thickness=7.5), tmp_path / "t")
    assert info["volume_m3"] == pytest.approx(7.5 * N_RELEASE * CELL * CELL, rel=1e-12)
    with rasterio.open(dem) as ds:
        z, profile = ds.read(1), ds.profile
    with rasterio.open(tmp_path / "surf.tif", "w", **profile) as ds:
        ds.write(z - 6.0, 1)
    info = write_site(SiteRequest(dem, str(tmp_path / "r.gpkg"), surface=str(tmp_path / "surf.tif")), tmp_path / "s")
    g, _ = release_grid(tmp_path / "s")
    assert np.allclose(g[g > 0], 6.0, atol=1e-3) and int(np.sum(g > 0)) == N_RELEASE


def test_the_written_case_runs_from_the_command_line(tmp_path, dem, capsys):
    """`runout run DIR/case.toml` and `runout run DIR` run the case; every parameter is written out."""
    from runout.params import PARAMETERS

    write_layer(tmp_path / "r.gpkg", [RELEASE], [10.0])
    assert main(["site", str(tmp_path / "site"), "--dem", dem, "--release", str(tmp_path / "r.gpkg"), "--thickness-field", "thick"]) == 0
    text = (tmp_path / "site" / "case.toml").read_text()
    for name in PARAMETERS:
        assert f"\n{name} = " in text or f"\n# {name} = " in text
    assert "[map]" in text and (tmp_path / "site" / "site.png").stat().st_size > 10000
    capsys.readouterr()
    assert main(["run", str(tmp_path / "site" / "case.toml"), "--model", "coulomb", "--json"]) == 0
    one = json.loads(capsys.readouterr().out)
    assert main(["run", str(tmp_path / "site"), "--model", "coulomb", "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == one and one["volume_final_m3"] > 0


def test_erodible_zones_are_rasterised_and_clipped_with_a_note(tmp_path, dem):
    """Erodible polygons with a depth field give erodible_depth.tif; the part beyond the DEM is said, not refused."""
    write_layer(tmp_path / "r.gpkg", [RELEASE], [10.0])
    zone = shapely.box(X0 + 1200, Y0 - 1300, X0 + 3300, Y0 - 700)  # 300 m beyond the DEM's east edge
    write_layer(tmp_path / "z.gpkg", [zone], [2.0], field="depth")
    info = write_site(SiteRequest(dem, str(tmp_path / "r.gpkg"), thickness_field="thick", erodible=str(tmp_path / "z.gpkg"), depth_field="depth"),
                      tmp_path / "site")
    assert info["erodible_outside_m2"] == pytest.approx(300.0 * 600.0)
    with rasterio.open(tmp_path / "site" / "erodible_depth.tif") as ds:
        d = ds.read(1)
    assert int(np.sum(d == 2.0)) == info["erodible_cells"] == 36 * 12
    assert 'erodible_depth = "erodible_depth.tif"' in (tmp_path / "site" / "case.toml").read_text()


def refused(tmp_path, req, match):
    with pytest.raises(ParameterError, match=match) as exc:
        write_site(req, tmp_path / "out")
    assert "\n" not in str(exc.value)
    assert not (tmp_path / "out").exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]  # nothing half-written


def test_bad_inputs_are_refused_with_one_line_and_nothing_written(tmp_path, dem):
    r = str(write_layer(tmp_path / "r.gpkg", [RELEASE], [10.0]))
    geo = str(write_dem(tmp_path / "geo.tif", crs="EPSG:4326", x0=7.0, y0=46.0))
    refused(tmp_path, SiteRequest(geo, r, thickness_field="thick"), "geographic CRS")
    far = str(write_layer(tmp_path / "far.gpkg", [shapely.box(X0 - 500, Y0 - 900, X0 + 200, Y0 - 700)], [10.0]))
    refused(tmp_path, SiteRequest(dem, far, thickness_field="thick"), "lie outside the DEM")
    holed = str(write_dem(tmp_path / "holed.tif", nodata_box=(19, 21, 7, 9)))
    refused(tmp_path, SiteRequest(holed, r, thickness_field="thick"), "4 released cells lie over nodata")
    over = str(write_layer(tmp_path / "over.gpkg", [RELEASE, quad(400, 1000, 700, 1200)], [10.0, 5.0]))
    refused(tmp_path, SiteRequest(dem, over, thickness_field="thick"), "polygons 1 and 2 overlap with different thickness values")
    empty = str(write_layer(tmp_path / "empty.gpkg", [], []))
    refused(tmp_path, SiteRequest(dem, empty, thickness_field="thick"), "is empty")
    refused(tmp_path, SiteRequest(dem, r, thickness_field="depth"), "has no field 'depth'; its fields: thick")
    zero = str(write_layer(tmp_path / "zero.gpkg", [RELEASE], [0.0]))
    refused(tmp_path, SiteRequest(dem, zero, thickness_field="thick"), r"thickness must be > 0 m; polygon 1 has 0.0")
    refused(tmp_path, SiteRequest(dem, r, thickness=-2.0), r"thickness must be > 0 m")
    tiny = str(write_layer(tmp_path / "tiny.gpkg", [quad(330, 930, 380, 980)], [10.0]))
    refused(tmp_path, SiteRequest(dem, tiny, thickness_field="thick"), rf"covers 1 cell of 50 x 50 m .* at least {MIN_RELEASE_CELLS} cells")
    refused(tmp_path, SiteRequest(dem, r), "give the release thickness one way")


def test_overlaps_with_one_thickness_and_a_folder_of_other_files(tmp_path, dem):
    """Overlapping polygons of one thickness burn once; a folder holding other files is not written over."""
    both = str(write_layer(tmp_path / "both.gpkg", [RELEASE, quad(400, 1000, 700, 1200)], [10.0, 10.0]))
    info = write_site(SiteRequest(dem, both, thickness_field="thick"), tmp_path / "site")
    g, _ = release_grid(tmp_path / "site")
    assert set(np.unique(g)) == {0.0, 10.0} and info["volume_m3"] == pytest.approx(10.0 * info["cells"] * CELL * CELL)
    write_site(SiteRequest(dem, both, thickness=3.0), tmp_path / "site")  # a site's folder is replaced whole
    assert release_grid(tmp_path / "site")[0].max() == 3.0
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("mine")
    with pytest.raises(ParameterError, match="other files than a site's"):
        write_site(SiteRequest(dem, both, thickness=3.0), tmp_path / "mine")
    assert [p.name for p in (tmp_path / "mine").iterdir()] == ["notes.txt"]
