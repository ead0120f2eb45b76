"""The General Model: special cases, energy budget, convergence and the paper's findings."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from runout import physics, simulate
from runout.cases import CASES
from runout import rheology as rheo
from runout.cases import Scenario
from runout.outcome import BUDGET, budget_sum
from runout.outcome import BUDGET, budget_sum

from strategies import random_params
from runout.solver import integrate

GM = rheo.get("general")


def _cm_limit(params):
    """G-M with r = 0 (no load split), no collisions and no granular temperature."""
    return dataclasses.replace(params.si(), split=False, C_coll=0.0, K=0.0)


@pytest.mark.parametrize("case", ["paper-fig8", "paper-param", "frank-1903"])
@pytest.mark.parametrize("d_w", [None, 0.5])
def test_gm_reduces_to_coulomb(case, d_w):
    params = CASES[case].scenario()
    if d_w is not None:
        params = params.replace(d_w=d_w * params.H)
    gm = integrate(GM, params, {}, si=_cm_limit(params))
    cm = simulate(params, "coulomb")
    for key in ("travel_m", "duration_s", "vmax_ms"):
        assert gm.summary[key] == pytest.approx(cm.summary[key], rel=1e-8)


@pytest.mark.parametrize("s_frozen", [1.0, 2.5, 6.0])
def test_gm_with_frozen_shear_zone_is_voellmy(s_frozen):
    params = CASES["paper-fig8"].scenario()
    p = dataclasses.replace(params.si(), split=False, K=0.0, s_s_frozen=s_frozen)
    gm = integrate(GM, params, {}, si=p)
    vm = simulate(params, "voellmy", Mbar=p.C_coll / s_frozen**2)
    for key in ("travel_m", "duration_s", "vmax_ms"):
        assert gm.summary[key] == pytest.approx(vm.summary[key], rel=1e-8)


def test_granular_temperature_alone_only_slows_the_clock():
    """With Coulomb resistance, inertia m0 + K leaves the path unchanged and stretches time by sqrt(1 + K/m0)."""
    params = CASES["paper-fig8"].scenario()
    base = _cm_limit(params)
    p = dataclasses.replace(base, K=params.si().K)
    a = integrate(GM, params, {}, si=base)
    b = integrate(GM, params, {}, si=p)
    k = params.si().k
    assert b.summary["travel_m"] == pytest.approx(a.summary["travel_m"], rel=1e-9)
    assert b.summary["duration_s"] == pytest.approx(a.summary["duration_s"] / math.sqrt(1 - k), rel=1e-8)
    assert b.summary["vmax_ms"] == pytest.approx(a.summary["vmax_ms"] * math.sqrt(1 - k), rel=1e-8)


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("model", ["general", "coulomb", "voellmy"])
def test_energy_budget_closes(case, model):
    res = simulate(case, model)
    assert res.summary["energy_residual"] < 1e-7
    E = budget_sum({key: getattr(res, key) for key, _sign in BUDGET})  # every declared term: entrainment and deposition too
    assert np.all(np.diff(res.Ecoll) >= -1e-6 * abs(res.Ep[0])) and np.all(np.diff(res.Efr) >= -1e-6 * abs(res.Ep[0]))
    assert np.max(np.abs(E - E[0])) / abs(res.Ep[0]) < 1e-7


@pytest.mark.parametrize("model", ["general", "coulomb", "voellmy"])
@pytest.mark.parametrize("case", ["paper-fig8", "frank-1903"])
def test_converges_under_tighter_tolerance(model, case):
    """The stated accuracy: runout and duration to 1e-6 relative at the default rtol."""
    a = simulate(case, model)
    b = simulate(case, model, rtol=1e-12)
    c = simulate(case, model, rtol=1e-7)
    for key in ("travel_m", "duration_s", "vmax_ms"):
        assert a.summary[key] == pytest.approx(b.summary[key], rel=1e-6)
        # the looser run is further off than the default one, or both are at round-off
        assert abs(c.summary[key] - b.summary[key]) >= abs(a.summary[key] - b.summary[key]) - 1e-9 * abs(b.summary[key])


def test_fig8_paper_findings(fig8):
    g, c, v = (fig8[m].summary for m in ("general", "coulomb", "voellmy"))
    # "C-M model gets run out and velocity values greater than G-M and V-M models"
    assert c["travel_m"] > g["travel_m"] and c["travel_m"] > v["travel_m"]
    assert c["vmax_ms"] > g["vmax_ms"] and c["vmax_ms"] > v["vmax_ms"]
    # "In G-M model, the duration of the motion is greater than in the others cases"
    assert g["duration_s"] > c["duration_s"] and g["duration_s"] > v["duration_s"]


def test_eq47_on_fig8_recovers_the_papers_mbar():
    """The defaults eta = 0.02 s/m, v_crit = 20 m/s were chosen so that eq. 47 on the Fig. 8
    case gives the paper's V-M coefficient, 8e4 kg/m (README, modelling choices)."""
    res = simulate("paper-fig8", "voellmy", Mbar=None)
    assert res.summary["Mbar_kg_per_m"] == pytest.approx(8e4, rel=0.05)
    assert "eq. 47" in res.summary["Mbar_source"]


def test_grain_size_trend():
    """Paper, Figs. 6-7: 'If d_p increases, the distance traveled, the maximum speed ... decrease'."""
    runs = [simulate("paper-param", "general", d_p=d).summary for d in (0.05, 0.10, 0.15)]
    assert runs[0]["travel_m"] > runs[1]["travel_m"] > runs[2]["travel_m"]
    assert runs[0]["vmax_ms"] > runs[1]["vmax_ms"] > runs[2]["vmax_ms"]


def test_collision_force_has_a_finite_low_speed_limit():
    sc = Scenario.from_values()
    p = sc.si()
    c, T = rheo.pack(p)[0], sc.profile().table
    F = [float(rheo.evaluate(GM, 0.0, v, c, T).F_coll) for v in (1e-14, 1e-10, 1e-6)]
    C = p.C_coll
    rov = physics.splitting_r_over_v(0.0, p.eta, p.v_crit)
    assert F[0] == pytest.approx(C / (rov * p.H) ** 2, rel=1e-9)
    assert F[2] == pytest.approx(F[0], rel=1e-5)
    assert float(rheo.evaluate(GM, 0.0, 0.0, c, T).F_coll) == pytest.approx(F[0], rel=1e-9)


def test_dilated_shear_zone_converges_as_start_speed_vanishes():
    """rho_s_zone < rho_b: inertia singular like 1/v at rest. The runout converges as v_eps -> 0."""
    runs = [simulate("paper-fig8", "general", rho_s_zone=1900.0, v_eps=ve).summary for ve in (1e-2, 1e-3, 1e-4, 1e-5)]
    x = [r["travel_m"] for r in runs]
    d = np.abs(np.diff(x))
    assert d[1] < d[0] and d[2] < d[1]
    assert d[2] / x[-1] < 1e-4
    assert all(r["energy_residual"] < 1e-7 for r in runs)
    plain = simulate("paper-fig8", "general").summary
    assert x[-1] != pytest.approx(plain["travel_m"], rel=1e-3)  # dilation is not a no-op


def test_never_stopping_counterslope_ends_with_a_message():
    for model in ("general", "coulomb", "voellmy"):
        s = simulate("paper-volume", model).summary  # alpha = -15 deg, saturated: effective friction 9.5 deg
        assert not s["stopped"] and s["never_stops"]
        assert "never stops" in s["message"]


def test_t_max_ends_an_unfinished_run():
    s = simulate("paper-fig8", "general", t_max=20.0).summary
    assert not s["stopped"] and s["duration_s"] == pytest.approx(20.0)
    assert "t_max" in s["message"]


def test_static_friction_holds_at_start():
    s = simulate("paper-fig8", "general", theta=5.0).summary
    assert s["stopped"] and s["travel_m"] == 0.0 and s["duration_s"] == 0.0


def test_slide_back_in_general_model():
    s = simulate("paper-fig8", "general", alpha=45.0, d_w=25.0).summary
    assert s["stopped"] and s["reversals"] >= 1 and s["energy_residual"] < 1e-7


@settings(max_examples=50, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(random_params())
def test_general_model_is_finite_and_closes_energy_on_random_inputs(values):
    res = simulate(Scenario.from_values({**values, "t_max": 600.0}), "general", rtol=1e-9)
    s = res.summary
    # every run ends for a stated reason: at rest, never stopping, or out of time
    assert s["stopped"] or s["never_stops"] or ("t_max" in s["message"] and s["duration_s"] == 600.0), s["message"]
    for k in ("x", "v", "s_b", "s_s", "Ep", "Ecoll", "Efr"):
        assert np.all(np.isfinite(res.series[k]))
    assert np.all(res.s_s >= -1e-9) and np.all(res.s_b > 0)
    assert res.summary["energy_residual"] < 1e-5


def test_shear_zone_bound_is_reported_when_reached():
    """A thin, nearly elastic mass sheared over 0.3 m: the dispersive thickness reaches its bound and s_s >= r d_p holds."""
    res = simulate("paper-fig8", "general", H=2.0, e=0.999, theta=60.0, L=3000.0, d_w=2.0, l=20.0, eta=0.5, v_crit=0.0, y_ref=0.3)
    assert res.summary["shear_zone_bound_reached"] and res.summary["stopped"]
    on = res.at_bound
    np.testing.assert_allclose(res.s_s[on], res.r[on] * 0.05, rtol=1e-9)  # at the bound s_s = r d_p exactly
    assert np.all(np.isfinite(res.v)) and np.all(res.s_s >= 0)
    assert res.summary["energy_residual"] < 1e-7
    assert not simulate("paper-fig8", "general").summary["shear_zone_bound_reached"]


# -- the low-speed knife edge and the shear-zone floor (parameter shear_grains) ----------------
def _coll_at(scenario, u):
    """The G-M's collisional force [N] at speed u at the start position."""
    prof = scenario.profile()
    c = rheo.pack(scenario.si(), 0.0, prof.curvature)[0]
    return float(rheo.evaluate(GM, np.array([prof.start]), np.array([u]), c, prof.table).F_coll[0])


def test_paper_form_holds_a_mass_by_collisions_and_the_floor_lets_it_go():
    sc = CASES["paper-fig8"].scenario().replace(d_p=0.3)
    paper = simulate(sc, "general").summary
    floored = simulate(sc.replace(shear_grains=3.0), "general").summary
    assert paper["end_code"] == 2 and paper["travel_m"] == 0.0  # held by M v^2 at v -> 0+
    assert floored["stopped"] and floored["travel_m"] > 500.0
    assert _coll_at(sc, 0.0) > 0.0 and _coll_at(sc.replace(shear_grains=3.0), 0.0) == 0.0
    f1, f2 = _coll_at(sc.replace(shear_grains=3.0), 1e-4), _coll_at(sc.replace(shear_grains=3.0), 2e-4)
    assert f2 / f1 == pytest.approx(4.0, rel=1e-9)  # M v^2 with a fixed s_s near rest


def test_floor_above_every_shear_zone_is_a_fixed_shear_zone():
    """When shear_grains d_p exceeds s_s throughout, eq. 38 sees s_s = shear_grains d_p."""
    sc = CASES["paper-fig8"].scenario().replace(d_p=0.1, shear_grains=60.0)
    a = simulate(sc, "general")
    assert a.summary["s_s_max_m"] < 6.0
    b = integrate(GM, sc, {}, si=dataclasses.replace(sc.si(), s_s_frozen=6.0))
    for key in ("travel_m", "duration_s", "vmax_ms"):
        assert a.summary[key] == pytest.approx(b.summary[key], rel=1e-8)


def test_floor_makes_the_runout_continuous_in_grain_size():
    """Paper form: the runout falls from about 1 km to nothing as d_p grows; with the floor it varies smoothly."""
    sc = CASES["paper-fig8"].scenario()
    d = np.linspace(0.1, 0.4, 13)
    paper = np.array([simulate(sc, "general", d_p=x).summary["travel_m"] for x in d])
    floored = np.array([simulate(sc, "general", d_p=x, shear_grains=5.0).summary["travel_m"] for x in d])
    k = np.flatnonzero(paper == 0.0)[0]
    assert paper[k - 1] > 900  # one step of 0.025 m in d_p: from about 1 km to no motion
    assert floored.min() > 900 and np.max(np.abs(np.diff(floored)) / floored[1:]) < 0.1


def test_floor_in_the_batch_equals_the_engine():
    from runout.batch import run_columns

    sc = CASES["paper-fig8"].scenario()
    d = np.array([0.05, 0.2, 0.3])
    res = run_columns({**sc.values, "d_p": d, "shear_grains": 4.0}, "general")
    for i, x in enumerate(d):
        e = simulate(sc, "general", d_p=x, shear_grains=4.0).summary
        assert res["travel_m"][i] == pytest.approx(e["travel_m"], rel=1e-4)
        assert res["end_code"][i] == e["end_code"]
