"""Real terrain: profiles from CSV, the centripetal load at bends, exact solutions on curved paths."""

import math

import numpy as np
import pytest

from runout import simulate
from runout.batch import run_columns
from runout.casefile import load_toml
from runout.cases import ProfilePath, Scenario, get_case
from runout.params import ParameterError

DRY = {"d_w": 25.0}


def _write(tmp_path, x, z, start, extra="", name="slope"):
    csv = tmp_path / f"{name}.csv"
    csv.write_text("x,z\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(x, z)))
    case = tmp_path / f"{name}.toml"
    case.write_text(f'case = "paper-fig8"\n[path]\nprofile = "{name}.csv"\nstart = {start!r}\n{extra}')
    return case


def _on_profile(x, z, start, curvature, base="paper-fig8", toe=None, bend_width=math.inf, **materials):
    sc = get_case(base).scenario().replace(**materials)
    return Scenario(ProfilePath(tuple(x), tuple(z), start, curvature, toe, bend_width=bend_width), sc.params)


def test_a_profile_that_is_two_planes_gives_the_two_plane_result(tmp_path):
    """Curvature off, the fig8 planes drawn as a CSV profile (with collinear extra points): the same run to 1e-9."""
    th = math.radians(30.0)
    up = 300.0  # the profile starts 300 m up-slope of the initial centroid
    s1 = np.linspace(0.0, 1000.0 + up, 14)
    x = np.concatenate([(s1 - up) * math.cos(th), 1000.0 * math.cos(th) + np.array([500.0, 4000.0])])
    z = np.concatenate([(1000.0 - (s1 - up)) * math.sin(th), [0.0, 0.0]])
    case = _write(tmp_path, x, z, up, "curvature = false\n")
    sc = load_toml(case)
    for model in ("general", "coulomb", "voellmy"):
        a = simulate(sc, model).summary
        b = simulate("paper-fig8", model).summary
        for key in ("travel_m", "front_beyond_toe_m", "horizontal_m", "drop_m", "reach_angle_deg", "vmax_ms", "duration_s"):
            assert a[key] == pytest.approx(b[key], rel=1e-9, abs=1e-9), (model, key)
        assert a["front_z_m"] == pytest.approx(0.0, abs=1e-6) and not a["detached"]


def _random_profile(seed):
    """A random polyline: steep, then moderate, then rising or gently falling, and a long 3 deg
    rise at its end, on which every mass of these tests comes to rest before the profile's end."""
    rng = np.random.default_rng(seed)
    dx = np.concatenate([rng.uniform(20.0, 120.0, 30), [3000.0]])
    slope = np.concatenate([rng.uniform(25, 45, 10), rng.uniform(-5, 25, 12), rng.uniform(-20, 5, 8), [-3.0]])
    x = np.concatenate([[0.0], np.cumsum(dx)])
    z = 2000.0 - np.concatenate([[0.0], np.cumsum(dx * np.tan(np.radians(slope)))])
    return x, z


@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize("d_w", [25.0, 10.0])
def test_coulomb_energy_line_on_arbitrary_profiles_without_curvature(seed, d_w):
    """drop of the base centroid = mu_eff x horizontal path travelled, on any polyline (curvature off)."""
    x, z = _random_profile(seed)
    sc = _on_profile(x, z, 150.0, False, d_w=d_w)
    res = simulate(sc, "coulomb")
    s = res.summary
    assert s["stopped"], s["message"]
    p = sc.si()
    mu_eff = p.tan_phi_b * (1 - p.gamma_w * (p.H - p.d_w) / (p.rho_b * p.g * p.H))
    h = res.profile.block(res.x, p.l)[4]
    horizontal = float(np.sum(np.abs(np.diff(h))))
    assert s["drop_m"] == pytest.approx(mu_eff * horizontal, rel=1e-7)
    assert s["energy_residual"] < 1e-8


def _bend(theta_deg, alpha_deg, L=800.0):
    th, al = math.radians(theta_deg), math.radians(alpha_deg)
    x = np.array([0.0, L * math.cos(th), L * math.cos(th) + 3000.0 * math.cos(al)])
    z = np.array([L * math.sin(th), 0.0, 3000.0 * math.sin(al)])
    return x, z


def _speeds_straddling_the_kink(res, sc, theta, alpha, mu, l):
    """The speeds where a block of length ``l`` on :func:`_bend` starts and ends straddling the
    kink, carried from the nearest samples outside it by the closed forms of constant
    acceleration on each plane (the block is wholly on one plane there, with Coulomb friction
    ``mu``: a = g (sin - mu cos) down slope 1, -g (sin + mu cos) up slope 2)."""
    s_toe = res.profile.kinks()[0]
    g, th, al = sc.si().g, math.radians(theta), math.radians(alpha)
    a1 = g * (math.sin(th) - mu * math.cos(th))
    a2 = -g * (math.sin(al) + mu * math.cos(al))
    i1 = int(np.flatnonzero(res.x > s_toe + l / 2)[0])  # the first passage (it may slide back later)
    i0 = int(np.flatnonzero(res.x[:i1] < s_toe - l / 2)[-1])
    v_before = math.sqrt(res.v[i0] ** 2 + 2 * a1 * (s_toe - l / 2 - res.x[i0]))
    v_after = math.sqrt(res.v[i1] ** 2 - 2 * a2 * (res.x[i1] - (s_toe + l / 2)))
    return v_before, v_after


def test_sharp_bend_limit_of_the_centripetal_load():
    """A point-like block crossing a sharp concave bend of turning psi with Coulomb friction mu:
    d(ln v)/ds = -mu kbar while it straddles the kink, so v_after = v_before exp(-mu psi) as l -> 0
    (gravity does O(l) work meanwhile).  Without curvature the speed passes unchanged."""
    theta, alpha = 35.0, 10.0
    x, z = _bend(theta, alpha)
    mu = math.tan(math.radians(18.0))
    psi = math.radians(theta + alpha)
    for l, tol in ((1.0, 2e-2), (0.01, 2e-4)):
        ratios = {}
        for curv in (True, False):
            sc = _on_profile(x, z, 400.0, curv, bend_width=0.0, l=l, H=1.0, Omega=1.0, d_w=1.0, d_p=0.01)
            res = simulate(sc, "coulomb")
            v_before, v_after = _speeds_straddling_the_kink(res, sc, theta, alpha, mu, l)
            ratios[curv] = v_after / v_before
        assert ratios[True] == pytest.approx(math.exp(-mu * psi), rel=tol)
        assert ratios[False] == pytest.approx(1.0, rel=tol)


def _arc(R, psi0_deg, psi1_deg, n, entry=400.0, exit_len=2000.0):
    """A straight entry at psi0, a concave circular arc of radius R drawn with n chords, a straight exit at psi1."""
    psi0, psi1 = math.radians(psi0_deg), math.radians(psi1_deg)
    ang = np.linspace(psi0, psi1, n + 1)
    # the arc: tangent angle psi (positive descending), ds = -R dpsi, so dh = cos(psi) ds and
    # dz = -sin(psi) ds integrate to the points below (chords between them)
    hx = np.concatenate([[0.0], np.cumsum(R * (np.sin(ang[:-1]) - np.sin(ang[1:])))])
    hz = np.concatenate([[0.0], np.cumsum(-R * (np.cos(ang[1:]) - np.cos(ang[:-1])))])
    x = np.concatenate([[-entry * math.cos(psi0)], hx, [hx[-1] + exit_len * math.cos(psi1)]])
    z = np.concatenate([[entry * math.sin(psi0)], hz, [hz[-1] - exit_len * math.sin(psi1)]])
    z = z - z.min() + 100.0
    return x, z


def _w_exact(psi, psi_in, w_in, R, mu, g):
    """v^2 on a concave arc with Coulomb friction and the centripetal load, as a function of the slope angle psi:
    dw/dpsi - 2 mu w = -2 g R (sin psi - mu cos psi), so
    w = C e^(2 mu psi) + 2 g R / (1 + 4 mu^2) (3 mu sin psi + (1 - 2 mu^2) cos psi)."""

    def part(p):
        return 2 * g * R / (1 + 4 * mu * mu) * (3 * mu * math.sin(p) + (1 - 2 * mu * mu) * math.cos(p))

    C = (w_in - part(psi_in)) * math.exp(-2 * mu * psi_in)
    return C * math.exp(2 * mu * psi) + part(psi)


def _arc_run(n, l=2.0, R=300.0):
    """The lumped block (length l) through the arc; v^2 where its rear leaves the arc, and the
    point-mass solution between the same two centroid positions: l/2 of straight entry, the
    arc (closed form), l/2 of straight exit (on a straight slope v^2 changes by 2 g (sin - mu cos) ds)."""
    psi0, psi1 = math.radians(35.0), math.radians(-10.0)
    x, z = _arc(R, 35.0, -10.0, n)
    sc = _on_profile(x, z, 100.0, True, l=l, H=1.0, Omega=2.0, d_w=1.0, d_p=0.01, phi_b=20.0)
    res = simulate(sc, "coulomb")
    g = sc.si().g
    k = res.profile.kinks()
    # the block wholly on the entry and clear of the first vertex's bend window (the
    # turning at a vertex is spread over a window centred on it, as wide as the shorter of
    # its segments: here a chord), then wholly on the exit and clear of the last window
    half = 0.5 * float(np.diff(res.profile.s)[1])
    s_in, s_out = k[0] - half - l / 2, k[-1] + half + l / 2
    mu = math.tan(math.radians(20.0))
    a_in, a_out = (g * (math.sin(q) - mu * math.cos(q)) for q in (psi0, psi1))  # on the straights
    # v^2 where the block is last wholly on the entry and first wholly on the exit, carried
    # from the nearest samples outside the arc (on a straight, v^2 changes by 2 a ds)
    i1 = int(np.flatnonzero(res.x > s_out)[0])  # the first passage
    i0 = int(np.flatnonzero(res.x[:i1] < s_in)[-1])
    w_in = res.v[i0] ** 2 + 2 * a_in * (s_in - res.x[i0])
    w_num = res.v[i1] ** 2 - 2 * a_out * (res.x[i1] - s_out)
    w = w_in + 2 * a_in * (half + l / 2)
    w = _w_exact(psi1, psi0, w, R, mu, g)
    w += 2 * a_out * (half + l / 2)
    return res, w_num, w


def test_point_block_on_a_concave_circular_arc_matches_the_closed_form_and_converges():
    """The classical rough circular track: v^2 where the block leaves the arc against the closed
    form, the error falling as the arc is drawn with more chords and as the block shrinks."""
    errs = []
    for n in (25, 50, 100, 200, 400):
        res, w_num, w_ex = _arc_run(n, l=0.5)
        errs.append(abs(w_num - w_ex) / w_ex)
        assert res.summary["energy_residual"] < 1e-6  # the centripetal load does no work
    assert all(a > 3 * b for a, b in zip(errs, errs[1:]))  # second order in the chord
    assert errs[-1] < 1e-5
    coarse = [abs(w - we) / we for _, w, we in (_arc_run(100, l=ll) for ll in (10.0, 2.0))]
    assert coarse[0] > coarse[1] > errs[2]  # and the finite block converges to the point as l -> 0


def test_the_batch_follows_the_engine_on_a_curved_profile():
    x, z = _random_profile(4)
    sc = _on_profile(x, z, 150.0, True)
    prof = sc.profile()
    cols = {k: v for k, v in sc.values.items()}
    cols["phi_b"] = np.array([14.0, 18.0, 22.0])
    for model in ("general", "coulomb", "voellmy"):
        b = run_columns(cols, model, path=prof)
        for i, phi in enumerate(cols["phi_b"]):
            e = simulate(sc.replace(phi_b=float(phi)), model).summary
            assert bool(b["stopped"][i]) == e["stopped"]
            assert b["travel_m"][i] == pytest.approx(e["travel_m"], rel=1e-4)
            assert b["duration_s"][i] == pytest.approx(e["duration_s"], rel=1e-3)
            assert b["energy_residual"][i] < 1e-4


def test_a_fast_mass_over_a_convex_crest_leaves_the_ground_and_says_so():
    """A convex bend taken fast: the normal load would be negative, it is clipped to zero (no
    friction).  It turns by 5.6 deg (0.098 rad) at x = 800 m, where the block (l = 5 m) moves
    at about 70 m/s: sharp, or spread over a 20 m window (curvature 4.9e-3 1/m, so
    v^2 kappa ~ 24 m/s2 against g cos(37 deg) = 7.8 m/s2), it leaves the ground; spread over
    its default window, as wide as its shorter segment (943 m: v^2 kappa ~ 0.5 m/s2), it does not."""
    x = np.array([0.0, 800.0, 1600.0, 4000.0])
    z = np.array([1500.0, 1000.0, 400.0, 300.0])  # 32 deg, then 37 deg (convex at x = 800), then gentle
    for width in (0.0, 20.0):
        s = simulate(_on_profile(x, z, 100.0, True, l=5.0, bend_width=width), "coulomb").summary
        assert s["detached"] and "left the ground" in s["message"], width
    assert not simulate(_on_profile(x, z, 100.0, True, l=5.0), "coulomb").summary["detached"]
    off = simulate(_on_profile(x, z, 100.0, False, l=5.0, bend_width=0.0), "coulomb").summary
    assert not off["detached"]


@pytest.mark.parametrize(
    "rows, fragment",
    [
        ("x,z\n0,100\n10,90\n10,80\n", "x must increase strictly"),
        ("x,z\n0,100\nnan,90\n", "must be finite"),
        ("x,z\n0,100\n", "at least two points"),
        ("h,z\n0,100\n10,90\n", "header 'x,z'"),
        ("x,z\n0,100\n10,abc\n", "is not two numbers"),
    ],
)
def test_bad_profiles_are_refused_naming_the_file(tmp_path, rows, fragment):
    (tmp_path / "bad.csv").write_text(rows)
    case = tmp_path / "c.toml"
    case.write_text('[path]\nprofile = "bad.csv"\nstart = 5.0\n')
    with pytest.raises(ParameterError, match=fragment) as err:
        load_toml(case)
    assert "bad.csv" in str(err.value)


def test_block_and_start_must_lie_on_the_profile(tmp_path):
    case = _write(tmp_path, [0.0, 100.0, 200.0], [100.0, 50.0, 40.0], 50.0)
    with pytest.raises(ParameterError, match="longer than the path"):
        load_toml(case).replace(l=500.0)
    case = _write(tmp_path, [0.0, 100.0, 200.0], [100.0, 50.0, 40.0], 10.0, name="s2")
    with pytest.raises(ParameterError, match="start = 10 m is outside the path"):
        load_toml(case)
    case = _write(tmp_path, [0.0, 1000.0, 2000.0], [800.0, 50.0, 40.0], 100.0, name="s3")
    with pytest.raises(ParameterError, match="belong to a 'planes' path; this case runs on a 'profile' path"):
        load_toml(case).replace(theta=20.0)


# -- DEM transects ----------------------------------------------------------------------------
def _asc(path, z, cell=20.0, x0=0.0, y0=0.0, nodata=-9999.0):
    ny, nx = z.shape
    head = f"ncols {nx}\nnrows {ny}\nxllcorner {x0}\nyllcorner {y0}\ncellsize {cell}\nNODATA_value {nodata}\n"
    path.write_text(head + "\n".join(" ".join(f"{v:.4f}" for v in row) for row in z) + "\n")
    return path


def _valley(nx=120, ny=40, cell=20.0):
    """A V-shaped valley along E: slopes of 30 deg down to E = 1400 m, 10 deg up beyond; flat in N."""
    E = (np.arange(nx) + 0.5) * cell
    z = np.where(E < 1400.0, (1400.0 - E) * math.tan(math.radians(30)), (E - 1400.0) * math.tan(math.radians(10))) + 500.0
    return np.tile(z, (ny, 1))


def test_dem_path_of_steepest_descent_runs_down_the_valley_and_up_the_other_side(tmp_path):
    from runout import simulate

    _asc(tmp_path / "dem.asc", _valley())
    rel = np.zeros((40, 120))
    rel[15:25, 20:30] = 20.0  # a 200 m x 200 m x 20 m release around E = 500 m
    _asc(tmp_path / "rel.asc", rel)
    case = tmp_path / "c.toml"
    # dry: the mass stops on the 10 deg side within the grid (saturated, its 9.5 deg effective friction would carry it to the grid's edge)
    case.write_text('case = "paper-fig8"\nd_w = "dry"\n[path]\nkind = "dem"\ndem = "dem.asc"\nrelease = "rel.asc"\ncurvature = false\n')
    sc = load_toml(case)
    p = sc.params
    assert p.H * p.Omega == pytest.approx(100 * 400.0 * 20.0, rel=1e-9)  # the released volume
    assert p.l == pytest.approx(200.0 / math.cos(math.radians(30.0)), rel=1e-5)  # the release's extent along the 30 deg slope (grid written to 4 decimals)
    assert p.Omega == pytest.approx(200.0 * 200.0 / math.cos(math.radians(30.0)), rel=1e-5)  # its area on the slope
    E = np.array(sc.path.E)
    assert np.all(np.diff(E) > 0) and np.ptp(np.array(sc.path.N)) < 1.0  # straight down the fall line, along E
    prof = sc.profile()
    assert prof.h[0] <= 500.0 - 100.0 + 1e-6  # the path begins above the release's top
    # the profile is the V: 30 deg down to the floor at E = 1400 m, 10 deg up beyond (the
    # grid's 4-decimal rounding and the smoothing round it off by less than a cell)
    psi = np.degrees(np.arctan2(-np.diff(prof.z), np.diff(prof.h)))
    assert np.allclose(psi[:5], 30.0, atol=0.05) and np.allclose(psi[-5:], -10.0, atol=0.05)
    assert float(np.interp(prof.toe, prof.s, E)) == pytest.approx(1400.0, abs=40.0)
    s = simulate(sc, "coulomb").summary
    assert s["stopped"]
    # the two planes of the same geometry give nearly the same run
    L = (1400.0 - float(np.interp(prof.start, prof.s, E))) / math.cos(math.radians(30.0))  # the exact V
    s2 = simulate("paper-fig8", "coulomb", theta=30.0, alpha=10.0, L=L, H=p.H, Omega=p.Omega, l=p.l, d_w=p.H).summary
    assert s["travel_m"] == pytest.approx(s2["travel_m"], rel=1e-2)


@pytest.mark.parametrize("fault, fragment", [
    ("offgrid", "on another grid"),
    ("nodata", "crosses nodata"),
    ("outside", "leaves the grid"),
    ("fine", "finer than the cell size"),
])
def test_dem_faults_are_refused_naming_the_file(tmp_path, fault, fragment):
    z = _valley()
    rel = np.zeros((40, 120))
    rel[15:25, 20:30] = 20.0
    extra = ""
    if fault == "nodata":
        z[:, 60:62] = -9999.0
    _asc(tmp_path / "dem.asc", z)
    _asc(tmp_path / "rel.asc", rel, cell=10.0 if fault == "offgrid" else 20.0)
    if fault == "outside":
        extra = "start = [-500.0, 400.0]\n"
        table = 'dem = "dem.asc"\n' + extra
    elif fault == "fine":
        table = 'dem = "dem.asc"\nrelease = "rel.asc"\nspacing = 5.0\n'
    else:
        table = 'dem = "dem.asc"\nrelease = "rel.asc"\n'
    case = tmp_path / "c.toml"
    case.write_text('case = "paper-fig8"\n[path]\nkind = "dem"\n' + table)
    with pytest.raises(ParameterError, match=fragment) as err:
        load_toml(case)
    assert "dem.asc" in str(err.value) or "rel.asc" in str(err.value)


def test_frank_on_its_dem_runs_and_writes_its_map_and_vectors(tmp_path):
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "runout.cli", "run", "frank-1903-dem", "--model", "coulomb", "--out", str(tmp_path), "--json"],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    import json

    s = json.loads(out.stdout)
    assert s["stopped"] and 2000.0 < s["crown_to_front_horizontal_m"] < 6000.0
    for f in ("profile.png", "map.png", "profile.csv", "path.gpkg"):
        assert (tmp_path / f).stat().st_size > 0
    import pyogrio

    layers = {name for name, _ in pyogrio.list_layers(tmp_path / "path.gpkg")}
    assert layers == {"path", "points"}
    assert not (tmp_path / "path.geojson").exists()  # the Frank grids carry no CRS: no WGS84 output


def test_an_ensemble_on_the_dem_case_shares_the_path(tmp_path):
    from runout.ensemble import parse_spec, run_ensemble

    spec = parse_spec({"case": "frank-1903-dem", "models": ["coulomb"], "n": 6, "params": {"phi_b": {"dist": "uniform", "low": 16.0, "high": 20.0}}})
    res = run_ensemble(spec, tmp_path, progress=False, plots=False)
    sc = get_case("frank-1903-dem").scenario()
    lo, hi = (simulate(sc, "coulomb", phi_b=phi).summary["travel_m"] for phi in (20.0, 16.0))
    p10, p90 = res["models"]["C-M"]["travel_m"]["P10"], res["models"]["C-M"]["travel_m"]["P90"]
    assert lo * (1 - 1e-4) <= p10 <= p90 <= hi * (1 + 1e-4)


def _geotiff(path, z, crs="EPSG:32611", x0=600000.0, y0=5500000.0, cell=20.0):
    import rasterio
    from affine import Affine

    with rasterio.open(path, "w", driver="GTiff", height=z.shape[0], width=z.shape[1], count=1, dtype="float64", crs=crs,
                       transform=Affine(cell, 0.0, x0, 0.0, -cell, y0), nodata=-9999.0) as ds:
        ds.write(z, 1)
    return path


@pytest.mark.parametrize("fmt", ["csv", "geojson", "gpkg"])
def test_a_given_polyline_in_a_projected_crs_gives_the_same_profile_and_wgs84_output(tmp_path, fmt):
    """A polyline along the fall line of a GeoTIFF in UTM (CSV, GeoJSON or GeoPackage), the run
    written out: GeoPackage in the DEM's CRS and GeoJSON in WGS84 longitude/latitude."""
    import json
    import subprocess
    import sys

    import shapely

    _geotiff(tmp_path / "dem.tif", _valley())
    E = 600000.0 + np.array([100.0, 1300.0, 2300.0])
    N = np.full(3, 5500000.0 - 400.0)
    if fmt == "csv":
        (tmp_path / "line.csv").write_text("E,N\n" + "".join(f"{a},{b}\n" for a, b in zip(E, N)))
    else:
        from pyogrio.raw import write

        write(tmp_path / f"line.{fmt}", shapely.to_wkb(np.array([shapely.LineString(np.stack([E, N], 1))], dtype=object)),
              [np.array(["p"], dtype=object)], ["name"], geometry_type="LineString", crs="EPSG:32611", driver="GeoJSON" if fmt == "geojson" else "GPKG")
    case = tmp_path / "c.toml"
    case.write_text(f'case = "paper-fig8"\n[path]\nkind = "dem"\ndem = "dem.tif"\npolyline = "line.{fmt}"\nstart = 300.0\n')
    sc = load_toml(case)
    assert sc.path.crs and "32611" in sc.path.crs
    np.testing.assert_allclose(sc.path.E[0], E[0]) and np.testing.assert_allclose(sc.path.E[-1], E[-1])
    out = subprocess.run([sys.executable, "-m", "runout.cli", "run", str(case), "--model", "coulomb", "--out", str(tmp_path / "o")],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    gj = json.loads((tmp_path / "o" / "path.geojson").read_text())
    lon, lat = np.array(gj["features"][0]["geometry"]["coordinates"]).T
    assert np.all((-116.0 < lon) & (lon < -115.0)) and np.all((49.0 < lat) & (lat < 50.0))  # UTM 11N (central meridian -117), 600 km E, 5500 km N
    assert [f["properties"]["name"] for f in gj["features"][1:]] == ["start (initial centroid)", "stop of C-M (final centroid)"]


def test_an_ensemble_on_a_profile_case_file(tmp_path):
    """A spec naming a case file on a CSV profile: the members share the profile, the spec's
    name follows the file's content."""
    from runout.ensemble import load_spec, run_ensemble

    x, z = _random_profile(2)
    _write(tmp_path, x, z, 150.0)
    spec_file = tmp_path / "spec.toml"
    spec_file.write_text('case = "slope.toml"\nmodels = ["coulomb"]\nn = 4\n[params.phi_b]\ndist = "uniform"\nlow = 16.0\nhigh = 20.0\n')
    spec = load_spec(spec_file)
    res = run_ensemble(spec, tmp_path / "out", progress=False, plots=False)
    import pyarrow.parquet as pq

    table = pq.read_table(res["table"]).to_pydict()
    sc = load_toml(tmp_path / "slope.toml")
    for phi, travel in zip(table["phi_b"], table["cm_travel_m"]):  # every member, against the engine on the same profile
        assert travel == pytest.approx(simulate(sc, "coulomb", phi_b=phi).summary["travel_m"], rel=1e-4)
    name = spec.name
    (tmp_path / "slope.csv").write_text((tmp_path / "slope.csv").read_text().replace("x,z\n", "x,z\n-1.0,2500.0\n", 1))
    assert load_spec(spec_file).name != name  # another profile, another ensemble


def test_sharp_bend_with_pore_pressure_scales_the_effective_friction():
    """Saturated: the pore-fluid column feels the same normal acceleration, so the bend's
    impulse uses the effective friction mu (1 - gamma_w (H - d_w) / (rho_b g H)), not mu."""
    theta, alpha = 35.0, 10.0
    x, z = _bend(theta, alpha)
    l = 0.01
    sc = _on_profile(x, z, 400.0, True, bend_width=0.0, l=l, H=1.0, Omega=1.0, d_w=0.0, d_p=0.01)
    res = simulate(sc, "coulomb")
    p = sc.si()
    mu_eff = p.tan_phi_b * (1 - p.gamma_w * p.H / (p.rho_b * p.g * p.H))
    v_before, v_after = _speeds_straddling_the_kink(res, sc, theta, alpha, mu_eff, l)
    ratio = v_after / v_before
    psi = math.radians(theta + alpha)
    assert ratio == pytest.approx(math.exp(-mu_eff * psi), rel=2e-4)
    assert abs(ratio - math.exp(-p.tan_phi_b * psi)) > 10 * abs(ratio - math.exp(-mu_eff * psi))


def test_gm_dispersive_thickness_carries_the_centripetal_load():
    """Eq. 8, 10: b balances dispersive pressure against the block's normal weight, which the
    bend raises from g cbar to g cbar + kbar v^2: b shrinks by cbar / (cbar + kbar v^2 / g)."""
    from runout import rheology as rheo

    x, z = _bend(35.0, 10.0)
    out = {}
    for curv in (True, False):
        sc = _on_profile(x, z, 400.0, curv, bend_width=0.0, l=100.0, H=25.0, Omega=750.0)
        prof, p = sc.profile(), sc.si()
        c = rheo.pack(p, 0.0, curv)[0]
        xk = prof.kinks()[0]  # the block straddles the bend
        out[curv] = rheo.evaluate(rheo.get("general"), xk, 30.0, c, prof.table)
        zbar, slope, cbar, dcbar, hbar, kbar = prof.block(xk, p.l)
    r = float(out[False].r)
    b_flat = (float(out[False].s_b) - (1 - r) * p.H) / r
    b_curv = (float(out[True].s_b) - (1 - r) * p.H) / r
    assert b_curv == pytest.approx(b_flat * cbar / (cbar + kbar * 30.0**2 / p.g), rel=1e-12)
    assert float(out[True].F_fr) > float(out[False].F_fr)  # and more friction on the concave bend
