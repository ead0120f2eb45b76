"""One vocabulary of uncertain inputs (runout.distributions): every family against scipy.stats,
truncation, one grammar for TOML and the command line, refusals in one line, the posterior's
samples, and the numbers of the code before the merge (tests/data/distributions_golden.json)."""

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from runout.distributions import DENSITIES, KINDS, SPELLED, Distribution, Samples, parse
from runout.ensemble import parse_spec
from runout.inference.priors import parse_prior
from runout.params import ParameterError

DATA = Path(__file__).parent / "data"

# each family with a density, its arguments, and the same distribution built directly in scipy
FAMILIES = [
    ("uniform", (2.0, 40.0), stats.uniform(2.0, 38.0)),
    ("loguniform", (1e3, 1e9), stats.loguniform(1e3, 1e9)),
    ("normal", (18.0, 2.0), stats.norm(18.0, 2.0)),
    ("lognormal", (0.05, 0.4), stats.lognorm(0.4, scale=0.05)),
    ("triangular", (0.1, 0.3, 0.9), stats.triang(0.25, loc=0.1, scale=0.8)),
    ("gamma", (2.0, 0.1), stats.gamma(2.0, scale=10.0)),
]


def test_every_family_with_a_density_is_tested():
    assert {f[0] for f in FAMILIES} == set(DENSITIES)


@pytest.mark.parametrize("kind, args, ref", FAMILIES, ids=[f[0] for f in FAMILIES])
def test_untruncated_pdf_cdf_ppf_are_scipys(kind, args, ref):
    d = Distribution("x", kind, args)
    u = np.linspace(0.001, 0.999, 41)
    x = ref.ppf(u)
    np.testing.assert_allclose(d.ppf(u), x, rtol=1e-12)
    np.testing.assert_allclose(d.cdf(x), u, rtol=1e-9)
    np.testing.assert_allclose(d.pdf(x), ref.pdf(x), rtol=1e-12)
    np.testing.assert_allclose(d.logpdf(x), ref.logpdf(x), rtol=1e-12)
    assert d.mass == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("kind, args, ref", FAMILIES, ids=[f[0] for f in FAMILIES])
def test_truncation_is_the_conditional_distribution(kind, args, ref):
    lo, hi = ref.ppf(0.2), ref.ppf(0.7)  # keep the middle half of the mass
    d = Distribution("x", kind, args, lo, hi)
    assert d.mass == pytest.approx(0.5, rel=1e-9)
    x = np.linspace(lo, hi, 25)
    np.testing.assert_allclose(d.pdf(x), ref.pdf(x) / 0.5, rtol=1e-9)  # integrates to one on [lo, hi]
    np.testing.assert_allclose(d.cdf(x), (ref.cdf(x) - 0.2) / 0.5, atol=1e-12)
    np.testing.assert_allclose(np.exp(d.logpdf(x)) / d.mass, d.pdf(x), rtol=1e-12)  # logpdf: up to the constant
    u = np.linspace(0.0, 1.0, 21)
    np.testing.assert_allclose(d.ppf(u), ref.ppf(0.2 + 0.5 * u), rtol=1e-9)
    np.testing.assert_allclose(d.cdf(d.ppf(u)), u, atol=1e-9)  # ppf inverts cdf
    outside = np.array([lo - 1e-3 * abs(lo) - 1e-9, hi + 1e-3 * abs(hi) + 1e-9])
    assert np.all(d.pdf(outside) == 0) and np.all(d.logpdf(outside) == -np.inf)
    assert np.array_equal(d.cdf(outside), [0.0, 1.0])
    draws = d.sample(np.random.default_rng(0), 4000)
    assert draws.min() >= lo and draws.max() <= hi
    assert stats.kstest(draws, d.cdf).pvalue > 1e-3


def test_fixed_and_posterior_index_have_quantiles_only():
    assert np.array_equal(Distribution("x", "fixed", (3.5,)).ppf(np.array([0.0, 0.7])), [3.5, 3.5])
    idx = Distribution("posterior_draw", "posterior", (4,), 0.0, 3.0).ppf(np.array([0.0, 0.249, 0.25, 0.999]))
    assert np.array_equal(idx, [0, 0, 1, 3])  # each of the 4 samples on a quarter of [0, 1)
    with pytest.raises(ValueError, match="no density"):
        Distribution("x", "fixed", (3.5,)).pdf(3.5)


# -- the grammar ---------------------------------------------------------------------------
@pytest.mark.parametrize("spelling", ["normal(18, 2)", " normal ( 18 , 2 ) ", "normal(mean=18, sd=2)", "normal(sd=2, mean=18)",
                                      "normal(18, sd=2)", {"dist": "normal", "mean": 18, "sd": 2.0}])
def test_one_grammar_in_every_spelling(spelling):
    d = parse("phi_b", spelling, 0.0, 89.0, where="here", allowed="range")
    assert (d.kind, d.args, d.named, d.text) == ("normal", (18.0, 2.0), {"mean": 18.0, "sd": 2.0}, "normal(18, 2)")


def test_a_text_and_a_table_in_an_ensemble_are_one_ensemble():
    base = {"case": "paper-fig8", "models": ["coulomb"], "n": 10}
    table = parse_spec({**base, "params": {"phi_b": {"dist": "triangular", "low": 10.0, "mode": 15.0, "high": 30.0}}})
    text = parse_spec({**base, "params": {"phi_b": "triangular(10, 15, 30)"}})
    assert table.name == text.name and table.dists == text.dists


def test_ensembles_take_the_priors_families_and_priors_take_the_ensembles():
    spec = parse_spec({"case": "paper-fig8", "models": ["voellmy"], "n": 10,
                       "params": {"xi": "loguniform(100, 2000)", "phi_b": {"dist": "gamma", "shape": 20.0, "rate": 1.0}}})
    assert [d.kind for d in spec.sampled] == ["loguniform", "gamma"]
    assert parse_prior("e", "triangular(0.1, 0.5, 0.9)").logpdf(np.array([0.5]))[0] == pytest.approx(np.log(2.5))


@pytest.mark.parametrize("name, spelling, fragments", [
    ("phi_b", "beta(1, 2)", ["--prior phi_b='beta(1, 2)'", "KIND one of", "uniform(low, high)", "gamma(shape, rate)"]),
    ("phi_b", "fixed(20)", ["--prior phi_b", "KIND one of", "normal(mean, sd)"]),  # a prior needs a density
    ("phi_b", "normal(18)", ["--prior phi_b", "normal(mean, sd)", "missing sd"]),
    ("phi_b", "normal(18, 2, 3)", ["--prior phi_b", "normal(mean, sd)"]),
    ("phi_b", "normal(mean=18, 2)", ["--prior phi_b", "normal(mean, sd)", "by name"]),
    ("phi_b", "normal(mean=18, sigma=2)", ["--prior phi_b", "normal(mean, sd)"]),
    ("phi_b", "normal(18, two)", ["--prior phi_b", "mean, sd must be numbers"]),
    ("phi_b", "normal(nan, 2)", ["--prior phi_b", "must be finite"]),
    ("e", "triangular(0.1, 0.95, 0.9)", ["--prior e", "low <= mode <= high"]),
    ("phi_b", "normal(200, 1)", ["--prior phi_b", "no probability inside the allowed range of 'phi_b', (0, 89]"]),
    ("rule.theta", "lognormal(-1, 0.3)", ["--rule-prior theta", "positive sigma_log and median"]),
])
def test_bad_priors_are_refused_in_one_line_naming_the_option_and_the_form(name, spelling, fragments):
    with pytest.raises(ParameterError) as err:
        parse_prior(name, spelling)
    msg = str(err.value)
    assert "\n" not in msg and all(f in msg for f in fragments), msg


@pytest.mark.parametrize("params, fragments", [
    ({"phi_b": "beta(1, 2)"}, ["[params] phi_b = 'beta(1, 2)'", "fixed(value)", "triangular(low, mode, high)"]),
    ({"phi_b": {"dist": "beta", "a": 1}}, ["[params.phi_b]", "dist = 'beta'", "fixed(value)"]),
    ({"phi_b": {"mean": 1}}, ["[params.phi_b] needs dist = one of", "normal(mean, sd)"]),
    ({"phi_b": {"dist": "normal", "mean": 18.0, "sd": "2"}}, ["[params.phi_b]", "sd must be a finite number"]),
    ({"phi_b": 18.0}, ["[params.phi_b]", "KIND(a, b)", "fixed(value)"]),
    ({"phi_b": "normal(18, 0)"}, ["phi_b", "normal needs a positive sd"]),
    ({"phi_b": "normal(150, 5)"}, ["phi_b", "no probability inside the allowed range of 'phi_b', (0, 89]"]),
    ({"d_w": "uniform(1e5, 2e5)"}, ["d_w", "the case's d_w_min to H"]),
])
def test_bad_ensemble_distributions_are_refused_in_one_line(params, fragments):
    with pytest.raises(ParameterError) as err:
        parse_spec({"case": "paper-fig8", "models": ["coulomb"], "n": 10, "params": params})
    msg = str(err.value)
    assert "\n" not in msg and all(f in msg for f in fragments), msg


def test_a_prior_must_lie_inside_the_range_an_ensemble_is_cut_to_it():
    with pytest.raises(ParameterError, match="leaves the allowed range of 'e', \\[0, 1\\]"):
        parse_prior("e", "uniform(-0.5, 0.5)")
    spec = parse_spec({"case": "paper-fig8", "models": ["coulomb"], "n": 10, "params": {"e": "uniform(-0.5, 0.5)"}})
    d = spec.sampled[0]
    assert (d.lo, d.hi) == (0.0, 1.0) and d.ppf(np.array([0.0, 0.999999]))[0] == 0.0 and d.ppf(np.array([0.999999]))[0] <= 0.5


def test_priors_and_rule_priors_take_every_spelling():
    from runout.events import read_catalogue
    from runout.inference import make_problem

    cat = read_catalogue("canada").subset(range(2))
    prob = make_problem(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(low=5, high=30)"}, sigma=0.1,
                        rule_priors={"theta": "triangular(25, mode=30, high=45)"}, rule_draws=2)
    assert prob.priors["phi_b"] == parse_prior("phi_b", "uniform(5, 30)")
    assert prob.rule_priors["theta"] == parse_prior("rule.theta", "triangular(25, 30, 45)")
    assert (prob.rule_priors["theta"].lo, prob.rule_priors["theta"].hi) == (25.0, 45.0)


def test_the_kinds_an_ensemble_takes_and_a_prior_takes():
    assert set(SPELLED) - set(DENSITIES) == {"fixed"} and "posterior" not in SPELLED
    assert all(KINDS[k].scipy is not None for k in DENSITIES)


# -- the posterior's samples ---------------------------------------------------------------
def _golden_module():
    spec = importlib.util.spec_from_file_location("distributions_golden", DATA / "distributions_golden.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_samples_read_back_as_written(tmp_path):
    from runout.inference.outputs import load_posterior

    folder = _golden_module()._fake_posterior(tmp_path / "post", hierarchical=False)
    s, post = Samples.read(folder), load_posterior(folder)
    assert type(s) is Samples and s.names == post.names == ["phi_b", "sigma"] and s.chain.shape == (60, 4, 2)
    assert np.array_equal(s.samples, post.samples) and s.fit == ["phi_b"]
    assert np.array_equal(s.draws("phi_b")[:, 0], s.column("phi_b"))
    assert post.sigma().shape == (240,)  # the posterior adds the observation error to the samples
    (folder / "posterior.json").write_text("{}")
    with pytest.raises(ParameterError, match="cannot read the back-analysis"):
        Samples.read(folder)
    with pytest.raises(ParameterError, match="not a back-analysis folder"):
        Samples.read(tmp_path)


def test_no_module_of_ensemble_imports_inference():
    import ast

    root = Path(__file__).parents[1] / "src" / "runout" / "ensemble"
    for path in root.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                assert "inference" not in (node.module or ""), f"{path.name} imports {node.module}"
            elif isinstance(node, ast.Import):
                assert not any("inference" in a.name for a in node.names), path.name


# -- nothing changed -----------------------------------------------------------------------
def test_the_draws_names_and_log_priors_of_the_code_before_the_merge(tmp_path):
    """Ensembles of every kind and sampling, posterior-driven ensembles (pooled and
    hierarchical), and the priors' log densities, quantiles and draws: bit for bit."""
    golden = json.loads((DATA / "distributions_golden.json").read_text())
    now = json.loads(json.dumps(_golden_module().compute(tmp_path)))
    assert now.keys() == golden.keys()
    for section in golden:
        assert now[section].keys() == golden[section].keys()
        for key in golden[section]:
            assert now[section][key] == golden[section][key], f"{section}/{key} changed"
    assert math.isfinite(float(golden["priors"]["nu=gamma(2, 0.1)"]["logpdf"][-1]))


def test_a_log_family_declares_the_family_of_its_log10():
    """Kind.log10 is the family of log10(x): its quantiles are the log10 of the family's
    (log-uniform: uniform, log-normal: normal), so a hierarchical population on a log scale
    (runout.inference.backanalysis.population_log) needs no kind's name."""
    u = np.linspace(0.01, 0.99, 41)
    logs = {name for name, k in KINDS.items() if k.log10 is not None}
    assert logs == {"loguniform", "lognormal"}
    for name, args, _ in FAMILIES:
        if name not in logs:
            continue
        d = Distribution("x", name, args)
        kind, log_args = d.family.log10(d.args)
        assert kind in KINDS and KINDS[kind].log10 is None
        assert np.allclose(Distribution("log10 x", kind, log_args).ppf(u), np.log10(d.ppf(u)), rtol=0, atol=1e-12)
