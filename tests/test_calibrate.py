"""Back analysis: a value used to simulate is recovered from the simulated output."""

import pytest

from runout import simulate
from runout.calibrate import calibrate
from runout.params import ParameterError


@pytest.mark.parametrize(
    "model, fit, true, observable",
    [
        ("coulomb", "phi_b", 21.0, "reach_angle_deg"),
        ("voellmy", "Mbar", 3e5, "front_beyond_toe_m"),
        ("general", "d_p", 0.08, "horizontal_m"),
        ("general", "e", 0.5, "duration_s"),
    ],
)
def test_round_trip(model, fit, true, observable):
    target = simulate("paper-fig8", model, **{fit: true}).summary[observable]
    c = calibrate("paper-fig8", observable, target, fit, model)
    assert c.matched, c.message
    assert c.value == pytest.approx(true, rel=1e-4)
    assert c.summary[observable] == pytest.approx(target, rel=1e-6)


def test_says_when_nothing_in_the_bounds_matches():
    c = calibrate("paper-fig8", "front_beyond_toe_m", 5000.0, "phi_b", "coulomb", bounds=(15.0, 30.0))
    assert not c.matched and c.value is None
    assert "no value of phi_b in [15, 30]" in c.message


def test_bad_calibration_input():
    with pytest.raises(ParameterError, match="observed quantity"):
        calibrate("paper-fig8", "runout", 1.0, "phi_b")
    with pytest.raises(ParameterError, match="Mbar does not act in the G-M: use --model voellmy"):
        calibrate("paper-fig8", "travel_m", 1.0, "Mbar", "general")
    with pytest.raises(ParameterError, match="e does not act in the C-M: use --model general"):  # the registry says who reads what
        calibrate("paper-fig8", "travel_m", 1.0, "e", "coulomb")
    with pytest.raises(ParameterError, match="'phi_b' = 95"):
        calibrate("paper-fig8", "travel_m", 1.0, "phi_b", "coulomb", bounds=(10, 95))
