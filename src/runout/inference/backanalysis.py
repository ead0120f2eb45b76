"""Bayesian back-analysis on a catalogue of past events, and the posterior predictive.

Model of the observations (docs/backanalysis.md): for event ``i`` with observed horizontal
runout ``L_i`` (crown to distal end) and the model's runout ``L(theta; event i)``,

    log10 L_i = log10 L(theta; event i) + eps_i,   eps_i independent with scale sigma,

from the error model (:mod:`runout.inference.errors`: normal, or Student-t).  ``theta`` is one
parameter set for all events (pooled), or per event or per class of a catalogue column
from a fitted population (hierarchical, non-centred).  ``sigma`` [log10 units] is fitted
(prior :func:`runout.inference.priors.default_prior`) or given.  With ``observable =
"reach"`` the observation is ``log10(H_i / L_i)`` instead (the tangent of the reach angle).

The rule's unknowns (``rule_priors``): an event built by the event rule is run as several
variants, Latin-hypercube points in the priors of the rule's fields, and its likelihood is
the mean over them (a Monte Carlo marginal; :meth:`Problem.per_event`).

A member that does not come to rest (it never stops, or reaches ``t_max``) or that never
starts gives zero likelihood: the observed event did move, and did stop.

The posterior is sampled with emcee's ensemble sampler (Foreman-Mackey et al. 2013) and
its differential-evolution moves (:func:`moves`) with ``vectorize=True``: each call evaluates the walkers
it is given on every event as one :func:`runout.batch.run_columns` batch.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from .. import outcome, rheology
from ..batch import run_columns
from ..balance import BALANCE_SIGMA, balance_loglik
from ..events import VOLUME_OBSERVATIONS, Catalogue, EventRule, ShapedEvent, rule_key, shared_names
from ..params import PARAMETERS, MemberParameterError, Params, ParameterError
from ..progress import Progress
from . import errors
from ..distributions import Distribution, Samples
from .priors import allowed_range, check_given, default_prior, parse_prior, priors_for

OBSERVABLES = ("L", "reach")
# The terms a back-analysis's likelihood may have (--likelihood, a catalogue's likelihood): the runout
# (the error model on log10 L), the observed volumes (runout.events.VOLUME_OBSERVATIONS, log10-normal)
# and the along-path balance (runout.balance.balance_loglik); the default, the first two.
LIKELIHOOD_TERMS = ("runout", "volumes", "balance")
DEFAULT_LIKELIHOOD = ("runout", "volumes")
DEFAULT_WALKERS = 16
DEFAULT_STEPS = 1500
DEFAULT_BURN = 500


@dataclass
class Problem:
    """What a back-analysis fits: a model, its fitted parameters and priors, the events and their observations.

    Build one with :func:`make_problem`, which checks the request.  Parameter values are in
    their user units (``runout params``); observation errors are in log10 units.

    Parameters
    ----------
    model : str
        The rheology.
    fit : tuple of str
        The fitted material parameters.
    priors : dict of str to Distribution
        The priors of the sampled quantities (:attr:`names`).
    sigma : float or None
        The observation error [log10], given; None: fitted (a column of theta).
    events : list of runout.events.ShapedEvent
        The events and their nominal scenarios.
    base : runout.params.Params
        The materials of the events built by the rule, and the shared ones (``given``) of
        every event.
    observable : {"L", "reach"}, optional
        The observation: the horizontal runout ``L`` [m], or the reach-angle tangent ``H/L`` [-].
    rtol : float, optional
        Relative tolerance of the batch solver (None: its default).
    rule : dict, optional
        The catalogue's event rule (:class:`runout.events.EventRule` fields).
    hierarchical : bool, optional
        Per-unit parameters from a fitted population (non-centred).
    base_priors : dict, optional
        The fitted parameters' own priors (hierarchical: those of the population means).
    source : str, optional
        The catalogue's file.
    error : str, optional
        The observation-error model (:data:`runout.inference.errors.ERRORS`).
    nu : float, optional
        The Student-t's degrees of freedom [-], given; None: fitted (error ``student``).
    group_by : str, optional
        Hierarchical over the classes of this catalogue column (None: over events).
    rule_priors : dict, optional
        The rule's unknowns, ``{key: Distribution}`` (empty: the fixed rule).
    rule_draws : int, optional
        Variants per rule-built event (a Latin hypercube in ``rule_priors``).
    volume_sigma : float, optional
        Standard deviation of log10 of an observed final volume [log10].
    likelihood : tuple of str, optional
        The likelihood's terms (:data:`LIKELIHOOD_TERMS`).
    balance_sigma : float, optional
        The error scale of one bin's volume of an observed along-path balance [m^3].
    variants : list, optional
        What is run: the events, or each rule-built event's variants (default: the events).
    owner : ndarray of int, optional
        The event of each variant.
    given : tuple of str, optional
        The names of ``base`` shared by every event, an event's case file too (``--set``;
        :func:`runout.events.shared_names`); the other materials of an event with a case file
        are its case's.
    _cache : dict, optional
        Internal: the columns, paths and observations, computed once.
    """

    model: str
    fit: tuple[str, ...]
    priors: dict[str, Distribution]
    sigma: float | None  # given observation error [log10]; None: fitted (last column of theta)
    events: list[ShapedEvent]
    base: Params
    observable: str = "L"
    rtol: float | None = None
    rule: dict = field(default_factory=dict)  # the catalogue's event rule (runout.events.EventRule fields)
    hierarchical: bool = False
    base_priors: dict = field(default_factory=dict)  # the fitted parameters' own priors (hierarchical: those of the population means)
    source: str = ""  # the catalogue's file
    error: str = "normal"  # the observation-error model (runout.inference.errors.ERRORS)
    nu: float | None = None  # the Student-t's degrees of freedom, given; None: fitted (error "student")
    group_by: str | None = None  # hierarchical over the classes of this catalogue column (None: over events)
    rule_priors: dict = field(default_factory=dict)  # the rule's unknowns: {field: Distribution} (empty: the fixed rule)
    rule_draws: int = 1  # variants per rule-built event (Latin hypercube in rule_priors)
    volume_sigma: float = errors.VOLUME_SIGMA  # sd of log10 of an observed final volume (a catalogue's final_volume_m3)
    likelihood: tuple = DEFAULT_LIKELIHOOD  # the likelihood's terms (LIKELIHOOD_TERMS)
    balance_sigma: float = BALANCE_SIGMA  # the error scale of one bin of an observed along-path balance [m3]
    variants: list = field(default_factory=list)  # what is run: the events, or each rule-built one's variants
    owner: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))  # the event of each variant
    given: tuple = ()  # the names of base shared by every event, a case file's too (--set)
    _cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        if not self.variants:  # the fixed rule: each event runs once
            self.variants = list(self.events)
            self.owner = np.arange(len(self.events))

    @property
    def names(self) -> list[str]:
        """The sampled quantities, in the order of theta's columns.

        The fitted parameters (pooled), or per fitted parameter its population mean and spread
        and one standard-normal deviate per unit (event, or class of ``group_by``;
        hierarchical); then the error model's fitted quantities.
        """
        if not self.hierarchical:
            return list(self.fit) + self.error_names
        out = [f"{q}_{p}" for p in self.fit for q in ("mu", "tau")]
        out += [f"z_{p}_{i}" for p in self.fit for i in range(len(self.classes))]
        return out + self.error_names

    @property
    def classes(self) -> list[str]:
        """The units of a hierarchical fit.

        The classes of the ``group_by`` column (partial pooling across classes), or each event
        its own (partial pooling across events).
        """
        if self.group_by is None:
            return [s.event.name for s in self.events]
        return sorted({s.event.attr(self.group_by) for s in self.events})

    @property
    def groups(self) -> np.ndarray:
        """The unit (index into :attr:`classes`) of each event."""
        if self.group_by is None:
            return np.arange(len(self.events))
        cl = self.classes
        return np.array([cl.index(s.event.attr(self.group_by)) for s in self.events])

    @property
    def error_names(self) -> list[str]:
        """The observation error's fitted quantities.

        ``sigma`` unless given, then the error model's shape parameters (the Student-t's ``nu``)
        unless given.
        """
        given = {"sigma": self.sigma, "nu": self.nu}
        return [n for n in ("sigma", *errors.get(self.error).shape) if given[n] is None]

    def error_values(self, theta: np.ndarray) -> dict[str, np.ndarray]:
        """``sigma`` and ``nu`` of each row of ``theta``: its column, or the given value.

        Parameters
        ----------
        theta : ndarray
            Points of the sampled space, ``(rows, ndim)``, columns as :attr:`names`.

        Returns
        -------
        dict of str to ndarray
            ``{"sigma": [log10], "nu": [-]}``, one value per row (NaN where not in the model).
        """
        names, out = self.names, {}
        for n, v in (("sigma", self.sigma), ("nu", self.nu)):
            out[n] = theta[:, names.index(n)] if n in names else np.full(theta.shape[0], np.nan if v is None else float(v))
        return out

    def event_values(self, theta: np.ndarray) -> np.ndarray:
        """The fitted parameters of every row of ``theta`` for every event.

        The same for all events (pooled), or ``inv(mu + tau z_c)`` with ``c`` the event's unit
        (hierarchical, non-centred; ``inv`` is ``10^x`` for a parameter whose prior is on a log
        scale).

        Parameters
        ----------
        theta : ndarray
            Points of the sampled space, ``(rows, ndim)``, columns as :attr:`names`.

        Returns
        -------
        ndarray
            ``(rows, k, events)``, in the parameters' user units.
        """
        k, ne = len(self.fit), len(self.events)
        if not self.hierarchical:
            return np.repeat(theta[:, :k, None], ne, axis=2)
        out = np.empty((theta.shape[0], k, ne))
        nc, g = len(self.classes), self.groups
        for j, p in enumerate(self.fit):
            mu, tau = theta[:, 2 * j], theta[:, 2 * j + 1]
            z = theta[:, 2 * k + j * nc: 2 * k + (j + 1) * nc][:, g]
            x = mu[:, None] + tau[:, None] * z
            out[:, j, :] = 10.0**x if population_log(self.base_priors[p]) else x
        return out

    @property
    def ndim(self) -> int:
        """The dimension of the sampled space, ``len(names)``.
        """
        return len(self.names)

    def observed(self) -> np.ndarray:
        """log10 of the observations, one per event.

        Returns
        -------
        ndarray
            ``log10 L`` (L in [m]) or ``log10(H / L)``, by event.

        Raises
        ------
        runout.params.ParameterError
            An event without its observed runout, or (observable ``reach``) without its fall height.
        """
        ev = [s.event for s in self.events]
        missing = [e.name for e in ev if e.L is None]
        if missing:
            raise ParameterError(f"every event of a back-analysis needs its observed runout L; {len(missing)} have none: "
                                 + ", ".join(repr(m) for m in missing[:5]) + (" ..." if len(missing) > 5 else ""))
        L = np.array([e.L for e in ev])
        if self.observable == "L":
            return np.log10(L)
        H = np.array([np.nan if e.H is None else e.H for e in ev])
        if np.isnan(H).any():
            raise ParameterError("observable 'reach' needs the fall height H of every event")
        return np.log10(H / L)

    def case_materials(self) -> dict[str, dict]:
        """The fixed materials each event with a case file takes from it, not from ``base``.

        Those the model reads that are neither fitted, nor unset by a fitted one, nor set per
        event by the rule (the block and its water table, :attr:`runout.events.EventRule.SETS`),
        and whose value differs from ``base``'s.

        Returns
        -------
        dict of str to dict
            ``{event name: {parameter: value in user units}}``, for the events with a case file
            that has any.
        """
        rh = rheology.get(self.model)
        skip = set(self.fit) | {PARAMETERS[f].alternative for f in self.fit} | set(EventRule.SETS)
        out = {}
        for s in self.events:
            if s.event.case is None:
                continue
            own = {k: v for k, v in s.scenario.params.values.items() if k not in skip and rh.reads(k) and v != self.base.values[k]}
            if own:
                out[s.event.name] = own
        return out

    def _columns(self):
        if "cols" not in self._cache:
            rows = [s.scenario.params.values for s in self.variants]
            unset = {PARAMETERS[f].alternative for f in self.fit} - {None}  # xi fitted unsets a case's Mbar (runout.params.merged)
            self._cache["cols"] = {k: np.array([np.nan if r[k] is None or k in unset else r[k] for r in rows], dtype=float) for k in PARAMETERS}
            self._cache["profiles"] = [s.scenario.profile() for s in self.variants]
            zones = [tuple(s.scenario.entrainment) for s in self.variants]  # an event's case file may have erodible zones
            self._cache["zones"] = zones if any(zones) else None
        return self._cache["cols"], self._cache["profiles"]

    @property
    def starts(self) -> np.ndarray:
        """The first variant of each event (variants are grouped by event, in order)."""
        return np.searchsorted(self.owner, np.arange(len(self.events)))

    def per_event(self, ll: np.ndarray) -> np.ndarray:
        """Log likelihoods of the variants as those of the events: the log of their mean.

        The rule's unknowns are marginalised by a Monte Carlo mean over each event's variants.

        Parameters
        ----------
        ll : ndarray
            ``(rows, variants)`` log likelihoods.

        Returns
        -------
        ndarray
            ``(rows, events)``.
        """
        if ll.shape[1] == len(self.events):
            return ll
        counts = np.bincount(self.owner, minlength=len(self.events))
        with np.errstate(invalid="ignore"):
            return np.logaddexp.reduceat(ll, self.starts, axis=1) - np.log(counts)[None, :]

    def run(self, values: np.ndarray) -> dict[str, np.ndarray]:
        """Run the model for each row of ``values`` on every event.

        A member that breaks a rule across parameters (e.g. ``d_p`` above an event's block
        height) or lies outside a parameter's allowed range is not run and marked invalid.

        Parameters
        ----------
        values : ndarray
            Fitted parameters in user units, ``(rows, k)`` (shared by all events) or
            ``(rows, k, events)`` (one set per event).

        Returns
        -------
        dict of str to ndarray
            Summary columns of shape ``(rows, variants)``: ``crown_to_front_horizontal_m`` [m],
            ``crown_to_front_drop_m`` [m], ``end_code``, ``stopped``, the volumes the events may
            observe (:data:`runout.events.VOLUME_OBSERVATIONS`: ``volume_final_m3``,
            ``entrained_m3``, ``deposited_m3`` [m^3]) and ``valid`` (bool); where the likelihood
            has the balance's term also ``along``, per row a list over variants of ``(eroded,
            deposited)`` per bin [m^3] (None: no balance observed, or not run).
        """
        base, profiles = self._columns()
        m, ne = values.shape[0], len(self.variants)
        if values.ndim == 2:  # one set per row, shared by all events
            values = np.repeat(values[:, :, None], ne, axis=2)
        elif values.shape[2] != ne:  # one set per event: the same for each of its variants
            values = values[:, :, self.owner]
        cols = {k: np.tile(v, m) for k, v in base.items()}
        for j, name in enumerate(self.fit):
            cols[name] = values[:, j, :].reshape(-1)  # row-major: row r, event e at r * ne + e
        index = np.tile(np.arange(ne), m)
        valid = np.ones(m * ne, dtype=bool)
        for j, name in enumerate(self.fit):  # outside a parameter's allowed range: no likelihood (hierarchical draws can be)
            lo, hi = allowed_range(name)
            out_of_range = ((values[:, j, :] < lo) | (values[:, j, :] > hi) | ~np.isfinite(values[:, j, :])).any(axis=1)
            valid &= np.repeat(~out_of_range, ne)
        keys = ("crown_to_front_horizontal_m", "crown_to_front_drop_m", "end_code", "stopped") + tuple(o for _c, o in VOLUME_OBSERVATIONS.values())
        out = {k: np.full(m * ne, np.nan) for k in keys}
        along = [None] * (m * ne)
        while valid.any():
            sel = np.flatnonzero(valid)
            try:
                res = run_columns({k: v[sel] for k, v in cols.items()}, self.model, rtol=self.rtol, path=profiles, path_index=index[sel],
                                  entrainment=self._cache["zones"], along=self._along_bins())
            except MemberParameterError as exc:  # a draw breaks a rule for one event: drop that draw everywhere
                row = sel[exc.member] // ne
                valid[row * ne:(row + 1) * ne] = False
                continue
            for k in keys:
                out[k][sel] = res[k]
            if "along" in res:
                for i, b in zip(sel, res["along"]):
                    along[i] = b
            break
        out = {k: v.reshape(m, ne) for k, v in out.items()}
        out["valid"] = valid.reshape(m, ne)
        if self._along_bins() is not None:
            out["along"] = [along[r * ne:(r + 1) * ne] for r in range(m)]
        return out

    def _along_bins(self):
        """Per variant, the bins' edges of its event's observed along-path balance (None: none),
        where the likelihood has the balance's term; else None."""
        if "balance" not in self.likelihood:
            return None
        return [None if s.event.balance is None else s.event.balance[0] for s in self.variants]

    def runout(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The modelled observable and whether each member came to rest after moving.

        Parameters
        ----------
        values : ndarray
            Fitted parameters in user units, as :meth:`run` takes them.

        Returns
        -------
        y : ndarray
            log10 of the modelled observable, ``(rows, variants)``.
        ok : ndarray of bool
            Whether the member moved and came to rest (and ``y`` is finite).
        """
        return self._observable(self.run(values))

    def _observable(self, r: dict) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`runout` of the runs ``r`` (:meth:`run`)."""
        code = r["end_code"]
        moved_and_stopped = r["valid"] & np.isin(code, (outcome.REST, outcome.REST_COLL))
        L = r["crown_to_front_horizontal_m"]
        with np.errstate(divide="ignore", invalid="ignore"):
            y = np.log10(L) if self.observable == "L" else np.log10(r["crown_to_front_drop_m"] / L)
        ok = moved_and_stopped & np.isfinite(y)
        return y, ok

    def log_prior(self, theta: np.ndarray) -> np.ndarray:
        """Log prior density of each row of ``theta``.

        Parameters
        ----------
        theta : ndarray
            Points of the sampled space, ``(rows, ndim)``, columns as :attr:`names`.

        Returns
        -------
        ndarray
            The sum over the sampled quantities of their priors' log densities, one per row.
        """
        theta = np.atleast_2d(theta)
        return sum(self.priors[n].logpdf(theta[:, j]) for j, n in enumerate(self.names))

    def log_prob(self, theta: np.ndarray) -> np.ndarray:
        """Log posterior (up to a constant) of each row of ``theta``.

        Parameters
        ----------
        theta : ndarray
            Points of the sampled space, ``(rows, ndim)``, columns as :attr:`names`.

        Returns
        -------
        ndarray
            Log prior plus log likelihood, one per row; ``-inf`` outside the priors' support or
            where an event does not move and come to rest.
        """
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        lp = self.log_prior(theta)
        out = np.full(theta.shape[0], -np.inf)
        live = np.flatnonzero(np.isfinite(lp))
        if live.size == 0:
            return out
        out[live] = lp[live] + self.pointwise(theta[live]).sum(axis=1)
        return out

    def pointwise(self, theta: np.ndarray) -> np.ndarray:
        """The log likelihood of each event under each row of ``theta``.

        The sum of the terms :attr:`likelihood` names: ``runout``, the error model's log density
        of ``y_obs - y(theta)``; ``volumes``, for an event with an observed volume (final,
        eroded or deposited: :data:`runout.events.VOLUME_OBSERVATIONS`), a log10-normal term
        about the model's (sd ``volume_sigma``); ``balance``, for an event with an observed
        along-path balance, a normal term per bin about the model's (scale ``balance_sigma``,
        :func:`runout.balance.balance_loglik`); ``-inf`` where the member did not move and come
        to rest.  The ``log_likelihood`` group
        of PSIS-LOO.

        Parameters
        ----------
        theta : ndarray
            Points of the sampled space, ``(rows, ndim)``, columns as :attr:`names`.

        Returns
        -------
        ndarray
            ``(rows, events)``.
        """
        if "y_obs" not in self._cache:
            self._cache["y_obs"] = self.observed()
            self._cache["v_obs"] = {f: np.log10([np.nan if getattr(s.event, f) is None else getattr(s.event, f) for s in self.events])
                                    for f in VOLUME_OBSERVATIONS}
        r = self.run(self.event_values(theta))
        y, ok = self._observable(r)
        ev = self.error_values(theta)
        ll = np.zeros(y.shape)
        if "runout" in self.likelihood:
            with np.errstate(invalid="ignore"):
                ll = errors.get(self.error).logpdf(self._cache["y_obs"][self.owner][None, :] - y, ev["sigma"], ev["nu"])
        for f, (_column, output) in VOLUME_OBSERVATIONS.items() if "volumes" in self.likelihood else ():  # log10-normal, sd volume_sigma
            v_obs = self._cache["v_obs"][f][self.owner]
            if np.isfinite(v_obs).any():
                seen = np.isfinite(v_obs)
                with np.errstate(invalid="ignore", divide="ignore"):
                    lv = errors.get("normal").logpdf(v_obs[None, :] - np.log10(r[output]), np.full(y.shape[0], self.volume_sigma))
                ll = ll + np.where(seen[None, :], lv, 0.0)
        if "along" in r:
            ll = ll + self._balance_ll(r["along"], ok)
        return self.per_event(np.where(ok, ll, -np.inf))

    def _balance_ll(self, along: list, ok: np.ndarray) -> np.ndarray:
        """The balance's term (:func:`runout.balance.balance_loglik`, scale ``balance_sigma``) of
        each row and variant, ``(rows, variants)``; 0 for a variant without an observed balance."""
        out = np.zeros(ok.shape)
        for j, sv in enumerate(self.variants):
            if sv.event.balance is None:
                continue
            _edges, obs_e, obs_d = sv.event.balance
            for i in np.flatnonzero(ok[:, j]):
                mod_e, mod_d = along[i][j]
                out[i, j] = balance_loglik(obs_e, obs_d, mod_e, mod_d, self.balance_sigma)
        return out


def _check_erodible(nominal: list, fit: tuple, offer: str) -> None:
    """A final volume on a path whose mass cannot change (no erodible zones, ``D_s = 0`` and not
    fitted), or ``--fit E_s`` where no path takes the
    parameter, refused in one line (:func:`make_problem`; ``offer``: what can be fitted)."""
    deposits = "D_s" in fit
    for ev in nominal:
        if ev.event.V_final is not None and not ev.scenario.entrainment and not (deposits or ev.scenario.si().D_s > 0):
            raise ParameterError(f"event {ev.event.name!r} has a final volume ({ev.event.V_final:.6g} m3) but its path has no erodible zones "
                                 "and no deposition (D_s = 0), so its volume cannot change: give it a case file with [[entrainment]] zones "
                                 "or an erodible depth (docs/entrainment.md), fit or set D_s, or leave final_volume_m3 blank")
    from ..entrainment import RATE, takes_rate

    if RATE in fit and not any(takes_rate(ev.scenario.entrainment) for ev in nominal):  # as a parameter the model does not read
        raise ParameterError(f"--fit {RATE!r}: no event's path has erodible zones that take the parameter {RATE} (a case file's "
                             "[[entrainment]] zones without their own E_s or final_volume, or an erodible depth; docs/entrainment.md), "
                             f"so it changes none of their runouts; {offer}")


def check_likelihood(catalogue: Catalogue, likelihood, sigma: float | None, balance_sigma: float | None = None) -> tuple:
    """The terms of a back-analysis's likelihood, checked.

    Parameters
    ----------
    catalogue : runout.events.Catalogue
        The events (and the terms their file asks for).
    likelihood : iterable of str or str or None
        The terms (``--likelihood``: a comma-separated string or a list); None: the
        catalogue's, else :data:`DEFAULT_LIKELIHOOD`.
    sigma : float or None
        The runout's observation error [log10], given; None: fitted.
    balance_sigma : float or None
        The balance's error scale [m3], given (``--balance-sigma``); None: its default.

    Returns
    -------
    tuple of str
        The terms, in the order of :data:`LIKELIHOOD_TERMS`.

    Raises
    ------
    runout.params.ParameterError
        An unknown or empty term list; the balance without any event observing it; the
        balance with the volumes (the bins hold the volumes: counted twice); no runout term
        with ``sigma`` fitted (nothing to fit it to); a ``balance_sigma`` without the balance
        (it would be ignored).
    """
    if likelihood is None:
        likelihood = catalogue.likelihood or DEFAULT_LIKELIHOOD
    if isinstance(likelihood, str):
        likelihood = [t.strip() for t in likelihood.split(",") if t.strip()]
    terms = tuple(likelihood)
    bad = [t for t in terms if t not in LIKELIHOOD_TERMS]
    if bad or not terms:
        raise ParameterError(f"--likelihood {','.join(terms)!r}: give one or more of {', '.join(LIKELIHOOD_TERMS)}, comma-separated")
    if "balance" in terms and not any(e.balance is not None for e in catalogue.events):
        raise ParameterError("--likelihood balance: no event of the catalogue has an observed along-path balance "
                             "(a TOML catalogue's along_path_edges_m, along_path_eroded_m3, along_path_deposited_m3)")
    if "balance" in terms and "volumes" in terms:
        raise ParameterError("--likelihood: balance and volumes together count the eroded and deposited volumes twice "
                             "(the bins sum to them); give one of them")
    if "runout" not in terms and sigma is None:
        raise ParameterError("--likelihood without runout leaves the runout's sigma nothing to be fitted to: give --sigma "
                             "(the runout's error of the posterior predictive) [log10 units]")
    if balance_sigma is not None and "balance" not in terms:
        raise ParameterError(f"--balance-sigma is the error scale of the balance term, which the likelihood ({', '.join(terms)}) leaves out: "
                             "it would be ignored; leave out --balance-sigma or give --likelihood with balance")
    return tuple(t for t in LIKELIHOOD_TERMS if t in terms)


def make_problem(catalogue: Catalogue, model: str, fit, priors: dict[str, str] | None = None, sigma: float | None = None,
                 base: Params | None = None, observable: str = "L", rtol: float | None = None, hierarchical: bool = False,
                 error: str = "normal", nu: float | None = None, rule_priors: dict[str, str] | None = None, rule_draws: int = 4,
                 group_by: str | None = None, volume_sigma: float | None = None, likelihood=None, balance_sigma: float | None = None, given=None) -> Problem:
    """Check a back-analysis request and build its :class:`Problem`.

    Parameters
    ----------
    catalogue : runout.events.Catalogue
        The events.
    model : str
        The rheology.
    fit : iterable of str
        The material parameters to fit (those the model reads, not the block's).
    priors : dict of str to str, optional
        ``{name: "KIND(a, b)"}`` for a parameter without a default prior, or to replace it.
    sigma : float, optional
        The observation error [log10], given; None: fitted.
    base : runout.params.Params, optional
        The materials (default: the defaults): all of them for the events built by the rule,
        those named by ``given`` for an event with a case file, which keeps its case's others.
    observable : {"L", "reach"}, optional
        The horizontal runout [m], or the reach-angle tangent [-].
    rtol : float, optional
        Relative tolerance of the batch solver.
    hierarchical : bool, optional
        One parameter set per event from a fitted population.
    error : str, optional
        The observation-error model (``normal`` or ``student``).
    nu : float, optional
        The Student-t's degrees of freedom [-], given; None: fitted.
    rule_priors : dict of str to str or None, optional
        The rule's unknowns: ``{key: "KIND(a, b)" or None (the field's default prior)}``.
    rule_draws : int, optional
        Variants per rule-built event, in [1, 64].
    group_by : str, optional
        Hierarchical over the classes of this catalogue column.
    volume_sigma : float, optional
        Standard deviation of log10 of an observed final volume [log10].
    likelihood : iterable of str, optional
        The likelihood's terms (:data:`LIKELIHOOD_TERMS`); None: the catalogue's, else
        :data:`DEFAULT_LIKELIHOOD`.
    balance_sigma : float, optional
        The error scale of one bin's volume of an observed along-path balance [m^3] (None:
        :data:`runout.balance.BALANCE_SIGMA`).
    given : iterable of str, optional
        The names of ``base`` shared by every event, a case file's too (``--set``; :func:`runout.events.shared_names`).

    Returns
    -------
    Problem
        The checked problem, with its priors.

    Raises
    ------
    runout.params.ParameterError
        A parameter that cannot be fitted, an unknown observable or error model, a value out
        of range, a ``group_by`` column some event lacks, or a final volume on a path without
        erodible zones (each message names the option and what is allowed).
    """
    rh = rheology.get(model)
    fit = tuple(fit)
    if not fit:
        raise ParameterError("--fit needs at least one parameter")
    # what can be fitted: the parameters the model reads, less the block and its water table
    # (each event's own); those with a default prior first, the rest with --prior NAME=...
    fittable = [n for n in PARAMETERS if rh.reads(n) and n not in EventRule.SETS]
    with_prior = [n for n in fittable if default_prior(n) is not None]
    offer = f"fit one of {', '.join(with_prior)} (or, with --prior NAME=KIND(a,b), {', '.join(n for n in fittable if n not in with_prior)})"
    for name in fit:
        if name in EventRule.SETS:
            raise ParameterError(f"--fit {name!r}: the block and its water table come from each event (the event rule or its case file); {offer}")
        if name not in PARAMETERS:
            raise ParameterError(f"--fit {name!r}: not a material parameter; {offer}")
        if not rh.reads(name):
            users = [m for m in rheology.REGISTRY if rheology.get(m).reads(name)]
            raise ParameterError(f"--fit {name!r}: the {rh.label} does not read it" + (f" (--model {' or '.join(users)} does)" if users else "") + f"; {offer}")
    if len(set(fit)) != len(fit):
        raise ParameterError("--fit names a parameter twice")
    if observable not in OBSERVABLES:
        raise ParameterError(f"--observable {observable!r}: choose one of {', '.join(OBSERVABLES)}")
    if sigma is not None:
        check_given("sigma", sigma, "sigma", "log10 units")
    volume_sigma = check_given("volume_sigma", errors.VOLUME_SIGMA if volume_sigma is None else volume_sigma, "volume-sigma", "log10 units")
    em = errors.get(error)  # an unknown --error is refused here, naming the choices
    if nu is not None:
        if not em.shape:
            raise ParameterError(f"--nu is the Student-t's degrees of freedom; the {error} error has none (give --error student)")
        check_given("nu", nu, "nu")
    from ..events import BUILTIN

    rp = {}
    for key, text in (rule_priors or {}).items():
        name, _, _ = rule_key(key)
        rp[key] = parse_prior(f"rule.{name}", EventRule.PRIORS[name] if text is None else text)
    if rp and (isinstance(rule_draws, bool) or not isinstance(rule_draws, int) or not 1 <= rule_draws <= MAX_RULE_DRAWS):
        raise ParameterError(f"--rule-draws {rule_draws!r} is outside the allowed range [1, {MAX_RULE_DRAWS}]")
    if group_by is not None:
        catalogue.classes(group_by)  # refuses two spellings of one class
        missing = [e.name for e in catalogue.events if e.attr(group_by) is None]
        if missing:
            have = sorted({k for e in catalogue.events for k, _ in e.attrs})
            raise ParameterError(f"--group-by {group_by!r}: {len(missing)} event(s) have no value in that column: "
                                 + ", ".join(repr(m) for m in missing[:5]) + (" ..." if len(missing) > 5 else "")
                                 + f" (the catalogue's other columns: {', '.join(have) or 'none'})")
        hierarchical = True
    variants, owner = catalogue.variants(base, rp, rule_draws, given := shared_names(base or Params(), given))
    nominal = catalogue.shaped(base, given)
    _check_erodible(nominal, fit, offer)
    terms = check_likelihood(catalogue, likelihood, sigma, balance_sigma)
    balance_sigma = check_given("balance_sigma", BALANCE_SIGMA if balance_sigma is None else balance_sigma, "balance-sigma", "m3")
    prob = Problem(model, fit, {}, sigma, nominal, base or Params(), observable, rtol, dict(catalogue.rule.__dict__), hierarchical, {},
                   source=str(BUILTIN.get(catalogue.source, catalogue.source)), error=error, nu=None if nu is None else float(nu),
                   rule_priors=rp, rule_draws=rule_draws if rp else 1, variants=variants, owner=np.asarray(owner, dtype=int), group_by=group_by,
                   volume_sigma=volume_sigma, likelihood=terms, balance_sigma=balance_sigma, given=given)
    pri = priors_for(list(fit) + prob.error_names, dict(priors or {}))
    prob.priors = prob.base_priors = pri
    if hierarchical:
        prob.priors = hierarchical_priors(pri, fit, len(prob.classes), prob.error_names)
    return prob


def describe(settings: dict) -> str:
    """A back-analysis as one line, from its settings (:attr:`Posterior.settings`).

    The model, the fitted quantities, the shared materials that differ from the defaults,
    the error model, the rule's unknowns and the hierarchy; the label of ``crossvalidate``
    and ``--compare``.

    Parameters
    ----------
    settings : dict
        A posterior's settings.

    Returns
    -------
    str
        The label.
    """
    s = settings
    rh = rheology.get(s["model"])
    parts = list(s["fit"]) + (["sigma"] if s.get("sigma") is None else [f"sigma={s['sigma']:g}"])
    default = Params().values
    parts += [f"{k}={v:g}" for k, v in (s.get("base") or {}).items()
              if k in default and v != default[k] and rh.reads(k) and isinstance(v, (int, float)) and k not in EventRule.SETS]
    if s.get("error", "normal") != "normal":
        parts.append(f"{s['error']} error" + (f" nu={s['nu']:g}" if s.get("nu") is not None else ", nu"))
    if s.get("rule_priors"):
        parts.append(f"rule {','.join(s['rule_priors'])} x{s.get('rule_draws', 1)}")
    if s.get("group_by"):
        parts.append(f"by {s['group_by']}")
    elif s.get("hierarchical"):
        parts.append("hierarchical")
    return f"{rh.label} ({', '.join(parts)})"


def check_rule_classes(catalogue: Catalogue, rule_priors: dict | None) -> None:
    """Check that each rule prior's condition ``@COLUMN=CLASS`` names a class of the catalogue.

    A typo would silently apply to no event.  Checked once on the whole catalogue, not per
    fold: a fold, or a catalogue of new sites, may lack the class.

    Parameters
    ----------
    catalogue : runout.events.Catalogue
        The whole catalogue.
    rule_priors : dict or None
        The rule priors, keys as :func:`runout.events.rule_key` reads them.

    Raises
    ------
    runout.params.ParameterError
        No event has the class (the message lists the column's classes), or the column spells
        one class two ways (:meth:`~runout.events.Catalogue.classes`).
    """
    for key in rule_priors or {}:
        _, col, cls = rule_key(key)
        seen = [] if col is None else catalogue.classes(col)
        if col is not None and cls not in seen:
            raise ParameterError(f"--rule-prior {key!r}: no event has {col} = {cls!r}" + (f" (its classes: {', '.join(seen)})" if seen else f" (no column {col!r})"))


def population_log(prior: Distribution) -> bool:
    """Whether a parameter's population lives on a log10 scale.

    Parameters
    ----------
    prior : Distribution
        The parameter's prior.

    Returns
    -------
    bool
        True for a prior whose family declares the family of its log10
        (:attr:`runout.distributions.Kind.log10`: log-uniform, log-normal).
    """
    return prior.family.log10 is not None


def hierarchical_priors(pri: dict[str, Distribution], fit, n_units: int, error_names) -> dict[str, Distribution]:
    """Priors of the hierarchical model.

    Each fitted parameter's prior becomes that of its population mean ``mu`` (on a log10
    scale for a log-uniform or log-normal prior), its spread ``tau`` is uniform on
    ``[0, width / 4]`` (``width``: the span of ``mu``'s support), and each unit's deviate
    ``z`` is standard normal.

    Parameters
    ----------
    pri : dict of str to Distribution
        The pooled priors of the fitted parameters and the error quantities.
    fit : iterable of str
        The fitted parameters.
    n_units : int
        Units of the hierarchy (events or classes).
    error_names : iterable of str
        The fitted error quantities (their priors are kept).

    Returns
    -------
    dict of str to Distribution
        ``mu_P``, ``tau_P``, ``z_P_i`` and the error quantities' priors.
    """
    out = {}
    for p in fit:
        q = pri[p]
        if population_log(q):
            lo, hi = math.log10(max(q.lo, 1e-300)), math.log10(q.hi)
            kind, args = q.family.log10(q.args)
            mu = Distribution(f"mu_{p}", kind, args, lo, hi)
        else:
            mu = Distribution(f"mu_{p}", q.kind, q.args, q.lo, q.hi)
        width = mu.hi - mu.lo if math.isfinite(mu.hi - mu.lo) else 4.0 * abs(mu.args[1])
        out[f"mu_{p}"] = mu
        out[f"tau_{p}"] = Distribution(f"tau_{p}", "uniform", (0.0, width / 4.0), 0.0, width / 4.0)
    for p in fit:
        for i in range(n_units):
            out[f"z_{p}_{i}"] = Distribution(f"z_{p}_{i}", "normal", (0.0, 1.0), -math.inf, math.inf)
    for n in error_names:
        out[n] = pri[n]
    return out


class Posterior(Samples):
    """Samples of a back-analysis, with the observation error a prediction adds to each member.

    Its samples, and how they are read, are those of :class:`runout.distributions.Samples`.

    Parameters
    ----------
    names : list of str
        The sampled quantities (:attr:`Problem.names`).
    chain : ndarray
        ``(steps, walkers, ndim)``, after burn-in.
    log_prob : ndarray
        ``(steps, walkers)``, the log posterior of each sample.
    settings : dict
        The request (model, fit, priors, sampler, events, ...), as written to ``posterior.json``.
    diagnostics : dict, optional
        Acceptance, autocorrelation times [steps], run time [s], model runs.
    """

    def sigma(self) -> np.ndarray:
        """The observation error of every sample.

        Returns
        -------
        ndarray
            sigma [log10], one per sample.
        """
        return self.error_value("sigma")

    def error_value(self, name: str) -> np.ndarray:
        """``sigma`` or ``nu`` of every sample: fitted, given (a setting), or NaN.

        Parameters
        ----------
        name : {"sigma", "nu"}
            The quantity.

        Returns
        -------
        ndarray
            One value per sample (NaN where not in the error model).
        """
        if name in self.names:
            return self.column(name)
        v = self.settings.get(name)
        return np.full(self.samples.shape[0], np.nan if v is None else float(v))

    @property
    def error(self) -> "errors.ErrorModel":
        """The observation-error model (a posterior written before it was a setting: normal)."""
        return errors.get(self.settings.get("error", "normal"))

    def residuals(self, rng: np.random.Generator, idx: np.ndarray, sites: int, tau: np.ndarray | None = None) -> np.ndarray:
        """Observation errors for the predictive, one per site for each of the samples ``idx``.

        Drawn from the error model with the samples' ``sigma`` (and ``nu``); with the
        between-site term ``tau`` (a new site, :class:`BetweenSite`), with the scale
        ``sqrt(sigma^2 + tau^2)``: for a normal error, the sum of an independent site offset
        ``N(0, tau)`` and the event's ``N(0, sigma)``; for the Student-t, its analogue.

        Parameters
        ----------
        rng : numpy.random.Generator
            The random generator.
        idx : ndarray of int
            Indices of the samples.
        sites : int
            Number of sites.
        tau : ndarray, optional
            The between-site term of each draw ``(len(idx),)`` or of each draw and site
            ``(len(idx), sites)`` [log10]; None: none (the catalogue's own events).

        Returns
        -------
        ndarray
            ``(len(idx), sites)`` errors [log10].
        """
        sigma = self.sigma()[idx]
        if tau is not None:
            t = np.asarray(tau, float)
            sigma = np.hypot(sigma[:, None], t[:, None] if t.ndim == 1 else t)
        return self.error.draw(rng, (idx.size, sites), sigma, self.error_value("nu")[idx])


@dataclass(frozen=True)
class BetweenSite:
    """The between-site term of a prediction for a site that is not in the catalogue.

    A site unlike the catalogue's scatters about the model by more than its events do: a
    site offset ``N(0, tau)`` is added to each event's error (:meth:`Posterior.residuals`).
    ``tau`` is not learnt from the catalogue (docs/backanalysis.md): it is given, or drawn
    for each posterior sample from its prior :data:`runout.inference.priors.TAU_SITE`,
    derived from Corominas (1996) and the catalogue's groups
    (:func:`runout.inference.errors.between_site_tau`).

    Parameters
    ----------
    tau : float, optional
        The term, given [log10 units], in [0, 2]; None: drawn from its prior.
    """

    tau: float | None = None

    def __post_init__(self):
        if self.tau is not None:
            check_given("tau_site", self.tau, "tau", "log10 units")

    def draws(self, n: int, seed: int) -> np.ndarray:
        """The term for ``n`` posterior samples.

        Parameters
        ----------
        n : int
            Samples.
        seed : int
            Seed of the prior's draws.

        Returns
        -------
        ndarray
            ``(n,)`` values of ``tau`` [log10 units].
        """
        if self.tau is not None:
            return np.full(n, float(self.tau))
        from .priors import TAU_SITE

        return parse_prior("tau_site", TAU_SITE).ppf(np.random.default_rng([seed, 17]).random(n))

    def text(self) -> str:
        """The line a prediction prints: what ``tau`` is, and that it is included.

        Returns
        -------
        str
            ``between-site tau = ... included`` with how to leave it out.
        """
        from .priors import TAU_SITE

        what = f"{self.tau:g}" if self.tau is not None else f"{TAU_SITE} (its prior; not learnt from the catalogue)"
        return f"between-site tau = {what} [log10 units] included: a new site scatters by sqrt(sigma^2 + tau^2) (--no-between-site: sigma only)"


NEW_SITE = BetweenSite()  # the one default of a new site's predictive (predict, map, crossvalidate --groups): tau from its prior


def initial_walkers(problem: Problem, nwalkers: int, rng: np.random.Generator, rounds: int = 50) -> np.ndarray:
    """Starting points drawn from the priors, each with a finite posterior.

    Every event must move and come to rest at each starting point.

    Parameters
    ----------
    problem : Problem
        The problem.
    nwalkers : int
        Number of walkers.
    rng : numpy.random.Generator
        The random generator.
    rounds : int, optional
        Rounds of ``nwalkers`` draws before giving up.

    Returns
    -------
    ndarray
        ``(nwalkers, ndim)``.

    Raises
    ------
    runout.params.ParameterError
        Too few draws with a finite posterior (the message lists the priors).
    """
    keep = []
    for _ in range(rounds):
        draw = np.column_stack([problem.priors[n].sample(rng, nwalkers) for n in problem.names])
        lp = problem.log_prob(draw)
        keep.extend(draw[np.isfinite(lp)])
        if len(keep) >= nwalkers:
            return np.array(keep[:nwalkers])
    raise ParameterError(f"of {rounds * nwalkers} draws from the priors, {len(keep)} let every event move and come to rest "
                         f"(needed {nwalkers}); widen or move the priors ({', '.join(p.name + '=' + p.text for p in problem.priors.values())})")


def moves():
    """emcee's differential-evolution moves with 20% snooker updates.

    On the Canadian catalogue (V-M, phi_b and xi, 16 walkers, 1000 steps) they gave about
    three times the bulk ESS of the default stretch move (288-345 against 104-140) and R-hat
    1.04-1.05 against 1.08-1.12 (measured, docs/backanalysis.md).

    Returns
    -------
    list of tuple
        ``(move, weight)`` pairs for ``emcee.EnsembleSampler``.

    References
    ----------
    .. [1] ter Braak, C. J. F. (2006), A Markov chain Monte Carlo version of the genetic algorithm Differential Evolution, Statistics and Computing 16, 239-249.
    .. [2] ter Braak, C. J. F. and Vrugt, J. A. (2008), Differential Evolution Markov chain with snooker updater and fewer chains, Statistics and Computing 18, 435-446.
    """
    import emcee

    return [(emcee.moves.DEMove(), 0.8), (emcee.moves.DESnookerMove(), 0.2)]


MAX_RULE_DRAWS = 64  # variants per event when the rule's unknowns are carried
MAX_WALKERS = 10_000  # a step runs walkers x events members as one batch: 1e4 x 24 events is about 2 GB of columns
MAX_CHAIN_BYTES = 4 * 2**30  # the chain (and its log-probabilities) kept in memory


def check_sampler(ndim: int, nwalkers: int, nsteps: int, burn: int) -> None:
    """Check the sampler's settings before anything runs.

    Parameters
    ----------
    ndim : int
        Dimension of the sampled space.
    nwalkers : int
        Walkers: even, at least ``max(4, 2 ndim)``, at most ``MAX_WALKERS``.
    nsteps : int
        Steps, at least 1.
    burn : int
        Steps discarded as burn-in, in [0, nsteps).

    Raises
    ------
    runout.params.ParameterError
        A setting out of range, or a chain larger than ``MAX_CHAIN_BYTES`` in memory.
    """
    for name, v, lo in (("--walkers", nwalkers, max(4, 2 * ndim)), ("--steps", nsteps, 1), ("--burn", burn, 0)):
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise ParameterError(f"{name} must be an integer >= {lo}; got {v!r}")
    if nwalkers % 2:
        raise ParameterError(f"--walkers must be even (emcee's moves update the walkers in two halves); got {nwalkers}")
    if burn >= nsteps:
        raise ParameterError(f"--burn ({burn}) must be below --steps ({nsteps})")
    if nwalkers > MAX_WALKERS:
        raise ParameterError(f"--walkers {nwalkers} is more than {MAX_WALKERS}: every step runs walkers x events members at once "
                             "(emcee mixes well with 2-4 times the dimension)")
    chain_bytes = 8.0 * nwalkers * nsteps * (ndim + 2)
    if chain_bytes > MAX_CHAIN_BYTES:
        raise ParameterError(f"--walkers {nwalkers} x --steps {nsteps} would keep {chain_bytes / 2**30:.1f} GiB of chain in memory "
                             f"(at most {MAX_CHAIN_BYTES / 2**30:.0f} GiB): fewer walkers or steps")


def default_walkers(ndim: int) -> int:
    """The default number of walkers: 16, or the least even number above twice the dimension.

    Parameters
    ----------
    ndim : int
        Dimension of the sampled space.

    Returns
    -------
    int
        Number of walkers.
    """
    return max(DEFAULT_WALKERS, 2 * ndim + 2)


def backanalyze(problem: Problem, nwalkers: int | None = None, nsteps: int = DEFAULT_STEPS, burn: int = DEFAULT_BURN, seed: int = 0,
                progress: bool = True) -> Posterior:
    """Sample the posterior of a problem with emcee; deterministic for a given seed.

    Parameters
    ----------
    problem : Problem
        The problem (:func:`make_problem`).
    nwalkers : int, optional
        Walkers (default :func:`default_walkers`).
    nsteps : int, optional
        Steps of each walker.
    burn : int, optional
        Steps discarded as burn-in.
    seed : int, optional
        Seed of the starting points and the sampler.
    progress : bool, optional
        Show a progress bar on stderr.

    Returns
    -------
    Posterior
        The kept chain, its log posterior, the settings and the diagnostics.

    Raises
    ------
    runout.params.ParameterError
        Bad sampler settings (:func:`check_sampler`), or no valid starting points.

    References
    ----------
    .. [1] Foreman-Mackey, D., Hogg, D. W., Lang, D. and Goodman, J. (2013), emcee: the MCMC hammer, Publications of the Astronomical Society of the Pacific 125, 306-312, doi:10.1086/670067.
    """
    import emcee

    nwalkers = default_walkers(problem.ndim) if nwalkers is None else nwalkers
    check_sampler(problem.ndim, nwalkers, nsteps, burn)
    rng = np.random.default_rng(seed)
    t0 = time.perf_counter()
    from ..progress import say_compiling

    say_compiling([problem.model], any(ev.scenario.entrainment for ev in problem.events), progress)
    p0 = initial_walkers(problem, nwalkers, rng)
    sampler = emcee.EnsembleSampler(nwalkers, problem.ndim, problem.log_prob, vectorize=True, moves=moves())
    sampler.random_state = np.random.RandomState(seed).get_state()
    bar = Progress(nsteps, unit="steps", min_interval=0.5, enabled=progress)
    for _ in sampler.sample(p0, iterations=nsteps):
        bar.update(1)
    chain = sampler.get_chain()[burn:]
    lp = sampler.get_log_prob()[burn:]
    tau, tau_reliable = _autocorr(sampler, burn, problem.ndim)
    settings = {
        "model": problem.model, "fit": list(problem.fit), "priors": {n: p.text for n, p in problem.base_priors.items()},
        "sampled_priors": {n: p.text for n, p in problem.priors.items() if not n.startswith("z_")},
        "sigma": problem.sigma, "error": problem.error, "nu": problem.nu, "volume_sigma": problem.volume_sigma,
        "likelihood": list(problem.likelihood), "balance_sigma": problem.balance_sigma,
        "rule_priors": {n: p.text for n, p in problem.rule_priors.items()}, "rule_draws": problem.rule_draws, "observable": problem.observable, "walkers": nwalkers, "steps": nsteps, "burn": burn, "seed": seed,
        "events": [s.event.name for s in problem.events], "base": dict(problem.base.values), "given": list(problem.given),
        "case_materials": problem.case_materials(), "rtol": problem.rtol,
        "rule": problem.rule, "hierarchical": problem.hierarchical, "group_by": problem.group_by,
        "classes": problem.classes if problem.group_by else None,
        "population": {p: {"log": population_log(problem.base_priors[p]), "lo": problem.base_priors[p].lo, "hi": problem.base_priors[p].hi}
                       for p in problem.fit},
    }
    diag = {"acceptance": float(np.mean(sampler.acceptance_fraction)), "autocorr_steps": [float(t) for t in tau],
            "autocorr_reliable": tau_reliable,
            "seconds": time.perf_counter() - t0, "model_runs": int(nsteps * nwalkers * len(problem.events))}
    return Posterior(problem.names, chain, lp, settings, diag)


def _autocorr(sampler, burn: int, ndim: int) -> tuple[np.ndarray, bool]:
    """emcee's integrated autocorrelation time per parameter [steps], and whether the chain
    after the burn-in is long enough to trust it: emcee's own test, at least ``tol = 50``
    times the estimate (Foreman-Mackey et al. 2013; emcee's ``get_autocorr_time``).  On a
    shorter chain the estimate is kept but flagged; emcee's warning and NumPy's about a
    constant chain are not printed (the summary reports ESS and R-hat)."""
    import logging

    from emcee.autocorr import AutocorrError

    if sampler.iteration - burn < 2:
        return np.full(ndim, np.nan), False
    logging.disable(logging.WARNING)
    try:
        with np.errstate(all="ignore"):
            return np.asarray(sampler.get_autocorr_time(discard=burn), float), True
    except AutocorrError as exc:
        return np.asarray(exc.tau, float), False
    finally:
        logging.disable(logging.NOTSET)


def arviz_summary(post: Posterior) -> dict:
    """ArviZ's summary of every sampled quantity.

    Mean, sd, 94% HDI, MCSE, bulk and tail ESS, R-hat; each walker is treated as a chain
    (walkers of an ensemble sampler are not independent, so R-hat here is a check of mixing,
    not a proof of convergence).

    Parameters
    ----------
    post : Posterior
        The samples.

    Returns
    -------
    dict of str to dict of str to float
        ``{name: {column: value}}``.
    """
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import arviz as az

        idata = az.from_dict(posterior={n: post.chain[:, :, j].T for j, n in enumerate(post.names)})
        table = az.summary(idata, round_to="none")
    return {name: {col: float(table.loc[name, col]) for col in table.columns} for name in post.names}


def predictive(post: Posterior, problem: Problem, n: int = 400, seed: int = 0, between_site: BetweenSite | None = None,
               new_sites: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """The posterior predictive of every event of a problem.

    ``n`` posterior samples (evenly spaced through the kept chain), each run on every event
    with what a new site gets from it (:meth:`Posterior.draws`), with the observation error
    of the likelihood added: ``L~ = L 10^eps``, ``eps`` from the error model
    (:meth:`Posterior.residuals`), with the between-site term for new sites.  A member that
    does not come to rest counts as ``inf`` (beyond every distance).

    Parameters
    ----------
    post : Posterior
        The samples.
    problem : Problem
        The events to predict.
    n : int, optional
        Number of posterior samples.
    seed : int, optional
        Seed of the population draws and the observation errors.
    between_site : BetweenSite, optional
        The between-site term of new sites (None: none, the catalogue's own events).
    new_sites : ndarray of bool, optional
        Which events are new sites (default: all), with ``between_site``.

    Returns
    -------
    dict of str to ndarray
        ``L_model`` and ``L_pred``, ``(n, events)``: the runout [m] (observable ``L``; for
        ``reach`` the tangent of the reach angle [-]); ``draws``, the indices of the samples.
    """
    S = post.samples
    idx = np.linspace(0, S.shape[0] - 1, min(n, S.shape[0])).round().astype(int)
    ne = len(problem.events)
    gb = post.settings.get("group_by")
    classes = [s.event.attr(gb) for s in problem.events] if gb else None
    values = np.stack([post.draws(p, ne, seed, classes)[idx] for p in post.fit], axis=1)  # (draws, k, events)
    r = problem.run(values)
    if len(problem.variants) != ne:  # the rule's unknowns: one of its event's variants for each draw, at random
        counts = np.bincount(problem.owner, minlength=ne)
        pick = problem.starts[None, :] + np.floor(np.random.default_rng([seed, 13]).random((idx.size, ne)) * counts[None, :]).astype(int)
        r = {k: np.take_along_axis(v, pick, axis=1) for k, v in r.items()}
    L = r["crown_to_front_horizontal_m"]
    if problem.observable == "reach":
        L = r["crown_to_front_drop_m"] / L
    stopped = r["stopped"].astype(bool) & r["valid"]
    L = np.where(stopped, L, np.inf)
    eps = predictive_errors(post, idx, ne, seed, between_site, new_sites)
    return {"L_model": L, "L_pred": observed_runout(L, eps), "draws": idx}


def predictive_errors(post: Posterior, idx: np.ndarray, sites: int, seed: int, between_site: BetweenSite | None = None,
                      new_sites: np.ndarray | None = None) -> np.ndarray:
    """The predictive's errors of the samples ``idx`` at ``sites`` sites: sigma, and tau at new sites.

    Parameters
    ----------
    post : Posterior
        The samples.
    idx : ndarray of int
        Indices of the samples.
    sites : int
        Number of sites.
    seed : int
        Seed of the errors (and of ``tau``'s draws).
    between_site : BetweenSite, optional
        The between-site term (None: none).
    new_sites : ndarray of bool, optional
        Which sites are new (default: all), with ``between_site``.

    Returns
    -------
    ndarray
        ``(len(idx), sites)`` errors [log10].
    """
    tau = None
    if between_site is not None:
        tau = between_site.draws(idx.size, seed)
        if new_sites is not None:
            tau = np.where(np.asarray(new_sites, bool)[None, :], tau[:, None], 0.0)
    return post.residuals(np.random.default_rng([seed, 7]), idx, sites, tau)


def observed_runout(L_model: np.ndarray, eps: np.ndarray) -> np.ndarray:
    """A modelled runout with the likelihood's observation error added: ``L 10^eps``.

    Parameters
    ----------
    L_model : ndarray
        Modelled runout [m].
    eps : ndarray
        Observation errors [log10].

    Returns
    -------
    ndarray
        ``L_model 10^eps`` [m].
    """
    return L_model * 10.0 ** eps


def intervals(L_pred: np.ndarray, q=(10, 50, 90)) -> np.ndarray:
    """Percentiles over draws (axis 0), not interpolated (``inf`` draws sort last).

    Parameters
    ----------
    L_pred : ndarray
        ``(draws, events)``.
    q : sequence of float, optional
        Percentiles [%].

    Returns
    -------
    ndarray
        ``(len(q), events)``, in the unit of ``L_pred``.
    """
    return np.percentile(L_pred, q, axis=0, method="inverted_cdf")
