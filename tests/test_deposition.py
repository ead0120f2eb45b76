"""Deposition (runout.entrainment): closed forms on a plane, momentum, the energy budget, bad input.

The law: ``dV/ds = -D_s f(S) V`` on fresh ground, ``f = 1 - (S/S_c)^2`` for ``0 < S < S_c``
and 1 on level or adverse ground.  Deposited material leaves with the block's velocity, so
``dv/dt`` is that of the constant-mass block.  The closed forms, for a dry Coulomb block
(whose friction per unit mass does not depend on the mass):

* on a flat from ``v0``: ``v^2 = v0^2 - 2 mu g s``, it stops at ``s* = v0^2 / (2 mu g)`` and
  has left ``V0 (1 - exp(-D_s s*))`` along the way, ``V(s) = V0 exp(-D_s s)``;
* on a plane at slope ``S = tan(beta)`` with ``tan(phi_b) = S`` (friction balances gravity) it
  keeps ``v0``, and ``V(t) = V0 exp(-D_s (1 - (S/S_c)^2) v0 t)``.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from runout import simulate
from runout.batch import member_columns, run_columns
from runout.cases import ProfilePath, Scenario
from runout.entrainment import Zone, deposition_spans
from runout.geometry import Profile
from runout.params import ParameterError

G = 9.81
DRY = {"d_w": "dry"}


def _straight(drop_deg, v0, **values):
    """A straight profile 20 km long descending at ``drop_deg``, curvature off."""
    L = 20000.0
    path = ProfilePath((0.0, L), (L * math.tan(math.radians(drop_deg)), 0.0), 100.0, curvature=False)
    return Scenario(path, Scenario.from_values({"l": 20.0, "v0": v0, **DRY, **values}).params)


def test_a_coulomb_block_on_a_flat_stops_where_it_would_and_leaves_the_closed_form_volume():
    D_s, phi, v0 = 2e-3, 25.0, 30.0
    sc = _straight(0.0, v0, phi_b=phi, D_s=D_s)
    r = simulate(sc, "coulomb")
    mu_g = math.tan(math.radians(phi)) * G
    s_star = v0 * v0 / (2.0 * mu_g)
    V0 = sc.derived()["V"]
    assert r.summary["stopped"]
    assert r.summary["travel_m"] == pytest.approx(s_star, rel=1e-6)  # deposition exerts no force
    assert r.summary["deposited_m3"] == pytest.approx(V0 * -math.expm1(-D_s * s_star), rel=1e-6)
    assert r.summary["volume_final_m3"] + r.summary["deposited_m3"] == pytest.approx(V0, rel=1e-12)  # mass
    assert r.summary["entrained_m3"] == 0.0
    s = r.x - r.x[0]
    assert np.max(np.abs(r.V / (V0 * np.exp(-D_s * s)) - 1.0)) < 1e-9
    assert np.max(np.abs(r.Vdep + r.V - V0)) < 1e-9 * V0


def test_on_a_plane_where_friction_balances_gravity_the_volume_decays_at_the_slope_factor():
    beta, theta_dep, D_s, v0 = 5.0, 10.0, 1e-3, 12.0
    sc = _straight(beta, v0, phi_b=beta, D_s=D_s, theta_dep=theta_dep, t_max=100.0)
    r = simulate(sc, "coulomb")
    f = 1.0 - (math.tan(math.radians(beta)) / math.tan(math.radians(theta_dep))) ** 2
    assert np.max(np.abs(r.v / v0 - 1.0)) < 1e-9  # a = 0: the speed stays
    V0 = sc.derived()["V"]
    assert np.max(np.abs(r.V / (V0 * np.exp(-D_s * f * v0 * r.t)) - 1.0)) < 1e-7
    steeper = simulate(_straight(12.0, v0, phi_b=12.0, D_s=D_s, theta_dep=theta_dep, t_max=100.0), "coulomb")
    assert steeper.summary["deposited_m3"] == 0.0  # above the critical slope nothing deposits


@pytest.mark.parametrize("d_w", ["dry", 0.0])
def test_deposition_leaves_a_coulomb_runout_unchanged_dry_or_saturated(d_w):
    """No force from the deposited mass, and the water column leaves in proportion (U / W kept)."""
    sc = Scenario.from_values({"theta": 30.0, "alpha": 0.0, "L": 2000.0, "l": 50.0, "d_w": d_w, "phi_b": 22.0})
    r0 = simulate(sc, "coulomb").summary
    r1 = simulate(sc.replace(D_s=3e-3), "coulomb").summary
    assert r1["deposited_m3"] > 0.5 * sc.derived()["V"]
    assert r1["travel_m"] == pytest.approx(r0["travel_m"], rel=1e-7)


@pytest.mark.parametrize("model", ["coulomb", "voellmy", "general"])
def test_the_energy_budget_closes_with_the_deposition_term(model):
    sc = Scenario.from_values({"theta": 30.0, "alpha": -3.0, "L": 1500.0, "l": 50.0, "phi_b": 14.0, "d_w": 0.0, "D_s": 2e-3,
                               "theta_dep": 20.0})
    h0 = sc.profile().point(sc.profile().start)[0]
    sc = replace(sc, entrainment=(Zone(h0 + 100.0, h0 + 800.0, E_s=8e-4, saturated=True),))
    r = simulate(sc, model)
    assert r.summary["stopped"] and r.summary["deposited_m3"] > 0.0 and r.summary["entrained_m3"] > 0.0
    assert r.summary["energy_residual"] < 1e-8
    e = r.summary["energies_at_end_J"]
    assert e["Edep"] > 0.0
    E = r.Ep + r.Ek + r.Egt + r.Ecoll + r.Efr + r.Ejoin - r.Ein + r.Edep
    assert np.max(np.abs(E - E[0])) < 1e-8 * (r.Ep[0] + 1.0)
    V0 = sc.derived()["V"]
    assert r.summary["volume_final_m3"] == pytest.approx(V0 + r.summary["entrained_m3"] - r.summary["deposited_m3"], rel=1e-9)


@pytest.mark.parametrize("model", ["coulomb", "voellmy", "general"])
def test_the_batch_deposits_as_the_engine(model):
    sc = Scenario.from_values({"theta": 30.0, "alpha": 0.0, "L": 1500.0, "l": 50.0, "phi_b": 16.0, "D_s": 1e-3, "theta_dep": 25.0})
    h0 = sc.profile().point(sc.profile().start)[0]
    sc = replace(sc, entrainment=(Zone(h0 + 100.0, h0 + 800.0, E_s=5e-4),))
    e = simulate(sc, model).summary
    b = run_columns(member_columns([sc, sc.replace(D_s=0.0)]), model, entrainment=sc.entrainment)
    for k in ("travel_m", "deposited_m3", "volume_final_m3", "entrained_m3", "duration_s"):
        assert b[k][0] == pytest.approx(e[k], rel=1e-4), k
    assert b["deposited_m3"][1] == 0.0


def test_the_spans_follow_the_slope_and_leave_the_erodible_ground_out():
    h = np.array([0.0, 100.0, 200.0, 300.0])
    z1 = 100.0 - 100.0 * math.tan(math.radians(5.0))
    z = np.array([100.0, z1, z1, z1 - 30.0])
    prof = Profile.from_points(h, z, bounded=True)
    S_c = math.tan(math.radians(10.0))
    spans = deposition_spans(prof, 0.0, 1e-2, S_c, taken=[(prof.s[1] + 20.0, prof.s[1] + 30.0)])
    f = 1.0 - (math.tan(math.radians(5.0)) / S_c) ** 2
    # segment 1 (5 deg) at the slope factor, segment 2 (level) at the full rate, split by the erodible interval;
    # segment 3 (16.7 deg) is steeper than the critical slope
    assert [round(r, 12) for _a, _b, r in spans] == [round(1e-2 * f, 12), 1e-2, 1e-2]
    assert spans[1][1] == pytest.approx(prof.s[1] + 20.0) and spans[2][0] == pytest.approx(prof.s[1] + 30.0)
    assert spans[2][1] == pytest.approx(prof.s[2])


@pytest.mark.parametrize("key, value", [("D_s", -1e-3), ("D_s", 2.0), ("theta_dep", 0.0), ("theta_dep", 70.0)])
def test_bad_deposition_parameters_are_refused_naming_them(key, value):
    with pytest.raises(ParameterError, match=key):
        simulate(Scenario.from_values({key: value}), "coulomb")


def test_deposition_with_a_dilated_shear_zone_is_refused():
    with pytest.raises(ParameterError, match="deposition"):
        simulate(Scenario.from_values({"D_s": 1e-3, "rho_s_zone": 2000.0}), "general")
