"""Hostile input: every parameter drawn across its whole allowed range, and bad input of every kind."""

import math
import os
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from runout import simulate
from runout.params import ParameterError
from strategies import every_param

N_EXAMPLES = int(os.environ.get("RUNOUT_HOSTILE_EXAMPLES", "40"))
STATS = []


@pytest.mark.parametrize("model", ["general", "coulomb", "voellmy"])
@settings(max_examples=N_EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow], database=None, derandomize=True)
@given(values=every_param())
def test_every_valid_parameter_set_ends_with_finite_outputs(model, values):
    """No exception but a documented parameter error; every output finite; stopped implies
    zero speed; the run ends by itself (its work is bounded inside the engine)."""
    try:
        t0 = time.perf_counter()
        res = simulate(values, model)
    except ParameterError:
        return  # a rule across parameters (documented), e.g. V-M's eq. 47 on a G-M mass that never moves
    STATS.append((model, time.perf_counter() - t0, res.summary["end_code"]))
    s = res.summary
    for key in ("travel_m", "front_beyond_toe_m", "horizontal_m", "drop_m", "reach_angle_deg", "vmax_ms", "duration_s", "energy_residual",
                "crown_to_front_horizontal_m", "crown_to_front_drop_m", "front_x_m", "front_z_m", "s_s_max_m"):
        assert math.isfinite(s[key]), (key, s[key])
    assert np.all(np.isfinite(res.series["x"])) and np.all(np.isfinite(res.series["v"]))
    if s["stopped"]:
        assert res.series["v"][-1] == 0.0 or abs(res.series["v"][-1]) <= values["v_eps"]
    else:
        assert s["message"]
