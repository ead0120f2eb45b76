"""Issue 18: hostile input to inference and the command line (each test failed before its fix)."""

import json
import math
import subprocess
import sys

import pytest

from runout import simulate
from runout.params import Params


def cli(*args):
    return subprocess.run([sys.executable, "-m", "runout.cli", *args], capture_output=True, text=True, timeout=600)


def test_giving_one_of_two_alternatives_replaces_the_other():
    """xi on a case with Mbar (frank-1903): xi replaces Mbar (it was "both given"); both at once is still refused."""
    s = simulate("frank-1903", "voellmy", xi=500.0).summary
    assert s["Mbar_source"] == "from xi (eq. 46)"
    p = Params.from_mapping({"Mbar": 1e5})
    assert p.replace(xi=300.0).Mbar is None and p.replace(xi=300.0).xi == 300.0
    with pytest.raises(ValueError, match="both given"):
        p.replace(xi=300.0, Mbar=2e5)


@pytest.mark.parametrize("args, msg", [
    (["--set", "d_w=5"], "--set d_w: the event rule sets it for each event"),
    (["--set", "H=30"], "--set H: the event rule sets it"),
    (["--walkers", "1000000"], "--walkers 1000000 is more than 10000"),
    (["--walkers", "9000", "--steps", "100000"], "GiB of chain"),
    (["--seed", "-1"], "argument --seed: must be a non-negative integer"),
])
def test_backanalyze_requests_that_cannot_work_are_refused_up_front(args, msg):
    proc = cli("backanalyze", "canada", "--model", "coulomb", "--fit", "phi_b", "--quiet", *args)
    assert proc.returncode == 2 and msg in proc.stderr and "Traceback" not in proc.stderr


def test_crossvalidate_refuses_a_bad_event_before_it_announces_anything(tmp_path):
    """The hostile round of 2026-12-18: crossvalidate checked the events of one fold only (all
    but the last), so a last event that the rule cannot build was refused after the run was
    announced, mid-way. Now every event is checked first, as backanalyze does."""
    cat = tmp_path / "cat.csv"
    cat.write_text("Event Name,H,L,Volume\nA,500,1500,2.0\nB,800,3000,10\nC,300,900,0.5\nX,40,1000,100\n")
    proc = cli("crossvalidate", str(cat), "--model", "coulomb", "--fit", "phi_b", "--steps", "60", "--burn", "20", "--quiet")
    assert proc.returncode == 2 and proc.stderr.strip().splitlines() == [
        "runout: error: event 'X': the block (58.02 m high from V = 1e+08 m3) is higher than the fall height H = 40 m"]


def test_json_files_are_strict_even_with_non_finite_values(tmp_path):
    from runout.io import json_text, write_json

    write_json({"a": math.nan, "b": [1.0, math.inf], "c": {"d": -math.inf}}, tmp_path / "x.json")
    assert json.loads((tmp_path / "x.json").read_text(), parse_constant=lambda c: pytest.fail(c)) == {"a": None, "b": [1.0, None], "c": {"d": None}}
    import numpy as np

    assert json_text({"n": np.float64("nan"), "v": np.arange(2)}) == '{"n": null, "v": [0, 1]}'


def test_posterior_json_is_strict_json_on_a_short_chain(tmp_path):
    """A chain too short for emcee's autocorrelation time wrote a literal NaN into posterior.json."""
    out = tmp_path / "post"
    proc = cli("backanalyze", "canada", "--model", "coulomb", "--fit", "phi_b", "--walkers", "8", "--steps", "30", "--burn", "10", "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert "fewer than 50 autocorrelation times" in proc.stdout  # and the summary says the chain is too short to trust
    for name in ("posterior.json", "provenance.json"):
        json.loads((out / name).read_text(), parse_constant=lambda c: pytest.fail(f"{name}: {c}"))


def test_predict_takes_set_and_says_when_the_case_is_wetter_than_the_calibration(tmp_path):
    """predict on frank-1903-dem (saturated) from a posterior of dry catalogue events: a note
    says so; --set d_w=dry makes the case match (predict had no --set)."""
    post = tmp_path / "post"
    proc = cli("backanalyze", "canada", "--model", "coulomb", "--fit", "phi_b", "--walkers", "8", "--steps", "40", "--burn", "10", "--out", str(post), "--quiet")
    assert proc.returncode == 0, proc.stderr
    wet = cli("predict", "frank-1903-dem", "--posterior", str(post), "--n", "40", "--out", str(tmp_path / "p1"), "--quiet", "--json")
    assert wet.returncode == 0, wet.stderr
    assert "d_w = 1 H (dry)" in wet.stderr and "--set d_w" in wet.stderr
    dry = cli("predict", "frank-1903-dem", "--posterior", str(post), "--n", "40", "--out", str(tmp_path / "p2"), "--quiet", "--json", "--set", "d_w=dry")
    assert dry.returncode == 0, dry.stderr
    assert "d_w = 1 H" not in dry.stderr
    a, b = json.loads(wet.stdout), json.loads(dry.stdout)
    assert b["L_p50_m"] < a["L_p50_m"]  # a dry mass (no pore pressure) runs shorter
    bad = cli("predict", "canada", "--posterior", str(post), "--set", "d_w=dry")
    assert bad.returncode == 2 and "--set applies to a case" in bad.stderr


@pytest.mark.parametrize("args, msg, absent", [
    (["--fit", "foo"], "fit one of phi_b, e, d_p", "fit one of l, Omega"),  # before: it offered l, Omega, H, d_w, then refused them
    (["--fit", "l"], "the block and its water table come from each event", None),
    (["--fit", "xi"], "(--model voellmy does)", None),
    (["--fit", "phi_b", "--prior", "phi_b=uniform(-5, 30)"], "allowed range of 'phi_b', (0, 89]", "4.94066e-324"),
])
def test_inference_refusals_offer_only_what_they_accept(args, msg, absent):
    """Issue 18, unclear messages: what --fit suggests, and ranges with open ends printed as such."""
    proc = cli("crossvalidate", "canada", "--model", "general", "--quiet", *args)
    assert proc.returncode == 2 and msg in proc.stderr, proc.stderr
    assert absent is None or absent not in proc.stderr


def test_crossvalidate_refuses_too_few_events_before_announcing_a_run(tmp_path):
    from runout.events import BUILTIN

    lines = BUILTIN["canada"].read_text().splitlines()
    (tmp_path / "one.csv").write_text("\n".join(lines[:2]) + "\n")
    proc = cli("crossvalidate", str(tmp_path / "one.csv"), "--model", "coulomb", "--fit", "phi_b", "--quiet")
    assert proc.returncode == 2 and "cross-validation needs at least 4 events; the catalogue has 1" in proc.stderr
    assert "back-analyses of" not in proc.stderr  # before: it announced the run, then refused it


def test_an_event_without_its_runout_is_named(tmp_path):
    """Issue 18, unclear messages: a catalogue row with a blank L is refused naming the event."""
    f = tmp_path / "cat.csv"
    f.write_text("Event Name,H,L,Volume\nAlpha,500,,2\nBeta,800,3000,10\n")
    proc = cli("backanalyze", str(f), "--model", "coulomb", "--fit", "phi_b", "--quiet", "--out", str(tmp_path / "ba"))
    assert proc.returncode == 2 and "1 have none: 'Alpha'" in proc.stderr, proc.stderr
