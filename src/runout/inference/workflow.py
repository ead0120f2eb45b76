"""The three commands: ``runout backanalyze``, ``runout crossvalidate``, ``runout predict``."""

from __future__ import annotations

import json
import math
import sys
import warnings
from pathlib import Path as FsPath

import numpy as np
from scipy import stats

from .. import empirical
from ..events import VOLUME_OBSERVATIONS, Catalogue, EventRule
from ..io import json_text
from ..params import ParameterError
from ..rheology import REGISTRY as MODELS
from ..progress import Progress
from .backanalysis import (NEW_SITE, BetweenSite, Posterior, Problem, arviz_summary, backanalyze, check_rule_classes, describe, intervals,
                           make_problem, predictive)
from ..distributions import calibration_bands, pit_bins
from .loo import coverage_band  # noqa: F401  (re-exported: the band is computed in one place, runout.inference.loo)
from .priors import parse_prior

Z80 = stats.norm.ppf(0.9)  # half-width of a central 80% interval in standard deviations
Z95 = stats.norm.ppf(0.975)
LS_NAME = "least squares log(H/L) ~ log V on the fold"


def event_rows(problem: Problem, pred: dict) -> list[dict]:
    """One row per event: the observation and the predictive P10/P50/P90.

    Parameters
    ----------
    problem : runout.inference.backanalysis.Problem
        The events.
    pred : dict
        The predictive (:func:`~runout.inference.backanalysis.predictive`).

    Returns
    -------
    list of dict
        ``name``, ``volume_m3`` [m^3], ``H_m`` [m], ``observed``, ``p10``/``p50``/``p90`` (the
        observable's unit: [m] for ``L``, [-] for ``reach``; None where not finite),
        ``unfinished_fraction`` [-], ``block_shortened`` and ``inside_80``.
    """
    q = intervals(pred["L_pred"])
    rows = []
    for i, s in enumerate(problem.events):
        e = s.event
        obs = e.L if problem.observable == "L" else (None if e.L is None or e.H is None else e.H / e.L)
        row = {"name": e.name, "volume_m3": e.V, "H_m": e.H, "observed": obs,
               "p10": _finite(q[0, i]), "p50": _finite(q[1, i]), "p90": _finite(q[2, i]),
               "unfinished_fraction": float(np.mean(~np.isfinite(pred["L_model"][:, i]))), "block_shortened": s.shortened}
        if obs is not None:
            row["inside_80"] = bool(q[0, i] <= obs <= q[2, i])
        rows.append(row)
    return rows


def _finite(x):
    x = float(x)
    return x if math.isfinite(x) else None


def run_backanalysis(problem: Problem, out: FsPath | None, walkers: int, steps: int, burn: int, seed: int, progress: bool = True,
                     plots: bool = True) -> dict:
    """``runout backanalyze``: sample, summarise (ArviZ), predict the events, write the folder and plots.

    Parameters
    ----------
    problem : runout.inference.backanalysis.Problem
        The problem.
    out : path or None
        The output folder (None: nothing written).
    walkers : int
        Walkers (None: the default).
    steps : int
        Steps of each walker.
    burn : int
        Burn-in steps.
    seed : int
        Seed of the sampler and the predictive.
    progress : bool, optional
        Show a progress bar on stderr.
    plots : bool, optional
        Write ``corner.png`` and ``observed_vs_predicted.png``.

    Returns
    -------
    dict
        The model, the sampled names, the ArviZ summary, the diagnostics (with PSIS-LOO), the
        80% coverage of the events, the events' rows (:func:`event_rows`) and, with
        ``group_by``, each class's parameters (P10, P50, P90).
    """
    post = backanalyze(problem, walkers, steps, burn, seed, progress)
    summary = arviz_summary(post)
    pred = predictive(post, problem, seed=seed)
    rows = event_rows(problem, pred)
    from . import loo

    names = [s.event.name for s in problem.events]
    idx, ll = loo.log_likelihood(post, problem)
    post.diagnostics["loo"] = loo.loo(ll, names)
    result = {"model": MODELS[problem.model].label, "fit": post.names, "hierarchical": problem.hierarchical, "summary": summary, "diagnostics": post.diagnostics,
              "coverage_80": float(np.mean([r["inside_80"] for r in rows])), "band_80": coverage_band(len(rows)), "sigma_warning": sigma_check(post)}
    if problem.group_by:  # each class's parameters: median and 80% interval over the samples
        result["classes"] = {c: {p: [float(v) for v in np.percentile(post.draws(p, 1, seed, [c])[:, 0], (10, 50, 90))] for p in post.fit}
                             for c in problem.classes}
    if out is not None:
        from .outputs import write_posterior

        write_posterior(out, post, summary, rows)
        loo.write(out, post, idx, ll, names)
        _write_provenance(problem, FsPath(out), walkers, steps, burn, seed)
        if plots:
            from ..plots.inference import plot_corner, plot_observed_vs_predicted

            plot_corner(post, FsPath(out) / "corner.png")
            what = "horizontal runout L [m]" if problem.observable == "L" else "H / L [-]"
            plot_observed_vs_predicted([r["name"] for r in rows], [r["observed"] for r in rows], *_q(rows),
                                       f"{result['model']}, pooled back-analysis ({', '.join(post.names)})", FsPath(out) / "observed_vs_predicted.png", what)
        result["out"] = str(out)
    result["events"] = rows
    return result


def _write_provenance(problem: Problem, out: FsPath, walkers: int, steps: int, burn: int, seed: int) -> None:
    """``inputs.toml`` (the shared materials, the fit, the priors, the event rule) and ``provenance.json``."""
    from .. import provenance
    from ..params import PARAMETERS

    cased = problem.case_materials()
    origin = {k: ("--set" if k in problem.given else "default (runout params)"
                  + (f"; the case file of {', '.join(repr(n) for n, own in cased.items() if k in own)} gives its own" if any(k in own for own in cased.values()) else ""))
              for k in PARAMETERS}
    origin.update({k: "fitted (see [fit])" for k in problem.fit})
    cases = [s.event.case for s in problem.events if s.event.case]
    settings = {
        "fit": {"model": problem.model, "parameters": list(problem.fit), "observable": problem.observable, "hierarchical": problem.hierarchical,
                "sigma": "fitted" if problem.sigma is None else problem.sigma, "error": problem.error,
                **({} if problem.nu is None else {"nu": problem.nu}), **({"group_by": problem.group_by} if problem.group_by else {}),
                **({"volume_sigma": problem.volume_sigma} if any(getattr(s.event, f) is not None for s in problem.events for f in VOLUME_OBSERVATIONS) else {}),
                "likelihood": list(problem.likelihood), **({"balance_sigma": problem.balance_sigma} if "balance" in problem.likelihood else {}),
                "walkers": walkers, "steps": steps, "burn": burn, "seed": seed},
        "priors": {k: p.text for k, p in problem.priors.items() if not k.startswith("z_")},
        **({"rule_priors": {k: p.text for k, p in problem.rule_priors.items()}, "rule_draws": {"draws": problem.rule_draws}} if problem.rule_priors else {}),
        "rule": dict(problem.rule),
        "events": {s.event.name: [s.event.V, s.event.H, s.event.L] for s in problem.events},
        **{f"case_materials.{json.dumps(name)}": own for name, own in cased.items()},
    }
    text = provenance.inputs_settings(problem.base, origin, settings, ["runout backanalyze: events as [volume_m3, H_m, L_m]"])
    provenance.write(out, text, [problem.source, *cases] if problem.source else cases)


def _q(rows):
    return [np.array([np.inf if r[k] is None else r[k] for r in rows]) for k in ("p10", "p50", "p90")]


# -- cross-validation ---------------------------------------------------------------------
def skill(log_ratio: np.ndarray, inside: np.ndarray | None) -> dict:
    """Point metrics of a prediction: bias, rmse and median absolute error; coverage of the 80% interval.

    Parameters
    ----------
    log_ratio : ndarray
        ``log10(L_pred / L_obs)`` of the predictive median, one per event [log10].
    inside : ndarray of bool or None
        Whether each observation lies in the 80% interval (None: the method gives none).

    Returns
    -------
    dict
        ``bias``, ``rmse``, ``median_abs_error`` [log10] and ``coverage_80`` [-] (or None).
    """
    r = np.asarray(log_ratio, float)
    return {"bias": float(np.mean(r)), "rmse": float(np.sqrt(np.mean(r * r))), "median_abs_error": float(np.median(np.abs(r))),
            "coverage_80": None if inside is None else float(np.mean(inside))}


def empirical_predictions(train: Catalogue, test: Catalogue) -> dict[str, dict]:
    """The empirical relations' predictions for the events of ``test``, fitted on ``train`` where fitted at all.

    * Scheidegger (1973) ``H/L = 10^(C1 + C2 log10 V)`` with the paper's constants (eq. 49);
    * Rickenmann (1999) ``L = 1.9 V^0.16 H^0.83`` (fitted to debris flows' total travel);
    * every row of Corominas (1996), Table 1, with an 80% interval from its 95% limit
      ``CL`` taken as normal: ``+/- (z80 / z95) CL`` in log10(H/L);
    * ``log10(H/L) = a + b log10 V`` fitted by least squares on ``train``, with the
      Student-t prediction interval of a new observation.

    Parameters
    ----------
    train : runout.events.Catalogue
        The events the least-squares line is fitted on.
    test : runout.events.Catalogue
        The events to predict.

    Returns
    -------
    dict of str to dict
        ``{method: {"p50": L [m], "p10": ..., "p90": ...}}`` (arrays over the test events;
        P10/P90 only where the method gives an interval; the least-squares line also
        ``"t"``: its mean, standard error [log10] and degrees of freedom).

    Raises
    ------
    runout.params.ParameterError
        An event without its fall height H (or a training event without its runout L).

    References
    ----------
    .. [1] Scheidegger, A. E. (1973), On the prediction of the reach and velocity of catastrophic landslides, Rock Mechanics 5, 231-236.
    .. [2] Rickenmann, D. (1999), Empirical relationships for debris flows, Natural Hazards 19, 47-77.
    .. [3] Corominas, J. (1996), The angle of reach as a mobility index for small and large landslides, Canadian Geotechnical Journal 33, 260-271.
    """
    if any(e.H is None for e in (*test.events, *train.events)) or any(e.L is None for e in train.events):
        raise ParameterError("the empirical relations need the fall height H of every event (and the runout L of the training events)")
    V = np.array([e.V for e in test.events])
    H = np.array([e.H for e in test.events], dtype=float)
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", empirical.ExtrapolationWarning)
        out["Scheidegger (1973), paper's constants"] = {"p50": H / np.array([empirical.scheidegger_f(v) for v in V])}
        out["Rickenmann (1999) 1.9 V^0.16 H^0.83"] = {"p50": np.array([empirical.rickenmann_travel(v, h) for v, h in zip(V, H)])}
        half = Z80 / Z95
        for line in empirical.corominas_table():
            logf = line.A + line.B * np.log10(V)
            out[f"Corominas (1996) {line.name}"] = {"p50": H / 10**logf, "p10": H / 10 ** (logf + half * line.CL),
                                                    "p90": H / 10 ** (logf - half * line.CL)}
    xt = np.log10([e.V for e in train.events])
    yt = np.log10([e.H / e.L for e in train.events])
    n = xt.size
    b, a = np.polyfit(xt, yt, 1)
    s = math.sqrt(np.sum((yt - (a + b * xt)) ** 2) / (n - 2))
    x0 = np.log10(V)
    se = s * np.sqrt(1 + 1 / n + (x0 - xt.mean()) ** 2 / np.sum((xt - xt.mean()) ** 2))
    tq = stats.t.ppf(0.9, n - 2)
    mid = a + b * x0
    out[LS_NAME] = {"p50": H / 10**mid, "p10": H / 10 ** (mid + tq * se), "p90": H / 10 ** (mid - tq * se), "t": (mid, se, n - 2)}
    return out


def check_folds(n_events: int, folds: int | None = None):
    """Check a cross-validation's size: at least 4 events, 2 to ``n_events`` folds, 3 events left to fit on.

    Parameters
    ----------
    n_events : int
        Events of the catalogue.
    folds : int, optional
        Number of folds (None: leave-one-out).

    Raises
    ------
    runout.params.ParameterError
        Too few events, or a number of folds out of range.
    """
    if n_events < 4:
        raise ParameterError(f"cross-validation needs at least 4 events; the catalogue has {n_events}")
    if folds is not None and (isinstance(folds, bool) or not isinstance(folds, int) or not 2 <= folds <= n_events):
        raise ParameterError(f"--folds {folds!r} is outside the allowed range [2, {n_events}] (the number of events: leave-one-out)")
    if folds is not None and n_events - -(-n_events // folds) < 3:
        raise ParameterError(f"--folds {folds}: a fold would keep fewer than 3 of the {n_events} events to fit on")


def fold_of(n_events: int, folds: int, seed: int) -> np.ndarray:
    """The fold of each event.

    Leave-one-out (``folds == n_events``) in catalogue order, else a random permutation
    under ``seed`` cut into ``folds`` groups of sizes differing by at most one.

    Parameters
    ----------
    n_events : int
        Events of the catalogue.
    folds : int
        Number of folds.
    seed : int
        Seed of the permutation.

    Returns
    -------
    ndarray of int
        The fold of each event.
    """
    if folds == n_events:
        return np.arange(n_events)
    perm = np.random.default_rng([seed, 5]).permutation(n_events)
    out = np.empty(n_events, dtype=int)
    out[perm] = np.arange(n_events) % folds
    return out


def catalogue_columns(catalogue: Catalogue) -> list[str]:
    """The catalogue's other columns (the events' attributes), in the order first met.

    Parameters
    ----------
    catalogue : runout.events.Catalogue
        The events.

    Returns
    -------
    list of str
        The column names (e.g. Mitchell et al.'s ``Confinement``, ``Substrate``).
    """
    seen: dict[str, str] = {}
    for e in catalogue.events:
        for k, _ in e.attrs:
            seen.setdefault(k.lower(), k)
    return list(seen.values())


BLANK_GROUP = "(blank)"  # the class of the events with no value in a --groups column


def group_folds(catalogue: Catalogue, column: str) -> tuple[np.ndarray, list[str]]:
    """Leave-one-group-out folds: one fold per class of a catalogue column.

    A fold holds out every event of its class and fits on the others, so that its
    predictive is scored on a kind of site it has not seen (issue #31).  Events with no value
    in the column form one more class, :data:`BLANK_GROUP`: held out together, they are
    sites the catalogue did not class, predicted from the classed ones.

    Parameters
    ----------
    catalogue : runout.events.Catalogue
        The events.
    column : str
        One of :func:`catalogue_columns`, case-insensitive.

    Returns
    -------
    fold : ndarray of int
        The fold of each event: the index of its class in ``classes``.
    classes : list of str
        The classes, sorted.

    Raises
    ------
    runout.params.ParameterError
        An unknown column (the message lists the columns), a single class (a group of all events leaves nothing to fit on), a class so large
        that fewer than 3 events are left to fit on, a column with a value per event (no class holds two), a class named
        :data:`BLANK_GROUP` (it would merge with the events of no value), or two spellings of one class
        (:meth:`~runout.events.Catalogue.classes`).
    """
    columns = catalogue_columns(catalogue)
    if column.lower() not in {c.lower() for c in columns}:
        raise ParameterError(f"--groups {column!r}: no such column in {catalogue.source or 'the catalogue'}; its columns: {', '.join(columns) or '(none)'}")
    named = catalogue.classes(column)  # refuses two spellings of one class
    given = [e.attr(column) for e in catalogue.events]
    if BLANK_GROUP in named:
        raise ParameterError(f"--groups {column!r}: a class named {BLANK_GROUP!r} in the catalogue would merge with the events of no value "
                             f"(the group {BLANK_GROUP!r}); rename it")
    values = [BLANK_GROUP if v is None else v for v in given]  # no value: a group of its own
    classes = sorted(set(values))
    if len(classes) == len(values):
        raise ParameterError(f"--groups {column!r}: every one of the {len(values)} events is a class of its own (a value per event, not "
                             "a class of sites); that is the leave-one-out (drop --groups), or give a column that classes the events")
    if len(classes) < 2:
        raise ParameterError(f"--groups {column!r}: all {len(values)} events are in one group ({classes[0]!r}); leave-one-group-out needs 2 groups or more")
    fold = np.array([classes.index(v) for v in values])
    big = max(classes, key=values.count)
    if len(values) - values.count(big) < 3:
        raise ParameterError(f"--groups {column!r}: holding out {big!r} ({values.count(big)} events) leaves fewer than 3 of the {len(values)} events to fit on")
    return fold, classes


def _folds(catalogue: Catalogue, folds: int | None, seed: int, groups: str | None):
    """The folds of a cross-validation: leave-one-out, K random folds, or one per group.

    Parameters
    ----------
    catalogue : runout.events.Catalogue
        The events.
    folds : int, optional
        Number of random folds (None: leave-one-out).
    seed : int
        Seed of the random folds.
    groups : str, optional
        A catalogue column: leave-one-group-out (:func:`group_folds`).

    Returns
    -------
    fold : ndarray of int
        The fold of each event.
    folds : int
        The number of folds.
    fold_groups : list of str or None
        Each fold's class (``groups`` only).

    Raises
    ------
    runout.params.ParameterError
        Bad folds or groups, or both given.
    """
    ne = len(catalogue)
    if groups is None:
        folds = ne if folds is None else folds
        check_folds(ne, folds)
        return fold_of(ne, folds, seed), folds, None
    if folds is not None:
        raise ParameterError("--folds and --groups exclude each other: the groups make the folds")
    check_folds(ne)
    fold, classes = group_folds(catalogue, groups)
    return fold, len(classes), classes


def band_text(n: int, level: float = 0.8) -> str:
    """How far an observed coverage of n events can be trusted, in a sentence.

    Parameters
    ----------
    n : int
        Events.
    level : float, optional
        Nominal level [-].

    Returns
    -------
    str
        The 90% binomial band of a calibrated ``level`` interval (:func:`coverage_band`).
    """
    lo, hi = coverage_band(n, level)
    return f"with {n} events, a calibrated {level:.0%} interval covers {lo:.0%} to {hi:.0%} of them (90% binomial band)"


def sigma_check(post: Posterior, prob: float = 0.1) -> str | None:
    """A warning when the posterior of sigma is much tighter than the published scatter.

    The rule: the posterior probability that ``sigma`` reaches the published typical
    scatter, the median of :data:`runout.inference.priors.SIGMA_PUBLISHED` (0.159, the
    geometric mean of Corominas 1996, Table 1), is below ``prob``. Then the catalogue is
    tighter than a typical compilation beyond what its size explains, and its intervals
    hold for sites like its own events, not for others.

    Parameters
    ----------
    post : runout.inference.backanalysis.Posterior
        The samples.
    prob : float, optional
        The threshold probability [-].

    Returns
    -------
    str or None
        The warning, or None (``sigma`` given, or not tighter).
    """
    from .priors import SIGMA_PUBLISHED

    if "sigma" not in post.names:
        return None
    typical = parse_prior("sigma", SIGMA_PUBLISHED).ppf(0.5)
    s = post.column("sigma")
    p = float(np.mean(s >= typical))
    if p >= prob:
        return None
    return (f"warning: sigma's posterior (median {np.median(s):.3f}, P90 {np.percentile(s, 90):.3f}) is tighter than the published scatter "
            f"({typical:.3f}): P[sigma >= {typical:.3f}] = {p:.2f} < {prob:g}. The intervals hold for sites like these events; "
            "a prediction for a new site adds the between-site tau (runout predict, runout map)")


def compare_validations(loo: dict, logo: dict) -> dict:
    """The model's leave-one-out and leave-one-group-out scores side by side.

    Parameters
    ----------
    loo : dict
        :func:`crossvalidate` without groups.
    logo : dict
        :func:`crossvalidate` with ``groups``, on the same events.

    Returns
    -------
    dict
        ``groups``, ``events``, ``band_80`` (:func:`coverage_band`), ``between_site`` (the
        leave-one-group-out's term, or None) and, for ``loo`` and ``logo`` (and, with the
        between-site term, ``logo_sigma_only``), the model's ``coverage_80`` [-], ``bias`` and
        ``rmse`` [log10], and ``band_80``: the 90% band of a calibrated joint predictive's
        coverage on those folds (:func:`~runout.distributions.grouped_coverage_band`; the
        binomial band where a result has none).
    """
    def scores(res, name):
        m = res["methods"][name]
        band = m.get("band_80", coverage_band(res["events"]))
        return {"folds": res["folds"], "coverage_80": m["coverage_80"], "bias": m["bias"], "rmse": m["rmse"], "band_80": tuple(band)}

    out = {"model": logo["model"], "groups": logo["groups"], "fold_groups": logo["fold_groups"], "events": logo["events"],
           "band_80": coverage_band(logo["events"]), "between_site": logo["settings"].get("between_site"),
           "loo": scores(loo, loo["model"]), "logo": scores(logo, logo["model"])}
    if model_method(logo["model"], SIGMA_ONLY) in logo["methods"]:
        out["logo_sigma_only"] = scores(logo, model_method(logo["model"], SIGMA_ONLY))
    return out


def comparison_table(cmp: dict) -> str:
    """:func:`compare_validations` as text.

    Parameters
    ----------
    cmp : dict
        The comparison.

    Returns
    -------
    str
        The lines of scores with their bands, and the binomial band.
    """
    lo, hi = cmp["band_80"]
    lines = [f"{cmp['model']}: leave-one-out against leave-one-group-out by {cmp['groups']} ({', '.join(cmp['fold_groups'])})",
             f"{'validation':40s} {'folds':>5s} {'cover80':>8s} {'bias':>7s} {'rmse':>7s} {'band (joint)':>12s}"]
    tag = ", with tau" if "logo_sigma_only" in cmp else ""
    for key, what in (("loo", "leave-one-out"), ("logo", f"leave-one-{cmp['groups']}-out{tag}"), ("logo_sigma_only", "  the same, sigma only")):
        if key in cmp:
            m = cmp[key]
            b0, b1 = m["band_80"]
            lines.append(f"{what[:40]:40s} {m['folds']:5d} {m['coverage_80']:8.2f} {m['bias']:7.3f} {m['rmse']:7.3f} {b0:6.2f}-{b1:.2f}")
    lines.append(f"a calibrated 80% interval covers {lo:.0%} to {hi:.0%} of {cmp['events']} independent events (90% binomial band); "
                 "band (joint): the 90% band when a fold's events share its posterior draws and a group's offset")
    lines.append("bias, rmse of log10(L_pred / L_obs)")
    if cmp.get("between_site"):
        lines.append(f"leave-one-group-out: {cmp['between_site']}; the leave-one-out has none (its events are the catalogue's own)")
    return "\n".join(lines)


LEVELS = (0.5, 0.6, 0.7, 0.8, 0.9, 0.95)  # nominal levels of the coverage curve


def calibration(pit: np.ndarray, inside: dict[float, np.ndarray]) -> dict:
    """The calibration of held-out predictions: PIT values and the coverage curve.

    Parameters
    ----------
    pit : ndarray
        Each held-out event's probability integral transform ``F(L_obs)`` under its
        predictive (uniform on [0, 1] if the predictive is calibrated).
    inside : dict of float to ndarray of bool
        For each nominal level of :data:`LEVELS`, whether each observation lies in the central
        interval.

    Returns
    -------
    dict
        ``pit`` (list) and ``coverage`` (``{level: fraction inside}``).
    """
    return {"pit": [float(x) for x in pit], "coverage": {f"{lv:g}": float(np.mean(inside[lv])) for lv in LEVELS}}


def crossvalidate(catalogue: Catalogue, model: str, fit, priors=None, sigma=None, base=None, walkers=None, steps=800, burn=300, seed=0,
                  n_pred: int = 400, progress: bool = True, rtol=None, hierarchical: bool = False, error: str = "normal", nu: float | None = None,
                  folds: int | None = None, rule_priors: dict | None = None, rule_draws: int = 4, group_by: str | None = None, likelihood=None,
                  volume_sigma: float | None = None, groups: str | None = None, between_site: BetweenSite | None = NEW_SITE, balance_sigma=None, given=None) -> dict:
    """``runout crossvalidate``: back-analyse each fold's complement, predict the fold; the same for the empirical relations.

    Besides the point metrics (:func:`skill`), the model's held-out predictive is scored by
    its calibration (:func:`calibration`, the same for the fold's least-squares line) and by
    the log predictive density of each held-out observation, ``log mean_s p(y_i | theta_s)``
    (the exact cross-validated counterpart of PSIS-LOO's elpd), as a density of L [1/m].

    Parameters
    ----------
    catalogue : runout.events.Catalogue
        The events (each with its observed runout L and fall height H).
    model : str
        The rheology.
    fit : iterable of str
        The material parameters to fit.
    priors : dict of str to str, optional
        ``{name: "KIND(a, b)"}`` (as :func:`~runout.inference.backanalysis.make_problem`).
    sigma : float, optional
        The observation error [log10], given; None: fitted.
    base : runout.params.Params, optional
        The materials (as :func:`~runout.inference.backanalysis.make_problem`).
    walkers : int, optional
        Walkers of each fold's sampler.
    steps : int, optional
        Steps of each fold's sampler.
    burn : int, optional
        Burn-in steps.
    seed : int, optional
        Seed of the folds, the samplers and the predictive.
    n_pred : int, optional
        Posterior samples of each held-out predictive.
    progress : bool, optional
        Show a progress bar over the folds on stderr.
    rtol : float, optional
        Relative tolerance of the batch solver.
    hierarchical : bool, optional
        A hierarchical fit on each fold.
    error : str, optional
        The observation-error model.
    nu : float, optional
        The Student-t's degrees of freedom [-], given.
    folds : int, optional
        Number of folds, in [2, events]; None or the number of events: leave-one-out.
    rule_priors : dict, optional
        The rule's unknowns.
    rule_draws : int, optional
        Variants per rule-built event.
    group_by : str, optional
        Hierarchical over the classes of this column.
    volume_sigma : float, optional
        Standard deviation of log10 of an observed final volume [log10].
    groups : str, optional
        Leave-one-group-out: each fold holds out the events of one class of this catalogue
        column (:func:`group_folds`); not with ``folds``.
    between_site : runout.inference.backanalysis.BetweenSite, optional
        With ``groups``: a held-out group is a new kind of site, its predictive carries the
        between-site term, and the model is also scored without it (:data:`SIGMA_ONLY`).
        Default :data:`~runout.inference.backanalysis.NEW_SITE` (``tau`` from its prior, as
        ``runout crossvalidate --groups``); None: sigma only.  Not used by leave-one-out or K
        folds (the catalogue's own sample).
    likelihood, balance_sigma, given : optional
        A fold's likelihood terms, a bin's error scale [m^3], the ``--set`` names (:func:`make_problem`); held out: the runout.

    Returns
    -------
    dict
        ``model`` (its label), ``events``, ``folds``, ``groups`` (the column, or None) and
        ``fold_groups`` (each fold's class), ``settings`` (with ``between_site``: its text or
        None), ``methods`` (each method's metrics, calibration and log predictive density
        [ln(1/m)]; a model's bands and their fold counts: :func:`_methods_table`),
        ``best_empirical`` and ``per_event`` (held-out predictions [m], PIT, fold).

    Raises
    ------
    runout.params.ParameterError
        Too few events or bad folds (:func:`check_folds`, :func:`group_folds`), ``folds``
        with ``groups``, an event without L or H, or a bad back-analysis request.
    """
    ne = len(catalogue)
    fold, folds, fold_groups = _folds(catalogue, folds, seed, groups)
    if any(e.L is None or e.H is None for e in catalogue.events):
        raise ParameterError("cross-validation needs the observed runout L and the fall height H of every event")
    check_rule_classes(catalogue, rule_priors)
    bar, obs = Progress(folds, unit="folds", enabled=progress), np.array([e.L for e in catalogue.events])
    between_site = between_site if groups else None
    scored = ["model"] + ([SIGMA_ONLY] if between_site is not None else [])  # the predictives scored: with tau first
    pred, lpds, counts = {k: np.full((3, ne), np.nan) for k in scored}, {k: np.full(ne, np.nan) for k in scored}, {k: [] for k in scored}
    pit, inside = {**{k: np.full(ne, np.nan) for k in scored}, "ls": np.full(ne, np.nan)}, {k: {lv: np.zeros(ne, bool) for lv in LEVELS} for k in [*scored, "ls"]}
    emp, lpd_ls, fold_info = {}, np.full(ne, np.nan), [{} for _ in range(ne)]  # emp: each relation's percentiles
    for k in range(folds):
        test_i = np.flatnonzero(fold == k)
        train, test = catalogue.subset(np.flatnonzero(fold != k)), catalogue.subset(test_i)
        kw = dict(rtol=rtol, error=error, nu=nu, rule_priors=rule_priors, rule_draws=rule_draws, volume_sigma=volume_sigma, balance_sigma=balance_sigma, given=given)
        post = backanalyze(make_problem(train, model, fit, priors, sigma, base, hierarchical=hierarchical, group_by=group_by, likelihood=likelihood, **kw),
                           walkers, steps, burn, seed, progress=False)
        held = make_problem(test, model, fit, priors, sigma, base, likelihood=("runout",), **kw)  # scored on the held-out runout
        for key, sc in zip(scored, _score_model_fold(post, held, obs[test_i], n_pred, seed, pit_bins(ne), [between_site, None][: len(scored)])):
            pred[key][:, test_i], pit[key][test_i], fold_inside, lpds[key][test_i], count = sc
            counts[key].append(count)  # the fold's count distributions inside the calibration's intervals
            for lv in LEVELS:
                inside[key][lv][test_i] = fold_inside[lv]
        info = {n: float(np.median(post.column(n))) for n in post.names if not n.startswith("z_")}  # the population, not a unit's deviates
        for i in test_i:
            fold_info[i] = {"fold": int(k), **({"group": fold_groups[k]} if groups else {}), **info, "acceptance": post.diagnostics["acceptance"]}
        _score_empirical_fold(train, test, test_i, obs, emp, pit, inside, lpd_ls)
        bar.update(1)
    label = describe(post.settings)  # the folds differ only in their events
    methods, per_event = _methods_table(catalogue, label, pred, emp, obs, pit, inside, lpds, lpd_ls, fold_info, counts)
    best_emp = min((m for m in methods if methods[m]["kind"] == "empirical"), key=lambda m: methods[m]["rmse"])
    settings = dict(walkers=walkers, hierarchical=hierarchical, steps=steps, burn=burn, seed=seed, n_pred=n_pred, error=error, nu=nu,
                    rule=catalogue.rule.__dict__, rule_priors=dict(rule_priors or {}), rule_draws=rule_draws, group_by=group_by,
                    volume_sigma=volume_sigma, catalogue=catalogue.source, between_site=None if between_site is None else between_site.text())
    return {"model": label, "events": ne, "folds": folds, "groups": groups, "fold_groups": fold_groups, "settings": settings,
            "methods": methods, "best_empirical": best_emp, "per_event": per_event}


def _score_model_fold(post, held: Problem, obs: np.ndarray, n_pred: int, seed: int, bins: int, between_sites=(None,)) -> list[tuple]:
    """The model's predictive of one fold's held-out events, and its scores, for each between-site term.

    The model is run once; each predictive adds its own errors
    (:func:`~runout.inference.backanalysis.predictive_errors`) to the same runs.

    Parameters
    ----------
    post : runout.inference.backanalysis.Posterior
        The posterior of the fold's complement.
    held : Problem
        The held-out events.
    obs : ndarray
        Their observed runouts L [m].
    n_pred : int
        Posterior samples of the predictive.
    seed : int
        Seed of the predictive.
    bins : int
        Bins of the PIT histogram (:func:`~runout.distributions.pit_bins` of all the events).
    between_sites : sequence of BetweenSite or None, optional
        The between-site terms to score (None: sigma only).

    Returns
    -------
    list of tuple
        For each term, ``(q, pit, inside, lpd, counts)``:
    q : ndarray
        The 10th, 50th and 90th percentiles of each event's predictive, shape (3, n) [m].
    pit : ndarray
        Each event's ``F(L_obs)`` under its predictive [-].
    inside : dict of float to ndarray of bool
        For each level of :data:`LEVELS`, whether the observation lies in the central interval.
    lpd : ndarray
        The log predictive density of each observation, as a density of L [ln(1/m)].
    counts : ndarray
        ``(intervals, events + 1)``: the distribution of the number of events inside each
        interval under the joint predictive (:func:`fold_count_pmf`) [-]; the intervals are the
        central ones of :data:`LEVELS`, then the ``bins`` PIT bins
        (:func:`~runout.distributions.calibration_bands`).
    """
    from .backanalysis import observed_runout, predictive_errors

    pr = predictive(post, held, n_pred, seed=seed, between_site=between_sites[0])
    out = [_scores(post, pr, pr["L_pred"], obs, between_sites[0], seed, bins)]
    for bs in between_sites[1:]:
        eps = predictive_errors(post, pr["draws"], obs.size, seed, bs)
        out.append(_scores(post, pr, observed_runout(pr["L_model"], eps), obs, bs, seed, bins))
    return out


def fold_count_pmf(post, pr: dict, lo: np.ndarray, hi: np.ndarray, between_site, seed: int) -> np.ndarray:
    """The distribution of how many of a fold's held-out events fall inside their intervals, under their joint predictive.

    The events of a fold share each posterior draw ``s`` (its parameters and ``sigma``) and,
    at a new kind of site, one site offset ``delta_s ~ N(0, tau_s)``: a replicate of the
    fold's observations is ``log10 L_i = log10 L_model[s, i] + delta_s + eps_si``, with
    ``eps_si`` from the error model of scale ``sigma_s``.  For a normal error its marginal
    is the predictive's (``sqrt(sigma^2 + tau^2)``, :meth:`Posterior.residuals`); for the
    Student-t it is the shared offset plus the event's Student-t.  Counted for each draw.

    Parameters
    ----------
    post : runout.inference.backanalysis.Posterior
        The fold's posterior.
    pr : dict
        Its predictive of the held-out events (:func:`~runout.inference.backanalysis.predictive`).
    lo, hi : ndarray
        Each event's interval [m], ``(events,)``; or ``(intervals, events)``: several intervals
        of each event, counted on the same replicates.
    between_site : runout.inference.backanalysis.BetweenSite or None
        The site offset's term (None: no shared offset).
    seed : int
        Seed of the replicates.

    Returns
    -------
    ndarray
        ``(events + 1,)`` probabilities of 0, 1, ..., events inside [-]; ``(intervals, events + 1)``
        for stacked intervals.
    """
    idx = pr["draws"]
    ne = pr["L_model"].shape[1]
    eps = post.residuals(np.random.default_rng([seed, 19]), idx, ne, None)
    if between_site is not None:
        eps = eps + between_site.draws(idx.size, seed)[:, None] * np.random.default_rng([seed, 23]).standard_normal((idx.size, 1))
    with np.errstate(invalid="ignore", over="ignore"):
        L = pr["L_model"] * 10.0**eps
    lo2, hi2 = np.atleast_2d(lo), np.atleast_2d(hi)
    count = np.sum((lo2[:, None, :] <= L[None]) & (L[None] <= hi2[:, None, :]), axis=2)  # (intervals, draws)
    pmf = np.stack([np.bincount(c, minlength=ne + 1) for c in count]) / idx.size
    return pmf if np.ndim(lo) == 2 else pmf[0]


def _scores(post, pr: dict, Lp: np.ndarray, obs: np.ndarray, between_site, seed: int, bins: int) -> tuple:
    """:func:`_score_model_fold`'s ``(q, pit, inside, lpd, counts)`` of one predictive ``Lp`` [m] of the runs ``pr``."""
    q = intervals(Lp)
    pit = np.mean(Lp < obs[None, :], axis=0)
    inside, ends = {}, []
    for lv in LEVELS:
        lo, hi = intervals(Lp, (50 * (1 - lv), 50 * (1 + lv)))
        inside[lv] = (lo <= obs) & (obs <= hi)
        ends.append((lo, hi))
    edges = intervals(Lp, np.linspace(0, 100, bins + 1))  # the PIT bins as intervals of L: F(L) in [j / bins, (j + 1) / bins]
    edges[0], edges[-1] = -np.inf, np.inf
    ends += [(edges[j], edges[j + 1]) for j in range(bins)]
    # log predictive density of each held-out observation: the error model's density about each draw's model runout
    idx = pr["draws"]
    scale = post.sigma()[idx]
    if between_site is not None:
        scale = np.hypot(scale, between_site.draws(idx.size, seed))
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.log10(obs)[None, :] - np.log10(pr["L_model"])
        dens = post.error.logpdf(r, scale, post.error_value("nu")[idx])
    dens = np.where(np.isfinite(pr["L_model"]), dens, -np.inf)
    with np.errstate(divide="ignore"):
        lpd = np.log(np.mean(np.exp(dens), axis=0)) - np.log(np.log(10.0) * obs)  # density of L [1/m]
    lo, hi = (np.array(e) for e in zip(*ends))
    return q, pit, inside, lpd, fold_count_pmf(post, pr, lo, hi, between_site, seed)


def _score_empirical_fold(train: Catalogue, test: Catalogue, test_i: np.ndarray, obs: np.ndarray, emp: dict, pit: dict, inside: dict,
                          lpd_ls: np.ndarray) -> None:
    """The empirical relations fitted on a fold's complement and scored on the fold, in place.

    Parameters
    ----------
    train : runout.events.Catalogue
        The fold's complement.
    test : runout.events.Catalogue
        The fold's events.
    test_i : ndarray of int
        Their indices in the catalogue.
    obs : ndarray
        The observed runouts L of the whole catalogue [m].
    emp : dict of str to ndarray
        Each relation's percentiles (3, events) [m]; filled at ``test_i``.
    pit : dict
        ``pit["ls"]``: the least-squares line's PIT [-]; filled at ``test_i``.
    inside : dict
        ``inside["ls"][level]``: its interval coverage; filled at ``test_i``.
    lpd_ls : ndarray
        Its log predictive density of L [ln(1/m)]; filled at ``test_i``.
    """
    for name, p in empirical_predictions(train, test).items():
        arr = emp.setdefault(name, np.full((3, len(obs)), np.nan))
        arr[1, test_i] = p["p50"]
        if "p10" in p:
            arr[0, test_i], arr[2, test_i] = p["p10"], p["p90"]
        if "t" in p:  # the least-squares line: a Student-t predictive of log10(H/L)
            mid, se, dof = p["t"]
            z = (np.log10(np.array([e.H / e.L for e in test.events])) - mid) / se
            pit["ls"][test_i] = 1.0 - stats.t.cdf(z, dof)  # L below the observed: H/L above it
            lpd_ls[test_i] = stats.t.logpdf(z, dof) - np.log(se) - np.log(np.log(10.0) * obs[test_i])
            for lv in LEVELS:
                inside["ls"][lv][test_i] = np.abs(z) <= stats.t.ppf(0.5 + lv / 2, dof)


SIGMA_ONLY = "sigma only"  # the key, and the label's tail, of the model scored without the between-site term


def model_method(label: str, key: str) -> str:
    """The name of a model's predictive in a cross-validation's methods: its label, with the key's tail.

    Parameters
    ----------
    label : str
        The model's label.
    key : str
        ``"model"`` (the default predictive) or :data:`SIGMA_ONLY`.

    Returns
    -------
    str
        The method's name.
    """
    return label if key == "model" else f"{label}, {key}"


def _methods_table(catalogue: Catalogue, label: str, q_models: dict, emp: dict, obs: np.ndarray, pit: dict, inside: dict,
                   lpds: dict, lpd_ls: np.ndarray, fold_info: list[dict], counts: dict):
    """Each method's held-out metrics and the model's per-event table.

    Parameters
    ----------
    catalogue : runout.events.Catalogue
        The events.
    label : str
        The model's label.
    q_models : dict of str to ndarray
        The model's held-out percentiles (3, events) [m]: ``"model"``, the default
        predictive, and (leave-one-group-out) :data:`SIGMA_ONLY`, without the between-site term.
    emp : dict of str to ndarray
        The empirical relations' percentiles (3, events) [m].
    obs : ndarray
        The observed runouts L [m].
    pit, inside : dict
        PIT [-] and interval coverage of ``"model"`` and ``"ls"``.
    lpds : dict of str to ndarray
        Log predictive densities of the model's predictives [ln(1/m)], keyed as ``q_models``.
    lpd_ls : ndarray
        That of the least-squares line [ln(1/m)].
    fold_info : list of dict
        Each event's fold and its fold's posterior medians.
    counts : dict of str to list
        Each fold's count distributions under the model's joint predictive
        (:func:`_score_model_fold`), keyed as ``q_models``.

    Returns
    -------
    methods : dict
        Per method: ``kind``, the metrics (:func:`skill`), and for the model and the
        least-squares line ``calibration`` and ``log_predictive_density``.  A model's
        calibration also holds ``fold_counts`` and ``band``, their 90% bands
        (:func:`~runout.distributions.calibration_bands`), whose 80% one is its ``band_80``.
    per_event : list of dict
        The model's held-out prediction of each event.
    """
    methods = {}
    per_event = []
    for key, q, kind in [(k, v, "model") for k, v in q_models.items()] + [(k, v, "empirical") for k, v in emp.items()]:
        name = model_method(label, key) if kind == "model" else key
        with np.errstate(divide="ignore"):
            r = np.log10(q[1] / obs)
        ins = None if np.isnan(q[0]).all() else (q[0] <= obs) & (obs <= q[2])
        methods[name] = {"kind": kind, **skill(r, ins)}
        if kind == "model":  # the bands of a calibrated joint predictive: a fold's events share its draws (and a group's offset)
            band = calibration_bands(counts[key], LEVELS)
            methods[name]["calibration"] = {**calibration(pit[key], inside[key]), "fold_counts": [c.tolist() for c in counts[key]], "band": band}
            methods[name]["log_predictive_density"] = float(np.sum(lpds[key]))
            methods[name]["band_80"] = tuple(band["coverage"]["0.8"])
        if key == "model":
            lpd = lpds[key]
            for i, e in enumerate(catalogue.events):
                per_event.append({"name": e.name, "observed_m": e.L, "p10_m": _finite(q[0, i]), "p50_m": _finite(q[1, i]),
                                  "p90_m": _finite(q[2, i]), "log10_ratio": float(r[i]), "inside_80": bool(ins[i]), "pit": float(pit[key][i]),
                                  "log_predictive_density": float(lpd[i]), **fold_info[i]})
        elif name == LS_NAME:
            methods[name]["calibration"] = calibration(pit["ls"], inside["ls"])
            methods[name]["log_predictive_density"] = float(np.sum(lpd_ls))
    return methods, per_event


def crossvalidation_table(res: dict) -> str:
    """The cross-validation as a text table, methods by rmse, with the coverage curves.

    Parameters
    ----------
    res : dict
        The result of :func:`crossvalidate`.

    Returns
    -------
    str
        The table.
    """
    what = "leave-one-out" if res.get("folds", res["events"]) == res["events"] else f"{res['folds']}-fold cross-validation"
    if res.get("groups"):
        what = f"leave-one-group-out by {res['groups']} ({res['folds']} groups)"
    lines = [f"{what} on {res['events']} events; log10(L_pred / L_obs) of the predictive median",
             f"{'method':58s} {'bias':>7s} {'rmse':>7s} {'MedAE':>7s} {'cover80':>8s} {'lpd':>8s}"]
    for name, m in sorted(res["methods"].items(), key=lambda kv: kv[1]["rmse"]):
        cov = "-" if m["coverage_80"] is None else f"{m['coverage_80']:.2f}"
        lpd = f"{m['log_predictive_density']:.2f}" if "log_predictive_density" in m else "-"
        tag = " *" if m["kind"] == "model" or name == LS_NAME else ""
        lines.append(f"{(name + tag)[:58]:58s} {m['bias']:7.3f} {m['rmse']:7.3f} {m['median_abs_error']:7.3f} {cov:>8s} {lpd:>8s}")
    lines.append("* fitted on each fold's training events; '-': the relation gives no interval")
    lines.append("lpd: sum over the held-out events of the log predictive density of the observed L [ln(1/m)]; higher is better")
    for name, m in res["methods"].items():
        if "calibration" in m:
            cov = m["calibration"]["coverage"]
            short = name if len(name) <= 44 else name[:41] + "..."
            lines.append(f"coverage of {short}: " + ", ".join(f"{float(k):.0%} -> {v:.0%}" for k, v in cov.items()))
        if "band_80" in m:
            lo, hi = m["band_80"]
            lines.append(f"  a calibrated joint predictive's 80% coverage on these folds: {lo:.0%} to {hi:.0%} (90% band; a fold's events share its draws)")
    return "\n".join(lines)


def write_crossvalidation(res: dict, out: FsPath) -> list[FsPath]:
    """Write a cross-validation: JSON, per-event CSV, text table and the two plots.

    Parameters
    ----------
    res : dict
        The result of :func:`crossvalidate`.
    out : path
        The folder (created if needed).

    Returns
    -------
    list of pathlib.Path
        ``crossvalidation.json``, ``crossvalidation_events.csv``, ``crossvalidation.png`` and
        ``calibration.png`` (``crossvalidation.txt`` is written too).
    """
    import csv

    from ..plots.inference import plot_crossvalidation

    out = FsPath(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "crossvalidation.json").write_text(json_text(res, indent=2))
    with open(out / "crossvalidation_events.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(res["per_event"][0]))
        w.writeheader()
        w.writerows(res["per_event"])
    (out / "crossvalidation.txt").write_text(crossvalidation_table(res) + "\n")
    plot_crossvalidation(res["methods"], out / "crossvalidation.png")
    from ..plots.inference import plot_calibration

    plot_calibration({k: m["calibration"] for k, m in res["methods"].items() if "calibration" in m}, out / "calibration.png")
    return [out / "crossvalidation.json", out / "crossvalidation_events.csv", out / "crossvalidation.png", out / "calibration.png"]


# -- prediction ---------------------------------------------------------------------------
def problem_from_posterior(post: Posterior, catalogue: Catalogue) -> Problem:
    """A catalogue's events run with a posterior's model, fitted parameters, materials and event rule.

    Parameters
    ----------
    post : runout.inference.backanalysis.Posterior
        The posterior.
    catalogue : runout.events.Catalogue
        The events (new sites need no observed runout).

    Returns
    -------
    runout.inference.backanalysis.Problem
        The problem, as the posterior's settings describe it.
    """
    from ..params import Params

    s = post.settings
    if s.get("group_by"):
        catalogue.classes(s["group_by"])  # a site's class is read as the fit read its classes: two spellings of one refused
    rule = s.get("rule") or {}
    cat = catalogue.with_rule(**rule) if rule else catalogue
    terms = s.get("likelihood")
    if terms and "balance" in terms and not any(e.balance is not None for e in cat.events):  # events without a balance: their runouts
        terms = [t for t in terms if t != "balance"] or ["runout"]
    return make_problem(cat, s["model"], s["fit"], s["priors"], s["sigma"], Params.from_mapping(s["base"]), s.get("observable", "L"), s.get("rtol"),
                        error=s.get("error", "normal"), nu=s.get("nu"), rule_priors=s.get("rule_priors") or None, rule_draws=int(s.get("rule_draws", 1)),
                        volume_sigma=s.get("volume_sigma"), likelihood=terms,
                        balance_sigma=s.get("balance_sigma") if terms and "balance" in terms else None,  # stored always; read with its term only
                        given=s.get("given", list(s["base"])))  # a posterior of before 2026-12-20 shared all of its base, case files' events too


def predict_catalogue(post: Posterior, catalogue: Catalogue, n: int = 400, seed: int = 0, between_site: BetweenSite | None = NEW_SITE) -> list[dict]:
    """The posterior predictive runout of every event of a catalogue.

    An event that the posterior was not fitted on (by name) is a new site, and its
    predictive carries the between-site term; one of the posterior's own events does not.

    Parameters
    ----------
    post : runout.inference.backanalysis.Posterior
        The posterior.
    catalogue : runout.events.Catalogue
        The sites.
    n : int, optional
        Posterior samples.
    seed : int, optional
        Seed of the predictive.
    between_site : runout.inference.backanalysis.BetweenSite, optional
        The between-site term of new sites (default: its prior); None: sigma only.

    Returns
    -------
    list of dict
        ``name``, ``L_p10_m``, ``L_p50_m``, ``L_p90_m``: the horizontal runout, crown to distal
        end [m] (None where not finite); ``L_observed_m``: the catalogue's L [m], or None;
        ``between_site``: whether the term was included; ``own``: whether the event is one of
        the posterior's own (by name); with a ``--group-by`` posterior, ``class``: the event's
        value of its column and ``class_fitted``: whether that class was fitted (else the
        event gets the population, :meth:`runout.distributions.Samples.draws`).
    """
    prob = problem_from_posterior(post, catalogue)
    prob.observable = "L"
    own = np.array([s.event.name in post.settings.get("events", {}) for s in prob.events], dtype=bool)
    new = ~own & (between_site is not None)
    q = intervals(predictive(post, prob, n, seed=seed, between_site=between_site, new_sites=new)["L_pred"])
    gb, fitted = post.settings.get("group_by"), post.settings.get("classes") or []
    return [{"name": s.event.name, "L_p10_m": _finite(q[0, i]), "L_p50_m": _finite(q[1, i]), "L_p90_m": _finite(q[2, i]),
             "L_observed_m": s.event.L, "between_site": bool(new[i]), "own": bool(own[i]),
             **({"class": s.event.attr(gb), "class_fitted": s.event.attr(gb) in fitted} if gb else {})} for i, s in enumerate(prob.events)]


def say(msg: str) -> None:
    """Print a message on stderr, prefixed ``runout:``.

    Parameters
    ----------
    msg : str
        The message.
    """
    print(f"runout: {msg}", file=sys.stderr, flush=True)


def _path_coordinate(profile, h: np.ndarray) -> np.ndarray:
    """Path coordinate [m] of horizontal positions ``h`` [m] on a profile (``h`` increases along
    it), extended linearly beyond its ends along the first and last segments."""
    s, hh = np.asarray(profile.s, float), np.asarray(profile.h, float)
    out = np.interp(h, hh, s)
    lo, hi = h < hh[0], h > hh[-1]
    out[lo] = s[0] + (h[lo] - hh[0]) * (s[1] - s[0]) / (hh[1] - hh[0])
    out[hi] = s[-1] + (h[hi] - hh[-1]) * (s[-1] - s[-2]) / (hh[-1] - hh[-2])
    return out


def predict_case(case: str, posterior_dir, n: int = 2000, seed: int = 0, out="runout-predict", progress: bool = True,
                 overrides: dict | None = None, between_site: BetweenSite | None = NEW_SITE) -> dict:
    """``runout predict CASE``: the posterior predictive on a new case, through the ensemble machinery.

    The posterior samples are the joint input of the fitted parameters (``posterior`` in an
    ensemble spec), the case gives the path and every other parameter; the likelihood's
    observation error is then added to each member's runout
    (:func:`~runout.inference.backanalysis.observed_runout`).

    Parameters
    ----------
    case : str
        A built-in case or a case file.
    posterior_dir : path
        A back-analysis folder.
    n : int, optional
        Members (posterior draws).
    seed : int, optional
        Seed of the ensemble and the observation errors.
    out : path, optional
        The ensemble's output folder.
    progress : bool, optional
        Show a progress bar on stderr.
    overrides : dict, optional
        Parameters set for every member (``--set``), in user units.
    between_site : runout.inference.backanalysis.BetweenSite, optional
        The between-site term of a new site (default: its prior); None: sigma only.

    Returns
    -------
    dict
        ``L_p10_m``, ``L_p50_m``, ``L_p90_m``: the horizontal runout, crown to front [m];
        ``between_site``: the line of :meth:`~runout.inference.backanalysis.BetweenSite.text`, or None;
        ``unstopped_fraction`` [-]; ``exceedance``: ``P[front beyond x]`` [-] along the path at
        ``front_beyond_toe_m`` [m] (path coordinate from the toe); the case, model, ensemble
        folder and posterior.
    """
    from .. import io
    from ..ensemble import parse_spec, run_ensemble
    from ..distributions import POSTERIOR_DRAW
    from ..ensemble.spec import base_scenario
    from .backanalysis import observed_runout
    from .outputs import load_posterior

    post = load_posterior(posterior_dir)
    model = post.settings["model"]
    given = base_scenario(case).replace(**overrides).values if overrides else {}  # validated, words resolved (d_w = "dry")
    fixed = {k: {"dist": "fixed", "value": given[k]} for k in overrides or {}}  # --set: the same value for every member
    spec = parse_spec({"case": case, "models": [model], "n": n, "seed": seed, "chunk": min(n, 2000), "posterior": str(posterior_dir), "params": fixed})
    run_ensemble(spec, out, progress=progress, plots=True)
    root = FsPath(out) / spec.name
    lab = MODELS[model].column_prefix
    cols = ["member", POSTERIOR_DRAW] + [f"{lab}_{k}" for k in ("crown_to_front_horizontal_m", "front_x_m", "stopped", "end_code")]
    t = io.read_chunks(root, cols).to_pydict()
    order = np.argsort(t["member"])
    draw = np.asarray(t[POSTERIOR_DRAW], dtype=np.int64)[order]
    L = np.asarray(t[f"{lab}_crown_to_front_horizontal_m"], float)[order]
    hf = np.asarray(t[f"{lab}_front_x_m"], float)[order]
    stopped = np.asarray(t[f"{lab}_stopped"], bool)[order]
    tau = None if between_site is None else between_site.draws(draw.size, seed)
    eps = post.residuals(np.random.default_rng([seed, 11]), draw, 1, tau)[:, 0]
    Lp = np.where(stopped, observed_runout(L, eps), np.inf)
    sc = base_scenario(spec.case)
    sc = sc.replace(**{k: given[k] for k in overrides}) if overrides else sc
    prof = sc.profile()
    with np.errstate(invalid="ignore"):
        front = np.where(stopped, _path_coordinate(prof, hf + (Lp - L)) - prof.toe, np.inf)
    fin = front[np.isfinite(front)]
    x = np.linspace(fin.min(), fin.max(), 200) if fin.size else np.zeros(1)
    p = (front[None, :] > x[:, None]).mean(axis=1)
    q = np.percentile(Lp, (10, 50, 90), method="inverted_cdf")
    warn_materials(post, sc)
    result = {"case": case, "model": MODELS[model].label, "n": n, "posterior": str(posterior_dir), "ensemble": str(root),
              "L_p10_m": _finite(q[0]), "L_p50_m": _finite(q[1]), "L_p90_m": _finite(q[2]), "unstopped_fraction": float(np.mean(~stopped)),
              "between_site": None if between_site is None else between_site.text(),
              "exceedance": {"front_beyond_toe_m": x.tolist(), "probability": p.tolist()}}
    from ..plots.inference import plot_exceedance

    plot_exceedance(x, p, q, f"{case} ({MODELS[model].label}, posterior predictive)", root / "exceedance_predictive.png")
    (root / "predict.json").write_text(json_text(result, indent=2))
    return result


def warn_materials(post: Posterior, scenario) -> None:
    """Say (on stderr) which materials of a case differ from those a posterior was calibrated with.

    ``runout predict`` and ``runout map --posterior`` say it before they run.  The fitted
    parameters, those the event rule sets per event and those a fitted one unsets are not
    compared; nor is a parameter the posterior's model does not read.  A calibration event
    with a case file was fitted with its case's own materials (``case_materials``), the others
    with ``base``: a value is said when it is none of those.  A case whose ``d_w / H`` differs
    from the event rule's ``d_w_ratio`` is said too.

    Parameters
    ----------
    post : Posterior
        The posterior (its settings: ``base``, the shared materials, ``case_materials``, the
        events' own, ``events`` and ``model``).
    scenario : runout.scenario.Scenario
        The case it predicts.
    """
    base = post.settings["base"]
    from ..params import PARAMETERS

    skip = set(post.fit) | set(EventRule.SETS) | {PARAMETERS[f].alternative for f in post.fit if f in PARAMETERS and PARAMETERS[f].alternative}
    rh = MODELS[post.settings["model"]]
    own = list((post.settings.get("case_materials") or {}).values())  # the events' case files' own materials
    events = max(len(post.settings.get("events") or ()), 1)
    fitted_with = {}
    for k in scenario.params.values:  # each parameter's values over the calibration's events
        vals = [o[k] for o in own if k in o] + ([base.get(k)] if sum(k in o for o in own) < events else [])
        fitted_with[k] = [v for i, v in enumerate(vals) if v not in vals[:i]]
    diff = [k for k, v in scenario.params.values.items() if k not in skip and rh.reads(k) and v not in fitted_with[k]]
    if diff:
        say("note: the case's " + ", ".join(f"{k} = {scenario.params.values[k]!r}" for k in diff)
            + " differ from the calibration's (" + ", ".join(" or ".join(map(repr, fitted_with[k])) + (" by event" if len(fitted_with[k]) > 1 else "") for k in diff)
            + "); the posterior was fitted with the latter")
    ratio = (post.settings.get("rule") or {}).get("d_w_ratio")
    p = scenario.params
    if ratio is not None and abs(p.d_w / p.H - ratio) > 1e-9:
        say(f"note: the posterior was fitted on events with d_w = {ratio:g} H ({'dry' if ratio == 1 else 'saturated' if ratio == 0 else 'partly saturated'}); "
            f"the case has d_w = {p.d_w:.6g} m of H = {p.H:.6g} m (d_w / H = {p.d_w / p.H:.3g}): give --set d_w=... to match, or say why not")
