"""Leave-one-group-out cross-validation (issue #31): it sees between-group offsets that leave-one-out cannot."""

import dataclasses

import numpy as np
import pytest

from runout.events import Catalogue, Event
from runout.inference.workflow import compare_validations, coverage_band, crossvalidate, group_folds
from runout.params import ParameterError
from runout import simulate


def _grouped(offsets=(-0.15, 0.0, 0.15), per_group=3, noise=0.02, phi_true=16.0, seed=4):
    """Events made by the C-M at phi_true, each group's runouts shifted by its offset [log10]."""
    rng = np.random.default_rng(seed)
    n = len(offsets) * per_group
    V, H = 10 ** rng.uniform(5.5, 7.5, n), rng.uniform(300, 1000, n)
    groups = [f"g{k}" for k in range(len(offsets)) for _ in range(per_group)]
    cat = Catalogue(tuple(Event(f"e{i}", V[i], 1.0, H[i], attrs=(("Site", groups[i]),)) for i in range(n)), source="synthetic")
    L = np.array([simulate(s.scenario, "coulomb", phi_b=phi_true).summary["crown_to_front_horizontal_m"] for s in cat.shaped()])
    shift = np.repeat(offsets, per_group) + noise * rng.standard_normal(n)
    return Catalogue(tuple(dataclasses.replace(e, L=float(x)) for e, x in zip(cat.events, L * 10**shift)), source="synthetic")


def test_leave_one_group_out_sees_group_offsets_that_leave_one_out_does_not():
    cat = _grouped()
    common = dict(walkers=8, steps=100, burn=40, n_pred=200, progress=False)
    loo = crossvalidate(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(8, 26)"}, None, **common)
    logo = crossvalidate(cat, "coulomb", ["phi_b"], {"phi_b": "uniform(8, 26)"}, None, groups="site", **common)
    assert logo["folds"] == 3 and logo["fold_groups"] == ["g0", "g1", "g2"]
    assert [r["group"] for r in logo["per_event"]] == [f"g{k}" for k in range(3) for _ in range(3)]
    cmp = compare_validations(loo, logo)
    assert cmp["logo"]["coverage_80"] < cmp["loo"]["coverage_80"]
    assert cmp["logo"]["rmse"] > cmp["loo"]["rmse"]


def test_group_folds_refusals():
    ev = [Event(f"e{i}", 1e6, 1000.0, 500.0, attrs=(("Site", "a" if i < 3 else "b"), ("Rock", "x"))) for i in range(7)]
    cat = Catalogue(tuple(ev), source="cat.csv")
    fold, classes = group_folds(cat, "SITE")
    assert classes == ["a", "b"] and list(fold) == [0, 0, 0, 1, 1, 1, 1]
    with pytest.raises(ParameterError, match=r"no such column.*its columns: Site, Rock"):
        group_folds(cat, "Region")
    with pytest.raises(ParameterError, match="all 7 events are in one group"):
        group_folds(cat, "Rock")
    blank = Catalogue(tuple(ev[:6]) + (dataclasses.replace(ev[6], attrs=(("Site", " "),)),))
    fold, classes = group_folds(blank, "Site")  # an event with no value: a stated group of its own
    assert classes == ["(blank)", "a", "b"] and list(fold) == [1, 1, 1, 2, 2, 2, 0]
    small = Catalogue(tuple(dataclasses.replace(e, attrs=(("Site", "a" if i < 5 else "b"),)) for i, e in enumerate(ev)))
    with pytest.raises(ParameterError, match="fewer than 3"):
        group_folds(small, "Site")
    with pytest.raises(ParameterError, match="exclude each other"):
        crossvalidate(cat, "coulomb", ["phi_b"], folds=2, groups="Site", progress=False)


def test_coverage_band_is_binomial():
    lo, hi = coverage_band(24)
    assert lo < 0.8 < hi and coverage_band(2400)[1] - coverage_band(2400)[0] < hi - lo
