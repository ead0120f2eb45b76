"""Entrainment (runout.entrainment): closed forms, limits, the energy budget, bad input.

The closed forms, for a Coulomb block (``m dv/dt = F - v dm/dt``, ``dm/ds = E_s m``) with a
constant ``a = F / m`` while it is over the zone:

* from rest: ``d(v^2)/ds = 2 a - 2 E_s v^2``, so ``v^2(s) = (a / E_s) (1 - exp(-2 E_s s))``;
* on a flat from ``v0`` with ``a = -mu g``: ``v^2(s) = (v0^2 + mu g / E_s) exp(-2 E_s s) - mu g / E_s``,
  zero at ``s* = ln(1 + E_s v0^2 / (mu g)) / (2 E_s)``.
"""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from runout import simulate
from runout.cases import ProfilePath, Scenario
from runout.entrainment import Zone, growth, zone_table
from runout.params import ParameterError

G = 9.81
DRY = {"d_w": "dry"}


def _planes(**values):
    return Scenario.from_values({"theta": 30.0, "alpha": 0.0, "L": 2000.0, "l": 50.0, **DRY, **values})


def _flat(v0, **values):
    path = ProfilePath((0.0, 20000.0), (0.0, 0.0), 100.0, curvature=False)
    return Scenario(path, Scenario.from_values({"l": 20.0, "v0": v0, **DRY, **values}).params)


def _with(sc, *zones):
    return replace(sc, entrainment=tuple(zones))


def test_a_coulomb_block_from_rest_on_a_plane_follows_the_closed_form():
    E_s, phi = 5e-4, 20.0
    sc = _planes(phi_b=phi)
    sc = _with(sc, Zone(-1e6, sc.profile().point(sc.profile().start)[0] + 2000.0, E_s=E_s))  # erodible past the toe (a growth of 3)
    r = simulate(sc, "coulomb")
    th = math.radians(30.0)
    a = G * (math.sin(th) - math.tan(math.radians(phi)) * math.cos(th))
    s = r.x - r.x[0]
    before_toe = (s > 1.0) & (s < 2000.0 - 25.0 - 1.0)  # the front reaches the toe after L - l/2
    assert before_toe.sum() > 50
    want = (a / E_s) * (1.0 - np.exp(-2.0 * E_s * s[before_toe]))
    assert np.max(np.abs(r.v[before_toe] ** 2 / want - 1.0)) < 1e-6
    # and the volume grows as exp(E_s s) there
    assert np.max(np.abs(r.V[before_toe] / (r.V[0] * np.exp(E_s * s[before_toe])) - 1.0)) < 1e-9


def test_a_growing_block_on_a_flat_stops_where_the_closed_form_says():
    E_s, phi, v0 = 2e-3, 25.0, 30.0
    sc = _with(_flat(v0, phi_b=phi), Zone(0.0, 1000.0, E_s=E_s))  # it stops after 83 m
    r = simulate(sc, "coulomb")
    mu_g = math.tan(math.radians(phi)) * G
    s_star = math.log(1.0 + E_s * v0 * v0 / mu_g) / (2.0 * E_s)
    assert r.summary["stopped"]
    assert abs(r.summary["travel_m"] / s_star - 1.0) < 1e-6
    no_growth = v0 * v0 / (2.0 * mu_g)
    assert r.summary["travel_m"] < no_growth  # the entrained mass brakes the block


@pytest.mark.parametrize("model", ["coulomb", "voellmy", "general"])
def test_a_vanishing_rate_recovers_the_constant_mass_run(model):
    sc = _planes(phi_b=22.0)
    r0 = simulate(sc, model).summary
    r1 = simulate(_with(sc, Zone(-1e6, 1e6, E_s=1e-14)), model).summary
    assert abs(r1["travel_m"] / r0["travel_m"] - 1.0) < 1e-9
    assert abs(r1["duration_s"] / r0["duration_s"] - 1.0) < 1e-9
    assert r0["entrained_m3"] == 0.0 and r0["volume_final_m3"] == pytest.approx(sc.derived()["V"], rel=1e-15)


@pytest.mark.parametrize("model", ["coulomb", "voellmy", "general"])
def test_the_energy_budget_closes_with_the_entrainment_terms(model):
    sc = _planes(phi_b=18.0, d_w=0.0)
    h0 = sc.profile().point(sc.profile().start)[0]
    sc = _with(sc, Zone(h0 - 1e6, h0 + 600.0, E_s=8e-4, saturated=True), Zone(h0 + 900.0, h0 + 5000.0, E_s=3e-4))
    r = simulate(sc, model)
    assert r.summary["entrained_m3"] > 0.5 * r.summary["volume_final_m3"] - r.summary["entrained_m3"]  # it grew by more than half
    assert r.summary["energy_residual"] < 1e-8
    e = r.summary["energies_at_end_J"]
    assert e["Ejoin"] > 0.0 and e["Ein"] != 0.0
    # the budget written out: every term of the series
    E = r.Ep + r.Ek + r.Egt + r.Ecoll + r.Efr + r.Ejoin - r.Ein
    assert np.max(np.abs(E - E[0])) < 1e-8 * (r.Ep[0] + 1.0)


def test_a_zone_given_by_its_final_volume_reaches_it_after_the_zone():
    sc = _planes(phi_b=15.0)
    V0 = sc.derived()["V"]
    h0 = sc.profile().point(sc.profile().start)[0]
    zone = Zone(h0 + 100.0, h0 + 600.0, final_volume=3.0 * V0)
    r = simulate(_with(sc, zone), "coulomb")
    assert r.summary["travel_m"] > 800.0  # past the zone
    assert abs(r.summary["volume_final_m3"] / (3.0 * V0) - 1.0) < 1e-9
    assert r.summary["entrained_m3"] == pytest.approx(2.0 * V0, rel=1e-9)
    assert r.m[-1] == pytest.approx(3.0 * V0 * sc.params.rho_b, rel=1e-9)


def test_the_maximum_depth_caps_what_a_zone_gives_exactly():
    sc = _planes(phi_b=15.0)
    prof = sc.profile()
    h0 = prof.point(prof.start)[0]
    a, b = h0 + 100.0, h0 + 600.0
    depth = 0.5
    width = sc.params.Omega / sc.params.l
    strip = (prof.s_at_h(b) - prof.s_at_h(a)) * width  # the strip the block's width sweeps over the zone
    r = simulate(_with(sc, Zone(a, b, E_s=5e-3, max_depth=depth)), "coulomb")
    assert r.summary["entrained_m3"] == pytest.approx(depth * strip, rel=1e-9)
    free = simulate(_with(sc, Zone(a, b, E_s=5e-3)), "coulomb")
    assert free.summary["entrained_m3"] > 2.0 * depth * strip  # the cap binds


def test_ground_already_eroded_gives_nothing_on_the_way_back():
    # a run-up: up the counter-slope, back down over the zone, and up again
    sc = Scenario.from_values({"theta": 30.0, "alpha": 25.0, "L": 800.0, "l": 50.0, "phi_b": 8.0, **DRY})
    prof = sc.profile()
    zone = Zone(prof.point(prof.start)[0] + 200.0, prof.point(prof.start)[0] + 5000.0, E_s=2e-4)
    r = simulate(_with(sc, zone), "coulomb")
    assert r.summary["reversals"] >= 1
    Z = zone_table((zone,), prof, prof.start, sc.derived()["V"], 1.0)
    furthest = prof.start + r.summary["furthest_m"]
    assert r.summary["volume_final_m3"] == pytest.approx(sc.derived()["V"] * growth(Z, furthest)[0], rel=1e-9)
    assert np.all(np.diff(r.V) >= 0.0)  # never shrinks


def test_a_saturated_zone_raises_the_pore_pressure_and_a_dry_one_does_not():
    sc = _planes(phi_b=22.0, d_w=0.0)  # a saturated mass
    prof = sc.profile()
    h0 = prof.point(prof.start)[0]
    wet = simulate(_with(sc, Zone(h0, h0 + 500.0, E_s=1e-3, saturated=True)), "coulomb").summary
    dry = simulate(_with(sc, Zone(h0, h0 + 500.0, E_s=1e-3, saturated=False)), "coulomb").summary
    assert wet["volume_final_m3"] == pytest.approx(dry["volume_final_m3"], rel=1e-12)
    assert wet["travel_m"] > dry["travel_m"]  # less effective stress under the saturated growth


def _run_case(tmp_path, zone_lines):
    (tmp_path / "case.toml").write_text('case = "paper-fig8"\n[[entrainment]]\n' + zone_lines)
    return subprocess.run([sys.executable, "-m", "runout.cli", "run", str(tmp_path / "case.toml"), "--model", "coulomb",
                           "--out", str(tmp_path / "out")], capture_output=True, text=True)


@pytest.mark.parametrize("lines, words", [
    ("start = 0.0\nend = 100.0\n", "gives neither E_s nor final_volume, and the parameter E_s is not set"),
    ("start = 0.0\nend = 100.0\nE_s = 1e-3\nfinal_volume = 1e5\n", "give one of E_s [1/m] and final_volume"),
    ("start = 0.0\nend = 100.0\nE_s = 2.0\n", "E_s = 2.0 must be a finite number in [0, 1] 1/m"),
    ("start = 0.0\nend = 100.0\nE_s = -1e-3\n", "E_s = -0.001"),
    ("start = 100.0\nend = 0.0\nE_s = 1e-3\n", "end = 0 m must be greater than start = 100 m"),
    ("start = 0.0\nend = 100.0\nfinal_volume = 0.0\n", "final_volume = 0.0"),
    ("start = 0.0\nend = 100.0\nE_s = 1e-3\nmax_depth = -1.0\n", "max_depth = -1.0"),
    ("start = 0.0\nend = 100.0\nE_s = 1e-3\nsaturated = 1\n", "saturated = 1 must be true or false"),
    ("start = 0.0\nend = 100.0\nE_s = 1e-3\nrate = 1\n", "unknown key 'rate'"),
    ("end = 100.0\nE_s = 1e-3\n", "start is missing"),
])
def test_a_bad_zone_is_refused_naming_its_key(tmp_path, lines, words):
    p = _run_case(tmp_path, lines)
    assert p.returncode == 2, p.stderr
    assert words in p.stderr and "zone 1" in p.stderr


def test_overlapping_zones_and_a_final_volume_below_the_entering_one_are_refused(tmp_path):
    p = _run_case(tmp_path, "start = 0.0\nend = 500.0\nE_s = 1e-3\n[[entrainment]]\nstart = 400.0\nend = 900.0\nE_s = 1e-3\n")
    assert p.returncode == 2 and "zones 1 and 2 overlap" in p.stderr
    sc = _planes()
    with pytest.raises(ParameterError, match="must exceed the volume entering it"):
        simulate(_with(sc, Zone(-1e6, 1e6, final_volume=0.5 * sc.derived()["V"])), "coulomb")


def test_a_zone_off_a_bounded_profile_is_refused():
    sc = _with(_flat(10.0, phi_b=20.0), Zone(0.0, 30000.0, E_s=1e-3))
    with pytest.raises(ParameterError, match="entrainment zone 1 end = 30000 m lies off the path"):
        simulate(sc, "coulomb")


def test_a_case_with_zones_writes_them_to_its_inputs_and_runs_again_from_them(tmp_path):
    p = _run_case(tmp_path, "start = -3000.0\nend = 500.0\nE_s = 2e-4\nmax_depth = 3.0\n")
    assert p.returncode == 0, p.stderr
    text = (tmp_path / "out" / "inputs.toml").read_text()
    assert "[[entrainment]]" in text and "max_depth = 3.0" in text
    again = subprocess.run([sys.executable, "-m", "runout.cli", "run", str(tmp_path / "out" / "inputs.toml"), "--model", "coulomb",
                            "--out", str(tmp_path / "again"), "--json"], capture_output=True, text=True)
    assert again.returncode == 0, again.stderr
    import json

    first = json.loads((tmp_path / "out" / "summary.json").read_text())[0]
    second = json.loads(again.stdout)
    assert first["entrained_m3"] > 0.0
    assert second["travel_m"] == pytest.approx(first["travel_m"], rel=1e-12)
    assert second["entrained_m3"] == pytest.approx(first["entrained_m3"], rel=1e-12)
    header = (tmp_path / "out" / "timeseries_coulomb.csv").read_text().splitlines()[0]
    assert "V [m^3]" in header and "m [kg]" in header and "Ejoin [J]" in header


def _batch_case():
    sc = _planes(d_w=0.0)
    h0 = sc.profile().point(sc.profile().start)[0]
    zones = (Zone(h0 - 1e6, h0 + 600.0, E_s=8e-4, saturated=True), Zone(h0 + 900.0, h0 + 3000.0, E_s=3e-4, max_depth=2.0))
    return sc, zones


@pytest.mark.parametrize("model", ["coulomb", "voellmy", "general"])
def test_the_batch_with_entrainment_equals_the_engine(model):
    from runout.batch import run_columns

    sc, zones = _batch_case()
    phi = np.array([12.0, 16.0, 20.0, 24.0])
    cols = {**sc.values, "phi_b": phi}
    b = run_columns(cols, model, entrainment=zones)
    for i, p in enumerate(phi):
        e = simulate(_with(sc.replace(phi_b=float(p)), *zones), model).summary
        for key in ("travel_m", "volume_final_m3", "vmax_ms", "duration_s"):
            assert b[key][i] == pytest.approx(e[key], rel=1e-4), key
        if model == "general":
            assert b["s_s_max_m"][i] == pytest.approx(e["s_s_max_m"], rel=1e-4)
        assert b["energy_residual"][i] < 1e-4


def test_the_batch_keeps_runs_with_and_without_entrainment_apart_in_one_process():
    # the compiled stepper has one specialisation with zones and one without: calling one must
    # never run the other (a cached entry point once did)
    from runout.batch import run_columns

    sc, zones = _batch_case()
    cols = {**sc.values, "phi_b": np.array([14.0, 18.0])}
    off1 = run_columns(cols, "coulomb")
    on = run_columns(cols, "coulomb", entrainment=zones)
    off2 = run_columns(cols, "coulomb")
    assert np.all(on["entrained_m3"] > 0.0) and np.all(off1["entrained_m3"] == 0.0)
    assert np.all(np.abs(on["travel_m"] - off1["travel_m"]) > 10.0)
    assert np.array_equal(off1["travel_m"], off2["travel_m"])


def test_an_ensemble_of_a_case_with_zones_entrains_in_every_member(tmp_path):
    import pyarrow.parquet as pq

    from runout.ensemble import parse_spec, run_ensemble

    (tmp_path / "case.toml").write_text('case = "paper-fig8"\n[[entrainment]]\nstart = -3000.0\nend = 1500.0\nE_s = 3e-4\n')
    spec = parse_spec({"case": str(tmp_path / "case.toml"), "models": ["coulomb"], "n": 40, "seed": 3, "chunk": 20,
                       "params": {"phi_b": {"dist": "uniform", "low": 14.0, "high": 22.0}}})
    out = run_ensemble(spec, tmp_path / "ens", progress=False, plots=False)
    t = pq.read_table(out["table"]).to_pydict()
    assert min(t["cm_entrained_m3"]) > 0.0
    i = 7
    e = simulate(str(tmp_path / "case.toml"), "coulomb", phi_b=t["phi_b"][i]).summary
    assert t["cm_travel_m"][i] == pytest.approx(e["travel_m"], rel=1e-4)
    assert t["cm_volume_final_m3"][i] == pytest.approx(e["volume_final_m3"], rel=1e-4)


def test_a_map_of_a_case_with_zones_is_refused(tmp_path):
    (tmp_path / "case.toml").write_text('case = "frank-1903-dem"\n[[entrainment]]\nstart = 0.0\nend = 1500.0\nE_s = 3e-4\n')
    p = subprocess.run([sys.executable, "-m", "runout.cli", "map", str(tmp_path / "case.toml"), "--n", "10", "--out", str(tmp_path / "m")],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "entrainment" in p.stderr and len(p.stderr.strip().splitlines()) == 1


def test_zones_without_their_own_rate_take_the_parameter_and_calibrate_recovers_it(tmp_path):
    from runout.calibrate import calibrate

    (tmp_path / "case.toml").write_text('case = "paper-fig8"\nphi_b = 18.0\n[[entrainment]]\nstart = -3000.0\nend = 1500.0\n')
    case = str(tmp_path / "case.toml")
    truth = 4.0e-4
    observed = simulate(case, "coulomb", E_s=truth).summary["travel_m"]
    assert observed < simulate(case, "coulomb", E_s=0.0).summary["travel_m"] - 50.0  # the rate matters
    cal = calibrate(case, "travel_m", observed, "E_s", model="coulomb", bounds=(0.0, 0.002))
    assert cal.matched
    assert cal.value == pytest.approx(truth, rel=1e-6)


# -- the erodible depth as data: a profile's column, a DEM's raster ------------------------------

def _depth_profile(tmp_path, depth_of_x, name="p.csv", spacing=25.0):
    """A 30 deg plane to x = 1000 m, flat beyond to 4000 m, with the depth column ``depth_of_x``."""
    x = np.arange(0.0, 4000.0 + 0.5 * spacing, spacing)
    z = np.maximum(0.0, math.tan(math.radians(30.0)) * (1000.0 - x))
    d = depth_of_x(x)
    lines = ["x,z,erodible_depth"] + [f"{float(a)!r},{float(b)!r},{float(c)!r}" for a, b, c in zip(x, z, d)]
    (tmp_path / name).write_text("\n".join(lines) + "\n")
    return x, z, d


def _profile_case(tmp_path, body="E_s = 5e-3\n", path_extra="", name="case.toml", csv="p.csv"):
    (tmp_path / name).write_text(f'case = "paper-fig8"\nl = 50.0\nphi_b = 8.0\nd_w = "dry"\n{body}[path]\nkind = "profile"\n'
                                 f'profile = "{csv}"\nstart = 300.0\ncurvature = false\n{path_extra}')
    return str(tmp_path / name)


def test_an_erodible_depth_column_gives_the_zones_its_depth_integral_says(tmp_path):
    """A run of positive depth is one zone, from the last vertex before it with none to the first
    after it; its cap is the layer's volume under the swept strip, int depth ds x Omega / l.  A
    depth ramping from 0 at x = 1500 m to 3 m at 2000 m, then 3 m to 2200 m and 0 at 2225 m (all
    on the flat, s = x): int depth ds = 3 (500 / 2 + 200 + 25 / 2) = 1387.5 m^2; with a rate
    high enough for the cap to bind, the block takes exactly that times its width."""
    from runout.casefile import load_toml

    _depth_profile(tmp_path, lambda x: np.where(x <= 2000.0, np.clip((x - 1500.0) / 500.0, 0.0, 1.0), np.where(x <= 2200.0, 1.0, 0.0)) * 3.0)
    sc = load_toml(_profile_case(tmp_path))
    assert len(sc.entrainment) == 1
    zone = sc.entrainment[0]
    assert (zone.start, zone.end) == (1500.0, 2225.0) and zone.E_s is None and not zone.saturated
    assert zone.max_depth == pytest.approx(1387.5 / 725.0, rel=1e-12)
    width = sc.params.Omega / sc.params.l
    r = simulate(sc, "coulomb")
    assert r.summary["entrained_m3"] == pytest.approx(1387.5 * width, rel=1e-9)
    # the same zone as a table gives the same run
    (tmp_path / "plain.csv").write_text("\n".join(["x,z"] + [",".join(row.split(",")[:2]) for row in (tmp_path / "p.csv").read_text().splitlines()[1:]]) + "\n")
    table = f"[[entrainment]]\nstart = 1500.0\nend = 2225.0\nmax_depth = {zone.max_depth!r}\n"
    same = simulate(load_toml(_profile_case(tmp_path, "E_s = 5e-3\n", "\n" + table, "t.toml", "plain.csv")), "coulomb").summary
    assert same["travel_m"] == r.summary["travel_m"] and same["entrained_m3"] == r.summary["entrained_m3"]
    uncapped = simulate(load_toml(_profile_case(tmp_path, "E_s = 5e-3\n", "\n" + table.split("max_depth")[0], "u.toml", "plain.csv")), "coulomb")
    assert uncapped.summary["entrained_m3"] > 1.5 * r.summary["entrained_m3"]  # the cap binds


def test_separate_runs_of_depth_are_separate_zones_and_a_zero_column_is_none(tmp_path):
    from runout.casefile import load_toml

    _depth_profile(tmp_path, lambda x: np.where((x >= 1500.0) & (x <= 1600.0), 1.0, 0.0) + np.where((x >= 2000.0) & (x <= 2050.0), 2.0, 0.0))
    zones = load_toml(_profile_case(tmp_path, path_extra="erodible_saturated = true\n")).entrainment
    assert [(z.start, z.end) for z in zones] == [(1475.0, 1625.0), (1975.0, 2075.0)] and all(z.saturated for z in zones)
    assert zones[0].max_depth == pytest.approx(1.0 * 125.0 / 150.0) and zones[1].max_depth == pytest.approx(2.0 * 75.0 / 100.0)
    _depth_profile(tmp_path, lambda x: 0.0 * x, "zero.csv")
    assert load_toml(_profile_case(tmp_path, csv="zero.csv", name="z.toml")).entrainment == ()


def test_a_case_with_an_erodible_depth_writes_it_to_its_outputs_and_runs_again_from_them(tmp_path):
    import json

    _depth_profile(tmp_path, lambda x: np.where((x >= 1500.0) & (x <= 2500.0), 2.0, 0.0))
    case = _profile_case(tmp_path, "E_s = 4e-4\n")
    p = subprocess.run([sys.executable, "-m", "runout.cli", "run", case, "--model", "coulomb", "--out", str(tmp_path / "out")],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "out" / "profile.csv").read_text().splitlines()[0] == "x,z,erodible_depth"
    assert "[[entrainment]]" not in (tmp_path / "out" / "inputs.toml").read_text()  # the profile's column gives them again
    again = subprocess.run([sys.executable, "-m", "runout.cli", "run", str(tmp_path / "out" / "inputs.toml"), "--model", "coulomb", "--json"],
                           capture_output=True, text=True)
    assert again.returncode == 0, again.stderr
    first, second = json.loads((tmp_path / "out" / "summary.json").read_text())[0], json.loads(again.stdout)
    assert first["entrained_m3"] > 0.0 and second["entrained_m3"] == pytest.approx(first["entrained_m3"], rel=1e-12)
    assert second["travel_m"] == pytest.approx(first["travel_m"], rel=1e-12)


@pytest.mark.parametrize("column, extra, words", [
    ("-1.0", "", "line 3: erodible_depth = -1 m must be >= 0"),
    ("nan", "", "must be finite"),
    (None, "erodible_saturated = true\n", "erodible_saturated is given but the path has no erodible depth"),
    ("1.0", "erodible_saturated = 1\n", "erodible_saturated must be true or false"),
    ("1.0", "[[entrainment]]\nstart = 0.0\nend = 100.0\n", "give the erodible zones one way"),
])
def test_a_bad_erodible_depth_is_refused_naming_it(tmp_path, column, extra, words):
    rows = ["x,z" if column is None else "x,z,erodible_depth"] + [f"{x},{z}" + ("" if column is None else f",{column if k == 1 else 0.0}")
                                                                  for k, (x, z) in enumerate([(0.0, 500.0), (1000.0, 0.0), (3000.0, 0.0)])]
    (tmp_path / "p.csv").write_text("\n".join(rows) + "\n")
    case = _profile_case(tmp_path, path_extra=extra)
    p = subprocess.run([sys.executable, "-m", "runout.cli", "run", case, "--model", "coulomb"], capture_output=True, text=True)
    assert p.returncode == 2 and words in p.stderr and len(p.stderr.strip().splitlines()) == 1, p.stderr


def _asc(path, z, cell, nodata=-9999.0):
    ny, nx = z.shape
    head = f"ncols {nx}\nnrows {ny}\nxllcorner 0.0\nyllcorner 0.0\ncellsize {cell}\nNODATA_value {nodata}\n"
    path.write_text(head + "\n".join(" ".join(f"{v:.6f}" for v in row) for row in np.where(np.isfinite(z), z, nodata)) + "\n")
    return path.name


def _dem_case(tmp_path, depth_band=(1200.0, 1600.0), depth=1.0, params='phi_b = 12.0\nE_s = 1e-2\n', nodata_outside=False):
    """A plane falling east at 30 deg to E = 1000 m, flat beyond (10 m cells, 31 rows), and an
    erodible layer ``depth`` deep on the cells whose centres lie in ``depth_band`` (E)."""
    cell, nx, ny = 10.0, 300, 31
    E = (np.arange(nx) + 0.5) * cell
    _asc(tmp_path / "dem.asc", np.tile(np.maximum(0.0, math.tan(math.radians(30.0)) * (1000.0 - E)), (ny, 1)), cell)
    band = (E > depth_band[0]) & (E < depth_band[1])
    d = np.where(band, depth, np.nan if nodata_outside else 0.0)
    _asc(tmp_path / "depth.asc", np.tile(d, (ny, 1)), cell)
    (tmp_path / "case.toml").write_text(f'l = 50.0\nH = 5.0\nOmega = 2000.0\nd_w = "dry"\n{params}[path]\nkind = "dem"\ndem = "dem.asc"\n'
                                        f'start = [300.0, 155.0]\ncurvature = false\nspacing = 10.0\nsmooth = 1\nerodible_depth = "depth.asc"\n'
                                        "[map]\nexponent = 50.0\npersistence = 0.0\n")
    return str(tmp_path / "case.toml")


@pytest.mark.parametrize("nodata_outside", [False, True])
def test_an_erodible_raster_gives_the_layer_under_the_strip_the_block_sweeps(tmp_path, nodata_outside):
    """A layer 1 m deep on the cells of the flat from E = 1200 to 1600 m: bilinear sampling ramps
    it over one cell at each edge, symmetrically, so int depth ds along the path is 400 m^2
    (nodata cells have none); with a binding cap the block takes 400 m^2 x Omega / l."""
    from runout.casefile import load_toml

    sc = load_toml(_dem_case(tmp_path, nodata_outside=nodata_outside))
    assert len(sc.entrainment) == 1
    r = simulate(sc, "coulomb")
    assert r.summary["entrained_m3"] == pytest.approx(400.0 * 2000.0 / 50.0, rel=1e-9)
    uncapped = simulate(replace(sc, entrainment=(replace(sc.entrainment[0], max_depth=None),)), "coulomb")
    assert uncapped.summary["entrained_m3"] > 1.5 * r.summary["entrained_m3"]  # the cap binds


def test_a_map_entrains_on_every_routed_path_and_reaches_no_further_than_without(tmp_path):
    """The joining only brakes a dry C-M block, whose friction per unit mass does not depend on
    the mass; on the same seed (the same paths) no cell is reached more often with the layer."""
    from runout.maps import MapRun, run_map
    import rasterio

    case = _dem_case(tmp_path, params='phi_b = 16.0\nE_s = 2e-3\n', depth=3.0)
    got = []
    for name, extra in (("with", {}), ("without", {"E_s": 0.0})):
        res = run_map(MapRun(case, "coulomb", n=8, seed=1, overrides=extra or None), tmp_path / name, progress=False, workers=1)
        with rasterio.open(tmp_path / name / "p_reach.tif") as ds:
            got.append(np.nan_to_num(ds.read(1, masked=True).filled(np.nan)))
        if name == "with":
            assert res["entrainment"]["members_that_entrained"] == 8
            assert res["entrainment"]["entrained_m3_p10_p50_p90"][0] > 0.0
    assert np.all(got[0] <= got[1] + 1e-12) and got[0].sum() < got[1].sum()


@pytest.mark.parametrize("values, words", [
    (lambda d: np.where(d > 0, -1.0, 0.0), "erodible depth -1 m at row 1"),
    (lambda d: np.where(d > 0, 2e4, 0.0), "erodible depth 20000 m at row 1, column 121; depths must be finite, in \\[0, 10000\\] m"),
])
def test_a_bad_erodible_raster_is_refused(tmp_path, values, words):
    from runout.casefile import load_toml

    case = _dem_case(tmp_path)
    d = np.loadtxt(tmp_path / "depth.asc", skiprows=6)
    _asc(tmp_path / "depth.asc", values(d), 10.0)
    with pytest.raises(ParameterError, match=words):
        load_toml(case)
    _asc(tmp_path / "depth.asc", np.zeros((30, 300)), 10.0)
    with pytest.raises(ParameterError, match="is on another grid than"):
        load_toml(case)


def test_an_infinite_erodible_depth_is_refused_naming_the_cell(tmp_path):
    """A float64 GeoTIFF can hold inf: it was taken as 1.8e308 m (nan_to_num) and overflowed in the
    zone's depth integral; it is refused, naming the raster's cell (an ASCII grid's "inf" reads as
    float32's largest value, 3.4e38 m, refused by the range above)."""
    import rasterio
    from rasterio.transform import from_origin

    from runout.casefile import load_toml

    case = _dem_case(tmp_path)
    d = np.loadtxt(tmp_path / "depth.asc", skiprows=6)
    with rasterio.open(tmp_path / "depth.tif", "w", driver="GTiff", height=d.shape[0], width=d.shape[1], count=1, dtype="float64",
                       transform=from_origin(0.0, 310.0, 10.0, 10.0)) as ds:
        ds.write(np.where(d > 0, np.inf, 0.0), 1)
    text = (tmp_path / "case.toml").read_text().replace('erodible_depth = "depth.asc"', 'erodible_depth = "depth.tif"')
    (tmp_path / "case.toml").write_text(text)
    with pytest.raises(ParameterError, match="erodible depth inf m at row 1, column 121; depths must be finite"):
        load_toml(case)


def test_a_back_analysis_recovers_a_synthetic_rate_from_events_whose_paths_entrain(tmp_path):
    """Issue 17, test 5.  Five events on paper-fig8-like slopes of 25 to 35 deg, each a case file
    whose runout slope is erodible at the parameter E_s; their runouts are the C-M's at
    E_s = 6e-4 1/m with 2 % noise.  The back-analysis of E_s (its default prior) has the truth
    inside its posterior, and without the zones the likelihood would not depend on E_s."""
    from runout.events import Catalogue, Event
    from runout.inference.backanalysis import backanalyze, make_problem

    from runout.casefile import load_toml
    from runout.params import Params

    truth, rng = 6e-4, np.random.default_rng(7)
    base = Params().replace(phi_b=14.0, d_w="dry")  # the materials of a back-analysis; the case files give the paths
    events = []
    for k, theta in enumerate((25.0, 27.5, 30.0, 32.5, 35.0)):
        f = tmp_path / f"e{k}.toml"
        f.write_text(f'case = "paper-fig8"\n[path]\ntheta = {theta}\n[[entrainment]]\nstart = 0.0\nend = 4000.0\n')
        sc = load_toml(f)
        events.append(Event(f"e{k}", sc.params.Omega * sc.params.H, 1.0, None, str(f)))
    shaped = Catalogue(tuple(events)).shaped(base)
    L = [simulate(s.scenario, "coulomb", E_s=truth).summary["crown_to_front_horizontal_m"] * 10 ** (0.02 * rng.standard_normal()) for s in shaped]
    prob = make_problem(Catalogue(tuple(replace(e, L=float(x)) for e, x in zip(events, L))), "coulomb", ["E_s"], sigma=0.02, base=base)
    lp = prob.log_prob(np.array([[1e-5], [truth], [5e-3]]))
    assert lp[1] > lp[0] + 10 and lp[1] > lp[2] + 10  # the zones are run: the rate moves the runouts
    post = backanalyze(prob, 8, 150, 50, seed=1, progress=False)
    x = post.column("E_s")
    lo, hi = np.percentile(x, [2.5, 97.5])
    assert lo < truth < hi and hi / lo < 3.0


def _entraining_events(tmp_path, truth, rng, n=5):
    """``n`` events on slopes of 25 to 35 deg whose case files make the runout slope erodible at
    the parameter E_s, with the C-M's runout and final volume at ``truth`` (2 % noise on L,
    5 % on V_final), and the materials of their back-analysis."""
    from runout.casefile import load_toml
    from runout.events import Catalogue, Event
    from runout.params import Params

    base = Params().replace(phi_b=14.0, d_w="dry")
    events = []
    for k, theta in enumerate(np.linspace(25.0, 35.0, n)):
        f = tmp_path / f"e{k}.toml"
        f.write_text(f'case = "paper-fig8"\n[path]\ntheta = {theta}\n[[entrainment]]\nstart = 0.0\nend = 4000.0\n')
        sc = load_toml(f)
        events.append(Event(f"e{k}", sc.params.Omega * sc.params.H, 1.0, None, str(f)))
    out = []
    for e, s in zip(events, Catalogue(tuple(events)).shaped(base)):
        r = simulate(s.scenario, "coulomb", E_s=truth).summary
        out.append(replace(e, L=float(r["crown_to_front_horizontal_m"] * 10 ** (0.02 * rng.standard_normal())),
                           V_final=float(r["volume_final_m3"] * 10 ** (0.02 * rng.standard_normal()))))
    return out, base


def test_an_observed_final_volume_adds_its_log_normal_term_and_narrows_the_rate(tmp_path):
    """A catalogue's final_volume_m3 is a second observation of each event: log10 V_final is
    normal about the model's with sd errors.VOLUME_SIGMA (checked against scipy on engine
    runs).  Volumes carry information on E_s that runouts alone do not: the posterior of E_s
    is narrower with them, and holds the truth."""
    from scipy import stats

    from runout.events import Catalogue
    from runout.inference import errors
    from runout.inference.backanalysis import backanalyze, make_problem

    truth = 6e-4
    events, base = _entraining_events(tmp_path, truth, np.random.default_rng(3))
    with_v = make_problem(Catalogue(tuple(events)), "coulomb", ["E_s"], sigma=0.05, base=base)
    without = make_problem(Catalogue(tuple(replace(e, V_final=None) for e in events)), "coulomb", ["E_s"], sigma=0.05, base=base)
    theta = np.array([[3e-4], [9e-4]])
    extra = with_v.pointwise(theta) - without.pointwise(theta)
    wider = make_problem(Catalogue(tuple(events)), "coulomb", ["E_s"], sigma=0.05, base=base, volume_sigma=0.2)
    extra_wider = wider.pointwise(theta) - without.pointwise(theta)
    for row, got, got_wider in zip(theta, extra, extra_wider):
        vf = [simulate(s.scenario, "coulomb", E_s=row[0]).summary["volume_final_m3"] for s in with_v.events]
        want = stats.norm.logpdf(np.log10([e.V_final for e in events]), np.log10(vf), errors.VOLUME_SIGMA)
        assert np.allclose(got, want, atol=1e-3)
        assert np.allclose(got_wider, stats.norm.logpdf(np.log10([e.V_final for e in events]), np.log10(vf), 0.2), atol=1e-3)
    widths = []
    for prob in (with_v, without):
        x = backanalyze(prob, 8, 150, 50, seed=2, progress=False).column("E_s")
        lo, hi = np.percentile(x, [5, 95])
        assert lo < truth < hi
        widths.append(math.log(hi / lo))
    assert widths[0] < 0.8 * widths[1]


def test_a_final_volume_is_refused_on_a_path_whose_mass_cannot_change(tmp_path):
    from runout.events import Catalogue, Event, read_catalogue
    from runout.inference.backanalysis import make_problem

    (tmp_path / "cat.csv").write_text("name,volume_m3,H_m,L_m,final_volume_m3\na,1e6,500,1500,5e5\n")
    shrunk = read_catalogue(tmp_path / "cat.csv")  # below the initial: the deposition law can leave mass behind
    assert shrunk.events[0].V_final == 5e5
    with pytest.raises(ParameterError, match="no erodible zones and no deposition"):
        make_problem(shrunk, "coulomb", ["phi_b"])
    make_problem(shrunk, "coulomb", ["phi_b", "D_s"])  # a fitted D_s can shrink it
    (tmp_path / "cat.csv").write_text("name,volume_m3,H_m,L_m,final_volume_m3\na,1e6,500,1500,2e6\nb,1e6,600,1700,\n")
    cat = read_catalogue(tmp_path / "cat.csv")
    assert cat.events[0].V_final == 2e6 and cat.events[1].V_final is None
    with pytest.raises(ParameterError, match="event 'a' has a final volume .* but its path has no erodible zones"):
        make_problem(cat, "coulomb", ["phi_b"])
    with pytest.raises(ParameterError, match=r"--volume-sigma 0.0 is outside the allowed range \(0, 2\]"):
        make_problem(cat, "coulomb", ["phi_b"], volume_sigma=0.0)
