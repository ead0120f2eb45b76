"""The band of the calibration plot (issue #31): of the joint predictive when a fold holds several
events (leave-one-group-out), binomial at one event per fold; drawn as computed."""

import numpy as np
import pytest
from scipy import stats

from runout.distributions import calibration_bands, coverage_band, grouped_coverage_band, pit_bins
from runout.inference.backanalysis import BetweenSite
from runout.inference.workflow import LEVELS, crossvalidate
from runout.plots import inference as plots
from test_groups import _grouped  # C-M events with group offsets [log10]

COMMON = dict(walkers=8, steps=30, burn=15, n_pred=200, progress=False)
PRIOR = {"phi_b": "uniform(15.9, 16.1)"}


def _drawn(res, monkeypatch, tmp_path):
    """The bands the calibration plot prepares, and the figure it draws (captured at its saving)."""
    cal = {k: m["calibration"] for k, m in res["methods"].items() if "calibration" in m}
    figs = []
    monkeypatch.setattr(plots, "save_figure", lambda fig, path, **kw: figs.append(fig) or path)
    plots.plot_calibration(cal, tmp_path / "calibration.png")
    return cal, plots.calibration_bands_drawn(cal), figs[0]


def _fill_at(ax, x):
    """The y range of the coverage panel's filled band at nominal level x, read from the figure."""
    verts = ax.collections[0].get_paths()[0].vertices
    ys = verts[np.isclose(verts[:, 0], x), 1]
    return float(ys.min()), float(ys.max())


def test_one_event_per_fold_is_the_binomial_band_exactly():
    levels = (0.5, 0.8)
    for n in (6, 24):
        bins = pit_bins(n)
        probs = [*levels, *[1 / bins] * bins]
        noisy = [np.array([[1 - p + d, p - d] for p in probs]) for d in np.linspace(-0.02, 0.02, n)]  # Monte Carlo estimates
        b = calibration_bands(noisy, levels)
        assert b["kind"] == "binomial" and b["bins"] == bins
        for lv in levels:
            assert b["coverage"][f"{lv:g}"] == pytest.approx(coverage_band(n, lv), abs=1e-12)
            assert grouped_coverage_band([[1 - lv, lv]] * n) == pytest.approx(coverage_band(n, lv), abs=1e-12)
        assert np.allclose(b["pit"], [[n * x for x in coverage_band(n, 1 / bins)]] * bins, rtol=0, atol=1e-9)


def test_a_fold_of_several_events_gets_the_joint_band():
    """Two folds of 12 events each, every event inside with the same 0/1 outcome in a fold (fully
    shared): the count is 0, 12 or 24, not binomial."""
    levels = (0.8,)
    shared = np.zeros((1 + pit_bins(24), 13))
    shared[:, 0], shared[:, 12] = 0.2, 0.8
    b = calibration_bands([shared, shared], levels)
    assert b["kind"] == "joint"
    assert b["coverage"]["0.8"] == pytest.approx(grouped_coverage_band([shared[0], shared[0]]), abs=1e-12)
    assert b["coverage"]["0.8"] == pytest.approx([0.5, 1.0])  # P[0] = 0.04, P[12] = 0.32, P[24] = 0.64
    with pytest.raises(ValueError, match="intervals"):
        calibration_bands([shared[:1]] * 2, levels)


def test_the_grouped_plot_draws_the_joint_band_of_its_folds(monkeypatch, tmp_path):
    offsets = np.random.default_rng(11).normal(0.0, 0.1, 6)
    cat = _grouped(offsets, per_group=4, noise=0.03, seed=1)
    res = crossvalidate(cat, "coulomb", ["phi_b"], PRIOR, 0.03, groups="Site", between_site=BetweenSite(0.1), **COMMON)
    cal, drawn, fig = _drawn(res, monkeypatch, tmp_path)
    model = cal[res["model"]]
    assert model["band"]["kind"] == "joint" and "joint predictive" in drawn["coverage"][2]
    lo, hi = drawn["coverage"][:2]
    counts = model["fold_counts"]
    for j, lv in enumerate(LEVELS):
        band = grouped_coverage_band([c[j] for c in counts])
        assert (lo[j], hi[j]) == pytest.approx(band, abs=1e-12)
        assert _fill_at(fig.axes[-1], lv) == pytest.approx(band, abs=1e-12)
    assert (lo[LEVELS.index(0.8)], hi[LEVELS.index(0.8)]) == pytest.approx(res["methods"][res["model"]]["band_80"], abs=1e-12)
    n, bins = len(cat), drawn["bins"]
    plo, phi, label = drawn["pit"][res["model"]]
    for j in range(bins):
        assert np.allclose((plo[j], phi[j]), [n * x for x in grouped_coverage_band([c[len(LEVELS) + j] for c in counts])], rtol=0, atol=1e-9)
    blo, bhi = coverage_band(n, 0.8)
    assert hi[LEVELS.index(0.8)] - lo[LEVELS.index(0.8)] > bhi - blo  # the shared offset widens it
    ls = next(k for k in cal if "band" not in cal[k])  # the fold least-squares line: no joint predictive, the binomial band
    assert drawn["pit"][ls][2] == plots.BINOMIAL


def test_leave_one_out_draws_the_binomial_band(monkeypatch, tmp_path):
    cat = _grouped([0.0, 0.05], per_group=3, noise=0.03, seed=1)
    res = crossvalidate(cat, "coulomb", ["phi_b"], PRIOR, 0.03, **COMMON)
    cal, drawn, fig = _drawn(res, monkeypatch, tmp_path)
    n = len(cat)
    assert cal[res["model"]]["band"]["kind"] == "binomial" and drawn["coverage"][2] == plots.BINOMIAL
    lo, hi = coverage_band(n, np.array(LEVELS))
    assert np.array_equal(drawn["coverage"][0], lo) and np.array_equal(drawn["coverage"][1], hi)
    assert _fill_at(fig.axes[-1], 0.8) == pytest.approx(coverage_band(n, 0.8), abs=1e-12)
    assert res["methods"][res["model"]]["band_80"] == pytest.approx(coverage_band(n), abs=1e-12)
    assert stats.binom.ppf(0.05, n, 0.8) / n == pytest.approx(lo[LEVELS.index(0.8)])
