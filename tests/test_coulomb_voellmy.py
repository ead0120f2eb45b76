"""Exact analytic limits: the Coulomb energy line and Voellmy's closed forms."""

import math

import numpy as np
import pytest

from runout import simulate

DRY = {"d_w": 25.0}  # d_w = H: no pore pressure


def total_horizontal_path(res):
    """Horizontal distance travelled by the base centroid, back-and-forth counted (sum of |dh|)."""
    h = res.profile.block(res.x, res.params.l)[4]
    return float(np.sum(np.abs(np.diff(h))))


GEOMETRIES = {
    "run-up alpha>0": dict(alpha=10.0),
    "flat alpha=0": dict(alpha=0.0),
    "descending alpha<0": dict(alpha=-5.0),
    "stop in transition zone": dict(alpha=20.0, L=200.0, theta=25.0),
    "slide-back": dict(alpha=45.0),
    "slide-back twice, steep valley": dict(theta=40.0, alpha=60.0, l=300.0, L=400.0),
}


@pytest.mark.parametrize("name", list(GEOMETRIES))
@pytest.mark.parametrize("d_w", [25.0, 12.0, 0.0, -10.0])  # dry, partly saturated, saturated, excess pressure
def test_coulomb_stops_on_the_energy_line(name, d_w):
    res = simulate("paper-fig8", "coulomb", d_w=d_w, **GEOMETRIES[name])
    s = res.summary
    assert s["stopped"], s["message"]
    p = res.params.si()
    # effective friction with pore pressure: (W - U) / W = 1 - gamma_w (H - d_w) / (rho_b g H)
    mu_eff = p.tan_phi_b * (1 - p.gamma_w * (p.H - p.d_w) / (p.rho_b * p.g * p.H))
    horizontal = total_horizontal_path(res)
    assert s["drop_m"] == pytest.approx(mu_eff * horizontal, rel=1e-7)
    if name.startswith("slide-back"):
        assert s["reversals"] >= 1
    if s["reversals"] == 0:
        assert s["horizontal_m"] == pytest.approx(horizontal, rel=1e-12)
    if name == "stop in transition zone":
        assert s["final_phase"] == 2


def test_energy_line_holds_for_a_dry_stop_inside_the_transition_zone_on_a_flat():
    # short slope: the block comes to rest straddling the toe
    res = simulate("paper-fig8", "coulomb", theta=20.0, L=60.0, l=100.0, **DRY)
    assert res.summary["final_phase"] == 2
    assert res.summary["drop_m"] == pytest.approx(math.tan(math.radians(18)) * res.summary["horizontal_m"], rel=1e-7)


def test_voellmy_speed_on_one_plane():
    """v^2(x) = v_inf^2 (1 - exp(-2 Mbar x / m)) while the block is on slope 1."""
    res = simulate("paper-fig8", "voellmy", L=5000.0, Mbar=8e4, **DRY)
    p = res.params.si()
    theta, L = math.radians(res.scenario.theta), res.scenario.L
    mu = p.tan_phi_b
    v_inf2 = p.m0 * p.g * (math.sin(theta) - mu * math.cos(theta)) / p.Mbar
    on1 = res.x < L - p.l / 2
    x, v = res.x[on1], res.v[on1]
    np.testing.assert_allclose(v**2, v_inf2 * (1 - np.exp(-2 * p.Mbar * x / p.m0)), rtol=1e-7, atol=1e-9)


@pytest.mark.parametrize("Mbar", [1e4, 4e4, 1e5])
def test_voellmy_stop_on_the_flat(Mbar):
    """From speed v3 on the flat: stop after (m/(2 Mbar)) ln(1 + Mbar v3^2/(m g mu)), in time
    sqrt(m/(Mbar g mu)) atan(v3 sqrt(Mbar/(m g mu)))."""
    res = simulate("paper-fig8", "voellmy", Mbar=Mbar, **DRY)
    p = res.params.si()
    assert res.summary["final_phase"] == 3
    x3 = res.scenario.L + p.l / 2  # block entirely on the flat from here on
    # the integrator restarts at the phase boundary, so the state there is a stored sample
    j = int(np.argmin(np.abs(res.x - x3)))
    assert abs(res.x[j] - x3) < 1e-9
    v3, t3 = res.v[j], res.t[j]
    mu = p.tan_phi_b
    dist = p.m0 / (2 * Mbar) * math.log(1 + Mbar * v3**2 / (p.m0 * p.g * mu))
    tstop = math.sqrt(p.m0 / (Mbar * p.g * mu)) * math.atan(v3 * math.sqrt(Mbar / (p.m0 * p.g * mu)))
    assert res.summary["travel_m"] - x3 == pytest.approx(dist, rel=1e-8)
    assert res.summary["duration_s"] - t3 == pytest.approx(tstop, rel=1e-8)


def test_coulomb_on_one_plane_is_uniformly_accelerated():
    res = simulate("paper-fig8", "coulomb", L=3000.0, **DRY)
    p = res.params.si()
    theta = math.radians(res.scenario.theta)
    a = p.g * (math.sin(theta) - p.tan_phi_b * math.cos(theta))
    on1 = res.x < res.scenario.L - p.l / 2
    np.testing.assert_allclose(res.x[on1], 0.5 * a * res.t[on1] ** 2, rtol=1e-9, atol=1e-9)


def test_mbar_from_xi_equals_given_mbar():
    xi = 500.0
    p = simulate("paper-fig8", "coulomb").params.si()
    a = simulate("paper-fig8", "voellmy", Mbar=None, xi=xi)
    b = simulate("paper-fig8", "voellmy", Mbar=p.rho_b * p.g * p.Omega / xi)
    assert a.summary["travel_m"] == pytest.approx(b.summary["travel_m"], rel=1e-12)
    assert "xi" in a.summary["Mbar_source"]
