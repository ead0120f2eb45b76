"""An event's case file gives its fixed materials in a back-analysis (issue #30, left open there):
the materials that are not fitted come from the event's case file, not from the defaults;
``--set`` shares a value with every event, a case file's too; the fitted ones are shared.

The events: paper-fig8's two planes (30 deg, then flat), a Coulomb block whose pore pressure
lowers its friction to ``tan(phi_b) (1 - gamma_w (H - d_w) / (rho_b g H))`` (eq. 40-44), so that
its runout depends on ``rho_b`` and ``gamma_w``: a case with ``rho_b = 1800``, ``gamma_w = 4000``
(friction factor 0.77) stops about a third shorter than one with the defaults (2105, 10000: 0.52).
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from runout import simulate
from runout.events import read_catalogue, shared_names
from runout.inference.backanalysis import make_problem
from runout.params import ParameterError, Params

WET = {"rho_b": 1800.0, "gamma_w": 4000.0}  # the case file's own materials (defaults: 2105, 10000)
PHI = 20.0  # the fitted basal friction [deg]
RTOL = 1e-10  # the batch stepper's tolerance, tightened so that it meets the single-run engine


@pytest.fixture(scope="module")
def catalogue(tmp_path_factory):
    """A catalogue of three events: one whose case file sets WET, one whose case file keeps the
    defaults, and one built by the event rule (no case file)."""
    d = tmp_path_factory.mktemp("cases")
    (d / "wet.toml").write_text('case = "paper-fig8"\n' + "".join(f"{k} = {v}\n" for k, v in WET.items()))
    (d / "plain.toml").write_text('case = "paper-fig8"\n[path]\nkind = "planes"\ntheta = 32.0\n')
    (d / "cat.toml").write_text(
        '[[event]]\nname = "wet"\nvolume_m3 = 18750.0\nL_m = 1500.0\ncase = "wet.toml"\n\n'
        '[[event]]\nname = "plain"\nvolume_m3 = 18750.0\nL_m = 1500.0\ncase = "plain.toml"\n\n'
        '[[event]]\nname = "rule"\nvolume_m3 = 1e6\nH_m = 400.0\nL_m = 1300.0\n')
    return d, read_catalogue(d / "cat.toml")


def _runout(scenario, **changes):
    """``runout run``'s runout of a scenario (the single-run engine), crown to front [m]."""
    return simulate(scenario, "coulomb", **changes).summary["crown_to_front_horizontal_m"]


def test_the_forward_run_takes_each_events_case_materials(catalogue):
    """Each event of the back-analysis runs with its own case file's materials and the shared
    fitted value: the forward run equals ``runout run`` of that case file with the same phi_b
    (two integrators, to 1e-9 at RTOL); the wet case's runout is a fifth or more off the defaults'."""
    d, cat = catalogue
    prob = make_problem(cat, "coulomb", ["phi_b"], sigma=0.05, rtol=RTOL)
    wet, plain, rule = prob.events
    for k, v in WET.items():
        assert wet.scenario.params.values[k] == v  # the case's value, not the default
        assert plain.scenario.params.values[k] == rule.scenario.params.values[k] == Params().values[k]
    assert prob.case_materials() == {"wet": WET}  # what the command says came from the case
    L = prob.run(np.array([[PHI]]))["crown_to_front_horizontal_m"][0]
    want = [_runout(str(d / "wet.toml"), phi_b=PHI), _runout(str(d / "plain.toml"), phi_b=PHI), _runout(rule.scenario, phi_b=PHI)]
    np.testing.assert_allclose(L, want, rtol=1e-9)
    defaults = _runout(str(d / "wet.toml"), phi_b=PHI, **{k: Params().values[k] for k in WET})
    assert L[0] < 0.8 * defaults  # the materials matter: the test would see the defaults


def test_a_shared_value_overrides_every_events_case(catalogue):
    """``--set rho_b=2105`` (the default's value, named) overrides the wet case's 1800 and
    leaves its gamma_w; the run is ``runout run`` of the case with rho_b = 2105."""
    d, cat = catalogue
    prob = make_problem(cat, "coulomb", ["phi_b"], sigma=0.05, base=Params.from_mapping({"rho_b": 2105.0}), given=("rho_b",), rtol=RTOL)
    wet = prob.events[0].scenario.params
    assert wet.rho_b == 2105.0 and wet.gamma_w == WET["gamma_w"]
    assert prob.case_materials() == {"wet": {"gamma_w": WET["gamma_w"]}}
    L = prob.run(np.array([[PHI]]))["crown_to_front_horizontal_m"][0, 0]
    assert L == pytest.approx(_runout(str(d / "wet.toml"), phi_b=PHI, rho_b=2105.0), rel=1e-9)
    # without the names, a shared value is one that differs from the default (a value set to its default is not seen)
    assert shared_names(Params.from_mapping({"rho_b": 2105.0, "gamma_w": 5000.0})) == ("gamma_w",)
    with pytest.raises(ParameterError, match="'nope' is not a parameter"):
        shared_names(Params(), ("nope",))


def test_a_fitted_xi_unsets_a_cases_mbar(catalogue):
    """paper-fig8 gives Mbar = 8e4 kg/m: a V-M fit of xi must replace it (Mbar = rho_b g Omega / xi,
    eq. 46), else the fitted xi would change nothing."""
    d, cat = catalogue
    one = cat.subset([0])
    assert one.shaped()[0].scenario.params.Mbar == 8e4
    prob = make_problem(one, "voellmy", ["xi"], sigma=0.05)
    L = prob.run(np.array([[100.0], [2000.0]]))["crown_to_front_horizontal_m"][:, 0]
    want = [simulate(str(d / "wet.toml"), "voellmy", xi=x).summary["crown_to_front_horizontal_m"] for x in (100.0, 2000.0)]
    np.testing.assert_allclose(L, want, rtol=1e-4)
    assert L[1] > 1.1 * L[0]


def test_the_command_says_which_materials_came_from_the_case(catalogue, tmp_path):
    """``runout backanalyze`` says on stderr what each event keeps from its case file, and
    writes it (and the --set names) into posterior.json and inputs.toml."""
    d, _cat = catalogue
    out = tmp_path / "post"
    r = subprocess.run([sys.executable, "-m", "runout.cli", "backanalyze", str(d / "cat.toml"), "--model", "coulomb", "--fit", "phi_b",
                        "--sigma", "0.05", "--set", "rho_b=2105", "--walkers", "4", "--steps", "12", "--burn", "4", "--out", str(out), "--quiet"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "event 'wet' keeps its case file's gamma_w = 4000 (not the defaults" in r.stderr and "rho_b = 1800" not in r.stderr
    settings = json.loads((out / "posterior.json").read_text())["settings"]
    assert settings["given"] == ["rho_b"] and settings["case_materials"] == {"wet": {"gamma_w": 4000.0}}
    inputs = (out / "inputs.toml").read_text()
    assert '[case_materials."wet"]' in inputs and "the case file of 'wet' gives its own" in inputs


def test_predict_compares_a_case_with_each_calibration_events_own_materials(capsys):
    """``runout predict`` / ``map --posterior`` say which of a case's materials no calibration
    event had: an event with a case file was fitted with its own (``case_materials``)."""
    from types import SimpleNamespace

    from runout.cases import get_case
    from runout.inference.workflow import warn_materials

    base = dict(Params().values)
    post = SimpleNamespace(fit=["phi_b"], settings={"base": base, "model": "coulomb", "events": ["wet", "rule"],
                                                    "case_materials": {"wet": {"rho_b": 1800.0}}})
    sc = get_case("paper-fig8").scenario()
    for rho_b, says in ((1800.0, False), (2105.0, False), (1500.0, True)):
        warn_materials(post, sc.replace(rho_b=rho_b))
        err = capsys.readouterr().err
        assert ("rho_b = 1500.0 differ from the calibration's (1800.0 or 2105.0 by event)" in err) == says, err
    post.settings["events"] = ["wet"]  # every calibration event had its own: the base's value was fitted with none
    warn_materials(post, sc.replace(rho_b=2105.0))
    assert "rho_b = 2105.0 differ from the calibration's (1800.0)" in capsys.readouterr().err
