"""Intervals for a site unlike the catalogue (issue #31): the binomial band, the warning on a
tight sigma, and the between-site term tau of a new site's predictive."""

import dataclasses
import math

import numpy as np
import pytest
from scipy import special, stats

from runout.events import Catalogue, Event, read_catalogue
from runout.inference import backanalyze, errors, make_problem, predictive
from runout.inference.backanalysis import BetweenSite, Posterior, predictive_errors
from runout.inference.priors import TAU_SITE
from runout.distributions import grouped_coverage_band
from runout.inference.workflow import compare_validations, coverage_band, crossvalidate, fold_count_pmf, predict_catalogue, sigma_check
from runout.params import ParameterError
from test_groups import _grouped  # C-M events with group offsets [log10]


def _direct_band(n, level, prob=0.9):
    """The band by summing the binomial probabilities: the smallest k with P[K <= k] >= q."""
    pmf = np.array([special.comb(n, k, exact=True) * level**k * (1 - level) ** (n - k) for k in range(n + 1)])
    cdf = np.cumsum(pmf)
    return tuple(int(np.argmax(cdf >= q - 1e-12)) / n for q in ((1 - prob) / 2, (1 + prob) / 2))


@pytest.mark.parametrize("n", [5, 24, 61])
def test_coverage_band_is_the_direct_binomial_computation(n):
    for level in (0.5, 0.8, 0.95):
        assert coverage_band(n, level) == pytest.approx(_direct_band(n, level), abs=1e-12)
    nom = np.array([0.5, 0.8, 0.95])
    lo, hi = coverage_band(n, nom)  # the plot's form: one band per level
    assert [(a, b) for a, b in zip(lo, hi)] == [coverage_band(n, float(v)) for v in nom]


def _fixed_posterior(sigma, phi=16.0, n=40, names=("phi_b", "sigma"), settings=None):
    """A posterior whose every sample is the same (phi_b, sigma)."""
    chain = np.tile(np.array([phi, sigma])[: len(names)], (n, 2, 1))
    return Posterior(list(names), chain, np.zeros((n, 2)), {"fit": ["phi_b"], "model": "coulomb", **(settings or {})})


def test_tau_widens_a_new_sites_interval_by_the_sqrt_rule():
    """Closed form on a fixed posterior: every draw's log10(L_pred / L_model) is its sigma-only
    value times sqrt(sigma^2 + tau^2) / sigma, so every interval widens by exactly that."""
    cat = Catalogue(tuple(Event(f"e{i}", v, 1.0, h) for i, (v, h) in enumerate([(1e6, 500.0), (4e7, 900.0)])))
    prob = make_problem(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(15, 17)"}, sigma=0.1)
    post = _fixed_posterior(0.1, settings={"sigma": 0.1})
    post.names = ["phi_b"]
    post.chain = post.chain[:, :, :1]
    without = predictive(post, prob, n=40, seed=3)
    tau = 0.07
    with_tau = predictive(post, prob, n=40, seed=3, between_site=BetweenSite(tau))
    assert np.array_equal(without["L_model"], with_tau["L_model"])
    r0 = np.log10(without["L_pred"] / without["L_model"])
    r1 = np.log10(with_tau["L_pred"] / with_tau["L_model"])
    assert np.allclose(r1, r0 * math.hypot(0.1, tau) / 0.1, rtol=1e-12, atol=1e-14)
    w0 = np.diff(np.log10(np.percentile(without["L_pred"], (10, 90), axis=0, method="inverted_cdf")), axis=0)
    w1 = np.diff(np.log10(np.percentile(with_tau["L_pred"], (10, 90), axis=0, method="inverted_cdf")), axis=0)
    assert np.allclose(w1 / w0, math.hypot(0.1, tau) / 0.1, rtol=1e-9)


def test_without_tau_the_predictive_errors_are_the_old_ones_bit_for_bit():
    post = _fixed_posterior(0.12)
    idx = np.arange(30)
    old = post.error.draw(np.random.default_rng([5, 7]), (30, 3), post.sigma()[idx], post.error_value("nu")[idx])
    assert np.array_equal(predictive_errors(post, idx, 3, 5), old)
    assert np.array_equal(predictive_errors(post, idx, 3, 5, BetweenSite(0.2), new_sites=np.zeros(3, bool)), old)  # no new site: sigma only


def test_student_t_analogue_scales_by_the_same_rule():
    post = _fixed_posterior(0.1, names=("phi_b", "sigma"), settings={"error": "student", "nu": 4.0})
    idx = np.arange(40)
    a = predictive_errors(post, idx, 2, 9)
    b = predictive_errors(post, idx, 2, 9, BetweenSite(0.05))
    assert np.allclose(b, a * math.hypot(0.1, 0.05) / 0.1, rtol=1e-12)


def test_tau_is_drawn_from_its_prior_and_refused_outside_its_range():
    d = BetweenSite().draws(20000, 1)
    med, sd_ln = (float(x) for x in TAU_SITE.removeprefix("lognormal(").rstrip(")").split(","))
    assert np.median(d) == pytest.approx(med, rel=0.03) and np.std(np.log(d)) == pytest.approx(sd_ln, rel=0.03)
    assert np.array_equal(BetweenSite().draws(50, 1), BetweenSite().draws(50, 1))  # deterministic under the seed
    with pytest.raises(ParameterError, match=r"--tau -0.1 is outside the allowed range \[0, 2\]"):
        BetweenSite(-0.1)


def test_the_tau_prior_is_derived_from_corominas_and_the_catalogues_groups():
    tau_a, tau_b, med, sd_ln = errors.between_site_tau()
    assert TAU_SITE == f"lognormal({med:.3f}, {sd_ln:.2f})"
    assert med == pytest.approx(math.sqrt(tau_a * tau_b)) and math.log(tau_a / med) == pytest.approx(sd_ln)
    assert 0.05 < tau_a < 0.2 and 0 < tau_b < tau_a


def test_group_spread_recovers_a_known_between_group_variance():
    """Synthetic log10(H/L) on a line, with group offsets of known sd 0.1 and noise 0.02."""
    rng = np.random.default_rng(2)
    k, m = 40, 6
    off = rng.normal(0, 0.1, k)
    ev = []
    for g in range(k):
        for j in range(m):
            V = 10 ** rng.uniform(5, 9)
            y = -0.15 - 0.06 * math.log10(V) + off[g] + rng.normal(0, 0.02)
            ev.append(Event(f"e{g}_{j}", V, 1000.0 / 10**y, 1000.0, attrs=(("Site", f"g{g}"),)))
    t2, groups = errors.group_spread(Catalogue(tuple(ev)), "Site")
    assert groups == k and math.sqrt(t2) == pytest.approx(np.std(off, ddof=1), rel=0.2)


def test_sigma_check_warns_on_a_tight_posterior_only():
    tight = _fixed_posterior(0.10)
    assert "tighter than the published scatter" in sigma_check(tight)
    assert sigma_check(_fixed_posterior(0.16)) is None
    given = _fixed_posterior(0.05, names=("phi_b",))
    assert sigma_check(given) is None  # sigma given, not learnt


def test_leave_one_group_out_with_tau_returns_inside_the_band_and_without_falls_below():
    """Between-group offsets of sd 0.1 (drawn), within-group noise 0.03 and sigma given at it:
    the held-out groups are covered as a calibrated 80% interval would be only with tau = 0.1."""
    offsets = np.random.default_rng(11).normal(0.0, 0.1, 6)
    cat = _grouped(offsets, per_group=4, noise=0.03, seed=1)
    common = dict(walkers=8, steps=40, burn=20, n_pred=200, progress=False)
    prior = {"phi_b": "uniform(15.9, 16.1)"}
    logo = crossvalidate(cat, "coulomb", ["phi_b"], prior, 0.03, groups="Site", between_site=BetweenSite(0.1), **common)
    loo = crossvalidate(cat.subset(range(8)), "coulomb", ["phi_b"], prior, 0.03, **common)
    cmp = compare_validations(loo, logo)
    lo, hi = coverage_band(len(cat))
    assert lo <= cmp["logo"]["coverage_80"] <= hi
    assert cmp["logo_sigma_only"]["coverage_80"] < lo
    assert cmp["logo"]["rmse"] == pytest.approx(cmp["logo_sigma_only"]["rmse"], abs=0.02)  # tau widens; the median barely moves


def test_leave_one_out_is_unchanged_by_tau():
    cat = _grouped([0.0, 0.05], per_group=3, noise=0.03, seed=1)
    common = dict(walkers=8, steps=30, burn=10, n_pred=100, progress=False)
    a = crossvalidate(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(12, 20)"}, None, **common)
    b = crossvalidate(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(12, 20)"}, None, between_site=BetweenSite(0.3), **common)
    assert a["per_event"] == b["per_event"] and a["methods"] == b["methods"]


def test_predict_catalogue_adds_tau_to_new_sites_only():
    cat = read_catalogue("canada").subset(range(4))
    prob = make_problem(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(15.999, 16.001)"}, sigma=0.1)  # phi_b pinned: the sqrt rule holds
    post = backanalyze(prob, 8, 20, 10, seed=0, progress=False)
    new = Catalogue(tuple(dataclasses.replace(e, name=e.name + " (new)") if i % 2 else e for i, e in enumerate(cat.events)))
    with_tau = predict_catalogue(post, new, 200, 2, BetweenSite(0.2))
    without = predict_catalogue(post, new, 200, 2, None)
    assert [r["between_site"] for r in with_tau] == [False, True, False, True]
    for r1, r0 in zip(with_tau, without):
        w1, w0 = math.log10(r1["L_p90_m"] / r1["L_p10_m"]), math.log10(r0["L_p90_m"] / r0["L_p10_m"])
        if r1["between_site"]:
            assert w1 == pytest.approx(w0 * math.hypot(0.1, 0.2) / 0.1, rel=1e-3)
        else:
            assert w1 == w0


def test_a_map_from_a_posterior_moves_each_front_by_the_predictive_error(tmp_path):
    """The map's predictive: the front moves by L (10^eps - 1), eps with tau by the sqrt rule."""
    from runout.inference.workflow import run_backanalysis
    from runout.maps import MapRun

    cat = read_catalogue("canada").subset(range(3))
    prob = make_problem(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(10, 20)"}, sigma=0.1)
    run_backanalysis(prob, tmp_path / "ba", 8, 20, 10, 0, progress=False, plots=False)
    maps = {k: MapRun("frank-1903-dem", "coulomb", 20, 0, "steepest", posterior=tmp_path / "ba", **kw)
            for k, kw in (("tau", {"tau": 0.2}), ("sigma", {"between_site": False}))}
    assert maps["tau"].name != maps["sigma"].name  # a chunk of one is never resumed as the other
    draws = np.arange(20) % 5
    L = np.full(20, 2000.0)
    r = {k: np.log10((L + m._predictive_shift(0, draws, np.arange(20), L)) / L) for k, m in maps.items()}
    assert np.allclose(r["tau"], r["sigma"] * math.hypot(0.1, 0.2) / 0.1, rtol=1e-12)
    chunk = maps["tau"].run_chunk(0)
    assert chunk["reach"].sum() > 0
    with pytest.raises(ParameterError, match="apply to a map from a posterior"):
        MapRun("frank-1903-dem", "coulomb", 20, 0, "steepest", tau=0.1)


def test_grouped_band_is_the_binomial_band_for_one_event_per_fold():
    for n in (6, 24, 50):
        assert grouped_coverage_band([[0.2, 0.8]] * n) == pytest.approx(coverage_band(n), abs=1e-12)
        assert grouped_coverage_band([stats.binom.pmf(np.arange(n + 1), n, 0.8)]) == pytest.approx(coverage_band(n), abs=1e-12)


def test_fold_count_pmf_is_the_shared_offset_mixture_of_binomials():
    """A fixed posterior (sigma 0.1), tau 0.08 and 5 events at their marginal 80% intervals:
    the count inside is binomial(5, p(delta)) mixed over delta ~ N(0, tau), by quadrature."""
    sigma, tau, ne, draws = 0.1, 0.08, 5, 20000
    post = _fixed_posterior(sigma, n=draws // 2)
    half = stats.norm.ppf(0.9) * math.hypot(sigma, tau)
    pr = {"draws": np.arange(draws), "L_model": np.full((draws, ne), 1000.0)}
    lo, hi = np.full(ne, 1000.0 * 10**-half), np.full(ne, 1000.0 * 10**half)
    pmf = fold_count_pmf(post, pr, lo, hi, BetweenSite(tau), seed=5)
    d, w = np.polynomial.hermite_e.hermegauss(60)
    p = stats.norm.cdf((half - tau * d) / sigma) - stats.norm.cdf((-half - tau * d) / sigma)
    exact = (w[:, None] * stats.binom.pmf(np.arange(ne + 1)[None, :], ne, p[:, None])).sum(axis=0) / w.sum()
    assert pmf == pytest.approx(exact, abs=0.012)
    assert exact @ np.arange(ne + 1) == pytest.approx(0.8 * ne, rel=1e-6)  # marginally calibrated
    indep = fold_count_pmf(post, pr, lo, hi, None, seed=5)  # no shared offset: binomial at the sigma-only coverage
    p0 = 2 * stats.norm.cdf(half / sigma) - 1
    assert indep == pytest.approx(stats.binom.pmf(np.arange(ne + 1), ne, p0), abs=0.012)


def test_leave_one_group_out_band_widens_with_a_shared_offset():
    """Offsets of sd 0.1 shared by groups of 4, sigma 0.03: the coverage count clusters by group, so the
    band of the joint predictive is wider than the binomial band of 24 independent events."""
    offsets = np.random.default_rng(11).normal(0.0, 0.1, 6)
    cat = _grouped(offsets, per_group=4, noise=0.03, seed=1)
    common = dict(walkers=8, steps=40, burn=20, n_pred=200, progress=False)
    logo = crossvalidate(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(15.9, 16.1)"}, 0.03, groups="Site", between_site=BetweenSite(0.1), **common)
    lo, hi = coverage_band(len(cat))
    jlo, jhi = logo["methods"][logo["model"]]["band_80"]
    assert jhi - jlo > hi - lo + 0.1 and jlo <= logo["methods"][logo["model"]]["coverage_80"] <= jhi
    slo, shi = logo["methods"][f"{logo['model']}, sigma only"]["band_80"]  # phi_b pinned, no offset: near independent
    assert slo == pytest.approx(lo, abs=1.01 / 24) and shi == pytest.approx(hi, abs=1.01 / 24)


def test_one_default_between_site_for_python_and_cli():
    import inspect

    from runout import cli
    from runout.inference.backanalysis import NEW_SITE
    from runout.inference.workflow import predict_case

    for f in (crossvalidate, predict_catalogue, predict_case):
        assert inspect.signature(f).parameters["between_site"].default is NEW_SITE
    args = cli.build_parser().parse_args(["crossvalidate", "canada", "--model", "coulomb", "--fit", "phi_b", "--groups", "Confinement"])
    assert cli._between_site(args) is NEW_SITE
    assert cli._between_site(cli.build_parser().parse_args(["crossvalidate", "canada", "--fit", "phi_b", "--groups", "x", "--no-between-site"])) is None
