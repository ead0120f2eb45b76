"""Catalogues, the event rule, the back-analysis (likelihood, sampler, predictive), leave-one-out, predict."""

import dataclasses
import json
import math
import subprocess
import sys

import numpy as np
import pytest
from scipy import stats

from runout import simulate
from runout.events import Catalogue, Event, EventRule, read_catalogue
from runout.inference import backanalyze, make_problem, parse_prior, predictive
from runout.inference.backanalysis import intervals
from runout.inference.workflow import crossvalidate, empirical_predictions, skill
from runout.params import ParameterError, Params


def cli(*args):
    return subprocess.run([sys.executable, "-m", "runout.cli", *args], capture_output=True, text=True, timeout=600)


# -- the catalogue and the event rule -------------------------------------------------------
def test_builtin_catalogue_reads_the_shipped_file_unchanged():
    cat = read_catalogue("canada")
    assert len(cat) == 24 and len(set(cat.names)) == 24
    frank = cat.events[cat.names.index("Frank Slide")]
    assert (frank.H, frank.L, frank.V) == (760.0, 3080.0, 36.5e6)  # Volume column in 10^6 m3
    assert "Vulcan Creek" in cat.names  # the trailing blank of the file is stripped


@pytest.mark.parametrize("rule", [EventRule(), EventRule(theta=45.0, length_ratio=2.0, thickness_ratio=0.2), EventRule(theta=28.0, d_w_ratio=0.5)])
def test_rule_puts_the_crown_at_the_fall_height_and_keeps_the_volume(rule):
    """On a flat runout, the crown-to-front drop of any run that leaves the slope is H exactly."""
    cat = read_catalogue("canada").with_rule(**dataclasses.asdict(rule))
    for se in cat.shaped()[:8]:
        p = se.scenario.params
        assert p.Omega * p.H == pytest.approx(se.event.V, rel=1e-12)
        assert p.d_w == pytest.approx(rule.d_w_ratio * p.H, rel=1e-12)
        assert se.scenario.path.L >= 0.5 * p.l - 1e-9
        r = simulate(se.scenario, "coulomb", phi_b=10.0).summary
        assert r["front_beyond_toe_m"] > 0
        assert r["crown_to_front_drop_m"] == pytest.approx(se.event.H, rel=1e-9)


def test_rule_shortens_a_block_longer_than_the_slope():
    rule = EventRule()
    l, hb, _ = rule.block(4.5e8)
    sc, short = rule.scenario("big", 830.0, 4.5e8, Params())
    assert short and sc.params.l < l
    assert sc.path.L == pytest.approx(0.5 * sc.params.l)  # the front starts at the toe
    assert sc.params.Omega * sc.params.H == pytest.approx(4.5e8)
    _, short = rule.scenario("small", 830.0, 1e6, Params())
    assert not short


@pytest.mark.parametrize("bad, msg", [({"theta": 95.0}, "'theta'"), ({"alpha": -40.0}, "'alpha'"), ({"length_ratio": 0.0}, "'length_ratio'"),
                                      ({"d_w_ratio": 1.5}, "'d_w_ratio'")])
def test_rule_rejects_values_outside_its_ranges(bad, msg):
    with pytest.raises(ParameterError, match=msg):
        EventRule(**bad)


@pytest.mark.parametrize("text, msg", [
    ("name,volume_m3,H_m\nA,1e6,300\n", "lacks L_m"),
    ("name,volume_m3,H_m,L_m\nA,1e6,300,900\nA,2e6,300,900\n", "appears twice"),
    ("name,volume_m3,H_m,L_m\nA,-1e6,300,900\n", "line 2: the volume must be a positive"),
    ("name,volume_m3,H_m,L_m\nA,1e6,abc,900\n", "line 2: the fall height H must be a number"),
    ("name,volume_m3,H_m,L_m\n,1e6,300,900\n", "line 2: the event has no name"),
    ("name,volume_m3,H_m,L_m\nA,1e6,300\n", "line 2: 3 values for 4 columns"),
    ("name,volume_m3,H_m,L_m\n", "holds no event"),
])
def test_bad_catalogues_are_refused_with_the_file_and_line(tmp_path, text, msg):
    f = tmp_path / "cat.csv"
    f.write_text(text)
    with pytest.raises(ParameterError, match=msg) as exc:
        read_catalogue(f)
    assert "cat.csv" in str(exc.value)


def test_catalogue_files_that_are_not_files(tmp_path):
    with pytest.raises(ParameterError, match="is a directory"):
        read_catalogue(tmp_path)
    with pytest.raises(ParameterError, match="not found"):
        read_catalogue(tmp_path / "none.csv")
    (tmp_path / "bin.csv").write_bytes(b"\xff\xfe\x00n\x00a")
    with pytest.raises(ParameterError, match="not UTF-8"):
        read_catalogue(tmp_path / "bin.csv")


def test_toml_catalogue_with_a_rule_and_a_case_file(tmp_path):
    (tmp_path / "slope.toml").write_text('l = 100.0\nH = 25.0\nOmega = 750.0\n[path]\nkind = "planes"\ntheta = 38.0\nL = 800.0\n')
    (tmp_path / "cat.toml").write_text(
        '[rule]\ntheta = 40.0\n\n[[event]]\nname = "A"\nvolume_m3 = 1e6\nH_m = 400.0\nL_m = 1300.0\n\n'
        '[[event]]\nname = "B"\nvolume_m3 = 18750.0\nL_m = 1500.0\ncase = "slope.toml"\n')
    cat = read_catalogue(tmp_path / "cat.toml")
    assert cat.rule.theta == 40.0
    a, b = cat.shaped()
    assert a.scenario.path.theta == 40.0
    assert b.scenario.path.theta == 38.0 and b.scenario.params.l == 100.0
    (tmp_path / "bad.toml").write_text('[[event]]\nname = "B"\nvolume_m3 = 2e6\nL_m = 1500.0\ncase = "slope.toml"\n')
    with pytest.raises(ParameterError, match="differs from its case file"):
        read_catalogue(tmp_path / "bad.toml").shaped()


def test_a_csv_catalogue_of_case_files_needs_no_fall_height_column(tmp_path):
    """The fall height only feeds the event rule: a CSV whose events all have case files may
    leave out H_m (before 2026-12-18 its header was refused); a row without a case still needs it."""
    (tmp_path / "slope.toml").write_text('l = 100.0\nH = 25.0\nOmega = 750.0\n[path]\nkind = "planes"\ntheta = 38.0\nL = 800.0\n')
    (tmp_path / "cat.csv").write_text("name,volume_m3,L_m,case\nB,18750,1500,slope.toml\n")
    (b,) = read_catalogue(tmp_path / "cat.csv").shaped()
    assert b.scenario.path.theta == 38.0 and b.event.H is None
    (tmp_path / "mixed.csv").write_text("name,volume_m3,L_m,case\nB,18750,1500,slope.toml\nA,1e6,1300,\n")
    with pytest.raises(ParameterError, match="mixed.csv', line 3: the fall height H is missing; the event rule needs it where an event has no case file"):
        read_catalogue(tmp_path / "mixed.csv")
    (tmp_path / "nocase.csv").write_text("name,volume_m3,L_m\nA,1e6,1300\n")
    with pytest.raises(ParameterError, match="lacks H_m"):
        read_catalogue(tmp_path / "nocase.csv")


def test_the_autocorrelation_time_is_flagged_on_a_chain_too_short_to_trust_it():
    """emcee's test (at least 50 times the autocorrelation time): on a standard normal, 40 steps
    are flagged and 3000 are not; the estimate of the long chain is a few tens of steps (the
    stretch move's on a 2-D Gaussian), and a chain of one step has none."""
    import emcee

    from runout.inference.backanalysis import _autocorr

    rng = np.random.default_rng(3)
    s = emcee.EnsembleSampler(16, 2, lambda x: -0.5 * np.sum(x ** 2, axis=1), vectorize=True)
    s.random_state = np.random.RandomState(3).get_state()
    s.run_mcmc(rng.normal(size=(16, 2)), 1)
    tau, ok = _autocorr(s, 0, 2)
    assert np.all(np.isnan(tau)) and not ok
    s.run_mcmc(None, 39)
    assert not _autocorr(s, 0, 2)[1]
    s.run_mcmc(None, 2960)
    tau, ok = _autocorr(s, 0, 2)
    assert ok and np.all((5 < tau) & (tau < 60)), tau


# -- priors -------------------------------------------------------------------------------
def test_priors_parse_and_are_truncated_to_the_allowed_range():
    p = parse_prior("phi_b", "normal(20, 50)")
    assert p.logpdf(np.array([-1.0, 0.0]))[0] == -np.inf and p.logpdf(np.array([20.0]))[0] == pytest.approx(stats.norm(20, 50).logpdf(20))
    draws = p.sample(np.random.default_rng(1), 2000)
    assert draws.min() > 0 and draws.max() <= 89
    lu = parse_prior("xi", "loguniform(10, 1000)")
    assert lu.logpdf(np.array([100.0]))[0] == pytest.approx(stats.loguniform(10, 1000).logpdf(100))


@pytest.mark.parametrize("name, text, msg", [("phi_b", "uniform(0, 95)", "leaves the allowed range"), ("phi_b", "beta(1, 2)", "KIND"),
                                             ("nu", "gamma(0, 0.1)", "positive rate and shape"), ("nu", "uniform(0.5, 10)", "allowed range"),
                                             ("xi", "loguniform(0, 10)", "low > 0"), ("phi_b", "uniform(30, 20)", "low < high"),
                                             ("sigma", "normal(0.1, -1)", "positive")])
def test_bad_priors_are_refused(name, text, msg):
    with pytest.raises(ParameterError, match=msg):
        parse_prior(name, text)


# -- the likelihood -------------------------------------------------------------------------
def _synthetic(phi_true=16.0, sigma=0.05, n=10, seed=3):
    """Events whose runouts are the C-M's at phi_true with log-normal noise."""
    rng = np.random.default_rng(seed)
    V = 10 ** rng.uniform(5.5, 7.5, n)
    H = rng.uniform(300, 1000, n)
    cat = Catalogue(tuple(Event(f"e{i}", V[i], 1.0, H[i]) for i in range(n)))
    L = np.array([simulate(s.scenario, "coulomb", phi_b=phi_true).summary["crown_to_front_horizontal_m"] for s in cat.shaped()])
    L_obs = L * 10 ** (sigma * rng.standard_normal(n))
    return Catalogue(tuple(dataclasses.replace(e, L=float(l)) for e, l in zip(cat.events, L_obs))), L


def test_log_posterior_is_the_normal_likelihood_of_engine_runs():
    """The batch likelihood against scipy.stats.norm on runs of the single-run engine."""
    cat, _ = _synthetic()
    prob = make_problem(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(5, 30)"}, sigma=None)
    theta = np.array([[14.0, 0.08], [19.0, 0.2]])
    lp = prob.log_prob(theta)
    for row, got in zip(theta, lp):
        L = [simulate(s.scenario, "coulomb", phi_b=row[0]).summary["crown_to_front_horizontal_m"] for s in prob.events]
        want = stats.norm.logpdf(np.log10([e.L for e in cat.events]), np.log10(L), row[1]).sum()
        want += stats.uniform(5, 25).logpdf(row[0]) + stats.lognorm(0.42, scale=0.159).logpdf(row[1])
        assert got == pytest.approx(want, abs=1e-3)


def test_members_that_do_not_start_or_never_stop_have_zero_likelihood():
    cat, _ = _synthetic(n=4)
    prob = make_problem(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(1, 60)"}, sigma=0.1)
    assert prob.log_prob(np.array([[50.0]]))[0] == -np.inf  # phi_b > theta = 35 deg: held at the start
    assert np.isfinite(prob.log_prob(np.array([[15.0]]))[0])
    down = cat.with_rule(alpha=-10.0)  # a runout slope descending at 10 deg
    prob = make_problem(down, "coulomb", ["phi_b"], {"phi_b": "uniform(1, 60)"}, sigma=0.1)
    assert prob.log_prob(np.array([[5.0]]))[0] == -np.inf  # tan 5 < tan 10: it never stops


def test_sampler_matches_the_posterior_by_quadrature_and_recovers_the_truth():
    """One parameter, fixed sigma: the posterior mean and sd by emcee against a 1-D grid."""
    cat, _ = _synthetic(phi_true=16.0, sigma=0.05)
    prob = make_problem(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(8, 26)"}, sigma=0.05)
    grid = np.linspace(8, 26, 721)
    lp = prob.log_prob(grid[:, None])
    w = np.exp(lp - lp.max())
    w /= w.sum()
    mean = (w * grid).sum()
    sd = math.sqrt((w * (grid - mean) ** 2).sum())
    post = backanalyze(prob, nwalkers=16, nsteps=700, burn=200, seed=2, progress=False)
    x = post.column("phi_b")
    assert abs(x.mean() - mean) < 0.1 * sd
    assert x.std() == pytest.approx(sd, rel=0.1)
    assert abs(mean - 16.0) < 3 * sd  # the truth lies in the posterior


def test_backanalysis_is_deterministic_under_its_seed():
    cat, _ = _synthetic(n=5)
    prob = make_problem(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(8, 26)"})
    a = backanalyze(prob, 8, 60, 10, seed=5, progress=False)
    b = backanalyze(prob, 8, 60, 10, seed=5, progress=False)
    c = backanalyze(prob, 8, 60, 10, seed=6, progress=False)
    assert np.array_equal(a.chain, b.chain) and not np.array_equal(a.chain, c.chain)


def test_predictive_adds_the_observation_error():
    """With sigma fixed and the model's runout exact, the predictive's log10 spread is sigma."""
    cat, L = _synthetic(n=3)
    prob = make_problem(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(15.999, 16.001)"}, sigma=0.1)
    post = backanalyze(prob, 8, 120, 20, seed=1, progress=False)
    pred = predictive(post, prob, n=960, seed=4)
    r = np.log10(pred["L_pred"] / L[None, :])
    assert np.abs(np.log10(pred["L_model"] / L[None, :])).max() < 1e-4
    assert r.std() == pytest.approx(0.1, rel=0.08)
    q = intervals(pred["L_pred"])
    assert (q[0] < q[1]).all() and (q[1] < q[2]).all()


def test_fit_requests_are_checked():
    cat, _ = _synthetic(n=4)
    with pytest.raises(ParameterError, match="does not read it"):
        make_problem(cat, "coulomb", ["xi"])
    with pytest.raises(ParameterError, match="not a material parameter"):
        make_problem(cat, "coulomb", ["theta"])
    with pytest.raises(ParameterError, match="come from each event"):
        make_problem(cat, "coulomb", ["H"])
    with pytest.raises(ParameterError, match="no default prior"):
        make_problem(cat, "general", ["nu_s"])
    with pytest.raises(ParameterError, match="--sigma"):
        make_problem(cat, "coulomb", ["phi_b"], sigma=3.0)
    prob = make_problem(cat, "coulomb", ["phi_b"])
    with pytest.raises(ParameterError, match="even"):
        backanalyze(prob, 7, 10, 2, progress=False)
    with pytest.raises(ParameterError, match="--burn"):
        backanalyze(prob, 8, 10, 10, progress=False)


# -- cross-validation and the empirical relations ------------------------------------------------
def test_fold_least_squares_uses_only_the_training_events():
    cat = read_catalogue("canada")
    test = cat.subset([3])
    train = cat.subset([i for i in range(len(cat)) if i != 3])
    p = empirical_predictions(train, test)["least squares log(H/L) ~ log V on the fold"]
    x = np.log10([e.V for e in train.events])
    y = np.log10([e.H / e.L for e in train.events])
    b, a = np.polyfit(x, y, 1)
    e = test.events[0]
    assert p["p50"][0] == pytest.approx(e.H / 10 ** (a + b * math.log10(e.V)), rel=1e-12)
    assert p["p10"][0] < p["p50"][0] < p["p90"][0]


def test_corominas_interval_is_its_95_percent_limit_scaled_to_80():
    cat = read_catalogue("canada").subset([0])
    from runout.empirical import corominas_line

    line = corominas_line("Rockfalls / All")
    p = empirical_predictions(read_catalogue("canada"), cat)["Corominas (1996) Rockfalls / All"]
    e = cat.events[0]
    width = math.log10(p["p90"][0] / p["p10"][0])
    assert width == pytest.approx(2 * line.CL * stats.norm.ppf(0.9) / stats.norm.ppf(0.975), rel=1e-12)
    assert p["p50"][0] == pytest.approx(e.H / line.f(e.V), rel=1e-12)


def test_skill_metrics():
    s = skill(np.array([0.1, -0.1, 0.3]), np.array([True, False, True]))
    assert s["bias"] == pytest.approx(0.1) and s["rmse"] == pytest.approx(math.sqrt(0.11 / 3))
    assert s["median_abs_error"] == pytest.approx(0.1) and s["coverage_80"] == pytest.approx(2 / 3)


def test_leave_one_out_on_synthetic_events_has_skill():
    """Events made by the C-M itself: the C-M's leave-one-out error is about the noise."""
    cat, _ = _synthetic(phi_true=16.0, sigma=0.05, n=6)
    res = crossvalidate(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(8, 26)"}, 0.05, walkers=8, steps=150, burn=50, n_pred=200, progress=False)
    m = res["methods"][res["model"]]
    assert m["rmse"] < 0.1
    assert len(res["per_event"]) == 6 and {"p10_m", "p50_m", "p90_m", "inside_80"} <= set(res["per_event"][0])
    assert res["best_empirical"] in res["methods"]


# -- the command line: backanalyze, predict ----------------------------------------------------------
@pytest.fixture(scope="module")
def posterior_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("ba") / "post"
    proc = cli("backanalyze", "canada", "--model", "coulomb", "--fit", "phi_b", "--walkers", "8", "--steps", "120", "--burn", "40",
               "--out", str(out), "--quiet", "--json")
    assert proc.returncode == 0, proc.stderr
    return out, json.loads(proc.stdout)


def test_backanalyze_writes_samples_summary_and_plots(posterior_dir):
    out, res = posterior_dir
    for f in ("posterior.parquet", "posterior.json", "predictions.csv", "corner.png", "observed_vs_predicted.png"):
        assert (out / f).stat().st_size > 0, f
    assert set(res["summary"]) == {"phi_b", "sigma"} and {"r_hat", "ess_bulk"} <= set(res["summary"]["phi_b"])
    import pyarrow.parquet as pq

    assert pq.read_table(out / "posterior.parquet").num_rows == 8 * 80


def test_predict_a_catalogue_prints_one_object_per_event(posterior_dir):
    out, _ = posterior_dir
    proc = cli("predict", "canada", "--posterior", str(out), "--n", "100", "--json")
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout)
    assert len(rows) == 24 and set(rows[0]) == {"name", "L_p10_m", "L_p50_m", "L_p90_m", "L_observed_m", "between_site", "own"}
    assert not any(r["between_site"] for r in rows) and all(r["own"] for r in rows)  # the posterior's own events: no between-site term
    assert all(r["L_observed_m"] > 0 for r in rows)  # the catalogue's L, beside the prediction
    assert all(r["L_p10_m"] <= r["L_p50_m"] <= r["L_p90_m"] for r in rows)


def test_predict_a_case_through_the_ensemble(posterior_dir, tmp_path):
    from runout.inference.outputs import load_posterior
    from runout.inference.workflow import predict_case

    out, _ = posterior_dir
    res = predict_case("paper-fig8", out, n=300, seed=1, out=tmp_path, progress=False)
    p = np.array(res["exceedance"]["probability"])
    assert np.all(np.diff(p) <= 0) and p[-1] == 0.0
    assert res["L_p10_m"] <= res["L_p50_m"] <= res["L_p90_m"]
    import pyarrow.parquet as pq

    t = pq.read_table(tmp_path / res["ensemble"].split("/")[-1] / "members.parquet").to_pydict()
    post = load_posterior(out)
    assert set(np.asarray(t["phi_b"])) <= set(post.column("phi_b"))  # the inputs are posterior samples, jointly


@pytest.mark.parametrize("args, msg", [
    (["--fit", "xi", "--model", "coulomb"], "--fit 'xi'"),
    (["--fit", "phi_b", "--prior", "phi_b=beta(1,2)"], "--prior phi_b"),
    (["--fit", "phi_b", "--walkers", "7"], "--walkers"),
    (["--fit", "phi_b", "--rule", "theta=100"], "'theta'"),
    (["--fit", "phi_b", "--set", "nonsense=1"], "unknown parameter"),
])
def test_backanalyze_bad_requests_exit_2_with_one_line(args, msg):
    proc = cli("backanalyze", "canada", "--quiet", *args)
    assert proc.returncode == 2 and msg in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_backanalyze_out_that_is_a_file_is_refused_before_computing(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    proc = cli("backanalyze", "canada", "--fit", "phi_b", "--out", str(f))
    assert proc.returncode == 2 and "is not a directory" in proc.stderr
    proc = cli("predict", "canada", "--posterior", str(tmp_path))
    assert proc.returncode == 2 and "not a back-analysis folder" in proc.stderr


# -- the hierarchical option -------------------------------------------------------------------
def test_hierarchical_with_no_spread_is_the_pooled_model():
    """tau = 0: every event gets mu; the log posterior is the pooled one plus the priors of tau and z."""
    cat, _ = _synthetic(n=5)
    pooled = make_problem(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(5, 30)"}, sigma=0.1)
    hier = make_problem(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(5, 30)"}, sigma=0.1, hierarchical=True)
    assert hier.names == ["mu_phi_b", "tau_phi_b"] + [f"z_phi_b_{i}" for i in range(5)]
    z = np.array([0.3, -1.2, 0.0, 2.0, -0.5])
    theta = np.concatenate([[17.0, 0.0], z])[None, :]
    assert np.array_equal(hier.event_values(theta)[0, 0], np.full(5, 17.0))
    want = pooled.log_prob(np.array([[17.0]]))[0] + stats.uniform(0, 25 / 4).logpdf(0.0) + stats.norm.logpdf(z).sum()
    assert hier.log_prob(theta)[0] == pytest.approx(want, rel=1e-12)


def test_hierarchical_population_of_a_log_uniform_prior_is_on_a_log_scale():
    cat, _ = _synthetic(n=3)
    hier = make_problem(cat, "voellmy", ["xi"], {"xi": "loguniform(100, 1000)"}, sigma=0.1, hierarchical=True)
    assert (hier.priors["mu_xi"].kind, hier.priors["mu_xi"].args) == ("uniform", (2.0, 3.0))
    v = hier.event_values(np.array([[2.5, 0.1, 1.0, 0.0, -1.0]]))[0, 0]
    assert v == pytest.approx(10 ** np.array([2.6, 2.5, 2.4]), rel=1e-12)


def test_a_new_site_draws_from_the_population():
    from runout.inference.backanalysis import Posterior

    S = 4000
    chain = np.column_stack([np.full(S, 18.0), np.full(S, 2.0)]).reshape(S, 1, 2)
    post = Posterior(["mu_phi_b", "tau_phi_b"], chain, np.zeros((S, 1)),
                     {"fit": ["phi_b"], "hierarchical": True, "population": {"phi_b": {"log": False, "lo": 2.0, "hi": 40.0}}})
    d = post.draws("phi_b", sites=3)
    assert d.shape == (S, 3)
    assert d.mean() == pytest.approx(18.0, abs=0.1) and d.std() == pytest.approx(2.0, rel=0.05)
    assert abs(np.corrcoef(d[:, 0], d[:, 1])[0, 1]) < 0.05  # independent sites
