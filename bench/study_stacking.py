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
(36 minutes on a shared 2-core machine, 2026-12-20). ``--columns`` and ``--models`` restrict it;
``--n-pred 400,2000`` scores the same fold fits with each number of predictive draws (the
first is the one of the stack). Each grouping's ``folds`` give, per fold and method, the events
covered, ``P[all covered]`` under the joint predictive with its Monte Carlo standard error, and
the fold posterior's ``sigma`` (P10, P50, P90).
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


def fold_summary(pmf: np.ndarray, covered: int, draws: int) -> dict:
    """One fold's events covered, and ``P[all covered]`` under its joint predictive with its Monte Carlo standard error."""
    p = float(pmf[-1])
    return {"covered": int(covered), "events": len(pmf) - 1, "p_all": p, "p_all_se": float(np.sqrt(p * (1 - p) / draws))}


def logo(cat, column: str, models: list[str], steps: int, burn: int, seed: int = 0, n_preds=(N_PRED,)) -> dict:
    """One grouping: each model with tau and sigma only (at each number of predictive draws), the stack and the fold least squares."""
    fold, classes = group_folds(cat, column)
    obs = np.array([e.L for e in cat.events])
    tags = [f"{t}@{n}" if n != n_preds[0] else t for n in n_preds for t in ("tau", "sigma")]
    q = {k: np.full((3, len(cat)), np.nan) for k in [*(f"{m}|{t}" for t in tags for m in models), "stack|tau", "ls"]}
    counts = {k: [] for k in q if k != "ls"}
    weights, folds = [], []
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
            sig = post.sigma()
            info = {"group": cls, "model": m, "sigma_p10_p50_p90": np.percentile(sig, (10, 50, 90)).tolist()}
            for n_pred in n_preds:
                pr = predictive(post, held[m], n_pred, seed=seed, between_site=NEW_SITE)
                prs.setdefault(m, pr)  # the stack's: the first number of draws
                sfx = "" if n_pred == n_preds[0] else f"@{n_pred}"
                for bs, tag, Lp in ((NEW_SITE, "tau", pr["L_pred"]),
                                    (None, "sigma", observed_runout(pr["L_model"], predictive_errors(post, pr["draws"], test_i.size, seed, None)))):
                    qq = intervals(Lp)
                    q[f"{m}|{tag}{sfx}"][:, test_i] = qq
                    pmf = fold_count_pmf(post, pr, qq[0], qq[2], bs, seed)
                    counts[f"{m}|{tag}{sfx}"].append(pmf.tolist())
                    covered = np.sum((qq[0] <= obs[test_i]) & (obs[test_i] <= qq[2]))
                    info[f"{tag}{sfx}"] = {**fold_summary(pmf, covered, pr["draws"].size),
                                           "half_width_mean": float(np.mean(np.log10(qq[2] / qq[0])) / 2)}
            folds.append(info)
        w = stacking_weights(fits) if len(models) > 1 else {models[0]: 1.0}
        weights.append({"group": cls, **w})
        qs = mixture({m: prs[m]["L_pred"] for m in models}, w)
        q["stack|tau"][:, test_i] = qs
        counts["stack|tau"].append(sum(w[m] * fold_count_pmf(fits[m][0], prs[m], qs[0], qs[2], NEW_SITE, seed) for m in models).tolist())
        p = empirical_predictions(train, test)[LS_NAME]
        q["ls"][:, test_i] = np.array([p["p10"], p["p50"], p["p90"]])
        print(f"{column} {cls}: {test_i.size} held out, weights {w}, {time.time() - t0:.0f} s", file=sys.stderr, flush=True)
    res = {k: {**scores(v, obs), **({"band_80": grouped_coverage_band(counts[k]), "fold_counts": counts[k]} if k in counts else {})}
           for k, v in q.items()}
    return {"column": column, "classes": classes, "sizes": np.bincount(fold).tolist(), "weights": weights, "folds": folds, "methods": res}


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
    ap.add_argument("--n-pred", default=str(N_PRED), help="predictive draws of each fold, comma-separated (default %(default)s)")
    a = ap.parse_args(argv)
    cat = read_catalogue("canada")
    models = a.models.split(",")
    n_preds = tuple(int(n) for n in a.n_pred.split(","))
    doc = {"settings": {"steps": a.steps, "burn": a.burn, "n_pred": list(n_preds), "seed": 0}, "logo": []}
    if not a.no_loo:
        t0 = time.time()
        doc["psis_loo"] = psis_loo(cat, models)
        print(f"PSIS-LOO: {time.time() - t0:.0f} s, weights {doc['psis_loo']['weights']}", file=sys.stderr, flush=True)
    for col in a.columns.split(","):
        doc["logo"].append(logo(cat, col, models, a.steps, a.burn, n_preds=n_preds))
        with open(a.out, "w") as f:
            json.dump(doc, f, indent=1)
    with open(a.out, "w") as f:
        json.dump(doc, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
