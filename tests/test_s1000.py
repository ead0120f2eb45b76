"""The built-in case s1000-2021 (issue #30): built from its grids, its observations measured
from them, the along-path balance, the deposit raster, and the volumes as observations of a
back-analysis."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from runout import simulate, terrain
from runout.balance import modelled_along, observed_event
from runout.builtin_cases import DATA

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "s1000"  # the repository's, not installed
from runout.cases import get_case

GRIDS = DATA / "s1000-2021"


@pytest.fixture(scope="module")
def grids():
    dem = terrain.read_grid(GRIDS / "pre_runout_DEM.asc")
    dod = terrain.read_grid(GRIDS / "DEM_of_Difference.asc", "DEM of difference")
    depth = terrain.read_grid(GRIDS / "landslide_depth.asc", "failure depth")
    return dem, dod, depth


def test_the_case_is_built_from_the_grids(grids):
    dem, dod, depth = grids
    sc = get_case("s1000-2021").scenario()
    released = -np.nansum(depth.values) * depth.dx * depth.dy  # the failure depth is negative down
    assert sc.params.Omega * sc.params.H == pytest.approx(released, rel=1e-9)
    assert sc.path.crs is None and dem.crs is None  # the grids have no CRS: the case runs in their local coordinates
    # the erodible depth along the path is the DoD's erosion outside the source, sampled on the path
    source = np.nan_to_num(depth.values, nan=0.0) < 0.0
    want = np.maximum(-np.nan_to_num(dod.values, nan=0.0), 0.0)
    want[source] = 0.0
    got = terrain.Grid(want, dem.x0, dem.y0, dem.dx, dem.dy, dem.crs, "x").sample(sc.path.E, sc.path.N)
    assert np.allclose(sc.path.depth, got, rtol=0, atol=1e-12)
    assert sc.entrainment  # the zones of that depth
    assert "MIT" in (GRIDS / "SOURCE.md").read_text() or "Permission is hereby granted" in (GRIDS / "SOURCE.md").read_text()


def test_the_observations_are_those_measured_from_the_grids(grids):
    dem, dod, depth = grids
    case = get_case("s1000-2021")
    sc = case.scenario()
    release = terrain.Grid(-depth.values, depth.x0, depth.y0, depth.dx, depth.dy, depth.crs, "release")
    measured = observed_event(dem, dod, release, sc.path, sc.profile())
    assert set(measured) == set(case.observed)
    for k, v in measured.items():
        assert np.allclose(case.observed[k][0], v, rtol=1e-12, atol=0), k
    # the figures of SOURCE.md, checked once more
    assert measured["entrained_m3"] == pytest.approx(5126.0, abs=1.0)
    assert measured["deposited_m3"] == pytest.approx(22332.0, abs=1.0)
    assert measured["crown_to_front_horizontal_m"] == pytest.approx(785.9, abs=0.1)
    # the along-path bins hold all of it
    assert sum(measured["along_path_eroded_m3"]) == pytest.approx(measured["entrained_m3"], rel=1e-12)
    assert sum(measured["along_path_deposited_m3"]) == pytest.approx(measured["deposited_m3"], rel=1e-12)


def test_the_modelled_balance_holds_the_runs_volumes():
    r = simulate("s1000-2021", "voellmy")
    S = r.summary
    edges = np.array(get_case("s1000-2021").observed["along_path_edges_m"][0])
    ero, dep = modelled_along(r, edges)
    assert S["stopped"] and S["energy_residual"] < 1e-8
    assert ero.sum() == pytest.approx(S["entrained_m3"], rel=1e-6)
    assert dep.sum() == pytest.approx(S["deposited_m3"] + S["volume_final_m3"], rel=1e-6)  # along the path and at rest
    V0 = r.scenario.si().V
    assert S["volume_final_m3"] + S["deposited_m3"] == pytest.approx(V0 + S["entrained_m3"], rel=1e-9)


def test_the_readme_one_line_form_runs_and_writes_the_deposit(tmp_path):
    out = tmp_path / "run"
    p = subprocess.run([sys.executable, "-m", "runout.cli", "run", "s1000-2021", "--model", "voellmy", "--out", str(out)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    import rasterio

    with rasterio.open(out / "deposit_voellmy.tif") as ds:
        t = ds.read(1)
        assert ds.crs is None and ds.res == (10.0, 10.0)
    r = simulate("s1000-2021", "voellmy").summary
    on_grid = float(np.sum(t[t > 0]) * 100.0)
    assert on_grid == pytest.approx(r["deposited_m3"] + r["volume_final_m3"], rel=0.1)  # rasterised over the block's width


def test_an_observed_deposited_volume_adds_its_log_normal_term(tmp_path):
    """A catalogue's deposited_m3 (and entrained_m3) are observations as final_volume_m3 is:
    log10-normal about the model's, sd VOLUME_SIGMA (checked against scipy on engine runs)."""
    from scipy import stats

    from runout.events import Catalogue, Event
    from runout.inference import errors
    from runout.inference.backanalysis import make_problem
    from runout.params import Params

    base = Params().replace(phi_b=14.0, d_w="dry", theta_dep=20.0)
    events = []
    for k, alpha in enumerate((-2.0, 0.0, 2.0)):
        f = tmp_path / f"e{k}.toml"
        f.write_text(f'case = "paper-fig8"\n[path]\nalpha = {alpha}\n')
        from runout.casefile import load_toml

        sc = load_toml(f)
        events.append(Event(f"e{k}", sc.params.Omega * sc.params.H, 1.0, None, str(f)))
    shaped = Catalogue(tuple(events)).shaped(base)
    obs = []
    for e, s in zip(events, shaped):
        r = simulate(s.scenario, "coulomb", D_s=1e-3).summary
        obs.append(replace(e, L=float(r["crown_to_front_horizontal_m"]), V_deposited=float(r["deposited_m3"]) * 1.05))
    with_v = make_problem(Catalogue(tuple(obs)), "coulomb", ["D_s"], sigma=0.05, base=base)
    without = make_problem(Catalogue(tuple(replace(e, V_deposited=None) for e in obs)), "coulomb", ["D_s"], sigma=0.05, base=base)
    theta = np.array([[5e-4], [2e-3]])
    extra = with_v.pointwise(theta) - without.pointwise(theta)
    for row, got in zip(theta, extra):
        dep = [simulate(s.scenario, "coulomb", D_s=row[0]).summary["deposited_m3"] for s in with_v.events]
        want = stats.norm.logpdf(np.log10([e.V_deposited for e in obs]), np.log10(dep), errors.VOLUME_SIGMA)
        assert np.allclose(got, want, atol=1e-3)


def test_the_example_catalogue_holds_the_case_observations():
    from runout.events import read_catalogue

    obs = get_case("s1000-2021").observed
    (e,) = read_catalogue(EXAMPLES / "catalogue.toml").events
    assert e.L == obs["crown_to_front_horizontal_m"][0] and e.H == obs["fall_height_m"][0]
    assert e.V_eroded == obs["entrained_m3"][0] and e.V_deposited == obs["deposited_m3"][0]
    sc = get_case("s1000-2021").scenario()
    assert e.V == pytest.approx(sc.params.Omega * sc.params.H, rel=1e-12)


def test_the_g_m_held_at_its_start_says_why_in_one_line(capsys):
    """With the paper's grains the G-M's collisional resistance at v -> 0+ holds the 7 m thin
    block on its 25 deg source: friction alone would not (a C-M moves from the same place)."""
    from runout import cli
    from runout.outcome import NOT_STARTED, START_HELD_COLL
    from runout.solver import start_forces

    r = simulate("s1000-2021", "general")
    assert r.summary["end_code"] == START_HELD_COLL and r.summary["travel_m"] == 0.0
    drive, fr, coll = start_forces(r)
    assert fr < drive < fr + coll  # the start rule (runout.plan.start_rule): held by the collisional term
    assert simulate("s1000-2021", "coulomb").summary["end_code"] not in NOT_STARTED  # same drive and friction: it moves
    assert cli.main(["run", "s1000-2021", "--model", "general"]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if "did not move" in ln]
    assert len(lines) == 1 and lines[0].startswith("G-M: did not move: ") and f"{drive:.3g} N/m" in lines[0] and f"{coll:.3g}" in lines[0]


def test_a_map_of_the_case_takes_its_release_sign_and_its_dod(tmp_path, grids):
    """runout map reads the release as the case does (release_sign = -1: the thickness is minus
    the failure depth) and the erodible raster from the DoD (its erosion outside the source),
    which is what the case's own path samples; its routed members entrain."""
    from runout.maps import MapRun, run_map

    dem, dod, depth = grids
    m = MapRun("s1000-2021", "voellmy", n=6, seed=1)
    assert np.array_equal(np.nan_to_num(m.release.values, nan=0.0), np.nan_to_num(-depth.values, nan=0.0))
    sc = get_case("s1000-2021").scenario()
    assert np.allclose(m.erodible.sample(sc.path.E, sc.path.N, "the path"), sc.path.depth, rtol=0, atol=1e-12)
    res = run_map(m, tmp_path / "map", progress=False, workers=1)
    assert res["entrainment"]["members_that_entrained"] >= 1
    assert (tmp_path / "map" / "p_reach.tif").is_file()
