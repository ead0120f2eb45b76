"""Model choice by PSIS-LOO (Vehtari, Gelman & Gabry 2017), computed by ArviZ.

A back-analysis stores the log likelihood of each event under a thinned set of its
posterior samples (``log_likelihood.parquet``: one row per sample, its walker and step, one
column per event).  From it ArviZ's ``loo`` gives the expected log pointwise predictive
density ``elpd_loo`` with its standard error, the effective number of parameters ``p_loo``
and a Pareto ``k`` per event (above ``good_k``, 0.62 for 400 draws and at most 0.7, that
event's estimate is unreliable; Vehtari et al. 2024, arXiv:1507.02646), and
``compare`` ranks several back-analyses of the same events, with the standard error
``dse`` of each difference from the best.

Two models "cannot be told apart" here when their ``elpd_loo`` differ by less than twice
that standard error (``|elpd_diff| < 2 dse``), the rule of thumb of Sivula, Magnusson &
Vehtari (2020, arXiv:2008.10296) for differences above about 4.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path as FsPath

import numpy as np
from scipy import stats

from ..params import ParameterError
from ..distributions import coverage_band  # noqa: F401  (the band lives in runout.distributions)
from .backanalysis import describe

FILE = "log_likelihood.parquet"
N_DRAWS = 400  # posterior samples the log likelihood is stored for (thinned evenly along each walker)
TELL_APART = 2.0  # |elpd_diff| below TELL_APART x dse: the two cannot be told apart


def thinned(post, n: int = N_DRAWS) -> np.ndarray:
    """Indices of a thinned set of the samples, every walker at the same evenly spread steps.

    ``ceil(n / walkers)`` steps over the kept chain, so that each walker is a chain for
    ArviZ's relative efficiency.

    Parameters
    ----------
    post : runout.inference.backanalysis.Posterior
        The samples.
    n : int, optional
        Samples wanted (at least one step of every walker).

    Returns
    -------
    ndarray of int
        ``(steps, walkers)`` indices into ``post.samples`` (step-major).
    """
    steps, walkers = post.chain.shape[:2]
    m = int(min(steps, max(1, -(-n // walkers))))
    at = np.linspace(0, steps - 1, m).round().astype(int)
    return at[:, None] * walkers + np.arange(walkers)[None, :]


def log_likelihood(post, problem, n: int = N_DRAWS) -> tuple[np.ndarray, np.ndarray]:
    """The log likelihood of each event under a thinned set of the samples.

    Parameters
    ----------
    post : runout.inference.backanalysis.Posterior
        The samples.
    problem : runout.inference.backanalysis.Problem
        The events (:meth:`~runout.inference.backanalysis.Problem.pointwise`).
    n : int, optional
        Samples wanted (:func:`thinned`).

    Returns
    -------
    idx : ndarray of int
        ``(steps, walkers)`` indices of the samples.
    ll : ndarray
        ``(steps, walkers, events)`` log likelihoods.
    """
    idx = thinned(post, n)
    ll = problem.pointwise(post.samples[idx.reshape(-1)])
    return idx, ll.reshape(*idx.shape, -1)


def _idata(ll: np.ndarray, events: list[str]):
    """An ArviZ InferenceData with the log likelihood ``(chain, draw, event)`` (walkers as chains)."""
    import arviz as az

    chains = np.moveaxis(ll, 1, 0)  # (walkers, steps, events)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "more chains than draws": a thinned ensemble has many walkers and few steps each
        return az.from_dict(posterior={"_": np.zeros(chains.shape[:2])}, log_likelihood={"y": chains},
                            coords={"event": list(events)}, dims={"y": ["event"]})


def loo(ll: np.ndarray, events: list[str]) -> dict:
    """ArviZ's PSIS-LOO of a log likelihood.

    Parameters
    ----------
    ll : ndarray
        ``(steps, walkers, events)`` log likelihoods.
    events : list of str
        The events' names.

    Returns
    -------
    dict
        ``elpd_loo``, its ``se``, ``p_loo``, the Pareto ``k`` of each event, ``good_k``
        (``min(1 - 1/log10(S), 0.7)`` for ``S`` draws; 0.62 for 400), the events above it and
        the number of draws; or ``elpd_loo = None`` with a ``note`` where some sample gives an
        event zero likelihood.

    References
    ----------
    .. [1] Vehtari, A., Gelman, A. and Gabry, J. (2017), Practical Bayesian model evaluation using leave-one-out cross-validation and WAIC, Statistics and Computing 27, 1413-1432, doi:10.1007/s11222-016-9696-4.
    """
    import arviz as az

    if not np.isfinite(ll).all():
        bad = [e for e, ok in zip(events, np.isfinite(ll).all(axis=(0, 1))) if not ok]
        return {"elpd_loo": None, "note": "some samples give these events zero likelihood (they did not move or stop): " + ", ".join(bad)}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = az.loo(_idata(ll, events), pointwise=True)
    k = np.asarray(res.pareto_k)
    good = float(res.get("good_k", 0.7))
    return {"elpd_loo": float(res.elpd_loo), "se": float(res.se), "p_loo": float(res.p_loo),
            "pareto_k": {e: float(v) for e, v in zip(events, k)}, "good_k": good, "k_above_good": [e for e, v in zip(events, k) if v > good],
            "draws": int(ll.shape[0] * ll.shape[1])}


def write(out: FsPath, post, idx: np.ndarray, ll: np.ndarray, events: list[str]) -> FsPath:
    """Write ``log_likelihood.parquet``: per sample its walker and step, then one column per event.

    Parameters
    ----------
    out : path
        The back-analysis folder.
    post : runout.inference.backanalysis.Posterior
        The samples (for the walkers and the burn-in).
    idx : ndarray of int
        ``(steps, walkers)`` indices of the samples (:func:`thinned`).
    ll : ndarray
        ``(steps, walkers, events)`` log likelihoods.
    events : list of str
        The events' names (the columns).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    walkers = post.chain.shape[1]
    flat = idx.reshape(-1)
    cols = {"walker": flat % walkers, "step": flat // walkers + post.settings["burn"]}
    cols.update({e: ll.reshape(-1, len(events))[:, j] for j, e in enumerate(events)})
    path = FsPath(out) / FILE
    pq.write_table(pa.table(cols), path)
    return path


def read(folder) -> tuple[np.ndarray, list[str], dict]:
    """The log likelihood, events and settings of a back-analysis folder.

    Parameters
    ----------
    folder : path
        A folder written by ``runout backanalyze --out``.

    Returns
    -------
    ll : ndarray
        ``(steps, walkers, events)`` log likelihoods.
    events : list of str
        The events' names.
    settings : dict
        The back-analysis's settings.

    Raises
    ------
    runout.params.ParameterError
        Not a back-analysis folder with a log likelihood.
    """
    import pyarrow.parquet as pq

    from .outputs import SETTINGS

    folder = FsPath(folder)
    if not (folder / FILE).is_file() or not (folder / SETTINGS).is_file():
        raise ParameterError(f"--compare {str(folder)!r}: not a back-analysis folder with {FILE} (write one with runout backanalyze --out)")
    doc = json.loads((folder / SETTINGS).read_text())
    t = pq.read_table(folder / FILE).to_pydict()
    events = list(doc["settings"]["events"])
    walkers = int(doc["settings"]["walkers"])
    ll = np.column_stack([np.asarray(t[e], float) for e in events])
    return ll.reshape(-1, walkers, len(events)), events, doc["settings"]


def compare(folders: list[str]) -> dict:
    """ArviZ's ``compare`` (PSIS-LOO, log scale) of back-analyses of the same events and observable.

    Two models cannot be told apart when ``|elpd_diff| < 2 dse`` (Sivula, Magnusson & Vehtari
    2020, arXiv:2008.10296).

    Parameters
    ----------
    folders : list of str
        At least two back-analysis folders.

    Returns
    -------
    dict
        ``events`` (their number), ``observable``, and ``rows``: one per folder, best first,
        with ``elpd_loo``, ``p_loo``, ``elpd_diff``, ``se``, ``dse``, stacking ``weight``,
        ``pareto_k_warning`` and ``tell_apart`` (``|elpd_diff| >= 2 dse`` from the best; None
        for the best).

    Raises
    ------
    runout.params.ParameterError
        Fewer than two folders, folders fitted on other events or another observable, or a
        log likelihood that is not finite.

    References
    ----------
    .. [1] Vehtari, A., Gelman, A. and Gabry, J. (2017), Practical Bayesian model evaluation using leave-one-out cross-validation and WAIC, Statistics and Computing 27, 1413-1432, doi:10.1007/s11222-016-9696-4.
    """
    import arviz as az

    if len(folders) < 2:
        raise ParameterError("--compare needs at least two back-analysis folders")
    data, first = {}, None
    for f in folders:
        ll, events, s = read(f)
        key = (tuple(events), s.get("observable", "L"))
        if first is None:
            first = key
        elif key != first:
            raise ParameterError(f"--compare {f!r}: fitted on other events or another observable than {folders[0]!r}; "
                                 "PSIS-LOO compares models of the same observations")
        if not np.isfinite(ll).all():
            raise ParameterError(f"--compare {f!r}: some samples give an event zero likelihood; PSIS-LOO needs finite values")
        name = f"{describe(s)} [{f}]"
        data[name] = _idata(ll, events)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        table = az.compare(data, ic="loo", scale="log")
    rows = []
    for name, r in table.iterrows():
        diff, dse = float(r["elpd_diff"]), float(r["dse"])
        rows.append({"model": name, "rank": int(r["rank"]), "elpd_loo": float(r["elpd_loo"]), "p_loo": float(r["p_loo"]),
                     "elpd_diff": diff, "se": float(r["se"]), "dse": dse, "weight": float(r["weight"]), "pareto_k_warning": bool(r["warning"]),
                     "tell_apart": None if int(r["rank"]) == 0 else bool(abs(diff) >= TELL_APART * dse)})
    return {"events": len(first[0]), "observable": first[1], "rows": rows}


def compare_table(res: dict) -> str:
    """The comparison of :func:`compare` as a text table, with a verdict per model.

    Parameters
    ----------
    res : dict
        The result of :func:`compare`.

    Returns
    -------
    str
        The table.
    """
    lines = [f"PSIS-LOO on {res['events']} events (ArviZ compare, log scale; higher elpd is better)",
             f"{'model':64s} {'elpd_loo':>9s} {'se':>6s} {'p_loo':>6s} {'diff':>7s} {'dse':>6s} {'weight':>6s}  verdict"]
    for r in res["rows"]:
        verdict = "best" if r["tell_apart"] is None else ("worse" if r["tell_apart"] else "cannot be told apart from the best")
        if r["pareto_k_warning"]:
            verdict += "; a Pareto k too high (unreliable)"
        lines.append(f"{r['model'][:64]:64s} {r['elpd_loo']:9.2f} {r['se']:6.2f} {r['p_loo']:6.2f} {r['elpd_diff']:7.2f} {r['dse']:6.2f} "
                     f"{r['weight']:6.2f}  {verdict}")
    lines.append(f"verdict: 'worse' when elpd_diff is at least {TELL_APART:g} x dse below the best")
    return "\n".join(lines)
