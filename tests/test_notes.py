"""What a run says about itself (issues #28 and #30's small gaps): a map whose members never
started counts them and says so; a flow's energy residual below round-off is "not measurable";
an ``E_s`` with no ground to take it is noted; a routed member's erodible run behind its start
is dropped while a single run refuses it; a catalogue's final volume below the initial is
read and refused only where the mass cannot change.  Small grids, few members.
"""

import json
import math

import numpy as np
import pytest

from runout import outcome
from runout.cli import main
from runout.flow import case as flowcase
from runout.flow import solver
from runout.maps import MapRun, run_map
from runout.maps.flowmap import FlowMapRun
from runout.params import ParameterError, Params

from test_flow import dem_case
from test_flowmap import _case as flow_map_case
from test_maps import _case as map_case
from test_maps import _plane_then_flat


# -- 1. a map whose members never started -----------------------------------------------------
def _routed(tmp_path, phi_b, name):
    """test_maps' 30 deg plane onto a flat, a dry C-M block at E = 300 m with friction phi_b [deg]."""
    dem, height = _plane_then_flat(tmp_path)
    return map_case(tmp_path, dem, f"start = [300.0, {height / 2}]\ncurvature = false\nspacing = 20.0\nsmooth = 1",
                    f'l = 50.0\nH = 5.0\nOmega = 2000.0\nphi_b = {phi_b}\nd_w = "dry"', "[map]\nexponent = 50.0\npersistence = 0.0", name=name)


def test_a_routed_map_whose_members_never_started_counts_them_and_says_so(tmp_path, capsys):
    """phi_b = 40 deg on the 30 deg plane: static friction holds every block at its start
    (an end code of outcome.NOT_STARTED), so the map counts them in ``not_started`` (and in
    ``stopped``), and its note says that no member moved; at phi_b = 20 deg they all move,
    none is counted and there is no note."""
    held = _routed(tmp_path, 40.0, "held")
    assert main(["map", held, "--model", "coulomb", "--n", "4", "--out", str(tmp_path / "h"), "--quiet"]) == 0
    out = capsys.readouterr().out
    info = json.loads((tmp_path / "h" / "map.json").read_text())
    assert info["members_run"] == 4 and info["stopped"] == 4 and info["not_started"] == 4
    assert set(info["end_codes"]) == {outcome.MESSAGES[outcome.START_HELD].split(" (")[0]}
    assert "4 stopped (4 did not start)" in out and "note: no member moved: all 4 were held at their start" in out
    assert any(n.startswith("no member moved") for n in info["notes"])
    res = run_map(MapRun(_routed(tmp_path, 20.0, "moves"), "coulomb", n=4, seed=0), tmp_path / "m", progress=False, workers=1)
    assert res["stopped"] == 4 and res["not_started"] == 0 and not any(n.startswith("no member moved") for n in res["notes"])


def test_a_flow_map_whose_flows_never_moved_counts_them_and_says_so(tmp_path):
    """A flow map's member that no cell of which moved (the implicit friction holds the cone
    exactly at rest: phi_b = 60 deg on the 30 deg plane) ends held at its start, as the routed
    map's; at phi_b = 20 deg the flows move and none is counted."""
    case = flow_map_case(tmp_path)
    spec = tmp_path / "held.toml"
    spec.write_text('[params.phi_b]\ndist = "fixed"\nvalue = 60.0\n')
    res = run_map(FlowMapRun(case, "coulomb", n=2, seed=0, spec=str(spec), threads=1), tmp_path / "h", progress=False, workers=1)
    assert res["members_run"] == 2 and res["stopped"] == 2 and res["not_started"] == 2
    assert any(n.startswith("no member moved: all 2") for n in res["notes"])
    res = run_map(FlowMapRun(case, "coulomb", n=2, seed=0, threads=1), tmp_path / "m", progress=False, workers=1)
    assert res["not_started"] == 0 and not any(n.startswith("no member moved") for n in res["notes"])


# -- 2. a flow's energy residual below round-off ---------------------------------------------
def test_the_round_off_bound_holds_and_is_tight_enough_to_measure_a_flow():
    """The bound of runout.flow.case.energy_roundoff covers the summation error of E_p (numpy's
    sum against the exactly rounded math.fsum of the same terms, on a random state of 40 x 40
    cells over a bed that crosses zero), and is far below E_p (a flow that releases a
    millionth of it is measured)."""
    rng = np.random.default_rng(4)
    n = 40
    x = (np.arange(n) + 0.5) * 10.0
    b = np.add.outer(np.sin(x / 70.0) * 30.0, 400.0 - x * 0.7)  # from +430 m to -10 m
    geo = solver.bed_geometry(b, 10.0, 10.0)
    for _ in range(5):
        V = rng.random((n, n)) * 10.0 * (rng.random((n, n)) > 0.3)
        terms = V * (geo.B + 0.5 * geo.c2 * V)
        err = abs(float(np.sum(terms)) - math.fsum(terms.reshape(-1)))
        bound = flowcase.energy_roundoff((V,), geo, 100.0, 9.81)
        assert 9.81 * 100.0 * err <= 0.5 * bound  # one evaluation: half the bound of a difference
        _, Ep = solver.energies(V, np.zeros_like(V), np.zeros_like(V), geo, 100.0, 9.81)
        assert bound < 1e-6 * abs(Ep)


def test_a_flow_that_released_no_measurable_energy_says_so(tmp_path, capsys):
    """A cone that friction holds exactly at rest (phi_b = 60 deg on the 25 deg plane) releases
    no energy: its residual, 0 / 0, is None in the summary, a note says why, and the table
    prints "not measurable" (it printed 0.0, a budget closed to the last digit); a flow that
    moves (phi_b = 18 deg) has a number and no such note."""
    case = dem_case(tmp_path)
    assert main(["flow", case, "--model", "coulomb", "--set", "d_w=dry", "--set", "phi_b=60", "--t-end", "5", "--threads", "1", "--quiet"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[list(flowcase.OUTPUTS).index("energy_residual")].endswith(" not measurable")
    assert lines[-1].startswith("note: energy residual not measurable: the energy released (0 J) is below the round-off bound")
    s = flowcase.flow_case(case, "coulomb", {"d_w": "dry", "phi_b": 60.0}, t_end=5.0, threads=1).summary
    assert s["v_max_m_s"] == 0.0 and s["energy_residual"] is None and len(s["notes"]) == 1
    s = flowcase.flow_case(case, "coulomb", {"d_w": "dry"}, t_end=5.0, threads=1).summary
    assert isinstance(s["energy_residual"], float) and abs(s["energy_residual"]) < 0.5
    assert not any(n.startswith("energy residual") for n in s["notes"])  # (it is still moving at 5 s: that note is test_hostile4's)


# -- 3. E_s with nothing to erode -------------------------------------------------------------
NO_EFFECT = "E_s = 0.001 1/m has no effect"


def test_a_rate_with_no_erodible_ground_is_noted_by_run_flow_and_map(tmp_path, capsys):
    """E_s given where no ground takes it: runout run notes it on stderr (and runs), runout flow
    in its summary's notes, runout map in map.json's notes; a case whose zones take it
    (s1000-2021 carries E_s with its DEM of difference) has no such note."""
    assert main(["run", "--model", "coulomb", "--set", "E_s=0.001"]) == 0
    assert f"runout: note: {NO_EFFECT}: the path has no erodible zone" in capsys.readouterr().err
    assert main(["run", "s1000-2021", "--model", "voellmy"]) == 0
    assert "has no effect" not in capsys.readouterr().err
    case = dem_case(tmp_path)
    s = flowcase.flow_case(case, "coulomb", {"d_w": "dry", "E_s": 0.001}, t_end=1.0, threads=1).summary
    assert [n for n in s["notes"] if n.startswith(NO_EFFECT)] == [f"{NO_EFFECT}: the case has no erodible_depth or erodible_dod raster"]
    assert not any("E_s" in n for n in flowcase.flow_case(case, "coulomb", {"d_w": "dry"}, t_end=1.0, threads=1).summary["notes"])
    res = run_map(MapRun(_routed(tmp_path, 20.0, "rate"), "coulomb", n=2, seed=0, overrides={"E_s": "0.001"}), tmp_path / "m",
                  progress=False, workers=1)
    assert any(n.startswith(NO_EFFECT + ": the case has no erodible_depth") for n in res["notes"])


# -- 4a. a routed member's erodible run behind its start --------------------------------------
def _erodible_behind(tmp_path):
    """test_maps' plane and flat with an erodible raster 2 m deep on E in [100, 200] m only, and
    a block (l = 50 m) starting at E = 300 m: the whole run lies behind its initial centroid."""
    from test_maps import _asc

    dem, height = _plane_then_flat(tmp_path)
    E = (np.arange(300) + 0.5) * 10.0
    _asc(tmp_path / "ero.asc", np.tile(np.where((E > 100.0) & (E < 200.0), 2.0, 0.0), (31, 1)), 10.0)
    return map_case(tmp_path, dem, f'start = [300.0, {height / 2}]\ncurvature = false\nspacing = 20.0\nsmooth = 1\nerodible_depth = "ero.asc"',
                    'l = 50.0\nH = 5.0\nOmega = 2000.0\nphi_b = 20.0\nd_w = "dry"\nE_s = 0.001', "[map]\nexponent = 50.0\npersistence = 0.0")


def test_a_routed_members_erodible_run_behind_its_start_is_dropped_but_a_single_run_refuses_it(tmp_path, capsys):
    """A single run of the case refuses the zone behind the block's start (one line naming it);
    the routed map's members, whose walks start at the same place, drop it: the map runs and
    nothing is entrained, and no member failed."""
    case = _erodible_behind(tmp_path)
    assert main(["run", case, "--model", "coulomb"]) == 2
    err = capsys.readouterr().err
    assert "entrainment zone 1 (80 to 200 m) lies behind the block's initial centroid" in err.strip().splitlines()[-1]
    res = run_map(MapRun(case, "coulomb", n=3, seed=0), tmp_path / "m", progress=False, workers=1)
    assert res["members_run"] == 3 and res["failed"] == 0 and res["no_path_count"] == 0
    assert res["entrainment"]["members_that_entrained"] == 0


# -- 4b. a catalogue's final volume below the initial -----------------------------------------
def test_a_final_volume_below_the_initial_is_read_and_refused_only_where_the_mass_cannot_change(tmp_path):
    """A catalogue's final volume below the initial is read (the deposition law leaves mass
    behind); make_problem refuses it only on a path with no erodible zones, D_s = 0 and D_s not
    fitted, and takes it where D_s > 0 is set (not fitted) or the path has erodible zones."""
    from runout.events import read_catalogue
    from runout.inference.backanalysis import make_problem

    (tmp_path / "cat.csv").write_text("name,volume_m3,H_m,L_m,final_volume_m3\na,1e6,500,1500,5e5\n")
    cat = read_catalogue(tmp_path / "cat.csv")
    assert cat.events[0].V_final == 5e5 < cat.events[0].V
    with pytest.raises(ParameterError, match="no erodible zones and no deposition"):
        make_problem(cat, "coulomb", ["phi_b"])
    make_problem(cat, "coulomb", ["phi_b"], base=Params.from_mapping({"D_s": 0.01}))  # set, not fitted: the mass can shrink
    (tmp_path / "zones.toml").write_text('case = "paper-fig8"\n[[entrainment]]\nstart = 100.0\nend = 400.0\n')
    (tmp_path / "cat2.csv").write_text("name,volume_m3,L_m,final_volume_m3,case\na,18750,1500,1e4,zones.toml\n")  # the case's Omega H
    make_problem(read_catalogue(tmp_path / "cat2.csv"), "coulomb", ["phi_b"])  # erodible zones: the mass can change
