"""The along-path balance as a likelihood term (issue #30): the batch's balance equals the
engine's and the closed form, the term's form, a synthetic E_s and D_s recovered from
balance data alone, and bad requests refused naming the option.

The synthetic event: paper-fig8's two planes (30 deg, then flat), a dry Coulomb block
(whose motion deposition leaves unchanged), an erodible zone on the slope at the parameter
E_s, deposition on the flat at D_s (theta_dep = 20 deg: none on the slope).  On the flat
the block leaves ``V(x) = V_a exp(-D_s (x - x_a))``, so a bin ``[a, b]`` inside the stretch it
covers holds ``V_a (exp(-D_s (a - x_a)) - exp(-D_s (b - x_a)))``.
"""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from scipy import stats

from runout import simulate
from runout.balance import BALANCE_KEYS, balance_loglik, check_balance, modelled_along
from runout.batch import run_columns
from runout.casefile import load_toml
from runout.events import Catalogue, Event, EventRule, read_catalogue
from runout.inference.backanalysis import make_problem
from runout.params import ParameterError, Params

BASE = Params().replace(phi_b=14.0, d_w="dry", theta_dep=20.0)
TRUTH = {"E_s": 4e-4, "D_s": 2e-3}


@pytest.fixture(scope="module")
def event(tmp_path_factory):
    """The synthetic event's case file, its scenario, the bins and the engine's run at the truth."""
    from runout.cases import get_case

    prof = get_case("paper-fig8").scenario().profile()
    h0, h_toe = float(prof.point(prof.start)[0]), float(prof.point(prof.toe)[0])
    f = tmp_path_factory.mktemp("balance") / "event.toml"
    f.write_text(f'case = "paper-fig8"\n[[entrainment]]\nstart = {h0 - 1.0}\nend = {h_toe - 100.0}\n')  # the slope below the block
    sc = load_toml(f).replace(**{**{k: v for k, v in BASE.values.items() if k not in EventRule.SETS}, **TRUTH})  # as the event runs
    r = simulate(sc, "coulomb")
    x = np.asarray(r.series["x"])
    edges = np.arange(math.floor(x[0] / 100.0) * 100.0, x.max() + 200.0, 100.0)
    return f, sc, edges, r


def _catalogue(f, sc, edges, eroded, deposited, L):
    e = Event("synthetic", sc.params.Omega * sc.params.H, L, None, str(f), balance=check_balance(edges, eroded, deposited, "test"))
    return Catalogue((e,))


def test_the_batch_balance_is_the_engine_balance(event):
    f, sc, edges, r = event
    S = r.summary
    assert S["stopped"] and S["entrained_m3"] > 0.0 and S["deposited_m3"] > 0.0
    ero_e, dep_e = modelled_along(r, edges)
    prof = sc.profile()
    b = run_columns({k: [v] for k, v in sc.params.values.items() if v is not None}, "coulomb", path=prof,
                    entrainment=sc.entrainment, along=[edges])
    ero_b, dep_b = b["along"][0]
    V0 = sc.si().V
    assert np.allclose(ero_b, ero_e, atol=1e-4 * V0) and np.allclose(dep_b, dep_e, atol=1e-4 * V0)
    # mass: the bins hold what was eroded, and what was left along the path and at rest
    assert ero_b.sum() == pytest.approx(S["entrained_m3"], rel=1e-4)
    assert dep_b.sum() == pytest.approx(V0 + S["entrained_m3"], rel=1e-4)


def test_on_a_flat_the_bins_hold_the_closed_form():
    """A dry Coulomb block from v0 on a flat (curvature off) leaves V0 exp(-D_s (x - x0)): a
    bin [a, b] it crossed holds V0 (exp(-D_s (a - x0)) - exp(-D_s (b - x0))); the block at rest
    lies over its length."""
    from runout.cases import ProfilePath, Scenario

    D = 2e-3
    path = ProfilePath((0.0, 20000.0), (0.0, 0.0), 100.0, curvature=False)
    sc = Scenario(path, Scenario.from_values({"l": 20.0, "v0": 30.0, "d_w": "dry", "phi_b": 14.0, "D_s": D}).params)
    prof = sc.profile()
    x0 = float(prof.start)
    edges = x0 + 25.0 * np.arange(0, 20)
    b = run_columns({k: [v] for k, v in sc.params.values.items() if v is not None}, "coulomb", path=prof, along=[edges])
    ero, dep = b["along"][0]
    r = simulate(sc, "coulomb")
    x_stop = float(r.series["x"][-1])
    assert x_stop - x0 == pytest.approx(30.0**2 / (2 * math.tan(math.radians(14.0)) * 9.81), rel=1e-6)
    l = sc.si().l
    inside = edges[1:] <= x_stop - 0.5 * l
    a_, b_ = edges[:-1][inside], edges[1:][inside]
    V0 = sc.si().V
    assert inside.sum() >= 3 and np.all(ero == 0.0)
    assert np.allclose(dep[inside], V0 * (np.exp(-D * (a_ - x0)) - np.exp(-D * (b_ - x0))), rtol=1e-5)
    assert dep.sum() == pytest.approx(V0, rel=1e-9)  # along the path and at rest: all of it


def test_the_balance_term_is_the_normal_density_of_each_bin(event):
    f, sc, edges, r = event
    ero, dep = modelled_along(r, edges)
    rng = np.random.default_rng(3)
    obs_e, obs_d = np.maximum(ero + rng.normal(0, 20, ero.size), 0), np.maximum(dep + rng.normal(0, 20, dep.size), 0)
    cat = _catalogue(f, sc, edges, obs_e, obs_d, r.summary["crown_to_front_horizontal_m"])
    both = make_problem(cat, "coulomb", ["E_s", "D_s"], sigma=0.05, base=BASE, likelihood="runout,balance", balance_sigma=50.0)
    runout = make_problem(cat, "coulomb", ["E_s", "D_s"], sigma=0.05, base=BASE, likelihood="runout")
    theta = np.array([[TRUTH["E_s"], TRUTH["D_s"]], [2 * TRUTH["E_s"], 0.5 * TRUTH["D_s"]]])
    got = both.pointwise(theta)[:, 0] - runout.pointwise(theta)[:, 0]
    for row, g in zip(theta, got):
        m = simulate(sc.replace(E_s=row[0], D_s=row[1]), "coulomb")
        me, md = modelled_along(m, edges)
        want = stats.norm.logpdf(obs_e, me, 50.0).sum() + stats.norm.logpdf(obs_d, md, 50.0).sum()
        assert g == pytest.approx(want, abs=1e-3 * abs(want) + 1e-6)
        assert balance_loglik(obs_e, obs_d, me, md, 50.0) == pytest.approx(want, rel=1e-12)


def test_a_synthetic_E_s_and_D_s_are_recovered_from_the_balance_alone(event):
    f, sc, edges, r = event
    ero, dep = modelled_along(r, edges)
    rng = np.random.default_rng(11)
    noise = 0.02 * max(ero.max(), dep.max())
    obs_e, obs_d = np.maximum(ero + rng.normal(0, noise, ero.size), 0), np.maximum(dep + rng.normal(0, noise, dep.size), 0)
    cat = _catalogue(f, sc, edges, obs_e, obs_d, r.summary["crown_to_front_horizontal_m"])
    prob = make_problem(cat, "coulomb", ["E_s", "D_s"], sigma=0.05, base=BASE, likelihood="balance", balance_sigma=noise)
    es = TRUTH["E_s"] * np.geomspace(0.5, 2.0, 13)
    ds = TRUTH["D_s"] * np.geomspace(0.5, 2.0, 13)
    grid = np.array([(a, b) for a in es for b in ds])
    ll = prob.pointwise(grid)[:, 0].reshape(es.size, ds.size)
    i, j = np.unravel_index(np.argmax(ll), ll.shape)
    assert abs(math.log(es[i] / TRUTH["E_s"])) <= math.log(2.0) / 6 + 1e-12  # within one step of the grid (a factor 2^(1/6))
    assert abs(math.log(ds[j] / TRUTH["D_s"])) <= math.log(2.0) / 6 + 1e-12
    # deposition leaves a dry Coulomb block's runout as it is: the runout alone does not see D_s
    runout = make_problem(cat, "coulomb", ["E_s", "D_s"], sigma=0.05, base=BASE, likelihood="runout").pointwise(grid)[:, 0]
    assert np.ptp(runout.reshape(es.size, ds.size), axis=1).max() < 1e-6


def test_the_example_catalogue_holds_the_case_balance():
    from pathlib import Path

    from runout.cases import get_case

    obs = get_case("s1000-2021").observed
    (e,) = read_catalogue(Path(__file__).resolve().parent.parent / "examples" / "s1000" / "catalogue.toml").events
    for k, v in zip(BALANCE_KEYS, e.balance):
        assert np.array_equal(v, np.asarray(obs[k][0], float)), k


@pytest.mark.parametrize("lists, says", [
    (([0.0, 50.0], [1.0, 2.0], [0.0]), "along_path_eroded_m3 has 2 values for 1 bins"),
    (([0.0, 50.0, 40.0], [1.0, 2.0], [0.0, 1.0]), "along_path_edges_m must be at least two increasing"),
    (([0.0, 50.0], [-1.0], [0.0]), "along_path_eroded_m3 must be volumes >= 0"),
    (([0.0, 50.0], ["a"], [0.0]), "along_path_eroded_m3 must be a list of finite numbers"),
])
def test_a_bad_balance_is_refused_naming_the_key(lists, says):
    with pytest.raises(ParameterError, match=says):
        check_balance(*lists, "event 1")


def test_bad_likelihood_requests_are_refused_in_one_line(event, tmp_path):
    f, sc, edges, r = event
    ero, dep = (np.maximum(v, 0.0) for v in modelled_along(r, edges))  # differences of running sums: -1e-12 where nothing changes
    cat = _catalogue(f, sc, edges, ero, dep, r.summary["crown_to_front_horizontal_m"])
    plain = Catalogue((replace(cat.events[0], balance=None),))
    for c, kw, says in ((cat, {"likelihood": "runout,speed"}, "give one or more of runout, volumes, balance"),
                        (plain, {"likelihood": "balance", "sigma": 0.05}, "no event of the catalogue has an observed along-path balance"),
                        (cat, {"likelihood": "balance,volumes", "sigma": 0.05}, "count the eroded and deposited volumes twice"),
                        (cat, {"likelihood": "balance"}, "give --sigma"),
                        (cat, {"likelihood": "balance", "sigma": 0.05, "balance_sigma": -1.0}, "--balance-sigma -1.0 is outside")):
        with pytest.raises(ParameterError, match=says) as exc:
            make_problem(c, "coulomb", ["D_s"], base=BASE, **kw)
        assert "\n" not in str(exc.value)
    # a TOML catalogue's likelihood is the default of --likelihood; half a balance is refused
    t = tmp_path / "c.toml"
    body = f'[[event]]\nname = "e"\nvolume_m3 = {sc.params.Omega * sc.params.H}\nL_m = 1000.0\ncase = "{f}"\n'
    lists = {k: json.dumps([float(x) for x in v]) for k, v in zip(BALANCE_KEYS, (edges, ero, dep))}
    t.write_text('likelihood = ["balance"]\n' + body + "".join(f"{k} = {v}\n" for k, v in lists.items()))
    assert read_catalogue(t).likelihood == ("balance",)
    assert make_problem(read_catalogue(t), "coulomb", ["D_s"], sigma=0.05, base=BASE).likelihood == ("balance",)
    t.write_text(body + f"along_path_edges_m = {lists[BALANCE_KEYS[0]]}\n")
    with pytest.raises(ParameterError, match="needs along_path_edges_m, along_path_eroded_m3, along_path_deposited_m3 together"):
        read_catalogue(t)


def test_calibrate_likelihood_refuses_what_it_cannot_fit_in_one_line(tmp_path):
    from runout.calibrate import calibrate_likelihood

    f = tmp_path / "c.toml"
    f.write_text('case = "s1000-2021"\n')
    for case, terms, kw, says in (("paper-fig8", "balance", {}, "case 'paper-fig8' does not observe along_path_edges_m"),
                                  (str(f), "balance", {}, "c.toml' does not observe along_path_edges_m"),  # a case file's own observations only
                                  (str(tmp_path / "nope.txt"), "balance", {}, "not a built-in case .* nor a case file"),
                                  ("s1000-2021", "runout,speed", {}, "give one or both of runout, balance"),
                                  ("s1000-2021", "balance", {"balance_sigma": 0.0}, "--balance-sigma 0.0 is outside"),
                                  ("s1000-2021", "runout", {"sigma": -1.0}, "--sigma -1.0 is outside")):
        with pytest.raises(ParameterError, match=says) as exc:
            calibrate_likelihood(case, terms, "D_s", "voellmy", **kw)
        assert "\n" not in str(exc.value)


def test_calibrate_likelihood_reads_a_case_files_observed_table(event, tmp_path):
    """A case file of one's own with an [observed] table (numbers, lists, or {value, origin}
    tables) is fitted as a built-in case is (one code path, runout.casefile.observations):
    its balance and runout, made by the engine at the truth D_s, give back D_s."""
    from runout.calibrate import calibrate_likelihood
    from runout.casefile import observations

    f0, _sc, edges, _r = event
    materials = 'phi_b = 14.0\nd_w = "dry"\ntheta_dep = 20.0\nE_s = 4e-4\n'
    body = f0.read_text().replace('case = "paper-fig8"\n', 'case = "paper-fig8"\n' + materials)
    f = tmp_path / "mine.toml"
    f.write_text(body)
    r = simulate(load_toml(f), "coulomb", D_s=TRUTH["D_s"])
    ero, dep = (np.maximum(a, 0.0) for a in modelled_along(r, edges))  # differences of running volumes: -1e-12 m3 of round-off
    lists = {k: json.dumps([float(x) for x in v]) for k, v in zip(BALANCE_KEYS, (edges, ero, dep))}
    L = r.summary["crown_to_front_horizontal_m"]
    f.write_text(body + "[observed]\n" + f'crown_to_front_horizontal_m = {{ value = {L!r}, origin = "the engine at D_s = 2e-3" }}\n'
                 + "".join(f"{k} = {v}\n" for k, v in lists.items()))
    obs = observations(str(f))
    assert obs["crown_to_front_horizontal_m"] == (L, "the engine at D_s = 2e-3") and obs[BALANCE_KEYS[0]][1].startswith("the case file")
    assert simulate(load_toml(f), "coulomb", D_s=TRUTH["D_s"]).summary == r.summary  # [observed] is not an input of a run
    for terms in ("balance", "runout,balance"):
        c = calibrate_likelihood(str(f), terms, "D_s", "coulomb", bounds=(5e-4, 1e-2))
        assert c.value == pytest.approx(TRUTH["D_s"], rel=1e-4), terms
    f.write_text(body + '[observed]\nentrained_m3 = "a lot"\n')
    with pytest.raises(ParameterError, match=r"mine.toml' \[observed\]: entrained_m3 = 'a lot' must be a finite number or a list of them"):
        observations(str(f))
