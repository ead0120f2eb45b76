"""Issue 16: hazard maps.  Physics and invariants of `runout map`, not its current output."""

import json
import math
from pathlib import Path as FsPath
import subprocess
import sys

import numpy as np
import pytest

from runout.maps import MapRun, run_map


def _asc(path, z, cell, x0=0.0, y0=0.0, nodata=-9999.0):
    """An ESRI ASCII grid (row 0 = north), lower-left corner (x0, y0)."""
    ny, nx = z.shape
    head = f"ncols {nx}\nnrows {ny}\nxllcorner {x0}\nyllcorner {y0}\ncellsize {cell}\nNODATA_value {nodata}\n"
    path.write_text(head + "\n".join(" ".join(f"{v:.6f}" for v in row) for row in np.where(np.isfinite(z), z, nodata)) + "\n")
    return path


def _case(tmp_path, dem, extra_path="", params="", map_table="", name="case"):
    f = tmp_path / f"{name}.toml"
    f.write_text(f'{params}\n[path]\nkind = "dem"\ndem = "{dem}"\n{extra_path}\n{map_table}\n')
    return str(f)


def _read(path):
    import rasterio

    with rasterio.open(path) as ds:
        return ds.read(1, masked=True).filled(np.nan), ds.tags(1)


def _plane_then_flat(tmp_path, theta_deg=30.0, cell=10.0):
    """A plane falling east at theta to E = 1000 m, then flat (z = 0) to E = 3000 m; 31 rows."""
    nx, ny = 300, 31
    E = (np.arange(nx) + 0.5) * cell
    z = np.maximum(0.0, math.tan(math.radians(theta_deg)) * (1000.0 - E))
    return _asc(tmp_path / "plane.asc", np.tile(z, (ny, 1)), cell), ny * cell


def test_on_a_plane_and_flat_p_reach_is_one_to_the_energy_line_reach_and_zero_beyond(tmp_path):
    """Issue 16, test 1.  A C-M block (dry, curvature off) from rest at E = 300 m on a 30 deg
    plane onto a flat, phi_b = 20 deg: the base centroid's drop equals tan(phi_b) times its
    horizontal travel (the energy line), so it rests with its centroid at
    E = 300 + zbar0 / tan(phi_b); every member takes the same path (exponent 50: the steepest
    neighbour), so p_reach is 1 from the rear at the start to the front at rest, 0 beyond,
    to one cell."""
    dem, height = _plane_then_flat(tmp_path)
    N_mid = height / 2
    case = _case(tmp_path, dem, f"start = [300.0, {N_mid}]\ncurvature = false\nspacing = 20.0\nsmooth = 1",
                 'l = 50.0\nH = 5.0\nOmega = 2000.0\nphi_b = 20.0\nd_w = "dry"', "[map]\nexponent = 50.0\npersistence = 0.0")
    req = MapRun(case, "coulomb", n=6, seed=3)
    res = run_map(req, tmp_path / "out", progress=False, workers=1)
    assert res["members_run"] == 6 and res["stopped"] == 6
    p, tags = _read(tmp_path / "out" / "p_reach.tif")
    assert tags["units"] == "1"
    zbar0 = math.tan(math.radians(30.0)) * (1000.0 - 300.0)  # the block lies wholly on the plane at the start
    front = 300.0 + zbar0 / math.tan(math.radians(20.0)) + 25.0
    rear0 = 300.0 - 25.0
    row = p[int(N_mid // 10)]
    Ec = (np.arange(row.size) + 0.5) * 10.0
    inside = (Ec > rear0 + 10.0) & (Ec < front - 10.0)
    outside = (Ec > front + 10.0) | (Ec < rear0 - 10.0)
    assert np.all(row[inside] == 1.0) and np.all(row[outside] == 0.0)
    # across the path, the block's width (Omega / l = 40 m), to a cell
    col = p[:, int((rear0 + front) / 2 // 10)]
    assert 30.0 <= 10.0 * np.sum(col == 1.0) <= 50.0
    dep, _ = _read(tmp_path / "out" / "p_deposit.tif")
    drow = dep[int(N_mid // 10)]
    assert np.all(drow[(Ec > front - 40.0) & (Ec < front - 10.0)] == 1.0) and np.all(drow[Ec < front - 60.0] == 0.0)
    # speed and first arrival where the front reaches a cell on the plane (the block wholly on
    # it): v^2 = 2 a d and t = sqrt(2 d / a), a = g (sin - mu cos), d the centroid's travel
    # along the slope; a cell is credited to the first lattice line (0.7 cell apart) that
    # covers it, and the rasters' bins are about 15 % wide
    th, mu = math.radians(30.0), math.tan(math.radians(20.0))
    a = 9.80665 * (math.sin(th) - mu * math.cos(th))
    prof, path = req.scenario.profile(), req.scenario.path
    E_start = float(np.interp(prof.point(np.array([prof.start]))[0][0], prof.h, path.E))  # the path's vertex nearest to [300, N]
    front0 = E_start + 25.0 * math.cos(th)
    v50, vt = _read(tmp_path / "out" / "speed_p50.tif")
    t50, tt = _read(tmp_path / "out" / "arrival_p50.tif")
    assert vt["units"] == "m/s" and tt["units"] == "s"
    on = (Ec - 5.0 > front0 + 20.0) & (Ec + 5.0 < 950.0)
    d_lo = (Ec[on] - 5.0 - front0) / math.cos(th)
    d_hi = (Ec[on] - 5.0 + 7.0 - front0) / math.cos(th)
    v = v50[int(N_mid // 10)][on]
    t = t50[int(N_mid // 10)][on]
    assert on.sum() > 30
    assert np.all(v >= 0.84 * np.sqrt(2 * a * d_lo)) and np.all(v <= 1.16 * np.sqrt(2 * a * d_hi))
    assert np.all(t >= 0.84 * np.sqrt(2 * d_lo / a)) and np.all(t <= 1.16 * np.sqrt(2 * d_hi / a))


def test_the_stepper_records_passages_as_the_engine_moves():
    """The speed and first-arrival rasters rest on the stepper's passages: the first passage
    time and greatest passage speed at given centroid positions, on the step's interpolant.
    They agree with the engine's time series (a run-up and slide-back case: two passages)."""
    from runout import simulate
    from runout.batch import passages_of, run_columns
    from runout.cases import get_case

    sc = get_case("paper-fig8").scenario().replace(alpha=40.0)
    px = np.linspace(50.0, 2500.0, 25)
    for model in ("coulomb", "general", "voellmy"):
        out = run_columns(sc.values, model, passages=[px])
        e = simulate(sc, model)
        te, ve = passages_of(e.t, e.x, e.v, px)
        t, v = out["passages"][0][0], out["passages"][1][0]
        assert np.array_equal(np.isnan(t), np.isnan(te)) and np.all(np.isfinite(t[:10]))
        ok = np.isfinite(te)
        assert np.allclose(t[ok], te[ok], rtol=1e-4, atol=1e-3) and np.allclose(v[ok], ve[ok], rtol=1e-4, atol=1e-3), model


def _cone(tmp_path, n=161, cell=10.0):
    c = (n - 1) / 2
    r = np.hypot(*np.meshgrid((np.arange(n) - c) * cell, (np.arange(n) - c) * cell))
    z = np.maximum(0.0, 420.0 - 0.7 * r)
    dem = _asc(tmp_path / "cone.asc", z, cell)
    rel = _asc(tmp_path / "rel.asc", np.where(r < 35.0, 5.0, 0.0), cell)
    return dem, rel


def test_a_cone_with_a_central_release_gives_a_map_symmetric_under_a_quarter_turn(tmp_path):
    """Issue 16, test 2: p_reach on a radially symmetric cone equals itself turned by 90 deg,
    within its Monte Carlo error (compared along the four axes from the apex)."""
    dem, rel = _cone(tmp_path)
    case = _case(tmp_path, dem, f'release = "{rel}"\ncurvature = false', 'phi_b = 28.0\nd_w = "dry"')
    n = 400
    res = run_map(MapRun(case, "coulomb", n=n, seed=1), tmp_path / "out", progress=False, workers=1)
    assert res["members_run"] == n
    p, _ = _read(tmp_path / "out" / "p_reach.tif")
    c = p.shape[0] // 2
    axes = np.array([p[c, c:], p[c:, c], p[c, c::-1], p[c::-1, c]])  # E, S, W, N of the apex
    mean = axes.mean(axis=0)
    se = np.sqrt(np.maximum(mean * (1 - mean), 1.0 / n) / n)
    assert np.all(np.abs(axes - mean) <= 5 * se + 1.0 / n)
    assert mean.max() > 0.1 and mean[-1] == 0.0  # reached along each axis, not to the grid's edge


def test_steepest_paths_and_one_material_give_the_footprint_of_runout_run():
    """Issue 16, test 3: with --paths steepest and the case's materials, every member is the
    `runout run` block; the map is its footprint (the engine's run stamped on the same grid),
    up to the cells on the footprint's edge where the batch and the engine differ."""
    from runout import simulate
    from runout.maps.route import stamp_counts

    req = MapRun("frank-1903-dem", "coulomb", n=3, seed=0, paths="steepest")
    chunk = req.run_chunk(0)
    assert np.all(chunk["reach"] == 3 * (chunk["reach"] > 0))
    s = simulate("frank-1903-dem", "coulomb").summary
    sc = req.scenario
    prof, p = sc.profile(), sc.params
    x0 = prof.start
    E, N = np.asarray(sc.path.E), np.asarray(sc.path.N)
    h = lambda x: float(np.interp(x, prof.s, prof.h))  # noqa: E731
    mine = np.zeros(req.dem.values.shape, np.int32)
    stamp_counts(mine, np.full(mine.shape, -1, np.int64), 0, E, N, prof.h, h(x0 + s["rearmost_m"] - p.l / 2), h(x0 + s["furthest_m"] + p.l / 2),
          p.Omega / p.l, req.dem.x0, req.dem.y0, req.dem.dx, req.dem.dy)
    differ = np.sum((chunk["reach"] > 0) != (mine > 0))
    assert (mine > 0).sum() > 1000 and differ <= 2 * (p.Omega / p.l / req.dem.cell + 2)


def test_p_reach_never_grows_with_the_friction_angle(tmp_path):
    """Issue 16, test 4: on the same seed (the same paths), a larger phi_b never reaches a cell more often."""
    dem, rel = _cone(tmp_path)
    case = _case(tmp_path, dem, f'release = "{rel}"', 'd_w = "dry"')
    maps = []
    for phi in (24.0, 30.0):
        run_map(MapRun(case, "coulomb", n=60, seed=2, overrides={"phi_b": phi}), tmp_path / f"o{phi:g}", progress=False, workers=1)
        maps.append(_read(tmp_path / f"o{phi:g}" / "p_reach.tif")[0])
    assert np.all(np.nan_to_num(maps[1]) <= np.nan_to_num(maps[0]) + 1e-12)
    assert np.nansum(maps[1]) < np.nansum(maps[0])


def test_two_seeds_agree_within_the_binomial_error_and_one_seed_repeats(tmp_path):
    """Issue 16, test 5, and determinism under --seed (a resumed run gives the same map)."""
    dem, rel = _cone(tmp_path)
    case = _case(tmp_path, dem, f'release = "{rel}"', 'phi_b = 28.0\nd_w = "dry"', "[map]\nchunk = 100")
    n = 300
    ps = []
    for seed in (4, 5):
        run_map(MapRun(case, "coulomb", n=n, seed=seed), tmp_path / f"s{seed}", progress=False, workers=1)
        ps.append(_read(tmp_path / f"s{seed}" / "p_reach.tif")[0])
    mean = 0.5 * (ps[0] + ps[1])
    se = np.sqrt(2 * np.maximum(mean * (1 - mean), 1.0 / n) / n)
    assert np.mean(np.abs(ps[0] - ps[1]) <= 4 * se) > 0.995
    # the same seed again, with a chunk removed (a killed run): it resumes to the same map
    folder = next((tmp_path / "s4").glob("chunks-*"))
    sorted(folder.glob("chunk-*.npz"))[1].unlink()
    res = run_map(MapRun(case, "coulomb", n=n, seed=4), tmp_path / "s4", progress=False, workers=1)
    assert res["timings"]["resumed_chunks"] == 2 and res["timings"]["chunks_run"] == 1
    assert np.array_equal(_read(tmp_path / "s4" / "p_reach.tif")[0], ps[0], equal_nan=True)


def cli(*args):
    return subprocess.run([sys.executable, "-m", "runout.cli", *args], capture_output=True, text=True, timeout=600)


def test_bad_map_requests_are_refused_with_one_line(tmp_path):
    """Issue 16, test 6: exit 2 and one line naming the fault."""
    dem, rel = _cone(tmp_path)
    empty = _asc(tmp_path / "empty.asc", np.zeros((161, 161)), 10.0)
    shifted = _asc(tmp_path / "shifted.asc", np.full((161, 161), 5.0), 10.0, x0=5000.0)
    post = tmp_path / "post"
    post.mkdir()
    (post / "posterior.json").write_text("{}")
    ro = tmp_path / "ro"
    ro.write_text("a file, not a folder")
    cases = {
        "empty": (_case(tmp_path, dem, f'release = "{empty}"', name="empty"), [], "no cell with a positive thickness"),
        "outside": (_case(tmp_path, dem, f'release = "{shifted}"', name="outside"), [], "is on another grid than"),
        "n0": ("frank-1903-dem", ["--n", "0"], "--n must be an integer in [1, 1e7]"),
        "two planes": ("paper-fig8", [], "runout map needs a DEM case"),
        "out": ("frank-1903-dem", ["--out", str(ro)], "exists and is not a directory"),
    }
    for name, (case, extra, msg) in cases.items():
        proc = cli("map", case, "--quiet", "--out", str(tmp_path / f"m-{name}"), *extra) if name != "out" else cli("map", case, "--quiet", *extra)
        assert proc.returncode == 2, (name, proc.stderr)
        lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and msg in lines[0] and "Traceback" not in proc.stderr, (name, proc.stderr)


def test_a_posterior_of_another_model_is_refused(tmp_path):
    """Issue 16, test 6: a C-M posterior for a G-M map names both models."""
    proc = cli("backanalyze", "canada", "--model", "coulomb", "--fit", "phi_b", "--steps", "60", "--burn", "20", "--walkers", "8",
               "--quiet", "--out", str(tmp_path / "ba"))
    assert proc.returncode == 0, proc.stderr
    proc = cli("map", "frank-1903-dem", "--model", "general", "--posterior", str(tmp_path / "ba"), "--quiet", "--out", str(tmp_path / "m"))
    assert proc.returncode == 2 and "fitted with --model coulomb" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_the_map_outputs_are_georeferenced_and_map_json_is_strict(tmp_path):
    """The files of the issue's table: GeoTIFFs with LZW and nodata, zones and paths GeoPackages, map.json."""
    import pyogrio
    import rasterio

    dem, rel = _cone(tmp_path)
    case = _case(tmp_path, dem, f'release = "{rel}"', 'phi_b = 28.0\nd_w = "dry"')
    res = run_map(MapRun(case, "coulomb", n=50, seed=0), tmp_path / "o", progress=False, workers=1)
    assert sorted(FsPath(w).name for w in res["written"]) == sorted(
        ["p_reach.tif", "p_deposit.tif", "speed_p50.tif", "speed_p90.tif", "arrival_p50.tif", "zones.gpkg", "paths.gpkg", "map.png", "map.json",
         "inputs.toml", "provenance.json", "map.qgz", "report.html"])
    for f in ("p_reach.tif", "p_deposit.tif", "speed_p50.tif", "arrival_p50.tif"):
        with rasterio.open(tmp_path / "o" / f) as ds:
            assert ds.compression.name.lower() == "lzw" and ds.nodata == -9999.0 and ds.tags()["units"] in ("1", "m/s", "s")
    assert pyogrio.read_info(tmp_path / "o" / "zones.gpkg", layer="zones")["features"] >= 1
    assert pyogrio.read_info(tmp_path / "o" / "paths.gpkg", layer="paths")["features"] == 50
    data = json.loads((tmp_path / "o" / "map.json").read_text(), parse_constant=lambda c: pytest.fail(f"non-strict JSON: {c}"))
    assert data["members_run"] == 50 and data["seed"] == 0 and "the DEM has no CRS" in " ".join(data["notes"])
    assert (tmp_path / "o" / "map.png").stat().st_size > 10_000



def test_the_furthest_travel_of_a_block_that_slides_back_agrees_in_both_solvers():
    """The footprint's far end: a block that runs up a 40 deg counter-slope and slides back
    reached further than where it rests (furthest_m > travel_m), in the engine and the batch alike."""
    from runout import simulate
    from runout.batch import run_columns
    from runout.cases import get_case

    sc = get_case("paper-fig8").scenario().replace(alpha=40.0)
    for model in ("coulomb", "general"):
        e = simulate(sc, model).summary
        assert e["reversals"] >= 1 and e["furthest_m"] > e["travel_m"] + 1.0 and e["rearmost_m"] == 0.0, (model, e["message"])
        b = run_columns(sc.values, model)
        assert b["furthest_m"][0] == pytest.approx(e["furthest_m"], rel=1e-4)
        assert b["travel_m"][0] == pytest.approx(e["travel_m"], rel=1e-4)


def test_a_map_on_a_dask_scheduler_equals_the_local_map(tmp_path):
    """--scheduler: the chunks run on Dask workers (the ensembles' driver) and give the same map."""
    from dask.distributed import LocalCluster

    dem, rel = _cone(tmp_path)
    case = _case(tmp_path, dem, f'release = "{rel}"', 'phi_b = 28.0\nd_w = "dry"', "[map]\nchunk = 20")
    run_map(MapRun(case, "coulomb", n=60, seed=6), tmp_path / "local", progress=False, workers=1)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        res = run_map(MapRun(case, "coulomb", n=60, seed=6), tmp_path / "dask", progress=False, scheduler=cluster.scheduler_address)
    assert res["timings"]["workers"] == "dask" and res["timings"]["chunks_run"] == 3
    assert np.array_equal(_read(tmp_path / "dask" / "p_reach.tif")[0], _read(tmp_path / "local" / "p_reach.tif")[0], equal_nan=True)


def test_materials_from_an_ensemble_spec(tmp_path):
    """--spec: the members draw phi_b from the spec's distribution; a spec that names the case is refused."""
    dem, rel = _cone(tmp_path)
    case = _case(tmp_path, dem, f'release = "{rel}"', 'd_w = "dry"')
    (tmp_path / "specs").mkdir()
    spec = tmp_path / "specs" / "mat.toml"  # in another folder than the case file
    spec.write_text('[params.phi_b]\ndist = "uniform"\nlow = 22.0\nhigh = 30.0\n')
    res = run_map(MapRun(case, "coulomb", n=40, seed=1, spec=str(spec)), tmp_path / "o", progress=False, workers=1)
    assert res["materials"]["params"]["phi_b"]["dist"] == "uniform"
    fixed = run_map(MapRun(case, "coulomb", n=40, seed=1, overrides={"phi_b": 22.0}), tmp_path / "f", progress=False, workers=1)
    assert res["cells"]["reached_any"] <= fixed["cells"]["reached_any"]  # phi_b >= 22 on the same paths
    bad = tmp_path / "bad.toml"
    bad.write_text('case = "paper-fig8"\n[params.phi_b]\ndist = "uniform"\nlow = 22.0\nhigh = 30.0\n')
    from runout.params import ParameterError

    with pytest.raises(ParameterError, match="'case' comes from the map command"):
        MapRun(case, "coulomb", n=4, spec=str(bad))


# -- issue 32: maps under hostile input (each test failed on the code before its fix) -----------------------------
PLUGINS = FsPath(__file__).resolve().parent / "plugins"


def _utm_plane(folder, cell, extent=600.0, x0=500000.1, y0=5500000.7):
    """A GeoTIFF plane falling east at 26.6 deg to the grid's east edge, at a UTM origin."""
    import rasterio
    from rasterio.transform import from_origin

    n = int(round(extent / cell))
    E = (np.arange(n) + 0.5) * cell
    z = np.tile(0.5 * (extent - E) + 100.0, (n, 1))
    folder.mkdir(parents=True, exist_ok=True)
    with rasterio.open(folder / "dem.tif", "w", driver="GTiff", height=n, width=n, count=1, dtype="float64", crs="EPSG:32611",
                       transform=from_origin(x0, y0, cell, cell)) as ds:
        ds.write(z, 1)
    return folder / "dem.tif", x0, y0


@pytest.mark.parametrize("cell", [0.5, 1.0, 1.2, 1.25, 3.0, 20.0])
def test_maps_on_dems_of_ordinary_cell_sizes_run_every_member(tmp_path, cell):
    """With 1.2 m cells, a walk that reached the east edge ended on a cell centre that
    Grid.sample called outside (r = -3e-10): every member got no path and the map was empty,
    exit 0.  At every cell size every member runs, and the edge's lower bound is noted."""
    dem, x0, y0 = _utm_plane(tmp_path, cell)
    case = _case(tmp_path, dem, f"start = [{x0 + 100.0}, {y0 - 300.0}]", 'l = 20.0\nH = 5.0\nOmega = 400.0\nphi_b = 10.0\nd_w = "dry"',
                 "[map]\nexponent = 50.0")
    res = run_map(MapRun(case, "coulomb", n=3, seed=0), tmp_path / "out", progress=False, workers=1)
    assert res["members_run"] == 3 and res["no_path_count"] == 0, res["no_path"]
    assert res["left_grid_unstopped"] == 3 and any("lower bound" in n for n in res["notes"])
    p, _ = _read(tmp_path / "out" / "p_reach.tif")
    assert np.nanmax(p) == 1.0


def _nan_plugin_env(tmp_path):
    """A folder with the NaN plugin and a dist-info that declares it (for a subprocess)."""
    import os
    import shutil

    folder = tmp_path / "plugins"
    (folder / "runout_toy_nan-0.1.dist-info").mkdir(parents=True)
    shutil.copy(PLUGINS / "runout_toy_nan.py", folder)
    (folder / "runout_toy_nan-0.1.dist-info" / "METADATA").write_text("Metadata-Version: 2.1\nName: runout-toy-nan\nVersion: 0.1\n")
    (folder / "runout_toy_nan-0.1.dist-info" / "entry_points.txt").write_text("[runout.rheologies]\nnanforce = runout_toy_nan:register\n")
    return dict(os.environ, PYTHONPATH=str(folder) + os.pathsep + os.environ.get("PYTHONPATH", ""))


def test_members_whose_forces_are_nan_stamp_nothing_and_an_empty_map_is_not_exit_0(tmp_path):
    """A plugin whose forces are NaN ended every member with code 10, yet its map reported
    thousands of cells reached and p_reach up to 1, with exit 0.  Failed members stamp no
    cell, are counted and named; a map where no member ran exits 1 and says why."""
    dem, x0, y0 = _utm_plane(tmp_path, 10.0)
    case = _case(tmp_path, dem, f"start = [{x0 + 100.0}, {y0 - 300.0}]", 'l = 20.0\nH = 5.0\nOmega = 400.0\nd_w = "dry"')
    proc = subprocess.run([sys.executable, "-m", "runout.cli", "map", case, "--model", "nanforce", "--n", "4", "--workers", "1", "--quiet", "--json",
                           "--out", str(tmp_path / "m")], capture_output=True, text=True, timeout=900, env=_nan_plugin_env(tmp_path))
    assert proc.returncode == 1, proc.stderr
    data = json.loads(proc.stdout)
    assert data["members_run"] == 0 and data["failed"] == 4 and data["cells"]["reached_any"] == 0
    assert any(n.startswith("4 members failed") for n in data["notes"])
    assert "no member of the map ran (0 got no path, 4 failed)" in proc.stderr
    p, _ = _read(tmp_path / "m" / "p_reach.tif")
    assert np.all(np.isnan(p))


def test_walks_cut_at_max_points_make_a_lower_bound_and_say_so(tmp_path):
    """Every walk ended at max_points with its block still moving, and map.json said nothing
    (the grid-edge case had its note): now it says that p_reach there is a lower bound."""
    dem, x0, y0 = _utm_plane(tmp_path, 10.0, extent=1200.0)
    case = _case(tmp_path, dem, f"start = [{x0 + 100.0}, {y0 - 600.0}]\nspacing = 10.0\nsmooth = 1",
                 'l = 20.0\nH = 5.0\nOmega = 400.0\nphi_b = 10.0\nd_w = "dry"', "[map]\nexponent = 50.0\nmax_points = 40")
    res = run_map(MapRun(case, "coulomb", n=2, seed=0), tmp_path / "out", progress=False, workers=1)
    assert res["members_run"] == 2 and res["route_ends"] == {"step limit": 2}
    assert res["end_codes"] and all("end of the path" in k for k in res["end_codes"])
    assert any("max_points = 40" in n and "lower bound" in n for n in res["notes"])


def test_a_one_member_footprint_has_no_holes():
    """A one-member steepest-path footprint on the Frank DEM had 42 empty cells inside it (the
    0.7-cell lattice fans out wider than a cell on the outside of bends; routed paths, with
    their turns at the start, had whole spokes missing).  No cell inside a footprint is left
    out, and the footprint still holds every cell of the lattice's cross-sections."""
    from scipy import ndimage

    for paths in ("steepest", "routed"):
        req = MapRun("frank-1903-dem", "coulomb", n=1, seed=0, paths=paths)
        reached = req.run_chunk(0)["reach"] > 0
        holes = ndimage.binary_fill_holes(reached) & ~reached
        assert reached.sum() > 1000 and holes.sum() == 0, (paths, int(holes.sum()))


def test_a_damaged_map_chunk_is_named_and_computed_again(tmp_path, capsys):
    """A zeroed or truncated map chunk gave BadZipFile (exit 70) until deleted by hand.  Map
    chunks are checksummed as an ensemble's are (runout.io.write_checksummed): a damaged one
    is named, computed again, and the map is the same."""
    dem, rel = _cone(tmp_path, n=81)
    case = _case(tmp_path, dem, f'release = "{rel}"', 'phi_b = 28.0\nd_w = "dry"', "[map]\nchunk = 10")
    first = run_map(MapRun(case, "coulomb", n=30, seed=1), tmp_path / "o", progress=False, workers=1)
    p0 = _read(tmp_path / "o" / "p_reach.tif")[0]
    files = sorted(next((tmp_path / "o").glob("chunks-*")).glob("chunk-*.npz"))
    assert len(files) == 3 and all(f.with_name(f.name + ".sha256").is_file() for f in files)
    files[0].write_bytes(bytes(files[0].stat().st_size))  # zeroed
    files[2].write_bytes(files[2].read_bytes()[:100])  # truncated
    capsys.readouterr()
    res = run_map(MapRun(case, "coulomb", n=30, seed=1), tmp_path / "o", progress=False, workers=1)
    err = capsys.readouterr().err
    assert "map chunk 0" in err and "map chunk 2" in err and "checksum" in err
    assert res["timings"]["resumed_chunks"] == 1 and res["timings"]["chunks_run"] == 2 and res["members_run"] == first["members_run"]
    assert np.array_equal(_read(tmp_path / "o" / "p_reach.tif")[0], p0, equal_nan=True)


def test_a_block_that_does_not_fit_the_dem_is_refused_with_one_line(tmp_path):
    """--set l=0.001 made the block 1.4e8 m wide, stamped cell by cell (~10 s per member):
    the length and the width Omega / l must each be at most the DEM's extent."""
    from runout.params import ParameterError

    dem, rel = _cone(tmp_path, n=81)
    case = _case(tmp_path, dem, f'release = "{rel}"', 'd_w = "dry"')
    for over in ({"l": 0.001}, {"l": 1.0}):
        with pytest.raises(ParameterError) as err:
            MapRun(case, "coulomb", n=4, overrides=over)
        msg = str(err.value)
        assert "\n" not in msg and msg.startswith(f"l = {over['l']:g} m and Omega") and "l in [" in msg
    MapRun(case, "coulomb", n=4, overrides={"l": 100.0})  # fits


def test_a_map_holds_histograms_of_the_reached_cells_only_and_refuses_what_memory_cannot_hold(tmp_path, capsys):
    """A 2000 x 2000 DEM used 6.9 GB: every chunk held 2 x 48 histogram bins of every cell, and
    the sum over chunks twice that in int64.  A chunk holds a row per cell it reached; the
    memory is estimated first, the workers made fewer where they would not fit, and a map that
    would not fit is refused with one line."""
    from runout.maps import fit_memory, memory_estimate
    from runout.params import ParameterError

    dem, rel = _cone(tmp_path, n=81)
    case = _case(tmp_path, dem, f'release = "{rel}"', 'phi_b = 28.0\nd_w = "dry"')
    req = MapRun(case, "coulomb", n=5, seed=0)
    chunk = req.run_chunk(0)
    reached = int(np.sum(chunk["reach"] > 0))
    assert chunk["hist_v"].shape == (reached, 48) and chunk["cells"].size == reached < chunk["reach"].size
    assert np.array_equal(chunk["hist_v"].sum(axis=1), chunk["reach"].reshape(-1)[chunk["cells"]])  # every reached cell has its speed
    est = memory_estimate(req)
    assert est["cells"] == 81 * 81 and est["worker"] > est["cells"] * 2 * 48 * 2
    assert fit_memory(req, 2, available=est["main"] + 2 * est["worker"]) == 2
    assert fit_memory(req, 2, available=est["main"] + est["worker"] + 1) == 1
    assert "1 worker(s) instead of 2" in capsys.readouterr().err
    with pytest.raises(ParameterError, match=r"a map of 81 x 81 cells needs up to .* GiB .* available: crop the DEM"):
        fit_memory(req, 1, available=est["main"])


def _children(pid):
    """The process ids whose parent is ``pid`` (Linux /proc)."""
    out = []
    for d in FsPath("/proc").iterdir():
        if d.name.isdigit():
            try:
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(d.name))
    return out


def _alive(pid):
    try:
        state = (FsPath("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc and PR_SET_PDEATHSIG")
@pytest.mark.parametrize("sig", ["SIGTERM", "SIGKILL"])
def test_the_workers_of_a_killed_map_die_with_it(tmp_path, sig):
    """SIGTERM or SIGKILL of `runout map` orphaned its worker processes (about 275 MB each),
    and a caller reading the pipes hung.  The workers die with the map's process (prctl
    PR_SET_PDEATHSIG; on SIGTERM the map ends them itself and exits 143), and the pipes close."""
    import signal
    import time

    dem, rel = _cone(tmp_path)
    case = _case(tmp_path, dem, f'release = "{rel}"', 'phi_b = 28.0\nd_w = "dry"', "[map]\nchunk = 50")
    proc = subprocess.Popen([sys.executable, "-m", "runout.cli", "map", case, "--n", "100000", "--workers", "2", "--quiet", "--out", str(tmp_path / "m")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    workers = []
    try:
        t0 = time.time()
        while time.time() - t0 < 120 and len(workers) < 2:
            workers = [c for c in _children(proc.pid) if b"spawn_main" in (FsPath("/proc") / str(c) / "cmdline").read_bytes()]
            time.sleep(0.5)
        assert len(workers) == 2, "the map started no workers"
        time.sleep(10.0)  # the workers have started (their initializer ran) and are running chunks
        assert all(_alive(w) for w in workers)
        proc.send_signal(getattr(signal, sig))
        out, err = proc.communicate(timeout=60)  # the pipes close: no worker holds them
        if sig == "SIGTERM":
            assert proc.returncode == 143 and b"terminated" in err, err
        t0 = time.time()
        while time.time() - t0 < 20 and any(_alive(w) for w in workers):
            time.sleep(0.2)
        assert not any(_alive(w) for w in workers)
    finally:
        for w in workers + [proc.pid]:
            if _alive(w):
                try:
                    import os

                    os.kill(w, signal.SIGKILL)
                except ProcessLookupError:
                    pass


def test_map_png_has_a_scale_bar_north_arrow_crs_and_hides_rare_reaches(monkeypatch):
    """map.png had no scale bar, north arrow or CRS, pale p_reach below 1 % hid the hillshade
    over most of the DEM, and UTM axes came in '1e6' offset notation."""
    import types

    import matplotlib

    matplotlib.use("Agg")
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar
    from pyproj import CRS

    import runout.plots.maps as pm
    from runout.terrain import Grid

    ny, nx = 60, 80
    dem = Grid(np.add.outer(np.arange(ny), np.arange(nx)).astype(float) * 5.0, 650000.0, 5500000.0, 10.0, 10.0, CRS.from_epsg(32611), "dem")
    p = np.zeros((ny, nx))
    p[10:50, 10:70] = 0.005  # rare reaches
    p[20:40, 20:60] = 0.6
    request = types.SimpleNamespace(dem=dem, release=None, case="c", model="coulomb", n=1000, paths="routed", seed=0, MEANINGS=MapRun.MEANINGS,
                                    label="on routed paths")
    figs = []
    monkeypatch.setattr(pm, "save_figure", lambda fig, path: figs.append(fig) or path)
    pm.plot_map(request, p, [], "map.png")
    fig = figs[0]
    ax = fig.axes[0]
    fig.canvas.draw()
    assert any(isinstance(a, AnchoredSizeBar) for a in ax.get_children())
    texts = [t.get_text() for t in ax.texts]
    assert "N" in texts and any("EPSG:32611" in t for t in texts)
    assert ax.xaxis.get_offset_text().get_text() == "" and ax.yaxis.get_offset_text().get_text() == ""
    assert ax.get_xlabel() == "E [km]" and all("e" not in t.get_text() for t in ax.get_yticklabels())
    shown = [im for im in ax.get_images() if np.ma.isMaskedArray(im.get_array()) and im.get_array().shape == p.shape][-1].get_array()
    assert np.array_equal(np.ma.getmaskarray(shown), p < pm.P_SHOWN)


def test_a_map_folder_has_inputs_toml_and_provenance_json(tmp_path):
    """Run folders had inputs.toml and provenance.json, map folders not: a map's inputs.toml
    is the case file of its base scenario (it resolves to the same block and materials), and
    provenance.json names the map, its settings and the files it read."""
    from runout.cases import resolve

    dem, rel = _cone(tmp_path, n=81)
    case = _case(tmp_path, dem, f'release = "{rel}"', 'd_w = "dry"')
    req = MapRun(case, "coulomb", n=4, seed=2, overrides={"phi_b": 27.0})
    run_map(req, tmp_path / "o", progress=False, workers=1)
    again = resolve(str(tmp_path / "o" / "inputs.toml"))
    assert again.values == req.scenario.values and again.values["phi_b"] == 27.0
    prov = json.loads((tmp_path / "o" / "provenance.json").read_text())
    assert prov["map"]["name"] == req.name and prov["map"]["seed"] == 2 and prov["map"]["settings"]["exponent"] == 4.0
    assert str(FsPath(dem).resolve()) in prov["input_files_sha256"]


@pytest.mark.parametrize("relief", [False, True])
def test_the_hillshade_of_a_plane_is_uniform_mid_grey(relief):
    """A plane (one slope and aspect) has a uniform hillshade: drawn mid-grey, not black; a DEM
    with relief keeps the shade stretched over its range."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from runout.plots.run import draw_terrain
    from runout.terrain import Grid

    ny, nx = 40, 50
    z = np.add.outer(np.arange(ny) * 3.0, np.arange(nx) * 1.0)
    if relief:
        z = z + 20.0 * np.sin(np.arange(nx) / 5.0)[None, :]
    fig, ax = plt.subplots()
    draw_terrain(ax, Grid(z, 0.0, 0.0, 10.0, 10.0, None, "dem"))
    im = ax.images[0]
    grey = im.norm(im.get_array())
    plt.close(fig)
    if relief:
        assert float(np.min(grey)) == pytest.approx(0.0) and float(np.max(grey)) == pytest.approx(1.0)
    else:
        assert np.allclose(grey, 0.5, atol=1e-6)
