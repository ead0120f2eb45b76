"""One vocabulary of uncertain inputs: truncated distributions, and the samples of a posterior.

Every uncertain input of ``runout`` is one of two things, both defined here, below the
ensembles (:mod:`runout.ensemble`) and the back-analysis (:mod:`runout.inference`):

* a :class:`Distribution`: one of the families in :data:`KINDS` (scipy.stats's densities,
  CDFs and quantiles), truncated to an interval, usually a parameter's allowed range. An
  ensemble's ``[params.NAME]``, a back-analysis's ``--prior NAME=...`` and
  ``--rule-prior FIELD=...``, and the fixed values of ``runout map --set`` are all written in
  one grammar (:func:`parse`, docs/distributions.md);
* :class:`Samples`: the kept samples of a back-analysis (``posterior.parquet`` and
  ``posterior.json`` in its folder, :meth:`Samples.read`), the joint input of the fitted
  parameters in ``runout predict`` and ``runout map --posterior``.

References
----------
Juarez, M. A. & Steel, M. F. J. (2010). Model-based clustering of non-Gaussian panel data
based on skew-t distributions. Journal of Business & Economic Statistics 28(1), 52-66.
https://doi.org/10.1198/jbes.2009.07145 (the gamma(2, 0.1) prior of a Student-t's degrees
of freedom).

Virtanen, P. et al. (2020). SciPy 1.0: fundamental algorithms for scientific computing in
Python. Nature Methods 17, 261-272. https://doi.org/10.1038/s41592-019-0686-2
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path as FsPath
from typing import Any, Callable

import numpy as np
from scipy import stats

from .params import ParameterError


# --------------------------------------------------------------------------------------
# the families
# --------------------------------------------------------------------------------------
def _fixed_quantile(args: tuple[float, ...], u) -> np.ndarray:
    """A point mass: every quantile is the value."""
    return np.full_like(u, args[0], dtype=float)


def _sample_index(args: tuple[float, ...], u) -> np.ndarray:
    """The index of one of ``n`` posterior samples, each equally likely: ``floor(u n)``."""
    n = args[0]
    return np.minimum(np.floor(np.asarray(u) * n), n - 1)


@dataclass(frozen=True)
class Kind:
    """A family of distributions: its arguments in order and how scipy.stats makes it.

    Parameters
    ----------
    name : str
        The family's name in the grammar (``normal``).
    args : tuple of str
        The arguments' names, in the order of the positional form (``mean, sd``).
    scipy : callable or None
        The frozen :mod:`scipy.stats` distribution from the arguments in order; None for a
        family with no density (a point mass, a posterior sample's index).
    positive : tuple of str
        Arguments that must be > 0.
    bounded : bool
        The first and the last argument are the ends of the support (``low``, ``high``).
    quantile : callable or None
        The quantile function of a family without ``scipy``: ``quantile(args, u)``.
    spelled : bool
        Whether a user may write it (False: made by the code, the posterior's index).
    log10 : callable or None
        For a family of a positive quantity whose log10 is of another family (log-uniform:
        uniform; log-normal: normal), that family's name and arguments from these arguments:
        ``log10(args) -> (name, args)``; None for the others.
    """

    name: str
    args: tuple[str, ...]
    scipy: Callable[..., Any] | None
    positive: tuple[str, ...] = ()
    bounded: bool = False
    quantile: Callable[[tuple[float, ...], Any], np.ndarray] | None = None
    spelled: bool = True
    log10: Callable[[tuple[float, ...]], tuple[str, tuple[float, ...]]] | None = None

    @property
    def form(self) -> str:
        """The positional form, ``normal(mean, sd)``."""
        return f"{self.name}({', '.join(self.args)})"


KINDS: dict[str, Kind] = {k.name: k for k in (
    Kind("fixed", ("value",), None, quantile=_fixed_quantile),
    Kind("uniform", ("low", "high"), lambda low, high: stats.uniform(low, high - low), bounded=True),
    # uniform in log(x): a scale known to a few decades
    Kind("loguniform", ("low", "high"), lambda low, high: stats.loguniform(low, high), positive=("low",), bounded=True,
         log10=lambda a: ("uniform", (math.log10(a[0]), math.log10(a[1])))),
    Kind("normal", ("mean", "sd"), lambda mean, sd: stats.norm(mean, sd), positive=("sd",)),
    # log(x) normal with median ``median`` and natural-log standard deviation ``sigma_log``
    Kind("lognormal", ("median", "sigma_log"), lambda median, sigma_log: stats.lognorm(sigma_log, scale=median), positive=("sigma_log", "median"),
         log10=lambda a: ("normal", (math.log10(a[0]), a[1] / math.log(10)))),  # log10 x normal: median's log10, sigma_log / ln 10
    Kind("triangular", ("low", "mode", "high"),
         lambda low, mode, high: stats.triang((mode - low) / (high - low), loc=low, scale=high - low), bounded=True),
    # mean shape / rate; gamma(2, 0.1) is the usual prior of a Student-t's degrees of freedom (Juarez & Steel 2010)
    Kind("gamma", ("shape", "rate"), lambda shape, rate: stats.gamma(shape, scale=1.0 / rate), positive=("rate", "shape")),
    Kind("posterior", ("n",), None, quantile=_sample_index, spelled=False),
)}
DENSITIES = tuple(k for k, v in KINDS.items() if v.spelled and v.scipy is not None)  # the kinds a prior may take
SPELLED = tuple(k for k, v in KINDS.items() if v.spelled)  # the kinds an ensemble may take
MIN_MASS = 1e-12  # the least probability a distribution must put inside its interval


def forms(kinds=SPELLED) -> str:
    """The positional forms of some families, as error messages list them.

    Parameters
    ----------
    kinds : tuple of str
        Keys of :data:`KINDS`.

    Returns
    -------
    str
        ``uniform(low, high), normal(mean, sd), ...``.
    """
    return ", ".join(KINDS[k].form for k in kinds)


# --------------------------------------------------------------------------------------
# one distribution
# --------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=512)
def _frozen(kind: str, args: tuple) -> Any:
    """The :mod:`scipy.stats` distribution of a family and its arguments, made once.

    Freezing a scipy distribution checks and stores its arguments (about 1 ms); a sampler's
    prior asks for the same few thousands of times.  A frozen distribution's densities and
    quantiles do not change it, so one object serves every call.

    Parameters
    ----------
    kind : str
        The family (:data:`KINDS`).
    args : tuple of float
        Its arguments, in the input's units.

    Returns
    -------
    scipy.stats.rv_frozen
        The family with these arguments.
    """
    return KINDS[kind].scipy(*args)


@dataclass(frozen=True)
class Distribution:
    """A distribution of one uncertain input, truncated to ``[lo, hi]``.

    Parameters
    ----------
    name : str
        What it describes: a parameter, ``rule.FIELD``, ``sigma``, ``mu_phi_b``, ...
    kind : str
        Its family, a key of :data:`KINDS`.
    args : tuple of float
        The family's arguments in order (:attr:`Kind.args`), in the input's user units
        (degrees for an angle).
    lo, hi : float
        The closed interval it is truncated to, in the same units (``-inf``, ``inf``: none).

    Notes
    -----
    The truncated density is ``f(x) / (F(hi) - F(lo))`` on ``[lo, hi]``, ``f`` and ``F``
    the family's density and CDF from :mod:`scipy.stats`; the quantile is
    ``F^-1(F(lo) + u (F(hi) - F(lo)))``, clipped to ``[lo, hi]`` against rounding.
    """

    name: str
    kind: str
    args: tuple[float, ...]
    lo: float = -math.inf
    hi: float = math.inf

    @property
    def family(self) -> Kind:
        """The family (:class:`Kind`)."""
        return KINDS[self.kind]

    @property
    def named(self) -> dict[str, float]:
        """The arguments by name, ``{"mean": 18.0, "sd": 2.0}`` (the TOML table's keys)."""
        return dict(zip(self.family.args, self.args))

    @property
    def text(self) -> str:
        """The positional form with its numbers, ``normal(18, 2)`` (what ``--prior`` takes)."""
        return f"{self.kind}({', '.join(f'{v:g}' for v in self.args)})"

    def frozen(self):
        """The untruncated :mod:`scipy.stats` distribution.

        Returns
        -------
        scipy.stats.rv_frozen
            The family with these arguments.

        Raises
        ------
        ValueError
            A family without a density (``fixed``, ``posterior``).
        """
        if self.family.scipy is None:
            raise ValueError(f"{self.name!r}: a {self.kind} distribution has no density")
        return _frozen(self.kind, tuple(self.args))

    @property
    def mass(self) -> float:
        """``F(hi) - F(lo)`` [-]: the probability of the untruncated family inside ``[lo, hi]``."""
        d = self.frozen()
        return float(d.cdf(self.hi) - d.cdf(self.lo))

    def ppf(self, u) -> np.ndarray:
        """The truncated distribution's quantile.

        Parameters
        ----------
        u : array_like
            Probabilities in [0, 1] [-].

        Returns
        -------
        numpy.ndarray
            The quantiles, in ``[lo, hi]``, in the input's units (for ``posterior``: the
            index of a sample).

        Raises
        ------
        runout.params.ParameterError
            The family puts no probability inside ``[lo, hi]``.
        """
        if self.family.quantile is not None:
            return self.family.quantile(self.args, u)
        d = self.frozen()
        c_lo, c_hi = d.cdf(self.lo), d.cdf(self.hi)
        if not c_hi > c_lo:
            raise ParameterError(f"distribution of {self.name!r} has no probability inside its allowed range [{self.lo:g}, {self.hi:g}]")
        return np.clip(d.ppf(c_lo + np.asarray(u, dtype=float) * (c_hi - c_lo)), self.lo, self.hi)

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` draws by the inverse CDF, :meth:`ppf` of ``rng.random(n)``.

        Parameters
        ----------
        rng : numpy.random.Generator
            The random numbers' source.
        n : int
            How many draws.

        Returns
        -------
        numpy.ndarray
            ``(n,)`` draws, in the input's units.
        """
        return self.ppf(rng.random(n))

    def logpdf(self, x) -> np.ndarray:
        """The log density up to the truncation's constant, ``-inf`` outside ``[lo, hi]``.

        ``log f(x)`` inside: a sampler needs no constant, and ``log(pdf(x)) = logpdf(x) -
        log(mass)``.

        Parameters
        ----------
        x : array_like
            Values, in the input's units.

        Returns
        -------
        numpy.ndarray
            ``log f(x)`` [log of 1/unit], ``-inf`` outside the interval.
        """
        x = np.asarray(x, dtype=float)
        inside = (x >= self.lo) & (x <= self.hi)
        out = np.full(x.shape, -np.inf)
        with np.errstate(divide="ignore"):
            out[inside] = self.frozen().logpdf(x[inside])
        return out

    def pdf(self, x) -> np.ndarray:
        """The truncated density ``f(x) / mass`` on ``[lo, hi]``, 0 outside.

        Parameters
        ----------
        x : array_like
            Values, in the input's units.

        Returns
        -------
        numpy.ndarray
            The density [1/unit].
        """
        x = np.asarray(x, dtype=float)
        inside = (x >= self.lo) & (x <= self.hi)
        return np.where(inside, self.frozen().pdf(x), 0.0) / self.mass

    def cdf(self, x) -> np.ndarray:
        """The truncated CDF ``(F(x) - F(lo)) / mass``, 0 below ``lo`` and 1 above ``hi``.

        Parameters
        ----------
        x : array_like
            Values, in the input's units.

        Returns
        -------
        numpy.ndarray
            Probabilities [-].
        """
        d = self.frozen()
        x = np.clip(np.asarray(x, dtype=float), self.lo, self.hi)
        return np.clip((d.cdf(x) - d.cdf(self.lo)) / self.mass, 0.0, 1.0)


# --------------------------------------------------------------------------------------
# the grammar
# --------------------------------------------------------------------------------------
_CALL = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*\((.*)\)\s*$", re.S)


def closed_interval(lo: float | None, hi: float | None, lo_open: bool = False, hi_open: bool = False,
                    inset: float | None = None) -> tuple[float, float]:
    """The closed interval a distribution is truncated to, from a range with open ends.

    Parameters
    ----------
    lo, hi : float or None
        The range's ends (None: unbounded), in the input's units.
    lo_open, hi_open : bool
        Whether an end is excluded.
    inset : float or None
        How far inside an open end the closed interval starts: None, the next
        floating-point number (priors); a number, that fraction of ``max(1, |lo|, |hi|)``
        (or the number itself when an end is infinite; ensembles, 1e-12, which their
        draws have always used).

    Returns
    -------
    tuple of float
        ``(low, high)``, ``-inf``/``inf`` for an unbounded end.
    """
    lo = -math.inf if lo is None else float(lo)
    hi = math.inf if hi is None else float(hi)
    if inset is None:
        return (math.nextafter(lo, math.inf) if lo_open else lo), (math.nextafter(hi, -math.inf) if hi_open else hi)
    eps = inset * max(1.0, abs(lo), abs(hi)) if math.isfinite(lo) and math.isfinite(hi) else inset
    return (lo + eps if lo_open else lo), (hi - eps if hi_open else hi)


def _number(where: str, key: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ParameterError(f"{where}: {key} must be a finite number; got {v!r}")
    return float(v)


def _from_table(where: str, d: dict, kinds) -> tuple[str, dict[str, float]]:
    """``{dist = KIND, ARG = number, ...}`` (a TOML table) as ``(kind, {arg: value})``."""
    if "dist" not in d:
        raise ParameterError(f"{where} needs dist = one of {', '.join(kinds)} (and its arguments: {forms(kinds)})")
    kind = d["dist"]
    if not isinstance(kind, str) or kind not in kinds:
        raise ParameterError(f"{where}: dist = {kind!r}; choose one of {forms(kinds)}")
    keys = set(d) - {"dist"}
    if keys != set(KINDS[kind].args):
        raise ParameterError(f"{where}: dist = {kind!r} takes {', '.join(KINDS[kind].args)}; got {', '.join(sorted(keys)) or 'nothing'}")
    return kind, {k: _number(where, k, d[k]) for k in KINDS[kind].args}


def _from_text(where: str, text: str, kinds) -> tuple[str, dict[str, float]]:
    """``KIND(a, b)`` or ``KIND(ARG=a, ARG=b)`` as ``(kind, {arg: value})``."""
    m = _CALL.match(text)
    if not m or m.group(1) not in kinds:
        raise ParameterError(f"{where}: expected KIND(a, b) with KIND one of {forms(kinds)}")
    kind, names = m.group(1), KINDS[m.group(1)].args
    items = [s.strip() for s in m.group(2).split(",")] if m.group(2).strip() else []
    given: dict[str, str] = {}
    by_name = False
    for i, item in enumerate(items):
        key, eq, number = item.partition("=")
        if not eq:  # positional: in order, before any argument given by name
            key, number = (names[i] if i < len(names) and not by_name else ""), item
        by_name = by_name or bool(eq)
        key = key.strip()
        if key not in names or key in given:
            raise ParameterError(f"{where}: {kind} takes {len(names)} number(s), {KINDS[kind].form}, in that order or by name")
        given[key] = number.strip()
    if set(given) != set(names):
        raise ParameterError(f"{where}: {kind} takes {len(names)} number(s), {KINDS[kind].form}; missing {', '.join(n for n in names if n not in given)}")
    try:
        out = {k: float(given[k]) for k in names}
    except ValueError:
        raise ParameterError(f"{where}: {', '.join(names)} must be numbers") from None
    if not all(math.isfinite(v) for v in out.values()):
        raise ParameterError(f"{where}: {', '.join(names)} must be finite")
    return kind, out


def _check(where: str, kind: str, a: dict[str, float]) -> None:
    """The family's own rules on its arguments: order of the bounds, positive scales."""
    k = KINDS[kind]
    if k.bounded and not a[k.args[0]] < a[k.args[-1]]:
        raise ParameterError(f"{where}: needs {k.args[0]} < {k.args[-1]}")
    if k.bounded and not all(a[p] <= a[q] for p, q in zip(k.args, k.args[1:])):  # a mode between the bounds
        raise ParameterError(f"{where}: needs {' <= '.join(k.args)}")
    bad = [p for p in k.positive if not a[p] > 0]
    if bad:
        raise ParameterError(f"{where}: {kind} needs a positive {' and '.join(k.positive)} ({' and '.join(p + ' > 0' for p in k.positive)})")


def parse(name: str, value, lo: float, hi: float, *, where: str, allowed: str, kinds=SPELLED, within: bool = False) -> Distribution:
    """A distribution from its spelling, truncated to ``[lo, hi]``.

    One grammar for TOML and for the command line (docs/distributions.md).

    Parameters
    ----------
    name : str
        What the distribution describes (a parameter, ``rule.FIELD``, ``sigma``).
    value : str or dict
        ``"KIND(a, b)"`` or ``"KIND(ARG=a, ARG=b)"`` (the arguments in the order of
        :attr:`Kind.args`, or by name), or a table ``{"dist": KIND, ARG: a, ...}`` (TOML's
        ``[params.NAME]``).
    lo, hi : float
        The closed interval the distribution is truncated to (the allowed range), in the
        input's units.
    where : str
        How the input is named in a refusal: ``--prior phi_b='beta(1, 2)'``, ``[params.e]``.
    allowed : str
        The allowed range as said in a refusal: ``the allowed range of 'phi_b', (0, 89]``.
    kinds : tuple of str
        The families accepted (:data:`SPELLED`: all; :data:`DENSITIES`: those with a density).
    within : bool
        True: a bounded family (uniform, loguniform, triangular) must lie inside
        ``[lo, hi]`` and is its own support (priors); False: it is cut to ``[lo, hi]``
        like any other (ensembles).

    Returns
    -------
    Distribution
        The distribution.

    Raises
    ------
    runout.params.ParameterError
        One line naming ``where`` and the allowed form: the spelling is not one of the
        grammar, the arguments break their family's rules (order, sign), a bounded family
        leaves ``[lo, hi]`` (``within``), or less than :data:`MIN_MASS` lies inside it.
    """
    if isinstance(value, str):
        kind, a = _from_text(where, value, kinds)
    elif isinstance(value, dict):
        kind, a = _from_table(where, value, kinds)
    else:
        raise ParameterError(f"{where}: expected a distribution, KIND(a, b) with KIND one of {forms(kinds)} "
                             f"(or a table with dist = KIND); got {value!r}")
    _check(where, kind, a)
    k = KINDS[kind]
    if within and k.bounded:
        low, high = a[k.args[0]], a[k.args[-1]]
        if low < lo or high > hi:
            raise ParameterError(f"{where}: [{low:g}, {high:g}] leaves {allowed}")
        lo, hi = max(lo, low), min(hi, high)
    out = Distribution(name, kind, tuple(a[n] for n in k.args), lo, hi)
    if k.scipy is not None and not out.mass > MIN_MASS:
        raise ParameterError(f"{where}: puts no probability inside {allowed}")
    return out


# --------------------------------------------------------------------------------------
# the samples of a posterior
# --------------------------------------------------------------------------------------
SAMPLES = "posterior.parquet"  # in a back-analysis folder: the kept samples, one column per name, walker, step, log_prob
SETTINGS = "posterior.json"  # names, settings, diagnostics, summary, the events' predictions
POSTERIOR_DRAW = "posterior_draw"  # the column of a posterior-driven ensemble that names each member's posterior sample


@dataclass
class Samples:
    """The kept samples of a back-analysis and the settings that produced them.

    The joint distribution of the fitted parameters, as ensembles, maps and predictions
    draw from it.

    Parameters
    ----------
    names : list of str
        The sampled quantities (fitted parameters in user units, ``sigma`` [log10], the
        hierarchical ``mu_*``, ``tau_*``, ``z_*``).
    chain : numpy.ndarray
        ``(steps, walkers, len(names))``, after burn-in.
    log_prob : numpy.ndarray
        ``(steps, walkers)`` log posterior.
    settings : dict
        The back-analysis's settings (``fit``, ``model``, ``walkers``, ``hierarchical``,
        ``population``, ...).
    diagnostics : dict
        Its convergence diagnostics.
    """

    names: list[str]
    chain: np.ndarray
    log_prob: np.ndarray
    settings: dict
    diagnostics: dict = field(default_factory=dict)

    @classmethod
    def read(cls, folder) -> "Samples":
        """The samples of a back-analysis folder (``runout backanalyze --out``).

        Parameters
        ----------
        folder : path-like
            The folder holding :data:`SAMPLES` and :data:`SETTINGS`.

        Returns
        -------
        Samples
            An instance of ``cls``.

        Raises
        ------
        runout.params.ParameterError
            One line naming the folder: not a back-analysis, unreadable, or its samples
            incomplete or not finite.
        """
        import pyarrow.parquet as pq

        folder = FsPath(folder)
        if not (folder / SAMPLES).is_file() or not (folder / SETTINGS).is_file():
            raise ParameterError(f"--posterior {str(folder)!r}: not a back-analysis folder (needs {SAMPLES} and {SETTINGS}; "
                                 "write one with runout backanalyze --out)")
        try:
            doc = json.loads((folder / SETTINGS).read_text())
            t = pq.read_table(folder / SAMPLES).to_pydict()
            names = list(doc["names"])
            walkers = int(doc["settings"]["walkers"])
            int(doc["settings"]["burn"])
            samples = np.column_stack([np.asarray(t[n], dtype=float) for n in names])
            lp = np.asarray(t["log_prob"], dtype=float)
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ParameterError(f"--posterior {str(folder)!r}: cannot read the back-analysis ({type(exc).__name__}: {exc})") from None
        if samples.shape[0] == 0 or samples.shape[0] % walkers or not np.isfinite(samples).all():
            raise ParameterError(f"--posterior {str(folder)!r}: the samples are incomplete or not finite")
        steps = samples.shape[0] // walkers
        return cls(names, samples.reshape(steps, walkers, -1), lp.reshape(steps, walkers), doc["settings"], doc.get("diagnostics", {}))

    @property
    def samples(self) -> np.ndarray:
        """All kept samples, ``(steps * walkers, len(names))``, step-major."""
        return self.chain.reshape(-1, self.chain.shape[-1])

    def column(self, name: str) -> np.ndarray:
        """Every sample's value of one sampled quantity.

        Parameters
        ----------
        name : str
            One of :attr:`names`.

        Returns
        -------
        numpy.ndarray
            ``(steps * walkers,)``, step-major, in the quantity's user units.
        """
        return self.samples[:, self.names.index(name)]

    @property
    def fit(self) -> list[str]:
        """The fitted material parameters."""
        return list(self.settings["fit"])

    @property
    def hierarchical(self) -> bool:
        """Whether the parameters were fitted per event from a population."""
        return bool(self.settings.get("hierarchical"))

    def index(self) -> Distribution:
        """The distribution of a member's sample, each of the samples equally likely.

        Returns
        -------
        Distribution
            Of the kind ``posterior``: its quantile is the sample's index.
        """
        n = self.samples.shape[0]
        return Distribution(POSTERIOR_DRAW, "posterior", (n,), 0.0, n - 1.0)

    def draws(self, name: str, sites: int = 1, seed: int = 0, site_classes: list | None = None) -> np.ndarray:
        """What a new site gets from each sample.

        Pooled: the fitted value. Hierarchical: a draw from the sample's population,
        ``inv(mu + tau z)`` with ``z`` standard normal and independent per site, clipped
        to the prior's support; with ``--group-by``, a site whose class was fitted gets
        that class's ``z``, a site of another class (or none) a fresh one.

        Parameters
        ----------
        name : str
            A fitted parameter.
        sites : int
            How many new sites.
        seed : int
            Seed of the sites' ``z`` (hierarchical).
        site_classes : list or None
            Each site's class (``--group-by``), or None.

        Returns
        -------
        numpy.ndarray
            ``(samples, sites)``, in the parameter's user units.
        """
        if not self.hierarchical:
            return np.repeat(self.column(name)[:, None], sites, axis=1)
        pop = self.settings["population"][name]
        z = np.random.default_rng([seed, 99]).standard_normal((self.samples.shape[0], sites))
        fitted = self.settings.get("classes") if self.settings.get("group_by") else None
        for j, c in enumerate(site_classes or []):
            if fitted and c in fitted:
                z[:, j] = self.column(f"z_{name}_{fitted.index(c)}")
        x = self.column(f"mu_{name}")[:, None] + self.column(f"tau_{name}")[:, None] * z
        x = 10.0**x if pop["log"] else x
        return np.clip(x, pop["lo"], pop["hi"])


def samples_digest(folder) -> str:
    """The first 16 hex digits of the SHA-256 of a back-analysis folder's samples.

    Part of an ensemble's name, so that changed samples make a new ensemble.

    Parameters
    ----------
    folder : path-like
        The back-analysis folder (its :data:`SAMPLES`).

    Returns
    -------
    str
        16 hexadecimal digits.
    """
    return hashlib.sha256((FsPath(folder) / SAMPLES).read_bytes()).hexdigest()[:16]


def coverage_band(n: int, level=0.8, prob: float = 0.9):
    """The band the observed coverage of a calibrated predictive falls in, with n events.

    The number of n independent observations inside a calibrated ``level`` interval is
    binomial(n, level); its central ``prob`` quantiles, divided by n.  The one place the
    band is computed: the tables, ``backanalyze`` and the calibration plot call it.

    Parameters
    ----------
    n : int
        Events.
    level : float or ndarray, optional
        Nominal level of the interval [-] (an array: a band for each level).
    prob : float, optional
        Probability of the band [-].

    Returns
    -------
    tuple of (float, float), or of two ndarrays
        The band's ends, as fractions [-], in the shape of ``level``.
    """
    lo, hi = (stats.binom.ppf(q, n, level) / n for q in ((1 - prob) / 2, (1 + prob) / 2))
    if np.ndim(level) == 0:
        return float(lo), float(hi)
    return lo, hi


def pit_bins(n: int) -> int:
    """The number of bins of a PIT histogram of n held-out events (5 below 40 events, else 10).

    Parameters
    ----------
    n : int
        Events.

    Returns
    -------
    int
        Bins on [0, 1].
    """
    return 5 if n < 40 else 10


def calibration_bands(fold_counts, levels, prob: float = 0.9) -> dict:
    """The 90% bands of a calibration: the coverage curve's at each level and each PIT bin's count.

    Each fold gives, for each interval (the central interval of each of ``levels``, then each
    PIT bin of :func:`pit_bins`), the distribution of how many of its events fall inside under
    the joint predictive (``runout.inference.workflow.fold_count_pmf``).  When a fold holds
    more than one event, they share its draws (and a group's offset) and the band is
    :func:`grouped_coverage_band` of those distributions (``kind`` "joint").  With one event
    per fold the joint predictive of an event is its marginal, so the band is exactly the
    binomial :func:`coverage_band` of the interval's probability (``kind`` "binomial"): the
    same number :func:`grouped_coverage_band` gives of exact Bernoulli distributions, without
    their Monte Carlo noise.

    Parameters
    ----------
    fold_counts : sequence of array_like
        For each fold, ``(intervals, n_fold + 1)``: the probabilities of 0, ..., n_fold of its
        events inside each interval [-].
    levels : sequence of float
        The nominal levels of the coverage curve's central intervals, the first rows [-].
    prob : float, optional
        Probability of the band [-].

    Returns
    -------
    dict
        ``kind``; ``coverage``: ``{level: [lo, hi]}`` as fractions of all events [-]; ``pit``:
        ``[[lo, hi], ...]``, each bin's band as a count of events [-]; ``bins``.

    Raises
    ------
    ValueError
        A fold without one distribution for each level and each PIT bin.
    """
    counts = [np.asarray(c, float) for c in fold_counts]
    n = sum(c.shape[1] - 1 for c in counts)
    bins = pit_bins(n)
    probs = [*levels, *[1.0 / bins] * bins]
    if any(c.shape[0] != len(probs) for c in counts):
        raise ValueError(f"each fold needs {len(probs)} intervals ({len(levels)} levels and {bins} PIT bins)")
    one = all(c.shape[1] == 2 for c in counts)
    bands = [coverage_band(n, p, prob) if one else grouped_coverage_band([c[j] for c in counts], prob) for j, p in enumerate(probs)]
    return {"kind": "binomial" if one else "joint", "coverage": {f"{lv:g}": list(b) for lv, b in zip(levels, bands)},
            "pit": [[n * lo, n * hi] for lo, hi in bands[len(levels):]], "bins": bins}


def grouped_coverage_band(fold_counts, prob: float = 0.9) -> tuple[float, float]:
    """The band of the observed coverage when the events of a fold share their predictive.

    The held-out events of one fold share its posterior draws and, at a new kind of site,
    the site offset: under their joint predictive the number of them inside their intervals
    is not binomial.  Each fold's count distribution is given (e.g. by
    ``runout.inference.workflow.fold_count_pmf``); folds are independent, so the total's is
    their convolution, and the band is its central ``prob`` quantiles (the smallest count
    whose cumulative probability reaches each), divided by the number of events.  With one
    event per fold and each fold's probability of coverage ``level``, this is
    :func:`coverage_band`.

    Parameters
    ----------
    fold_counts : sequence of ndarray
        For each fold, the probabilities of 0, 1, ..., n_fold of its events inside [-].
    prob : float, optional
        Probability of the band [-].

    Returns
    -------
    tuple of (float, float)
        The band's ends, as fractions of all events [-].
    """
    total = np.ones(1)
    for pmf in fold_counts:
        total = np.convolve(total, np.asarray(pmf, float) / np.sum(pmf))
    cdf = np.cumsum(total)
    n = total.size - 1
    lo, hi = (int(np.searchsorted(cdf, q - 1e-12)) for q in ((1 - prob) / 2, (1 + prob) / 2))
    return lo / n, min(hi, n) / n
