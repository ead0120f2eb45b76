"""Priors of a back-analysis: ``NAME=KIND(a,b)`` on the command line, log densities on arrays.

Kinds (all from :mod:`scipy.stats`; every prior is truncated to the parameter's allowed
range in :data:`runout.params.SPECS`):

* ``uniform(low, high)``;
* ``loguniform(low, high)``: uniform in ``log``, the usual choice for a scale over decades;
* ``normal(mean, sd)``;
* ``lognormal(median, sigma_log)``: ``log(x)`` normal with that median and natural-log sd;
* ``gamma(shape, rate)``: mean ``shape / rate``; the usual prior of a Student-t's degrees
  of freedom, ``gamma(2, 0.1)`` (Juarez & Steel 2010).

``sigma`` (the observation-error scale of the likelihood, log10 units) and ``nu`` (the
degrees of freedom of a Student-t error) are not model parameters; their allowed ranges
are in :data:`ERROR_RANGES` (:mod:`runout.inference.errors`).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np
from scipy import stats

from ..params import SPECS, ParameterError, interval_text

KINDS = {"uniform": ("low", "high"), "loguniform": ("low", "high"), "normal": ("mean", "sd"), "lognormal": ("median", "sigma_log"),
         "gamma": ("shape", "rate")}

# The observation error's quantities: (low, high, low open) and default prior; a
# parameter's own are its declaration's (runout.params.Spec.prior, docs/backanalysis.md);
# a parameter without a prior needs --prior.
# volume_sigma [log10] is never fitted: given, or runout.inference.errors.VOLUME_SIGMA.
ERROR_RANGES = {"sigma": (0.0, 2.0, True), "nu": (1.0, 1000.0, False), "volume_sigma": (0.0, 2.0, True)}
# sigma [log10]: the residual scales of the 13 regressions of Corominas (1996), Table 1
# (geometric mean 0.159, log-sd 0.42; runout.inference.errors.published_sigma recomputes them).
# Until 2026-12-18 it was loguniform(0.01, 1); give that with --prior to reproduce older results.
SIGMA_PUBLISHED = "lognormal(0.159, 0.42)"
ERROR_PRIORS = {
    "sigma": SIGMA_PUBLISHED,
    "nu": "gamma(2, 0.1)",  # Juarez & Steel (2010), J. Business & Economic Statistics 28(1), 52-66
}
SIGMA_RANGE = ERROR_RANGES["sigma"][:2]
SIGMA_PRIOR = ERROR_PRIORS["sigma"]


def default_prior(name: str) -> str | None:
    """The default prior text of ``name`` (a parameter, ``sigma`` or ``nu``), or None."""
    return ERROR_PRIORS[name] if name in ERROR_PRIORS else getattr(SPECS.get(name), "prior", None)


@dataclass(frozen=True)
class Prior:
    name: str
    kind: str
    args: tuple[float, float]
    lo: float  # support, within the parameter's allowed range
    hi: float

    @property
    def text(self) -> str:
        return f"{self.kind}({self.args[0]:g}, {self.args[1]:g})"

    def _dist(self):
        a, b = self.args
        if self.kind == "uniform":
            return stats.uniform(a, b - a)
        if self.kind == "loguniform":
            return stats.loguniform(a, b)
        if self.kind == "normal":
            return stats.norm(a, b)
        if self.kind == "gamma":
            return stats.gamma(a, scale=1.0 / b)
        return stats.lognorm(b, scale=a)

    def logpdf(self, x: np.ndarray) -> np.ndarray:
        """Log density (up to the truncation constant, which the sampler does not need); ``-inf`` outside the support."""
        x = np.asarray(x, dtype=float)
        inside = (x >= self.lo) & (x <= self.hi)
        out = np.full(x.shape, -np.inf)
        with np.errstate(divide="ignore"):
            out[inside] = self._dist().logpdf(x[inside])
        return out

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` draws from the truncated prior (inverse CDF)."""
        return self.ppf(rng.random(n))

    def ppf(self, u) -> np.ndarray:
        """The truncated prior's quantile at ``u`` in [0, 1]."""
        d = self._dist()
        c_lo, c_hi = d.cdf(self.lo), d.cdf(self.hi)
        return np.clip(d.ppf(c_lo + np.asarray(u, float) * (c_hi - c_lo)), self.lo, self.hi)


def _bounds(name: str) -> tuple[float, float, bool, bool] | None:
    """``(low, high, low open, high open)`` of a rule field (``rule.NAME``) or an error
    quantity (:data:`ERROR_RANGES`); None for a parameter (its :class:`runout.params.Spec`)."""
    if name.startswith("rule."):
        from ..events import EventRule

        lo, hi, closed = EventRule.RANGES[name[5:]]
        return lo, hi, not closed, not closed
    if name in ERROR_RANGES:
        lo, hi, lo_open = ERROR_RANGES[name]
        return lo, hi, lo_open, False
    return None


def check_given(name: str, value, option: str, unit: str = "") -> float:
    """A given (not fitted) value of an error quantity, refused outside its allowed range
    with a message naming the option ``--OPTION``."""
    lo, hi = allowed_range(name)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (lo <= value <= hi):
        raise ParameterError(f"--{option} {value!r} is outside the allowed range {range_text(name)}" + (f" ({unit})" if unit else ""))
    return float(value)


def allowed_range(name: str) -> tuple[float, float]:
    """The closed interval a prior of ``name`` is truncated to (a rule field: ``rule.NAME``)."""
    b = _bounds(name)
    if b is not None:
        lo, hi, lo_open, hi_open = b
        return (math.nextafter(lo, math.inf) if lo_open else lo), (math.nextafter(hi, -math.inf) if hi_open else hi)
    spec = SPECS[name]
    lo = -math.inf if spec.lo is None else spec.lo
    hi = math.inf if spec.hi is None else spec.hi
    if spec.lo_open:
        lo = math.nextafter(lo, math.inf)
    if spec.hi_open:
        hi = math.nextafter(hi, -math.inf)
    return lo, hi


def range_text(name: str) -> str:
    """The allowed range of ``name`` as printed, open ends as parentheses (``(0, 89]``), not
    the floating-point neighbours :func:`allowed_range` uses."""
    b = _bounds(name)
    return interval_text(*b) if b is not None else SPECS[name].range_text()


_FORM = re.compile(r"^\s*([a-z]+)\s*\(\s*([^,()]+)\s*,\s*([^,()]+)\s*\)\s*$")


def parse_prior(name: str, text: str) -> Prior:
    """A prior from ``KIND(a, b)``; errors name the parameter and what is allowed.  A field of
    the event rule is named ``rule.FIELD`` (``--rule-prior FIELD=...``)."""
    opt = f"--rule-prior {name[5:]}" if name.startswith("rule.") else f"--prior {name}"
    m = _FORM.match(text)
    if not m or m.group(1) not in KINDS:
        raise ParameterError(f"{opt}={text!r}: expected KIND(a, b) with KIND one of "
                             + ", ".join(f"{k}({', '.join(v)})" for k, v in KINDS.items()))
    kind = m.group(1)
    try:
        a, b = float(m.group(2)), float(m.group(3))
    except ValueError:
        raise ParameterError(f"{opt}={text!r}: {', '.join(KINDS[kind])} must be numbers") from None
    if not (math.isfinite(a) and math.isfinite(b)):
        raise ParameterError(f"{opt}={text!r}: {', '.join(KINDS[kind])} must be finite")
    lo, hi = allowed_range(name)
    if kind in ("uniform", "loguniform"):
        if not a < b:
            raise ParameterError(f"{opt}={text!r}: needs low < high")
        if kind == "loguniform" and a <= 0:
            raise ParameterError(f"{opt}={text!r}: loguniform needs low > 0")
        if a < lo or b > hi:
            raise ParameterError(f"{opt}={text!r}: [{a:g}, {b:g}] leaves the allowed range of {name.removeprefix('rule.')!r}, {range_text(name)}")
        lo, hi = max(lo, a), min(hi, b)
    elif b <= 0 or (kind in ("lognormal", "gamma") and a <= 0):
        raise ParameterError(f"{opt}={text!r}: {kind} needs a positive {KINDS[kind][1]}"
                             + (f" and {KINDS[kind][0]}" if kind in ("lognormal", "gamma") else ""))
    prior = Prior(name, kind, (a, b), lo, hi)
    d = prior._dist()
    if not d.cdf(hi) - d.cdf(lo) > 1e-12:
        raise ParameterError(f"{opt}={text!r} puts no probability inside the allowed range of {name.removeprefix('rule.')!r}, {range_text(name)}")
    return prior


def priors_for(names: list[str], given: dict[str, str]) -> dict[str, Prior]:
    """A prior for each of ``names``: the given text, else :func:`default_prior`."""
    for name in given:
        if name not in names:
            raise ParameterError(f"--prior {name}=...: {name!r} is not fitted (fitted: {', '.join(names)})")
    out = {}
    for name in names:
        text = given.get(name, default_prior(name))
        if text is None:
            raise ParameterError(f"no default prior for {name!r}: give --prior {name}=KIND(a, b)")
        out[name] = parse_prior(name, text)
    return out
