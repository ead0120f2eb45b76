"""Back analysis: the value of one parameter for which a model reproduces one observation.

The observed quantity ``q(p)`` (any summary key of a run: ``reach_angle_deg``,
``horizontal_m``, ``front_beyond_toe_m``, ``travel_m``, ``duration_s``, ``vmax_ms``) is
evaluated on a grid over the bounds; each sign change of ``q(p) - observed`` is refined
with Brent's method.  If no value in the bounds matches, the result says so and gives
the closest value found.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from .cases import resolve
from .params import PLANES_PARAMETERS
from .rheology import REGISTRY
from .rheology import get as get_model
from .params import ALL_PARAMETERS
from .params import ParameterError
from .solver import simulate

def observables(model: str) -> list[str]:
    """The summary keys a parameter can be fitted to for a model.

    Its outputs declared ``observable`` (:data:`runout.outcome.OUTPUTS` and the rheology's
    maxima).

    Parameters
    ----------
    model : str
        A registered rheology (``runout.rheology.REGISTRY``).

    Returns
    -------
    list of str
        Summary keys, e.g. ``reach_angle_deg``, ``front_beyond_toe_m``, ``duration_s``.
    """
    return [o.key for o in get_model(model).outputs() if o.observable]


@dataclass
class Calibration:
    """The result of :func:`calibrate`: the value of one parameter that reproduces one observation.

    Parameter values are in the parameter's user unit (``runout params``: degrees for
    angles); an observed value is in the unit of its summary key (the key's suffix: ``_m``
    [m], ``_deg`` [deg], ``_s`` [s], ``_ms`` [m/s]).

    Parameters
    ----------
    parameter : str
        The fitted parameter.
    observed_name : str
        The summary key it was fitted to.
    observed : float
        The observed value (the key's unit).
    model : str
        The rheology.
    value : float or None
        The fitted value (the parameter's user unit); None if none matched.
    residual : float or None
        The run's value minus the observed one at ``value`` (or at the closest value found).
    matched : bool
        Whether a value in the bounds reproduces the observation.
    summary : dict or None
        The run summary at ``value`` (or at the closest value); None if no run stopped.
    message : str
        A one-line account of the result.
    roots : list of float
        Every value in the bounds that reproduces the observation, ranked (fewest slide-backs,
        then the lower value).
    grid : list of tuple of (float, float)
        The scan: (parameter value, the run's observed quantity, NaN where it did not stop).
    """
    parameter: str
    observed_name: str
    observed: float
    model: str
    value: float | None
    residual: float | None
    matched: bool
    summary: dict | None
    message: str
    roots: list[float] = field(default_factory=list)
    grid: list[tuple[float, float]] = field(default_factory=list)


def calibrate(case, observed_name: str, observed: float, fit: str, model: str = "general", bounds=None, n_grid: int = 13, xtol: float = 1e-9,
              announce=None) -> Calibration:
    """Find the value of one parameter for which a model reproduces one observed quantity.

    The quantity ``q(p)`` is evaluated on a grid over the bounds (geometric for a
    parameter on a log scale); each sign change of ``q(p) - observed`` is refined with
    Brent's method.  Runs that do not come to rest are skipped.  If no value in the bounds
    matches, the result says so and gives the closest value found.

    Parameters
    ----------
    case : str or runout.scenario.Scenario
        A built-in case, a case file or a scenario (``runout.cases.resolve``).
    observed_name : str
        A summary key of the model (:func:`observables`).
    observed : float
        Its observed value, in the key's unit ([m], [deg], [s] or [m/s]).
    fit : str
        The parameter to fit.
    model : str, optional
        The rheology (default ``"general"``).
    bounds : tuple of (float, float), optional
        ``(LO, HI)`` in the parameter's user unit; default its ``fit_bounds``, else its
        allowed range (just inside open ends; ``d_w``: from ``d_w_min`` to ``H``).
    n_grid : int, optional
        Points of the scan.
    xtol : float, optional
        Relative tolerance of Brent's method on the parameter [-].
    announce : callable, optional
        Called once the request is valid, before the first run.

    Returns
    -------
    Calibration
        The fitted value (or the closest one), the roots and the scan.

    Raises
    ------
    runout.params.ParameterError
        An unknown observable or parameter, a parameter the model does not read, a
        non-finite observation, bounds not ordered or outside the parameter's range.
    """
    base, lo, hi = _checked_request(case, observed_name, observed, fit, model, bounds)
    if announce is not None:
        announce()

    cache: dict[float, dict] = {}

    def run(value):
        if value not in cache:
            cache[value] = simulate(base.replace(**{fit: value}), model).summary
        return cache[value]

    def g(value):
        s = run(value)
        # a run that did not come to rest has no runout to compare
        return s[observed_name] - observed if s["stopped"] else math.nan

    if ALL_PARAMETERS[fit].log_scale and lo > 0:
        grid = np.geomspace(lo, hi, n_grid)
    else:
        grid = np.linspace(lo, hi, n_grid)
    vals = [g(float(p)) for p in grid]
    roots = _bracketed_roots(g, grid, vals, xtol)
    grid_pairs = [(float(p), math.nan if math.isnan(v) else float(run(float(p))[observed_name])) for p, v in zip(grid, vals)]
    roots = [r for r in roots if not math.isnan(g(r))]
    if not roots:
        return _no_match(run, fit, observed_name, observed, model, lo, hi, grid, vals, grid_pairs)
    # several values may reproduce the observation: the first is the one whose mass comes to
    # rest without sliding back (fewest reversals), then the lower value; the others follow
    roots = sorted(roots, key=lambda r: (run(r)["reversals"], r))
    value = roots[0]
    msg = f"{fit} = {value:.6g} reproduces {observed_name} = {observed:g}"
    if len(roots) > 1:
        msg += (f" with {run(value)['reversals']} slide-back(s); other solutions in the bounds: "
                + ", ".join(f"{r:.4g} ({run(r)['reversals']} slide-back(s))" for r in roots[1:])
                + " (ranked: fewest slide-backs first, then the lower value)")
    return Calibration(fit, observed_name, observed, model, value, float(g(value)), True, run(value), msg, roots, grid_pairs)


CALIBRATE_TERMS = ("runout", "balance")  # the terms of calibrate's likelihood (--likelihood): backanalyze's without the volumes
RUNOUT_KEY = "crown_to_front_horizontal_m"  # the runout a case observes (its [observed] table)


def calibrate_likelihood(case: str, terms, fit: str, model: str = "general", bounds=None, sigma: float | None = None,
                         balance_sigma: float | None = None, n_grid: int = 13, announce=None) -> Calibration:
    """The value of one parameter of greatest likelihood of a case's observations.

    The likelihood is that of ``runout backanalyze`` (docs/backanalysis.md, docs/entrainment.md)
    for one event, one parameter and flat prior: the terms ``runout`` (``log10 L_obs`` normal
    about ``log10 L`` with sd ``sigma``) and ``balance`` (:func:`runout.balance.balance_loglik`
    on the along-path balance, scale ``balance_sigma``), each from the case's ``[observed]``
    table (a built-in case's or a case file's: :func:`runout.casefile.observations`).  Its log is evaluated on a grid over the bounds (geometric for a log-scale
    parameter) and its greatest value refined by Brent's bounded method between the grid's
    neighbours.  Runs that do not come to rest have no likelihood.

    Parameters
    ----------
    case : str
        A built-in case with observations (``runout cases``), or a case file (``.toml``) with
        an ``[observed]`` table.
    terms : str or iterable of str
        The likelihood's terms (:data:`CALIBRATE_TERMS`), a comma-separated string or a list.
    fit : str
        The parameter to fit.
    model : str, optional
        The rheology.
    bounds : tuple of (float, float), optional
        ``(LO, HI)`` in the parameter's user unit (default as :func:`calibrate`).
    sigma : float, optional
        The runout's error [log10 units] (None: 0.05); only with the ``runout`` term.
    balance_sigma : float, optional
        The error scale of one bin's volume [m^3] (None: :data:`runout.balance.BALANCE_SIGMA`);
        only with the ``balance`` term.
    n_grid : int, optional
        Points of the scan.
    announce : callable, optional
        Called once the request is valid, before the first run.

    Returns
    -------
    Calibration
        ``value`` the maximum-likelihood value, ``residual`` the log likelihood there [-],
        ``grid`` the scan as ``(value, log likelihood)``.

    Raises
    ------
    runout.params.ParameterError
        A case that is neither built in nor a case file, or does not observe a term, an unknown term, a bad
        ``sigma`` or ``balance_sigma``, or a request :func:`calibrate` refuses.
    """
    from scipy.optimize import minimize_scalar

    from .balance import BALANCE_KEYS, BALANCE_SIGMA, balance_loglik, check_balance, modelled_along
    from .casefile import observations

    terms = [t.strip() for t in terms.split(",")] if isinstance(terms, str) else list(terms)
    if not terms or any(t not in CALIBRATE_TERMS for t in terms):
        raise ParameterError(f"--likelihood {','.join(terms)!r}: give one or both of {', '.join(CALIBRATE_TERMS)}, comma-separated")
    terms = [t for t in CALIBRATE_TERMS if t in terms]  # each term once, as backanalyze reads them
    for given, term, option in ((sigma, "runout", "--sigma"), (balance_sigma, "balance", "--balance-sigma")):
        if given is not None and term not in terms:
            raise ParameterError(f"{option} is the error scale of the {term} term, which --likelihood {','.join(terms)} leaves out: "
                                 f"it would be ignored; leave out {option} or add {term}")
    sigma = 0.05 if sigma is None else sigma
    obs = observations(case)
    need = ([RUNOUT_KEY] if "runout" in terms else []) + (list(BALANCE_KEYS) if "balance" in terms else [])
    missing = [k for k in need if k not in obs]
    if missing:
        raise ParameterError(f"--likelihood {','.join(terms)}: case {case!r} does not observe {', '.join(missing)}")
    if not (isinstance(sigma, (int, float)) and 0.0 < sigma <= 2.0):
        raise ParameterError(f"--sigma {sigma!r} is outside the allowed range (0, 2] (log10 units)")
    balance_sigma = BALANCE_SIGMA if balance_sigma is None else balance_sigma
    if not (isinstance(balance_sigma, (int, float)) and 0.0 < balance_sigma <= 1e9):
        raise ParameterError(f"--balance-sigma {balance_sigma!r} is outside the allowed range (0, 1e+09] (m3)")
    edges, obs_e, obs_d = check_balance(*(obs[k][0] for k in BALANCE_KEYS), f"case {case!r}") if "balance" in terms else (None,) * 3
    L_obs = obs[RUNOUT_KEY][0] if "runout" in terms else 1.0
    base, lo, hi = _checked_request(case, RUNOUT_KEY, L_obs, fit, model, bounds)
    if announce is not None:
        announce()
    cache: dict[float, tuple] = {}

    def loglik(value):
        if value not in cache:
            r = simulate(base.replace(**{fit: value}), model)
            ll = -math.inf
            if r.summary["stopped"]:
                ll = 0.0
                if "runout" in terms:
                    z = (math.log10(L_obs) - math.log10(r.summary[RUNOUT_KEY])) / sigma
                    ll += -0.5 * z * z - math.log(sigma * math.sqrt(2.0 * math.pi))
                if "balance" in terms:
                    ll += float(balance_loglik(obs_e, obs_d, *modelled_along(r, edges), balance_sigma))
            cache[value] = (ll, r.summary)
        return cache[value][0]

    log = ALL_PARAMETERS[fit].log_scale and lo > 0
    grid = np.geomspace(lo, hi, n_grid) if log else np.linspace(lo, hi, n_grid)
    lls = np.array([loglik(float(p)) for p in grid])
    if not np.isfinite(lls).any():
        return Calibration(fit, "likelihood " + "+".join(terms), math.nan, model, None, None, False, None,
                           f"no value of {fit} in [{lo:g}, {hi:g}] brings the mass to rest", [], [(float(p), -math.inf) for p in grid])
    k = int(np.argmax(lls))
    a, b = grid[max(k - 1, 0)], grid[min(k + 1, n_grid - 1)]
    to, back = (math.log, math.exp) if log else (float, float)
    res = minimize_scalar(lambda u: -loglik(back(u)), bounds=(to(a), to(b)), method="bounded", options={"xatol": 1e-6 * max(1.0, abs(to(b)))})
    value = float(back(res.x)) if -res.fun >= lls[k] else float(grid[k])
    ll = loglik(value)
    msg = (f"{fit} = {value:.6g} has the greatest likelihood ({'+'.join(terms)}: log L = {ll:.6g}) of the observations of case "
           f"{case!r} in [{lo:g}, {hi:g}]")
    return Calibration(fit, "likelihood " + "+".join(terms), math.nan, model, value, ll, True, cache[value][1], msg, [value],
                       [(float(p), float(v)) for p, v in zip(grid, lls)])


def _checked_request(case, observed_name, observed, fit, model, bounds):
    """Check a calibration request and settle its bounds.

    Parameters
    ----------
    case, observed_name, observed, fit, model, bounds
        As for :func:`calibrate`.

    Returns
    -------
    base : runout.scenario.Scenario
        The resolved case.
    lo, hi : float
        The bounds of the scan, in the parameter's user unit; both ends validated.

    Raises
    ------
    runout.params.ParameterError
        As listed for :func:`calibrate`.
    """
    obs_keys = observables(model)
    if observed_name not in obs_keys:
        raise ParameterError(f"observed quantity {observed_name!r} unknown for --model {model}; choose one of: {', '.join(obs_keys)}")
    if fit not in ALL_PARAMETERS:
        raise ParameterError(f"unknown parameter {fit!r} to fit; known parameters: {', '.join(ALL_PARAMETERS)}")
    if not math.isfinite(observed):
        raise ParameterError(f"observed {observed_name} = {observed!r} is not finite")
    base = resolve(case)
    rh = get_model(model)
    if fit not in PLANES_PARAMETERS and not rh.reads(fit):
        users = [m for m, r in REGISTRY.items() if r.reads(fit)]
        raise ParameterError(f"{fit} does not act in the {rh.label}: use --model {' or '.join(users) or '(none reads it)'}")
    if bounds is None:
        bounds = _default_bounds(base, fit)
    lo, hi = float(bounds[0]), float(bounds[1])
    if not lo < hi:
        raise ParameterError(f"bounds for {fit!r} must satisfy LO < HI; got {lo:g}, {hi:g}")
    base.replace(**{fit: lo}), base.replace(**{fit: hi})  # validates both ends
    return base, lo, hi


def _default_bounds(base, fit):
    """The default bounds of a fit: the parameter's ``fit_bounds``, else its allowed range.

    Parameters
    ----------
    base : runout.scenario.Scenario
        The case (``d_w`` runs from its ``d_w_min`` to its ``H`` [m]).
    fit : str
        The parameter.

    Returns
    -------
    tuple of (float, float)
        ``(LO, HI)`` in the parameter's user unit, just inside open ends of its range.

    Raises
    ------
    runout.params.ParameterError
        The parameter has no default bounds and an unbounded range.
    """
    bounds = ALL_PARAMETERS[fit].fit_bounds
    if bounds is not None:
        return bounds
    if fit == "d_w":
        return (base.derived()["d_w_min"], base.H)
    spec = ALL_PARAMETERS[fit]
    if spec.lo is None or spec.hi is None:
        raise ParameterError(f"give --bounds for {fit!r}")
    lo, hi = float(spec.lo), float(spec.hi)
    pad = 1e-6 * (hi - lo)  # open ends of the allowed range: the bounds lie just inside
    return (lo + pad if spec.lo_open else lo, hi - pad if spec.hi_open else hi)


def _bracketed_roots(g, grid, vals, xtol):
    """The roots of ``g`` in the scan: exact zeros and each sign change refined by Brent.

    Parameters
    ----------
    g : callable
        ``q(p) - observed``, NaN where the run does not stop.
    grid : numpy.ndarray
        The scanned parameter values (user unit).
    vals : list of float
        ``g`` on the grid.
    xtol : float
        Relative tolerance of Brent's method [-].

    Returns
    -------
    list of float
        The roots, in scan order.
    """
    roots = []
    for a, b, ga, gb in zip(grid[:-1], grid[1:], vals[:-1], vals[1:]):
        if math.isnan(ga) or math.isnan(gb):
            continue
        if ga == 0:
            roots.append(float(a))
        elif ga * gb < 0:
            try:
                roots.append(float(brentq(g, a, b, xtol=xtol * max(abs(a), abs(b)), rtol=1e-10)))
            except ValueError:  # a run inside the bracket does not stop: no genuine crossing
                continue
    if vals[-1] == 0:
        roots.append(float(grid[-1]))
    return roots


def _no_match(run, fit, observed_name, observed, model, lo, hi, grid, vals, grid_pairs):
    """The result of a scan in which no value reproduces the observation: the closest one.

    Parameters
    ----------
    run : callable
        The (cached) summary of a run at a parameter value.
    fit, observed_name, observed, model : str, str, float, str
        As for :func:`calibrate`.
    lo, hi : float
        The bounds of the scan (user unit).
    grid : numpy.ndarray
        The scanned values.
    vals : list of float
        ``q(p) - observed`` on the grid, NaN where the run does not stop.
    grid_pairs : list of tuple
        The scan as ``(value, q)`` pairs.

    Returns
    -------
    Calibration
        Not matched; the closest value that stops, or none if no run stops.
    """
    finite = [(abs(v), float(p), v) for p, v in zip(grid, vals) if not math.isnan(v)]
    if not finite:
        return Calibration(
            fit, observed_name, observed, model, None, None, False, None,
            f"no value of {fit} in [{lo:g}, {hi:g}] brings the mass to rest", [], grid_pairs,
        )
    _, best, vbest = min(finite)
    got = [run(p)[observed_name] for _, p, _ in finite]  # the values themselves (v + observed loses them to cancellation)
    return Calibration(
        fit, observed_name, observed, model, None, float(vbest), False, run(best),
        f"no value of {fit} in [{lo:g}, {hi:g}] reproduces {observed_name} = {observed:g}: the runs that stop give "
        f"{min(got):.4g} to {max(got):.4g}; closest at {fit} = {best:.4g}",
        [], grid_pairs,
    )
