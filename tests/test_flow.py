"""The depth-averaged flow solver (runout.flow): analytic solutions, invariants, symmetry.

Each test fails if the physics or the scheme is wrong: Ritter's and Mangeney et al.'s dam
breaks against their closed forms (with the L1 error converging), a lake and a pile that
must stay exactly at rest, mass to round-off, the energy budget to the scheme's
truncation error, and the mirror symmetries of a conical release.  Grids are small (1D runs
on one row); every run uses one thread (faster on small grids, docs/flow.md).
"""

import numpy as np
import pytest

from runout.flow import core, solver

G = 9.81


def law(tan_delta=0.0, inv_xi=0.0, curvature=1.0):
    """Constants of the built-in Coulomb-Voellmy law (core.coulomb_voellmy)."""
    return np.array([G, tan_delta, inv_xi, curvature])


def run(b, V0, dx, t_end, rc, **kw):
    geo = solver.bed_geometry(b, dx, dx)
    return geo, solver.run(geo, V0, dx, dx, t_end, core.coulomb_voellmy, rc, g=G, threads=1, **kw)


def ritter_h(x, t, h0):
    """Ritter (1892): dam break of depth h0 at x = 0 onto a dry flat bed, thickness [m]."""
    c0 = np.sqrt(G * h0)
    xi = x / t
    return np.where(xi <= -c0, h0, np.where(xi >= 2 * c0, 0.0, (2 * c0 - xi) ** 2 / (9 * G)))


def ritter_error(n, order, h0=10.0, t=10.0, L=900.0):
    dx = L / n
    x = (np.arange(n) + 0.5) * dx - L / 2
    _, r = run(np.zeros((1, n)), np.where(x < 0, h0, 0.0)[None, :], dx, t, law(), order=order)
    return float(np.abs(r.h[0] - ritter_h(x, r.t, h0)).sum() * dx) / (h0 * L / 2), r


def test_ritter_dam_break_converges():
    """Frictionless dam break on a flat bed: the L1 error of the thickness against Ritter's
    solution halves with the cell (order >= 0.9 at second order, where the kinks at the
    rarefaction's head and the dry front bound it; measured 0.95 and 1.03 on 9, 4.5, 2.25 m
    cells, relative errors 0.96 %, 0.50 %, 0.24 %) and is below the first-order scheme's
    (order 0.56 and 0.59), and the front moves out at the right place."""
    e2 = [ritter_error(n, 2)[0] for n in (100, 200, 400)]
    e1 = [ritter_error(n, 1)[0] for n in (100, 400)]
    orders = np.log2(np.array(e2[:-1]) / np.array(e2[1:]))
    assert np.all(orders > 0.9), (e2, orders)
    assert e2[-1] < 0.5 * e1[-1] and e2[-1] < 3e-3
    _, r = ritter_error(400, 2)
    x = (np.arange(400) + 0.5) * 900.0 / 400 - 450.0
    front = x[np.flatnonzero(r.h[0] > 1.0).max()]  # where Ritter's thickness is 1 m
    c0 = np.sqrt(G * 10.0)
    assert abs(front - (2 * c0 - np.sqrt(9 * G)) * r.t) < 3 * 900.0 / 400


def mangeney(n, theta=25.0, delta=15.0, h0=10.0, T=10.0, reservoir=400.0):
    """Granular dam break on an inclined plane with Coulomb friction (Mangeney et al. 2000):
    in the frame that slides with the acceleration m = g (sin - cos tan delta), Ritter's
    solution with gravity g cos(theta); x along the slope, h normal to it."""
    th, de = np.radians(theta), np.radians(delta)
    c = np.cos(th)
    c0, m = np.sqrt(G * c * h0), G * (np.sin(th) - c * np.tan(de))
    xi_lo, xi_hi = -reservoir - 50.0, 350.0
    dx = (xi_hi - xi_lo) * c / n
    x = xi_lo * c + (np.arange(n) + 0.5) * dx
    xi = x / c
    _, r = run(-x[None, :] * np.tan(th), np.where((xi < 0) & (xi > -reservoir), h0 / c, 0.0)[None, :], dx, T, law(np.tan(de)))
    s = xi - m * T * T / 2  # position in the sliding frame
    h = np.where(s <= -c0 * T, h0, np.clip(2 * c0 - s / T, 0.0, None) ** 2 / (9 * G * c))
    h = np.where(s >= 2 * c0 * T, 0.0, h)
    valid = xi > -reservoir + c0 * T + m * T * T / 2 + 20.0  # ahead of the rarefaction from the reservoir's top
    return xi, r.h[0], h, valid, (2 * c0 * T + m * T * T / 2, -c0 * T + m * T * T / 2), dx / c


def test_mangeney_granular_dam_break():
    """Coulomb dam break on a 25 deg plane, delta = 15 deg: the profile within 1 % (L1) of
    Mangeney et al. (2000)'s, converging (measured 1.48 %, 0.46 %, 0.22 % on 4, 2, 1 m cells);
    the closed form's rear (``-c0 t + m t^2 / 2``) where the analytic profile leaves h0; the
    rear (where h falls to 0.95 h0) and the front (where h is 5 % of h0) within two cells.
    The thinnest front lags: where h is 1 % of h0 it is 24, 16 and 7 m behind on those cells
    (the dry tip converges slowly, as in every scheme that smears it)."""
    errs = []
    for n in (200, 400):
        xi, h, ha, ok, (front, rear), dxi = mangeney(n)
        errs.append(np.abs(h - ha)[ok].sum() / ha[ok].sum())
    assert errs[1] < 0.01 and errs[1] < 0.5 * errs[0], errs
    h0 = 10.0
    assert abs(xi[np.flatnonzero(ok & (ha < h0 * (1 - 1e-9)))[0]] - rear) <= 1.01 * dxi
    rear_num = xi[np.flatnonzero(ok & (h < 0.95 * h0))[0]]
    rear_ana = xi[np.flatnonzero(ok & (ha < 0.95 * h0))[0]]
    assert abs(rear_num - rear_ana) <= 2.01 * dxi
    front_ana = xi[np.flatnonzero(ha > 0.05 * h0).max()]
    front_num = xi[np.flatnonzero(h > 0.05 * h0).max()]
    assert abs(front_num - front_ana) <= 2.01 * dxi, (front_num, front_ana, front)
    assert front_ana < front  # the closed form's tip, where h = 0


def bumps(n=16, dx=50.0):
    x = (np.arange(n) + 0.5) * dx
    X, Y = np.meshgrid(x, x)
    b = 3 * np.exp(-((X - 250) ** 2 + (Y - 400) ** 2) / 150.0 ** 2) + 9 * np.exp(-((X - 550) ** 2 + (Y - 300) ** 2) / 100.0 ** 2)
    return X, Y, b


def test_lake_at_rest():
    """A frictionless lake over two bumps stays at rest for 1000 s: the largest speed stays
    below 1e-10 m/s.  The lake's state is the model's hydrostatic one, ``w + B`` uniform with
    ``w = c h`` and ``B`` the scheme's bilinear bed (the pressure is hydrostatic normal to the
    bed; on a flat bed ``w = h``).  The scheme is exactly balanced where the lake covers the
    bed; a shoreline is not (Kurganov & Petrova's limit, docs/flow.md)."""
    X, Y, b = bumps()
    geo = solver.bed_geometry(b, 50.0, 50.0)
    V0 = np.maximum(12.0 - geo.B, 0.0) / geo.c2
    assert (V0 > 0).all()
    geo, r = run(b, V0, 50.0, 1000.0, law(), stop_at_rest=False, dt_max=10.0)
    assert r.t == pytest.approx(1000.0)
    assert r.series["v_max"].max() < 1e-10 and r.v_max.max() < 1e-10
    assert np.abs(r.V - V0).max() < 1e-10


def test_pile_at_rest_on_a_gentle_slope():
    """A conical pile on a 10 deg plane with a friction angle of 30 deg stays exactly at rest
    for 1000 s (the implicit friction holds it; no creep)."""
    X, Y, _ = bumps()
    b = -X * np.tan(np.radians(10.0))
    V0 = np.maximum(0.0, 20.0 - 0.2 * np.hypot(X - 400, Y - 400))
    _, r = run(b, V0, 50.0, 1000.0, law(np.tan(np.radians(30.0))), stop_at_rest=False, dt_max=10.0)
    assert r.t == pytest.approx(1000.0)
    assert r.series["v_max"].max() < 1e-10
    assert np.array_equal(r.V, V0)


def test_pile_on_a_steep_slope_moves_and_stops():
    """The same friction on a 40 deg plane leading onto a flat: the pile moves, then stops
    (every momentum exactly zero, so the state can no longer change) before 200 s; the volume
    on the grid and the volume that left it add up to the release's to 1e-12."""
    n, dx = 60, 10.0
    x = (np.arange(n) + 0.5) * dx
    X, Y = np.meshgrid(x, (np.arange(12) + 0.5) * dx)
    b = np.where(X < 200, (200 - X) * np.tan(np.radians(40.0)), 0.0)
    V0 = np.maximum(0.0, 8.0 - 0.5 * np.hypot(X - 80, Y - 60))
    _, r = run(b, V0, dx, 200.0, law(np.tan(np.radians(30.0))))
    assert r.stopped and r.t < 200.0
    assert r.series["v_max"].max() > 10.0
    assert abs(r.V.sum() * dx * dx + r.outflow - V0.sum() * dx * dx) <= 1e-12 * V0.sum() * dx * dx  # some spreads off the sides


def test_a_thin_layer_on_a_steep_bumpy_slope_stays_below_free_fall():
    """A 1 m layer released on a 41 deg slope with 1 m bumps (20 m cells: the changes of the
    bed's step from cell to cell exceed the layer's thickness, as on the Frank DEM), Coulomb
    friction 15 deg, for 40 s (it runs off the grid's lower edge): no cell is ever faster
    than free fall without friction from the release's top to the lowest bed the mass
    reached, plus the most the pressure of a layer h0 can give (``4 g h0``: Ritter's front,
    ``u^2 = 4 g h0``).  The earlier reconstruction pooled such a layer at each cell's higher
    face, so a cell could not drain while gravity and the centripetal load accelerated it:
    275 m/s here at 40 s (bound 177 m/s), 700 m/s and more on the Frank DEM."""
    dx, nx, ny, h0, lam = 20.0, 96, 24, 1.0, 120.0
    X, Y = np.meshgrid((np.arange(nx) + 0.5) * dx, (np.arange(ny) + 0.5) * dx)
    k = 2 * np.pi / lam
    b = -X * np.tan(np.radians(41.0)) + np.sin(k * X) * np.sin(0.9 * k * Y + 0.3) + 0.5 * np.cos(0.7 * k * X + 1.1 * k * Y)
    V0 = np.where((X > 60) & (X < 200) & (Y > 120) & (Y < 360), h0, 0.0)
    geo, r = run(b, V0, dx, 40.0, law(np.tan(np.radians(15.0))), speed_cap=False)
    top = float(np.max(np.where(V0 > 0, geo.B + geo.c2 * V0, -np.inf)))
    low = float(geo.B[r.h_max > 0].min())
    bound = np.sqrt(2 * G * (top - low) + 4 * G * h0)
    assert r.v_max.max() < bound, (r.v_max.max(), bound)
    assert r.v_max.max() > 0.6 * bound  # it did fall


def slide(n, dx, t_end=8.0):
    x = (np.arange(n) + 0.5) * dx
    X, Y = np.meshgrid(x, x)
    b = -X * np.tan(np.radians(20.0))
    V0 = np.maximum(0.0, 10.0 - np.hypot(X - 100, Y - 200) / 5.0)
    return run(b, V0, dx, t_end, law(np.tan(np.radians(12.0))), dt_series=0.5)


def test_mass_and_energy_budget():
    """A cone sliding down a 20 deg plane with Coulomb friction (12 deg): the volume is kept to
    1e-12, and potential + kinetic + dissipated energy stays equal to the initial energy
    within 1 % of the energy released (the largest gap over the run, measured 0.87 % on 10 m
    cells and 0.42 % on 5 m: the scheme's truncation error, halving with the cell)."""
    res = []
    for n, dx in ((40, 10.0), (80, 5.0)):
        _, r = slide(n, dx)
        S = r.series
        assert r.outflow == 0.0
        assert np.abs(S["volume"] - S["volume"][0]).max() <= 1e-12 * S["volume"][0]
        E = S["E_k"] + S["E_p"] + S["E_d"]
        released = S["E_p"][0] - S["E_p"][-1]
        assert S["E_k"][-1] > 0.3 * released and S["E_d"][-1] > 0.3 * released  # both budgets matter
        res.append(np.abs(E - E[0]).max() / released)
    assert res[1] < 0.01 and res[1] < res[0], res


def test_symmetric_footprint():
    """A conical release on a flat plane spreads with the grid's four mirror symmetries
    (x, y and the diagonal) to round-off, and reaches as far along the diagonal as along the
    axes to within a cell; on a plane that slopes along the diagonal, the footprint is
    symmetric about it."""
    n, dx = 41, 10.0
    x = (np.arange(n) - n // 2) * dx
    X, Y = np.meshgrid(x, x)
    V0 = np.maximum(0.0, 30.0 - np.hypot(X, Y) / 2.0)
    _, r = run(np.zeros_like(X), V0, dx, 15.0, law(np.tan(np.radians(20.0))))
    h = r.h_max
    scale = h.max()
    for mirrored in (h[::-1, :], h[:, ::-1], h.T):
        assert np.abs(mirrored - h).max() < 1e-9 * scale
    wet = h > 0.1
    along_axis = np.abs(x[wet[n // 2, :]]).max()
    diag = np.abs(x[np.diag(wet)]).max() * np.sqrt(2.0)
    assert abs(diag - along_axis) <= 1.5 * dx, (along_axis, diag)
    b = -(X + Y) * np.tan(np.radians(20.0)) / np.sqrt(2.0)
    V0 = np.maximum(0.0, 10.0 - np.hypot(X + 100, Y + 100) / 3.0)
    _, r = run(b, V0, dx, 10.0, law(np.tan(np.radians(10.0))))
    assert np.abs(r.h_max - r.h_max.T).max() < 1e-9 * r.h_max.max()
    assert r.series["x_c"][-1] - r.series["x_c"][0] > 50.0  # it did slide down the diagonal


# -- the basal resistance from the rheology registry (runout.flow.basal) -------------------
from runout.flow import basal  # noqa: E402
from runout.params import ParameterError, Params  # noqa: E402
from runout import simulate  # noqa: E402

from test_plugins import plastic  # noqa: E402,F401  (the toy plugin's fixture)

FIG8 = Params.from_mapping({})  # the defaults are the paper's Fig. 8 block (H 25 m, Omega 750 m2)


def strip(theta, n, dx, V0_of_xi):
    """A one-row plane of slope theta [deg] falling along +x; the release from ``V0_of_xi(xi)``."""
    th = np.radians(theta)
    x = (np.arange(n) + 0.5) * dx
    return x, (-x * np.tan(th))[None, :], V0_of_xi(x / np.cos(th))[None, :]


def layer_speed(model, params, theta=30.0, times=(3.0, 6.0, 9.0), n=240, dx=5.0):
    """A uniform layer of the block's height H (normal to the bed) over a plane: the speed along
    the bed of its middle cell, which no edge has reached, at the recorded times."""
    c = np.cos(np.radians(theta))
    x, b, V0 = strip(theta, n, dx, lambda xi: np.full_like(xi, params.H / c))
    resist, rc = basal.basal_law(model, params, dx * dx, curvature=False)
    geo = solver.bed_geometry(b, dx, dx)
    times, speeds = [], []
    r = None
    for t in times:
        r = solver.run(geo, V0, dx, dx, t, resist, rc, g=params.g, threads=1)
        times.append(r.t)
        speeds.append(float(solver.tangential_speed(r.V, r.qx, r.qy, geo)[0, n // 2]))
    return np.array(times), np.array(speeds)


@pytest.mark.parametrize("model, changes", [("coulomb", {"d_w": 25.0}), ("coulomb", {"d_w": 0.0}), ("voellmy", {"xi": 500.0}),
                                            ("general", {"beta": 0.0})])
def test_a_uniform_layer_moves_as_the_lumped_block(model, changes):
    """Every rheology through its own kernel, the same code: a uniform layer of the block's
    height H on a 30 deg plane accelerates exactly as the lumped block of that H on the same
    plane (the local closure is exact there: per unit mass, every force of a block of height H
    is independent of its area).  C-M dry and saturated (pore pressure, eq. 40), V-M (eq.
    45-46), G-M with beta = 0 (K = 0 by eq. 37: the flow carries no granular-temperature
    inertia, docs/modelling-choices.md) with its shear zone and collisions (eqs. 6-10, 38)."""
    p = FIG8.replace(**changes)
    t, u = layer_speed(model, p)
    lumped = simulate("paper-fig8", model=model, theta=30.0, L=5000.0, **changes)
    v = np.interp(t, lumped.series["t"], lumped.series["v"])
    assert np.all(u > 1.0)
    np.testing.assert_allclose(u, v, rtol=2e-3)


def test_pile_centre_of_mass_moves_as_the_lumped_coulomb_block():
    """A parabolic pile on a 30 deg plane, C-M with phi_b = 18 deg, dry: while all of its mass
    moves down the slope, its centre of mass travels exactly as the lumped C-M block on that
    plane (its internal pressure cancels; friction acts against one direction everywhere), to
    1e-3 of the travel."""
    th = np.radians(30.0)
    p = FIG8.replace(d_w=25.0)
    dx = 2.0
    # surface slope at most 0.1 (10 m over a half-length of 200 m): gravity less the earth
    # pressure exceeds friction everywhere, so all of the pile moves from the start
    x, b, V0 = strip(30.0, 460, dx, lambda xi: np.maximum(0.0, 10.0 * (1 - ((xi - 250.0) / 200.0) ** 2)) / np.cos(th))
    resist, rc = basal.basal_law("coulomb", p, dx * dx, curvature=False)
    geo = solver.bed_geometry(b, dx, dx)
    for t in (0.05, 12.0):  # all of it moves down the slope from the start (but the rear edge's cell)
        r = solver.run(geo, V0, dx, dx, t, resist, rc, g=p.g, threads=1, dt_series=1.0)
        assert r.V[r.qx <= 0.0].sum() < 1e-4 * r.V.sum()
    S = r.series
    travel = (S["x_c"] - S["x_c"][0]) / np.cos(th)
    lumped = simulate("paper-fig8", model="coulomb", theta=30.0, L=5000.0, d_w=25.0)
    ref = np.interp(S["t"], lumped.series["t"], lumped.series["x"] - lumped.series["x"][0])
    assert travel[-1] > 100.0
    np.testing.assert_allclose(travel[1:], ref[1:], rtol=1e-3)


def test_the_toy_plugin_runs_in_the_flow(plastic):
    """A plugin's rheology runs through the same path: the toy plastic law (a constant basal
    stress tau_y) holds a uniform 10 m layer on a 10 deg plane exactly at rest when tau_y
    exceeds the driving stress rho_b g h sin(theta), and lets it accelerate at
    g sin(theta) - tau_y / (rho_b h) along the bed when it does not."""
    th = np.radians(10.0)
    drive = 2105.0 * 9.81 * 10.0 * np.sin(th)
    for tau, moves in ((1.05 * drive, False), (0.5 * drive, True)):
        p = FIG8.replace(H=10.0, tau_y=tau)
        t, u = layer_speed("plastic", p, theta=10.0)
        if moves:
            np.testing.assert_allclose(u, (9.81 * np.sin(th) - tau / (2105.0 * 10.0)) * t, rtol=1e-9)
        else:
            assert np.all(u == 0.0)


# -- runout flow: a DEM case, its folder, and bad input refused ------------------------------
import json  # noqa: E402
import math  # noqa: E402

from runout.cli import main  # noqa: E402
from runout.flow import case as flowcase  # noqa: E402


def _asc(path, z, cell, nodata=-9999.0):
    """An ESRI ASCII grid (row 0 = north), lower-left corner at (0, 0)."""
    ny, nx = z.shape
    head = f"ncols {nx}\nnrows {ny}\nxllcorner 0.0\nyllcorner 0.0\ncellsize {cell}\nNODATA_value {nodata}\n"
    path.write_text(head + "\n".join(" ".join(f"{v:.6f}" for v in row) for row in np.where(np.isfinite(z), z, nodata)) + "\n")
    return path


def dem_case(tmp_path, release_scale=1.0, dem_nodata_at_release=False, other_grid=False):
    """A 25 deg plane falling east onto a flat, 10 m cells, with a conical release on the plane."""
    cell, nx, ny = 10.0, 60, 21
    E = (np.arange(nx) + 0.5) * cell
    N = (ny - np.arange(ny) - 0.5) * cell
    EE, NN = np.meshgrid(E, N)
    z = np.maximum(0.0, math.tan(math.radians(25.0)) * (300.0 - EE))
    t = release_scale * np.maximum(0.0, 8.0 - 0.4 * np.hypot(EE - 100.0, NN - 105.0))
    if dem_nodata_at_release:
        z = np.where(t > 4.0, np.nan, z)
    _asc(tmp_path / "dem.asc", z, cell)
    _asc(tmp_path / "rel.asc", t[:, :-1] if other_grid else t, cell)
    f = tmp_path / "case.toml"
    f.write_text('case = "paper-fig8"\n[path]\nkind = "dem"\ndem = "dem.asc"\nrelease = "rel.asc"\n')
    return str(f)


def test_runout_flow_writes_its_folder(tmp_path, capsys):
    """``runout flow`` on a DEM case: the rasters on the DEM's grid, the summary (mass kept, the
    flow came down the plane and stopped), the series, the picture and the provenance."""
    import rasterio

    case = dem_case(tmp_path)
    out = tmp_path / "out"
    assert main(["flow", case, "--model", "coulomb", "--set", "d_w=dry", "--t-end", "200", "--threads", "1", "--quiet",
                 "--json", "--out", str(out)]) == 0
    s = json.loads(capsys.readouterr().out)
    assert set(s) == set(flowcase.OUTPUTS)
    assert s["stopped"] and abs(s["mass_residual"]) < 1e-12 and s["outflow_m3"] == 0.0
    assert 60.0 < s["com_azimuth_deg"] < 120.0 and s["com_travel_m"] > 50.0  # east, down the plane
    with rasterio.open(tmp_path / "dem.asc") as d:
        for name in ("h_max", "v_max", "h_final", "p_max", "arrival"):
            with rasterio.open(out / f"{name}.tif") as ds:
                assert ds.shape == d.shape and ds.transform == d.transform
    for f in ("summary.json", "series.csv", "flow.png", "inputs.toml", "provenance.json"):
        assert (out / f).is_file()


@pytest.mark.parametrize("kw, args, words", [
    ({}, ["--t-end", "-5"], "--t-end must be a time in s greater than 0"),
    ({"release_scale": 0.0}, [], "no cell with a positive thickness"),
    ({"other_grid": True}, [], "on another grid"),
    ({"dem_nodata_at_release": True}, [], "nodata"),
])
def test_runout_flow_refuses_bad_input(tmp_path, capsys, kw, args, words):
    """Bad input gets one line naming the setting: a negative --t-end, a release of zero
    volume, a release off the DEM's grid, nodata under the release."""
    assert main(["flow", dem_case(tmp_path, **kw), "--quiet", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err, err


def test_a_grid_too_large_for_the_memory_is_refused(tmp_path, monkeypatch):
    """A grid whose flow would not fit in the memory is refused before anything runs."""
    monkeypatch.setattr(flowcase, "_available_memory", lambda: 1e5)
    with pytest.raises(ParameterError, match=r"21 x 60 cells\) needs about .* GiB for the flow"):
        flowcase.flow_case(dem_case(tmp_path), "coulomb", t_end=10.0)
