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
        ["p_reach.tif", "p_deposit.tif", "speed_p50.tif", "speed_p90.tif", "arrival_p50.tif", "zones.gpkg", "paths.gpkg", "map.png", "map.json"])
    for f in ("p_reach.tif", "p_deposit.tif", "speed_p50.tif", "arrival_p50.tif"):
        with rasterio.open(tmp_path / "o" / f) as ds:
            assert ds.compression.name.lower() == "lzw" and ds.nodata == -9999.0 and ds.tags()["units"] in ("1", "m/s", "s")
    assert pyogrio.read_info(tmp_path / "o" / "zones.gpkg")["features"] >= 1
    assert pyogrio.read_info(tmp_path / "o" / "paths.gpkg")["features"] == 50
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
