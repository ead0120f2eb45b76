"""The batch solver against the single-run engine at tight tolerance, member by member."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from runout import simulate
from runout.batch import simulate_batch
from runout.cases import get_case
from runout.cases import Scenario
from runout.params import ParameterError

from strategies import random_params, wide_params

MODELS = ("general", "coulomb", "voellmy")


def assert_members_agree(members, model):
    batch = simulate_batch(members, model)
    for m, b in zip(members, batch):
        s = simulate(m, model, rtol=1e-10).summary
        assert (b["stopped"], b["never_stops"]) == (s["stopped"], s["never_stops"]), (b["message"], s["message"])
        if s["stopped"] or s["never_stops"]:  # a never-stopping run ends as the block leaves the toe
            assert b["travel_m"] == pytest.approx(s["travel_m"], rel=1e-4, abs=1e-6)
            assert b["duration_s"] == pytest.approx(s["duration_s"], rel=1e-3, abs=1e-6)
            assert b["reversals"] == s["reversals"]
        assert b["energy_residual"] < 1e-4
    return batch


@pytest.mark.parametrize("model", MODELS)
def test_scattered_fig8_members(model):
    base = get_case("paper-fig8").scenario()
    rng = np.random.default_rng(7)
    members = [base.replace(e=rng.uniform(0.1, 0.9), d_p=rng.uniform(0.02, 0.15), phi_b=rng.uniform(12, 24)) for _ in range(12)]
    batch = assert_members_agree(members, model)
    assert max(b["energy_residual"] for b in batch) < 1e-5  # no reversals here: ~1e-6 measured
    for b in batch:
        s = b  # same keys as runout run --json
        assert {"model", "travel_m", "front_beyond_toe_m", "horizontal_m", "drop_m", "reach_angle_deg", "vmax_ms", "duration_s", "stopped", "energy_residual"} <= set(s)


@pytest.mark.parametrize("model", MODELS)
def test_every_kind_of_ending(model):
    base = get_case("paper-fig8").scenario()
    members = [
        base.replace(theta=10.0, d_w=25.0, v0=20.0),  # decelerates and stops on slope 1 (phase 1)
        base.replace(alpha=20.0, L=200.0, theta=25.0, d_w=25.0),  # stops straddling the toe (phase 2)
        base,  # phase 3
        base.replace(alpha=45.0),  # slide-back
        base.replace(theta=40.0, alpha=60.0, l=300.0, L=400.0),  # several slide-backs
        get_case("paper-volume").scenario(),  # never stops
        base.replace(t_max=20.0),  # out of time
        base.replace(theta=5.0),  # never starts
    ]
    batch = assert_members_agree(members, model)
    phases = [simulate(m, model).summary["final_phase"] for m in members[:3]]
    assert phases == [1, 2, 3]
    assert batch[3]["reversals"] >= 1 and batch[5]["never_stops"] and not batch[6]["stopped"]
    assert batch[6]["duration_s"] == pytest.approx(20.0)


@settings(max_examples=10, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(st.lists(random_params(), min_size=4, max_size=8), st.sampled_from(MODELS), st.floats(min_value=3.0, max_value=7.0))
def test_random_members_across_the_allowed_ranges(values, model, log_mbar):
    members = [Scenario.from_values({**v, "t_max": 600.0, "Mbar": 10**log_mbar}) for v in values]
    assert_members_agree(members, model)


def test_eq47_in_batch_matches_single_run():
    base = get_case("paper-fig8").scenario().replace(Mbar=None)
    members = [base, base.replace(d_p=0.08)]
    b = simulate_batch(members, "voellmy")
    for m, bb in zip(members, b):
        s = simulate(m, "voellmy").summary
        assert bb["Mbar_kg_per_m"] == pytest.approx(s["Mbar_kg_per_m"], rel=1e-4)
        assert bb["travel_m"] == pytest.approx(s["travel_m"], rel=1e-4)


def test_dilated_members_are_refused():
    with pytest.raises(ParameterError, match="dilated"):
        simulate_batch([Scenario.from_values({"rho_s_zone": 1900.0})], "general")


def test_batch_hands_stiff_members_to_the_implicit_engine():
    stiff = Scenario.from_values({"theta": 35.539, "alpha": 20.195, "l": 846.692, "H": 66.525, "Omega": 322467.533, "phi_b": 10.418, "e": 0.982,
                                 "beta": 1.829, "d_p": 0.291, "eta": 0.408, "v_crit": 8.969, "nu_s": 0.665, "L": 2747.303, "d_w": 13.096})
    b = simulate_batch([stiff, Scenario.from_values()], "general", step_budget=1000)
    assert b[0]["handed_off"] and not b[1]["handed_off"]
    engine = simulate(stiff, "general").summary
    assert b[0]["travel_m"] == pytest.approx(engine["travel_m"], rel=1e-9)
    # with the default budget the compiled path finishes it itself, held to the stable steps
    own = simulate_batch([stiff], "general")[0]
    assert not own["handed_off"]
    assert own["travel_m"] == pytest.approx(engine["travel_m"], rel=1e-4)
    assert own["duration_s"] == pytest.approx(engine["duration_s"], rel=1e-3)


@settings(max_examples=15, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much])
@given(st.lists(wide_params(), min_size=3, max_size=6), st.sampled_from(MODELS), st.floats(min_value=0.0, max_value=10.0))
def test_random_members_across_the_whole_allowed_ranges(values, model, log_mbar):
    """Angles over (0, 90), lengths and areas over their full decades, every material parameter."""
    members = []
    for v in values:
        try:
            members.append(Scenario.from_values({**v, "t_max": 300.0, "Mbar": 10**log_mbar}))
        except ParameterError:  # a cross-parameter rule (e.g. k >= 1): not a member
            continue
    if members:
        assert_members_agree(members, model)


@pytest.mark.parametrize("model", ["coulomb", "general"])
def test_a_member_that_stops_and_restarts_eighty_times_keeps_its_energy_budget(model):
    """Errors pass from stop to stop; after its first restart a member is integrated at a
    tenth of rtol (without that: residual 1.5e-4 of Ep(0) here at the default rtol)."""
    m = Scenario.from_values({"theta": 7.5, "alpha": 87.958, "l": 1.0, "L": 9.1667, "H": 1.0, "Omega": 1.0, "phi_b": 0.5, "e": 0.0, "beta": 0.0,
                             "d_p": 0.0001, "eta": 0.3333, "v_crit": 0.0, "nu_max": 0.5, "nu_s": 0.0641, "rho_b": 1000.0, "rho_s": 1000.0, "a_i": 1.0,
                             "phi": 1.0, "omega": 6.0833, "y_ref": 1.0, "gamma_w": 4324.357, "d_w": 0.3618, "t_max": 300.0, "Mbar": 1.0})
    b = assert_members_agree([m], model)[0]
    assert b["reversals"] >= 50 and not b["handed_off"]


def test_energy_residual_of_a_block_starting_near_the_toes_level():
    """Ep(0) is almost 0 here (theta = 1.5 deg, the block 0.5 m from the toe): the residual is
    scaled by m0 g H, and the batch closes the budget to 1e-4 of it (2.4e-4 when scaled by Ep(0))."""
    from runout import outcome

    assert outcome.energy_residual(1.0, 0.0, 0.0, 2.0) == 0.5 and outcome.energy_residual(1.0, -4.0, 0.5, 2.0) == 0.25
    m = Scenario.from_values({"theta": 1.5, "alpha": -1.0, "l": 1.0, "L": 0.5, "H": 1.0, "Omega": 1.0, "phi_b": 0.5, "e": 0.0, "beta": 0.0,
                              "d_p": 0.001, "eta": 0.5, "v_crit": 0.0, "nu_max": 0.5, "nu_s": 0.25, "rho_b": 1000.0, "rho_s": 1000.0, "a_i": 1.0,
                              "phi": 1.0, "omega": 1.0, "gamma_w": 0.0, "y_ref": 0.001, "d_w": -10.0, "t_max": 300.0, "Mbar": 1.0})
    assert_members_agree([m], "general")
