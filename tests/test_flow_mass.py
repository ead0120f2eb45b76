"""Mass change in the depth-averaged flow (runout.flow.mass): entrainment and deposition.

Each test fails if the physics is wrong: the growing mass of a uniform layer on an erodible
plane against the lumped engine's closed form (issue 28, test 7), converging with the
cell and the step; a deposition closed form on a plane; mass to round-off; the energy
budget with the new terms (exactly per step, and to the scheme's truncation error over a
run); with both laws off, every output bit-identical to the code before them (a golden
file); bad input refused with one line.  Grids are small (1D runs on one row), one thread.
"""

import json
import math
import pathlib
import sys

import numpy as np
import pytest

from runout.cli import main
from runout.flow import case as flowcase
from runout.flow import core, mass, solver

from test_flow import _asc, dem_case

sys.path.insert(0, str(pathlib.Path(__file__).parent / "data"))
from flow_golden import arrays, golden_flow  # noqa: E402

G = 9.81


def law(tan_delta):
    """Constants of the built-in Coulomb law without drag or curvature (core.coulomb_voellmy)."""
    return np.array([G, tan_delta, 0.0, 0.0])


def plane(theta, n, dx):
    """A one-row plane of slope theta [deg] falling along +x, its bed and cos(zeta)."""
    x = (np.arange(n) + 0.5) * dx
    b = (-x * math.tan(math.radians(theta)))[None, :]
    return solver.bed_geometry(b, dx, dx, curvature=False), math.cos(math.radians(theta))


def layer(theta, dx, t, mass_law, rc, h0=2.0, s0=0.0, L=1200.0):
    """A uniform layer ``h0`` thick (normal) on a plane, from the speed ``s0`` along the bed;
    the volume [m] and the speed along the bed [m/s] of its middle cell at ``t``, which no edge has reached."""
    n = int(round(L / dx))
    geo, c = plane(theta, n, dx)
    V0 = np.full((1, n), h0 / c)
    q0 = (V0 * s0 * c, np.zeros_like(V0))  # the horizontal projection of a speed s0 along the bed
    r = solver.run(geo, V0, dx, dx, t, core.coulomb_voellmy, rc, g=G, threads=1, q0=q0, mass=mass_law, stop_at_rest=False)
    m = n // 2
    return float(r.V[0, m]), float(solver.tangential_speed(r.V, r.qx, r.qy, geo)[0, m]), V0[0, m], r


def test_a_uniform_erodible_layer_grows_as_the_lumped_closed_form():
    """Issue 28, test 7.  On a 30 deg plane with Coulomb friction (15 deg), a uniform layer over
    a uniform erodible bed (deep enough never to be used up), from rest, at E_s = 0.01 1/m.
    The lumped engine's closed form (docs/entrainment.md) is ``V = V0 exp(E_s s)`` and
    ``v^2 = (a / E_s) (1 - exp(-2 E_s s))``, ``a = g (sin - cos tan delta)``; in time,
    ``v = sqrt(a / E_s) tanh(sqrt(a E_s) t)`` and ``V = V0 cosh(sqrt(a E_s) t)``.  After 10 s
    (the volume grown 2.6 times) the middle cell is within the splitting error of the
    entrainment (Strang, second order in the step): measured 3.5e-4, 7.4e-5, 1.8e-5 of the
    volume and 1.5e-4, 3.4e-5, 8.6e-6 of the speed on cells of 10, 5, 2.5 m (the step in
    proportion: 52, 104, 205 steps), a quarter each time."""
    E_s, th, td = 0.01, math.radians(30.0), math.tan(math.radians(15.0))
    a = G * (math.sin(th) - math.cos(th) * td)
    t = 10.0
    errs = []
    for dx in (10.0, 5.0, 2.5):
        ml = solver.MassLaw(np.full((1, int(round(1200.0 / dx))), 100.0), E_s=E_s)
        V, s, V0, r = layer(30.0, dx, t, ml, law(td))
        k = math.sqrt(a * E_s)
        errs.append((abs(V / (V0 * math.cosh(k * r.t)) - 1), abs(s / (math.sqrt(a / E_s) * math.tanh(k * r.t)) - 1)))
        travel = math.log(V / V0) / E_s  # the closed form's V(s) and v(s), against each other
        assert s ** 2 == pytest.approx(a / E_s * (1 - math.exp(-2 * E_s * travel)), rel=1e-2)
    errs = np.array(errs)
    assert V / V0 > 2.5
    assert np.all(errs[0] < 1e-3) and np.all(errs[-1] < 5e-5), errs
    assert np.all(errs[1:] < 0.35 * errs[:-1]), errs  # second order: a quarter with half the cell and the step


def test_deposition_on_a_plane_follows_the_closed_form():
    """On a 5 deg plane with friction 5 deg (friction balances gravity: the speed stays), a
    uniform layer moving at 10 m/s deposits at ``dV/ds = -D_s (1 - (S/S_c)^2) V``, S = tan 5,
    S_c = tan 10: ``V(t) = V0 exp(-D_s (1 - (S/S_c)^2) v0 t)`` and the speed stays (deposited
    material takes its momentum with it) to 1e-9; on a 12 deg plane (above theta_dep = 10)
    nothing deposits."""
    D_s, t, v0 = 0.01, 20.0, 10.0
    ml = solver.MassLaw(np.zeros((1, 240)), D_s=D_s, theta_dep=math.radians(10.0))
    V, s, V0, r = layer(5.0, 5.0, t, ml, law(math.tan(math.radians(5.0))), s0=v0)
    f = 1.0 - (math.tan(math.radians(5.0)) / math.tan(math.radians(10.0))) ** 2
    assert V == pytest.approx(V0 * math.exp(-D_s * f * v0 * r.t), rel=1e-9)
    assert s == pytest.approx(v0, rel=1e-9)
    assert r.deposited[0, 120] == pytest.approx(V0 - V, rel=1e-9)
    V, s, V0, r = layer(12.0, 5.0, 5.0, ml, law(math.tan(math.radians(12.0))), s0=v0)
    assert V == pytest.approx(V0, rel=1e-12) and not r.deposited.any()


def erodible_slide(dx, D_s=0.02, E_s=0.005, t_end=30.0):
    """A cone down a 25 deg plane onto a flat (Coulomb 20 deg), over a 0.5 m erodible strip on
    the plane, depositing on the flat (theta_dep 10 deg)."""
    n, ny = int(300 / dx), int(120 / dx)
    x, y = (np.arange(n) + 0.5) * dx, (np.arange(ny) + 0.5) * dx
    X, Y = np.meshgrid(x, y)
    b = np.maximum(0.0, 150.0 - X) * math.tan(math.radians(25.0))
    V0 = np.maximum(0.0, 6.0 - np.hypot(X - 40.0, Y - 60.0) / 4.0)
    ero = np.where((X > 60.0) & (X < 130.0) & (np.abs(Y - 60.0) < 30.0), 0.5, 0.0)
    geo = solver.bed_geometry(b, dx, dx)
    ml = solver.MassLaw(ero, E_s=E_s, D_s=D_s, theta_dep=math.radians(10.0))
    return solver.run(geo, V0, dx, dx, t_end, core.coulomb_voellmy, np.array([G, math.tan(math.radians(20.0)), 0.0, 1.0]), g=G,
                      threads=1, mass=ml, dt_series=0.5), V0.sum() * dx * dx, ero


def erodible_cone(n, dx, t_end=8.0):
    """tests/test_flow.py's budget flow (a cone down a 20 deg plane, Coulomb 12 deg) over a 0.3 m
    erodible strip, E_s = 0.01 1/m, and depositing elsewhere at D_s = 0.01 1/m below theta_dep = 25 deg."""
    x = (np.arange(n) + 0.5) * dx
    X, Y = np.meshgrid(x, x)
    b = -X * math.tan(math.radians(20.0))
    V0 = np.maximum(0.0, 10.0 - np.hypot(X - 100, Y - 200) / 5.0)
    ero = np.where((X > 150.0) & (X < 250.0) & (np.abs(Y - 200.0) < 60.0), 0.3, 0.0)
    geo = solver.bed_geometry(b, dx, dx)
    ml = solver.MassLaw(ero, E_s=0.01, D_s=0.01, theta_dep=math.radians(25.0))
    return solver.run(geo, V0, dx, dx, t_end, core.coulomb_voellmy, np.array([G, math.tan(math.radians(12.0)), 0.0, 1.0]), g=G,
                      threads=1, mass=ml, dt_series=0.5)


def test_mass_is_kept_with_entrainment_and_deposition():
    """Volume on the grid + deposited - entrained (+ outflow) = the release, to 1e-12 at every
    recorded time; the eroded volume is the erodible store's loss, cell by cell; no cell gives
    more than it had."""
    r, V0, ero = erodible_slide(5.0)
    S = r.series
    assert r.outflow == 0.0 and S["entrained"][-1] > 0.05 * V0 and S["deposited"][-1] > 0.05 * V0
    np.testing.assert_allclose(S["volume"] + S["deposited"] - S["entrained"], V0, rtol=1e-12, atol=0)
    np.testing.assert_allclose(r.eroded + r.erodible_left, ero, rtol=0, atol=1e-14)
    assert r.erodible_left.min() >= 0.0 and not r.deposited[ero > 0].any()
    assert r.eroded.sum() * 25.0 == pytest.approx(S["entrained"][-1], rel=1e-12)


def test_the_energy_budget_closes_with_the_mass_terms():
    """``E_p + E_k + E_d + E_join - E_in + E_dep`` stays the initial energy: exactly in the
    exchange itself (a random state, one call: 1e-12 of the energy exchanged), and over a run
    to the scheme's truncation error, which falls with the cell (the cone of tests/test_flow.py
    over an erodible strip, depositing elsewhere: measured 1.8 % and 0.68 % of the energy
    released on 10 and 5 m cells, the largest gap over the run; 0.87 % and 0.42 % without the
    mass change).  ``E_in`` and ``E_dep`` carry potential energy from the bed's datum, so their
    sign is the datum's (here below 0: the plane falls below it)."""
    rng = np.random.default_rng(1)
    ny, nx = 6, 7
    V = rng.uniform(0.0, 3.0, (ny, nx))
    qx, qy = rng.normal(0.0, 10.0, (ny, nx)), rng.normal(0.0, 10.0, (ny, nx))
    geo = solver.bed_geometry(rng.uniform(0.0, 5.0, (ny, nx)), 4.0, 4.0)
    ero = np.where(rng.uniform(size=(ny, nx)) < 0.5, rng.uniform(0.0, 0.2, (ny, nx)), 0.0)
    Ek0, Ep0 = solver.energies(V, qx, qy, geo, 1.0, G)
    tot = np.zeros((ny, len(mass.TOTALS)))
    mass.exchange(V, qx, qy, geo.B, geo.bx, geo.by, geo.c2, ero.copy(), ero == 0.0, 0.5, 0.05, 0.05, math.tan(0.3), G,
                  np.zeros((ny, nx)), np.zeros((ny, nx)), tot)
    Ek1, Ep1 = solver.energies(V, qx, qy, geo, 1.0, G)
    join, ein, dep = tot[:, 2:5].sum(axis=0)
    assert join > 0 and ein != 0 and dep > 0 and tot[:, 5].sum() > 0  # every term acts, some stores are used up
    assert abs((Ek1 + Ep1 + join - ein + dep) - (Ek0 + Ep0)) < 1e-12 * (join + abs(ein) + dep)
    gaps = []
    for n, dx in ((40, 10.0), (80, 5.0)):
        r = erodible_cone(n, dx)
        S = r.series
        E = S["E_k"] + S["E_p"] + S["E_d"] + S["Ejoin"] - S["Ein"] + S["Edep"]
        released = S["E_p"][0] - S["E_p"][-1] + S["Ein"][-1]
        assert S["Ejoin"][-1] > 0.01 * released and abs(S["Edep"][-1]) > 0.01 * released  # the terms matter
        assert S["entrained"][-1] > 0.03 * S["volume"][0] and S["deposited"][-1] > 0.03 * S["volume"][0]
        gaps.append(np.abs(E - E[0]).max() / released)
    assert gaps[1] < 0.01 and gaps[1] < 0.6 * gaps[0], gaps


def test_with_both_laws_off_every_output_is_bit_identical(tmp_path):
    """The flow of tests/data/flow_golden.py, run now, against its outputs written by the code
    before mass change (every array, series and summary value, bit for bit); and a law that
    cannot change any mass (an erodible bed with E_s = 0, D_s = 0) runs the same flow."""
    golden = np.load(pathlib.Path(__file__).parent / "data" / "flow_golden.npz")
    now = arrays(golden_flow(tmp_path))
    for k in golden.files:
        assert np.array_equal(golden[k], now[k], equal_nan=True), k
    geo, _ = plane(20.0, 60, 5.0)
    V0 = np.zeros((1, 60))
    V0[0, 5:15] = 3.0
    kw = dict(g=G, threads=1)
    a = solver.run(geo, V0, 5.0, 5.0, 10.0, core.coulomb_voellmy, law(0.2), **kw)
    b = solver.run(geo, V0, 5.0, 5.0, 10.0, core.coulomb_voellmy, law(0.2), mass=solver.MassLaw(np.ones((1, 60))), **kw)
    for f in ("V", "qx", "h_max", "v_max", "arrival"):
        assert np.array_equal(getattr(a, f), getattr(b, f), equal_nan=True), f


def erodible_case(tmp_path, depth=None, other_grid=False, extra=""):
    """tests/test_flow.py's DEM case with an erodible-depth raster (0.5 m over part of the plane by default)."""
    case = pathlib.Path(dem_case(tmp_path))
    cell, nx, ny = 10.0, 60, 21
    E = (np.arange(nx) + 0.5) * cell
    d = np.where((E > 150.0) & (E < 280.0), 0.5, 0.0)[None, :].repeat(ny, 0) if depth is None else depth
    _asc(tmp_path / "ero.asc", d[:, :-1] if other_grid else d, cell)
    case.write_text(case.read_text() + f'erodible_depth = "ero.asc"\n{extra}')
    return str(case)


def test_runout_flow_entrains_and_deposits(tmp_path, capsys):
    """``runout flow`` on a DEM case with an erodible-depth raster and ``--set E_s, D_s``: the
    summary's entrained and deposited volumes close the mass, and deposit.tif / eroded.tif
    (normal to the bed) hold them."""
    import rasterio

    out = tmp_path / "out"
    assert main(["flow", erodible_case(tmp_path), "--model", "coulomb", "--set", "d_w=dry", "--set", "E_s=0.005", "--set", "D_s=0.01",
                 "--t-end", "200", "--threads", "1", "--quiet", "--json", "--out", str(out)]) == 0
    s = json.loads(capsys.readouterr().out)
    assert set(s) == set(flowcase.OUTPUTS) and s["entrained_m3"] > 0 and s["deposited_m3"] > 0
    assert abs(s["mass_residual"]) < 1e-12
    assert s["volume_final_m3"] == pytest.approx(s["volume_m3"] + s["entrained_m3"] - s["deposited_m3"] - s["outflow_m3"], rel=1e-12)
    c = math.cos(math.radians(25.0))
    with rasterio.open(out / "deposit.tif") as d, rasterio.open(out / "eroded.tif") as e:
        assert d.read(1).sum() * 100.0 > 0.9 * c * s["deposited_m3"]  # normal thickness: cos(zeta) = 1 on the flat, c on the plane
        assert e.read(1).sum() * 100.0 == pytest.approx(c * s["entrained_m3"], rel=1e-6)


@pytest.mark.parametrize("kw, sets, words", [
    ({"other_grid": True}, ["E_s=0.01"], "on another grid"),
    ({"depth": np.full((21, 60), -1.0)}, ["E_s=0.01"], "erodible depth -1 m"),
    ({}, [], "needs the entrainment rate E_s"),
    ({"extra": "erodible_saturated = true\n"}, ["E_s=0.01"], "erodible_saturated"),
])
def test_bad_erodible_input_is_refused(tmp_path, capsys, kw, sets, words):
    """An erodible raster on another grid, a negative depth, a raster without a rate, and
    saturated erodible ground (the lumped engine's; the flow takes up dry material) are refused
    with one line naming the fault."""
    args = [a for v in sets for a in ("--set", v)]
    assert main(["flow", erodible_case(tmp_path, **kw), "--quiet", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err, err


def test_a_flow_map_entrains_and_maps_the_deposit(tmp_path):
    """``runout map --solver flow`` takes the erodible raster: each member is the ``runout flow``
    of its materials, so one fixed material gives that flow's entrained and deposited volumes,
    and p_deposit counts the deposition law's deposit with the flow at rest."""
    from runout.flow.case import flow_case
    from runout.maps import run_map
    from runout.maps.flowmap import FlowMapRun

    case = erodible_case(tmp_path, extra="\n[map]\nt_end = 200.0\n")
    spec = tmp_path / "spec.toml"
    spec.write_text('[params.phi_b]\ndist = "fixed"\nvalue = 22.0\n')
    over = {"E_s": 0.005, "D_s": 0.01, "d_w": "dry"}
    res = run_map(FlowMapRun(case, "coulomb", n=2, seed=0, spec=str(spec), threads=1, overrides=over), tmp_path / "m", progress=False, workers=1)
    one = flow_case(case, "coulomb", {**over, "phi_b": 22.0}, t_end=200.0, threads=1)
    assert res["members_run"] == 2 and res["failed"] == 0
    p10, p50, p90 = res["members_p10_p50_p90"]["deposited_m3"]
    assert p10 == p90 == pytest.approx(one.summary["deposited_m3"], rel=1e-12) and one.summary["deposited_m3"] > 0
    assert res["members_p10_p50_p90"]["entrained_m3"][1] == pytest.approx(one.summary["entrained_m3"], rel=1e-12)
    import rasterio

    with rasterio.open(tmp_path / "m" / "p_deposit.tif") as ds:
        p = ds.read(1)
    r = one.result
    assert np.array_equal(p == 1.0, (r.h + one.cos * r.deposited)[::-1] >= 1.0)


def test_a_signed_release_and_a_dem_of_difference_give_the_same_flow(tmp_path):
    """A case given as the S-1000 case is (``release_sign = -1``, a failure depth negative
    down, and ``erodible_dod``, a DEM of difference whose erosion outside the release is the
    erodible depth) runs the flow of the same case given as a thickness and a depth raster, bit
    for bit; a flow map takes it, and a routed map reads the same rasters from it."""
    from runout.maps.flowmap import FlowMapRun
    from runout.maps import MapRun

    plain = pathlib.Path(erodible_case(tmp_path))
    ero = np.loadtxt(tmp_path / "ero.asc", skiprows=6)
    rel = np.loadtxt(tmp_path / "rel.asc", skiprows=6)
    signed = tmp_path / "signed"
    signed.mkdir()
    for f in ("dem.asc",):
        (signed / f).write_text((tmp_path / f).read_text())
    _asc(signed / "rel.asc", -rel, 10.0)
    _asc(signed / "dod.asc", np.where(rel > 0, -rel, -ero) + 0.3 * (ero == 0), 10.0)  # the source's own loss and a deposit elsewhere
    case = signed / "case.toml"
    case.write_text('case = "paper-fig8"\n[path]\nkind = "dem"\ndem = "dem.asc"\nrelease = "rel.asc"\nrelease_sign = -1\n'
                    'erodible_dod = "dod.asc"\n')
    over = {"E_s": 0.005, "D_s": 0.01, "d_w": "dry"}
    a = flowcase.flow_case(str(plain), "coulomb", over, t_end=30.0, threads=1)
    b = flowcase.flow_case(str(case), "coulomb", over, t_end=30.0, threads=1)
    assert a.summary["entrained_m3"] > 0
    for f in ("V", "qx", "qy", "eroded", "deposited"):
        assert np.array_equal(getattr(a.result, f), getattr(b.result, f)), f
    FlowMapRun(str(case), "coulomb", n=1, overrides=over)
    # the routed map takes it too (issue #30): the same release and, outside the source, the same erodible raster
    m_plain, m_signed = MapRun(str(plain), "coulomb", n=1, overrides=over), MapRun(str(case), "coulomb", n=1, overrides=over)
    assert np.array_equal(np.nan_to_num(m_plain.release.values, nan=0.0), np.nan_to_num(m_signed.release.values, nan=0.0))
    out = np.nan_to_num(m_plain.release.values, nan=0.0) <= 0.0
    assert np.array_equal(m_plain.erodible.values[out], m_signed.erodible.values[out])
