"""Honest predictions for new sites: the observation-error models, the rule's unknowns
carried, PSIS-LOO and model comparison, K-fold cross-validation and calibration."""

import dataclasses
import json
import math
import subprocess
import sys

import numpy as np
import pytest
from scipy import stats

from runout import simulate
from runout.events import Catalogue, Event, read_catalogue
from runout.inference import backanalyze, errors, loo, make_problem, predictive
from runout.inference.priors import parse_prior
from runout.inference.workflow import calibration, check_folds, crossvalidate, fold_of
from runout.params import ParameterError


def cli(*args):
    return subprocess.run([sys.executable, "-m", "runout.cli", *args], capture_output=True, text=True, timeout=600)


def _synthetic(phi_true=16.0, sigma=0.05, n=8, seed=3, noise=None):
    """Events whose runouts are the C-M's at ``phi_true``, with log10 noise (normal, or the
    draws ``noise`` given)."""
    rng = np.random.default_rng(seed)
    V = 10 ** rng.uniform(5.5, 7.5, n)
    H = rng.uniform(300, 1000, n)
    cat = Catalogue(tuple(Event(f"e{i}", V[i], 1.0, H[i]) for i in range(n)))
    L = np.array([simulate(s.scenario, "coulomb", phi_b=phi_true).summary["crown_to_front_horizontal_m"] for s in cat.shaped()])
    eps = sigma * rng.standard_normal(n) if noise is None else noise
    return Catalogue(tuple(dataclasses.replace(e, L=float(l)) for e, l in zip(cat.events, L * 10**eps))), L


# -- the observation-error models ---------------------------------------------------------------
def test_error_densities_are_scipys():
    r = np.array([[-0.3, 0.0, 0.05, 0.4]])
    s = np.array([0.12])
    got = errors.get("normal").logpdf(r, s)
    assert np.allclose(got, stats.norm.logpdf(r, 0, 0.12), atol=1e-12)
    for nu in (1.0, 3.5, 30.0):
        got = errors.get("student").logpdf(r, s, np.array([nu]))
        assert np.allclose(got, stats.t.logpdf(r / 0.12, nu) - math.log(0.12), atol=1e-12)
    # a Student-t of many degrees of freedom is the normal: to first order in 1/nu the log
    # densities differ by (z^4 - 2 z^2 - 1) / (4 nu)
    z = r / 0.12
    big = errors.get("student").logpdf(r, s, np.array([1000.0]))
    assert np.allclose(big - errors.get("normal").logpdf(r, s), (z**4 - 2 * z**2 - 1) / 4000.0, rtol=0.05, atol=1e-5)


def test_the_published_sigma_prior_is_corominas_table_1():
    gm, sdlog = errors.published_sigma()
    text = f"lognormal({gm:.3f}, {sdlog:.2f})"
    assert text == errors.SIGMA_PUBLISHED, text
    assert 0.1 < gm < 0.2  # the scatter of log10(H/L) in published regressions


def test_student_likelihood_is_that_of_engine_runs():
    cat, _ = _synthetic(n=5)
    prob = make_problem(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(5, 30)"}, error="student")
    assert prob.names == ["phi_b", "sigma", "nu"]
    theta = np.array([[14.0, 0.08, 4.0], [19.0, 0.2, 40.0]])
    for row, got in zip(theta, prob.log_prob(theta)):
        L = [simulate(s.scenario, "coulomb", phi_b=row[0]).summary["crown_to_front_horizontal_m"] for s in prob.events]
        z = (np.log10([e.L for e in cat.events]) - np.log10(L)) / row[1]
        want = (stats.t.logpdf(z, row[2]) - math.log(row[1])).sum()
        want += stats.uniform(5, 25).logpdf(row[0]) + stats.lognorm(0.42, scale=0.159).logpdf(row[1]) + stats.gamma(2, scale=10).logpdf(row[2])
        assert got == pytest.approx(want, abs=1e-3)
    given = make_problem(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(5, 30)"}, error="student", nu=5.0)
    assert given.names == ["phi_b", "sigma"]


def test_student_predictive_has_the_t_quantiles():
    """phi_b pinned, sigma and nu given: log10(L_pred / L_model) has the t(nu) quantiles times sigma."""
    cat, L = _synthetic(n=3)
    prob = make_problem(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(15.999, 16.001)"}, sigma=0.1, error="student", nu=3.0)
    post = backanalyze(prob, 8, 300, 50, seed=1, progress=False)
    pred = predictive(post, prob, n=2000, seed=4)
    r = np.log10(pred["L_pred"] / pred["L_model"]).ravel()
    for q in (0.1, 0.25, 0.75, 0.9):
        assert np.quantile(r, q) == pytest.approx(0.1 * stats.t.ppf(q, 3.0), rel=0.1)
    assert np.mean(np.abs(r) > 0.1 * stats.norm.ppf(0.995)) > 0.02  # heavier tails than the normal (1%)


@pytest.mark.parametrize("kw, msg", [({"nu": 5.0}, "--nu"), ({"error": "student", "nu": 0.5}, r"--nu 0.5 is outside the allowed range \[1, 1000\]"),
                                     ({"error": "cauchy"}, "--error 'cauchy'"), ({"rule_priors": {"slope": None}}, "--rule-prior 'slope'"),
                                     ({"rule_priors": {"theta": None}, "rule_draws": 0}, r"--rule-draws 0 is outside the allowed range \[1, 64\]"),
                                     ({"rule_priors": {"theta": "uniform(20, 95)"}}, r"--rule-prior theta=.*allowed range of 'theta', \(0, 90\)")])
def test_bad_error_and_rule_requests_are_refused(kw, msg):
    cat, _ = _synthetic(n=4)
    with pytest.raises(ParameterError, match=msg):
        make_problem(cat, "coulomb", ["phi_b"], **kw)


def test_nu_prior_is_juarez_steel_and_gamma_priors_parse():
    p = parse_prior("nu", "gamma(2, 0.1)")
    assert p.logpdf(np.array([10.0]))[0] == pytest.approx(stats.gamma(2, scale=10).logpdf(10.0))
    assert p.logpdf(np.array([0.9]))[0] == -np.inf  # nu >= 1


# -- the rule's unknowns -----------------------------------------------------------------------
def test_rule_variants_are_a_latin_hypercube_in_the_prior():
    cat = read_catalogue("canada").subset(range(3))
    prob = make_problem(cat, "coulomb", ["phi_b"], rule_priors={"theta": "uniform(25, 45)", "length_ratio": None}, rule_draws=16)
    assert len(prob.variants) == 3 * 16 and list(np.bincount(prob.owner)) == [16, 16, 16]
    for i in range(3):
        mine = [v for v, o in zip(prob.variants, prob.owner) if o == i]
        th = np.sort([v.scenario.path.theta for v in mine])
        assert np.all((th >= 25 + 20 * np.arange(16) / 16) & (th <= 25 + 20 * (np.arange(16) + 1) / 16))  # one per stratum
        V = cat.events[i].V
        for v in mine:  # every variant keeps the event: its volume and its fall height
            p = v.scenario.params
            assert p.Omega * p.H == pytest.approx(V, rel=1e-12)
            assert p.l == pytest.approx(min(p.l, 1e9))
    again = make_problem(cat.subset([2, 0]), "coulomb", ["phi_b"], rule_priors={"theta": "uniform(25, 45)", "length_ratio": None}, rule_draws=16)
    a = [v.scenario.path.theta for v, o in zip(prob.variants, prob.owner) if o == 0]
    b = [v.scenario.path.theta for v, o in zip(again.variants, again.owner) if o == 1]
    assert a == b  # an event gets the same variants in any catalogue (every fold)


def test_marginal_likelihood_is_the_mean_over_variants():
    cat, _ = _synthetic(n=4)
    prob = make_problem(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(5, 30)"}, sigma=0.1, rule_priors={"theta": "uniform(25, 45)"}, rule_draws=6)
    theta = np.array([[13.0], [17.0]])
    got = prob.pointwise(theta)
    y_obs = np.log10([e.L for e in cat.events])
    for r, row in enumerate(theta):
        for i in range(4):
            mine = [v for v, o in zip(prob.variants, prob.owner) if o == i]
            L = np.array([simulate(v.scenario, "coulomb", phi_b=row[0]).summary["crown_to_front_horizontal_m"] for v in mine])
            want = np.log(np.mean(stats.norm.pdf(y_obs[i], np.log10(L), 0.1)))
            assert got[r, i] == pytest.approx(want, abs=1e-3)


def test_a_degenerate_rule_prior_is_the_fixed_rule():
    cat, _ = _synthetic(n=4)
    fixed = make_problem(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(5, 30)"}, sigma=0.1)
    narrow = make_problem(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(5, 30)"}, sigma=0.1, rule_priors={"theta": "uniform(34.9999999, 35.0000001)"},
                          rule_draws=3)
    theta = np.array([[12.0], [16.0], [21.0]])
    assert np.allclose(narrow.pointwise(theta), fixed.pointwise(theta), atol=1e-5)


def test_rule_unknowns_widen_the_predictive():
    """theta and the block proportions uncertain: the V-M's runout varies between variants,
    so with the same parameters and sigma the predictive interval is wider."""
    cat = read_catalogue("canada").subset(range(6))
    kw = dict(priors={"phi_b": "uniform(9.999, 10.001)", "xi": "loguniform(999, 1001)"}, sigma=0.05)
    fixed = make_problem(cat, "voellmy", ["phi_b", "xi"], **kw)
    open_ = make_problem(cat, "voellmy", ["phi_b", "xi"], rule_priors={"theta": None, "length_ratio": None, "thickness_ratio": None}, rule_draws=8, **kw)
    w = []
    for prob in (fixed, open_):
        post = backanalyze(prob, 8, 60, 20, seed=1, progress=False)
        L = predictive(post, prob, n=400, seed=2)["L_pred"]
        q = np.percentile(np.log10(L), [10, 90], axis=0)
        w.append(np.mean(q[1] - q[0]))
    assert w[0] == pytest.approx(2 * stats.norm.ppf(0.9) * 0.05, rel=0.15)
    assert w[1] > 1.1 * w[0]


# -- PSIS-LOO and compare --------------------------------------------------------------------------
def test_psis_loo_matches_the_exact_leave_one_out_of_a_conjugate_model():
    """y_i ~ N(mu, 1), flat prior: mu | y ~ N(ybar, 1/n) and y_i | y_-i ~ N(ybar_-i, 1 + 1/(n-1))."""
    rng = np.random.default_rng(0)
    n = 20
    y = rng.standard_normal(n)
    mu = y.mean() + rng.standard_normal((500, 8)) / math.sqrt(n)  # (steps, walkers) exact posterior draws
    ll = stats.norm.logpdf(y[None, None, :], mu[:, :, None], 1.0)
    res = loo.loo(ll, [f"e{i}" for i in range(n)])
    exact = sum(stats.norm.logpdf(y[i], np.delete(y, i).mean(), math.sqrt(1 + 1 / (n - 1))) for i in range(n))
    assert res["elpd_loo"] == pytest.approx(exact, abs=0.05)
    lppd = sum(stats.norm.logpdf(y[i], y.mean(), math.sqrt(1 + 1 / n)) for i in range(n))  # in-sample: y_i | y ~ N(ybar, 1 + 1/n)
    assert res["p_loo"] == pytest.approx(lppd - exact, abs=0.05)
    assert max(res["pareto_k"].values()) < 0.7


@pytest.fixture(scope="module")
def two_fits(tmp_path_factory):
    root = tmp_path_factory.mktemp("cmp")
    outs = []
    for extra in ([], ["--error", "student", "--nu", "4"]):
        out = root / ("t" if extra else "n")
        proc = cli("backanalyze", "canada", "--model", "coulomb", "--fit", "phi_b", "--walkers", "8", "--steps", "150", "--burn", "50",
                   "--out", str(out), "--quiet", "--json", *extra)
        assert proc.returncode == 0, proc.stderr
        outs.append((out, json.loads(proc.stdout)))
    return outs


def test_backanalyze_stores_the_log_likelihood_and_psis_loo(two_fits):
    import pyarrow.parquet as pq

    out, res = two_fits[0]
    t = pq.read_table(out / loo.FILE)
    assert t.num_rows == 400 and t.num_columns == 2 + 24
    lo = res["diagnostics"]["loo"]
    assert lo["elpd_loo"] < sum(np.max(np.column_stack([t[c].to_numpy() for c in t.column_names[2:]]), axis=0))  # below the in-sample best
    assert set(lo["pareto_k"]) == set(read_catalogue("canada").names)
    doc = json.loads((out / "posterior.json").read_text())
    assert doc["diagnostics"]["loo"]["elpd_loo"] == pytest.approx(lo["elpd_loo"])


def test_crossvalidate_compare_ranks_back_analyses(two_fits, tmp_path):
    dirs = [str(o) for o, _ in two_fits]
    proc = cli("crossvalidate", "--compare", *dirs, "--json", "--out", str(tmp_path / "c"))
    assert proc.returncode == 0, proc.stderr
    res = json.loads(proc.stdout)
    assert res["events"] == 24 and len(res["rows"]) == 2
    best, other = res["rows"]
    assert best["elpd_loo"] >= other["elpd_loo"] and best["tell_apart"] is None
    assert other["tell_apart"] == (abs(other["elpd_diff"]) >= 2 * other["dse"])
    for o, r in two_fits:  # the table's elpd is the one each back-analysis reported
        assert any(row["elpd_loo"] == pytest.approx(r["diagnostics"]["loo"]["elpd_loo"], abs=1e-6) for row in res["rows"])
    assert (tmp_path / "c" / "compare.txt").read_text().count("\n") >= 4
    proc = cli("crossvalidate", "--compare", dirs[0])
    assert proc.returncode == 2 and "at least two" in proc.stderr


def test_compare_refuses_back_analyses_of_other_events(two_fits, tmp_path):
    from runout.inference.workflow import run_backanalysis

    out = tmp_path / "sub"
    prob = make_problem(read_catalogue("canada").subset(range(6)), "coulomb", ["phi_b"])
    run_backanalysis(prob, out, 8, 60, 20, 0, progress=False, plots=False)
    proc = cli("crossvalidate", "--compare", str(two_fits[0][0]), str(out))
    assert proc.returncode == 2 and "other events" in proc.stderr


# -- cross-validation: folds and calibration -----------------------------------------------------------
def test_folds_partition_the_events():
    f = fold_of(24, 3, seed=1)
    assert sorted(np.bincount(f)) == [8, 8, 8]
    assert np.array_equal(f, fold_of(24, 3, seed=1)) and not np.array_equal(f, fold_of(24, 3, seed=2))
    assert np.array_equal(fold_of(7, 7, 0), np.arange(7))
    assert sorted(np.bincount(fold_of(10, 4, 0))) == [2, 2, 3, 3]
    for n, k, msg in ((24, 1, r"\[2, 24\]"), (24, 25, r"\[2, 24\]"), (5, 2, "fewer than 3"), (3, None, "at least 4")):
        with pytest.raises(ParameterError, match=msg):
            check_folds(n, k)


def test_calibration_of_a_calibrated_predictive():
    """PITs of draws from the predictive itself are uniform and the coverage is nominal."""
    rng = np.random.default_rng(0)
    pit = rng.random(4000)
    inside = {lv: np.abs(pit - 0.5) <= lv / 2 for lv in (0.5, 0.6, 0.7, 0.8, 0.9, 0.95)}
    cal = calibration(pit, inside)
    for lv, c in cal["coverage"].items():
        assert c == pytest.approx(float(lv), abs=0.03)


def test_k_fold_on_synthetic_events_is_calibrated_and_scored():
    """Events made by the C-M with normal noise of a known sigma: 3-fold predictions cover
    about their nominal levels, and a Student-t error scores no better than the normal."""
    cat, _ = _synthetic(phi_true=16.0, sigma=0.08, n=12, seed=5)
    common = dict(priors={"phi_b": "uniform(8, 26)"}, sigma=0.08, walkers=8, steps=120, burn=40, n_pred=300, progress=False, folds=3)
    res = crossvalidate(cat, "coulomb", ["phi_b"], **common)
    m = res["methods"][res["model"]]
    assert res["folds"] == 3 and {r["fold"] for r in res["per_event"]} == {0, 1, 2}
    pit = np.array(m["calibration"]["pit"])
    assert pit.min() >= 0 and pit.max() <= 1
    assert stats.kstest(pit, "uniform").pvalue > 0.01
    assert m["calibration"]["coverage"]["0.95"] >= 0.75
    assert np.isfinite(m["log_predictive_density"])
    ls = res["methods"]["least squares log(H/L) ~ log V on the fold"]
    assert "calibration" in ls and np.isfinite(ls["log_predictive_density"])


def test_crossvalidate_cli_writes_the_calibration_plot(tmp_path):
    cat, _ = _synthetic(n=6)
    f = tmp_path / "cat.csv"
    f.write_text("name,volume_m3,H_m,L_m\n" + "".join(f"{e.name},{e.V},{e.H},{e.L}\n" for e in cat.events))
    proc = cli("crossvalidate", str(f), "--model", "coulomb", "--fit", "phi_b", "--sigma", "0.05", "--folds", "2", "--walkers", "8", "--steps", "60",
               "--burn", "20", "--out", str(tmp_path / "cv"), "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert "2-fold cross-validation" in proc.stdout and "coverage of" in proc.stdout
    assert (tmp_path / "cv" / "calibration.png").stat().st_size > 0
    proc = cli("crossvalidate", str(f), "--model", "coulomb", "--fit", "phi_b", "--folds", "9", "--quiet")
    assert proc.returncode == 2 and "--folds 9" in proc.stderr


# -- covariates: partial pooling across the classes of a column ----------------------------------------
def _classed(n=8, seed=4):
    """C-M events of two classes, 'soft' with phi_b = 12 deg and 'hard' with 20 deg, small noise."""
    rng = np.random.default_rng(seed)
    V = 10 ** rng.uniform(5.5, 7.5, n)
    H = rng.uniform(300, 1000, n)
    cls = ["soft" if i % 2 else "hard" for i in range(n)]
    cat = Catalogue(tuple(Event(f"e{i}", V[i], 1.0, H[i], attrs=(("Kind", cls[i]),)) for i in range(n)))
    L = [simulate(s.scenario, "coulomb", phi_b=12.0 if c == "soft" else 20.0).summary["crown_to_front_horizontal_m"] for s, c in zip(cat.shaped(), cls)]
    return Catalogue(tuple(dataclasses.replace(e, L=float(l) * 10 ** (0.02 * rng.standard_normal())) for e, l in zip(cat.events, L)))


def test_group_by_with_no_spread_is_the_pooled_model():
    cat = _classed()
    pooled = make_problem(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(5, 30)"}, sigma=0.05)
    grouped = make_problem(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(5, 30)"}, sigma=0.05, group_by="kind")
    assert grouped.hierarchical and grouped.classes == ["hard", "soft"]
    assert grouped.names == ["mu_phi_b", "tau_phi_b", "z_phi_b_0", "z_phi_b_1"]
    theta = np.array([[16.0, 0.0, 0.7, -1.1]])
    want = pooled.log_prob(np.array([[16.0]]))[0] + stats.uniform(0, 25 / 4).logpdf(0.0) + stats.norm.logpdf([0.7, -1.1]).sum()
    assert grouped.log_prob(theta)[0] == pytest.approx(want, rel=1e-12)
    v = grouped.event_values(np.array([[16.0, 2.0, 1.0, -1.0]]))[0, 0]
    assert np.allclose(v, [18.0 if e.attr("Kind") == "hard" else 14.0 for e in cat.events])


def test_group_by_recovers_each_class_and_predicts_a_held_out_event_with_its_class():
    cat = _classed()
    prob = make_problem(cat.subset(range(1, 8)), "coulomb", ["phi_b"], {"phi_b": "uniform(5, 30)"}, sigma=0.05, group_by="Kind")
    post = backanalyze(prob, 16, 500, 200, seed=3, progress=False)
    hard, soft = (np.median(post.draws("phi_b", 1, 0, [c])[:, 0]) for c in ("hard", "soft"))
    assert hard == pytest.approx(20.0, abs=1.0) and soft == pytest.approx(12.0, abs=1.0)
    held = make_problem(cat.subset([0]), "coulomb", ["phi_b"], {"phi_b": "uniform(5, 30)"}, sigma=0.05)  # e0 is 'hard'
    L = predictive(post, held, n=400, seed=1)["L_pred"][:, 0]
    q = np.percentile(L, [10, 90])
    assert q[0] <= cat.events[0].L <= q[1]
    new = post.draws("phi_b", 1, 0, ["unknown class"])[:, 0]  # a class not fitted: the population
    assert new.std() > np.std(post.draws("phi_b", 1, 0, ["hard"])[:, 0])


def test_group_by_needs_the_column_on_every_event():
    cat = read_catalogue("canada")
    with pytest.raises(ParameterError, match=r"--group-by 'Substrate': 2 event\(s\) have no value"):
        make_problem(cat, "coulomb", ["phi_b"], group_by="Substrate")
    with pytest.raises(ParameterError, match="other columns: Area, Confinement"):
        make_problem(cat, "coulomb", ["phi_b"], group_by="Geology")
    assert make_problem(cat, "coulomb", ["phi_b"], group_by="Confinement").classes == ["Frontal", "Lateral", "Unconfined"]


def test_a_rule_prior_of_one_class_applies_to_its_events_only():
    cat = read_catalogue("canada")
    prob = make_problem(cat, "coulomb", ["phi_b"], rule_priors={"d_w_ratio@Substrate=Saturated": "uniform(0, 1)", "theta": "uniform(30, 40)"}, rule_draws=5)
    for i, e in enumerate(cat.events):
        mine = [v for v, o in zip(prob.variants, prob.owner) if o == i]
        dw = {round(v.scenario.params.d_w / v.scenario.params.H, 12) for v in mine}
        assert len(mine) == 5
        assert (len(dw) == 5) if e.attr("Substrate") == "Saturated" else (dw == {1.0})  # dry unless the class maps it
    only = make_problem(cat, "coulomb", ["phi_b"], rule_priors={"d_w_ratio@Substrate=Saturated": "uniform(0, 1)"}, rule_draws=5)
    assert len(only.variants) == 15 * 5 + 9  # the other events are not varied
    from runout.inference.backanalysis import check_rule_classes

    with pytest.raises(ParameterError, match="no event has Substrate = 'Wet'"):
        check_rule_classes(cat, {"d_w_ratio@Substrate=Wet": None})
    held = make_problem(cat.subset([0]), "coulomb", ["phi_b"], rule_priors={"d_w_ratio@Substrate=Saturated": None})  # a fold without the class
    assert len(held.variants) == 1 and cat.events[0].attr("Substrate") == "Unsaturated"
    proc = cli("crossvalidate", "canada", "--model", "coulomb", "--fit", "phi_b", "--rule-prior", "d_w_ratio@Substrate=Wet", "--quiet")
    assert proc.returncode == 2 and "no event has Substrate = 'Wet' (its classes: Bedrock, Saturated, Unsaturated)" in proc.stderr


def test_a_posterior_with_the_rule_unknowns_predicts_new_sites_with_them(tmp_path):
    """backanalyze --rule-prior writes the rule's priors into the posterior; predict on a
    catalogue of new sites (no L) draws the same variants; inputs.toml records them."""
    out = tmp_path / "ba"
    proc = cli("backanalyze", "canada", "--model", "coulomb", "--fit", "phi_b", "--rule-prior", "theta", "--rule-prior", "alpha=uniform(-2, 2)",
               "--rule-draws", "3", "--walkers", "8", "--steps", "60", "--burn", "20", "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads((out / "posterior.json").read_text())
    assert doc["settings"]["rule_priors"] == {"theta": "uniform(25, 45)", "alpha": "uniform(-2, 2)"} and doc["settings"]["rule_draws"] == 3
    assert "rule_priors" in (out / "inputs.toml").read_text()
    new = tmp_path / "new.csv"
    new.write_text("name,volume_m3,H_m\nsite A,5e6,600\nsite B,2e7,900\n")
    proc = cli("predict", str(new), "--posterior", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout)
    assert [r["name"] for r in rows] == ["site A", "site B"] and all(r["L_p10_m"] < r["L_p50_m"] < r["L_p90_m"] for r in rows)


def test_leave_one_out_with_a_class_mapping_runs_every_fold():
    """A held-out event outside the mapped class is a fold without the class: it runs once."""
    cat = _classed(n=5)
    res = crossvalidate(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(8, 26)"}, 0.05, walkers=8, steps=40, burn=10, n_pred=100, progress=False,
                        rule_priors={"d_w_ratio@Kind=soft": "uniform(0.5, 1)"}, rule_draws=3)
    assert len(res["per_event"]) == 5 and all(np.isfinite(r["log_predictive_density"]) for r in res["per_event"])
