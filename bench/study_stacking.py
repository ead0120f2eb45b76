"""Issue #31: leave-one-group-out and PSIS-LOO of each model and of their Bayesian stacking.

For every model of the study (V-M, C-M, G-M) and every site column of the shipped catalogue,
each class is held out and each model fitted on the others, exactly as ``runout crossvalidate
--groups`` does (same calls, same seeds), and scored with the default predictive of a new site
(the between-site ``tau``) and with ``sigma`` only. The stack mixes the models' held-out
predictives with ArviZ's stacking weights (``az.compare(method="stacking")``) of the fold's
training fits. The same for the whole catalogue by PSIS-LOO: each model's leave-one-out
predictive is its posterior predictive reweighted by ArviZ's Pareto-smoothed importance weights
(``az.psislw``), and the stack mixes them with the stacking weights of the full fits. The fold
least-squares line ``log(H/L) ~ log V`` is scored beside them.

Usage: ``nice -n 10 python bench/study_stacking.py OUT.json [--steps 800 --burn 300]``
(36 minutes on a shared 2-core machine, 2026-12-20). ``--columns`` and ``--models`` restrict it.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings

import numpy as np

from runout.distributions import grouped_coverage_band
from runout.events import read_catalogue
from runout.inference import backanalyze, make_problem, predictive
from runout.inference import loo as loo_mod
from runout.inference.backanalysis import NEW_SITE, intervals, observed_runout, predictive_errors
from runout.inference.workflow import LS_NAME, empirical_predictions, fold_count_pmf, group_folds

MODELS = {"V-M": ("voellmy", ["phi_b", "xi"]), "C-M": ("coulomb", ["phi_b"]), "G-M": ("general", ["phi_b", "d_p"])}
COLUMNS = ["Confinement", "Substrate", "Source_Geo", "E_Dissipation"]
N_PRED = 400


def stacking_weights(fits: dict) -> dict:
    """ArviZ's stacking weights of the models' PSIS-LOO on their training events."""
    import arviz as az

    data = {}
    for name, (post, prob) in fits.items():
        _, ll = loo_mod.log_likelihood(post, prob)
        data[name] = loo_mod._idata(ll, [s.event.name for s in prob.events])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        table = az.compare(data, ic="loo", method="stacking", scale="log")
    return {name: float(table.loc[name, "weight"]) for name in fits}


def mixture(draws: dict, weights: dict, extra: dict | None = None) -> np.ndarray:
    """P10/P50/P90 of a weighted mixture of predictive draws (``extra``: per-draw weights, e.g. PSIS)."""
    a = np.concatenate([draws[m] for m in draws], axis=0)
    w = np.concatenate([np.broadcast_to(weights[m] * (np.ones(draws[m].shape) / draws[m].shape[0] if extra is None else extra[m]),
                                        draws[m].shape) for m in draws], axis=0)
    out = np.empty((3, a.shape[1]))
    for i in range(a.shape[1]):
        out[:, i] = np.percentile(a[:, i], (10, 50, 90), weights=w[:, i], method="inverted_cdf")
    return out


def scores(q: np.ndarray, obs: np.ndarray) -> dict:
    """bias, rmse of log10(P50 / obs) and the 80% coverage."""
    r = np.log10(q[1] / obs)
    return {"bias": float(np.mean(r)), "rmse": float(np.sqrt(np.mean(r**2))), "coverage_80": float(np.mean((q[0] <= obs) & (obs <= q[2]))),
            "log10_ratio": r.tolist()}


def logo(cat, column: str, models: list[str], steps: int, burn: int, seed: int = 0) -> dict:
    """One grouping: each model with tau and sigma only, the stack and the fold least squares."""
    fold, classes = group_folds(cat, column)
    obs = np.array([e.L for e in cat.events])
    q = {k: np.full((3, len(cat)), np.nan) for k in [*(f"{m}|tau" for m in models), *(f"{m}|sigma" for m in models), "stack|tau", "ls"]}
    counts = {k: [] for k in q if k != "ls"}
    weights = []
    for k, cls in enumerate(classes):
        t0 = time.time()
        test_i = np.flatnonzero(fold == k)
        train, test = cat.subset(np.flatnonzero(fold != k)), cat.subset(test_i)
        fits, prs, held = {}, {}, {}
        for m in models:
            model, fit = MODELS[m]
            prob = make_problem(train, model, fit)
            post = backanalyze(prob, None, steps, burn, seed, progress=False)
            fits[m] = (post, prob)
            held[m] = make_problem(test, model, fit)
            pr = predictive(post, held[m], N_PRED, seed=seed, between_site=NEW_SITE)
            prs[m] = pr
            for bs, tag, Lp in ((NEW_SITE, "tau", pr["L_pred"]),
                                (None, "sigma", observed_runout(pr["L_model"], predictive_errors(post, pr["draws"], test_i.size, seed, None)))):
                qq = intervals(Lp)
                q[f"{m}|{tag}"][:, test_i] = qq
                counts[f"{m}|{tag}"].append(fold_count_pmf(post, pr, qq[0], qq[2], bs, seed).tolist())
        w = stacking_weights(fits) if len(models) > 1 else {models[0]: 1.0}
        weights.append({"group": cls, **w})
        qs = mixture({m: prs[m]["L_pred"] for m in models}, w)
        q["stack|tau"][:, test_i] = qs
        counts["stack|tau"].append(sum(w[m] * fold_count_pmf(fits[m][0], prs[m], qs[0], qs[2], NEW_SITE, seed) for m in models).tolist())
        p = empirical_predictions(train, test)[LS_NAME]
        q["ls"][:, test_i] = np.array([p["p10"], p["p50"], p["p90"]])
        print(f"{column} {cls}: {test_i.size} held out, weights {w}, {time.time() - t0:.0f} s", file=sys.stderr, flush=True)
    res = {k: {**scores(v, obs), **({"band_80": grouped_coverage_band(counts[k])} if k in counts else {})} for k, v in q.items()}
    return {"column": column, "classes": classes, "sizes": np.bincount(fold).tolist(), "weights": weights, "methods": res}


def psis_loo(cat, models: list[str], seed: int = 0) -> dict:
    """PSIS-LOO predictives of the full fits (backanalyze's defaults), their stack, and the exact LOO of least squares."""
    import arviz as az

    obs = np.array([e.L for e in cat.events])
    fits, draws, lw, res = {}, {}, {}, {}
    for m in models:
        model, fit = MODELS[m]
        prob = make_problem(cat, model, fit)
        post = backanalyze(prob, None, seed=seed, progress=False)
        fits[m] = (post, prob)
        pr = predictive(post, prob, N_PRED, seed=seed)
        ll = prob.pointwise(post.samples[pr["draws"]])  # (draws, events)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            logw, k = az.psislw(-ll.T)  # (events, draws), normalised
        draws[m], lw[m] = pr["L_pred"], np.exp(logw.T)
        res[m] = {**scores(mixture({m: draws[m]}, {m: 1.0}, {m: lw[m]}), obs), "pareto_k_max": float(np.max(k))}
    w = stacking_weights(fits) if len(models) > 1 else {models[0]: 1.0}
    res["stack"] = scores(mixture(draws, w, lw), obs)
    q = np.full((3, len(cat)), np.nan)
    for i in range(len(cat)):
        p = empirical_predictions(cat.subset([j for j in range(len(cat)) if j != i]), cat.subset([i]))[LS_NAME]
        q[:, i] = [p["p10"][0], p["p50"][0], p["p90"][0]]
    res["ls"] = scores(q, obs)
    return {"weights": w, "methods": res}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--steps", type=int, default=800)
    ap.add_argument("--burn", type=int, default=300)
    ap.add_argument("--columns", default=",".join(COLUMNS))
    ap.add_argument("--models", default=",".join(MODELS))
    ap.add_argument("--no-loo", action="store_true")
    a = ap.parse_args(argv)
    cat = read_catalogue("canada")
    models = a.models.split(",")
    doc = {"settings": {"steps": a.steps, "burn": a.burn, "n_pred": N_PRED, "seed": 0}, "logo": []}
    if not a.no_loo:
        t0 = time.time()
        doc["psis_loo"] = psis_loo(cat, models)
        print(f"PSIS-LOO: {time.time() - t0:.0f} s, weights {doc['psis_loo']['weights']}", file=sys.stderr, flush=True)
    for col in a.columns.split(","):
        doc["logo"].append(logo(cat, col, models, a.steps, a.burn))
        with open(a.out, "w") as f:
            json.dump(doc, f, indent=1)
    with open(a.out, "w") as f:
        json.dump(doc, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
