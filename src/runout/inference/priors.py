"""Priors of a back-analysis: ``--prior NAME=KIND(a,b)`` and ``--rule-prior FIELD=KIND(a,b)``.

A prior is a :class:`runout.distributions.Distribution` with a density, written in the one
grammar of uncertain inputs (docs/distributions.md) and truncated to the allowed range of
what it describes: a parameter (:data:`runout.params.PARAMETERS`), a field of the event rule
(``rule.FIELD``) or a quantity of the observation error. Unlike an ensemble's
distribution, a bounded prior (uniform, loguniform, triangular) must lie inside that range.

``sigma`` (the observation-error scale of the likelihood, log10 units) and ``nu`` (the
degrees of freedom of a Student-t error) are not model parameters; their allowed ranges
are in :data:`ERROR_RANGES` (:mod:`runout.inference.errors`).
"""

from __future__ import annotations

from ..distributions import DENSITIES, Distribution, closed_interval, parse
from ..params import PARAMETERS, ParameterError, interval_text

# The observation error's quantities: (low, high, low open) and default prior; a
# parameter's own are its declaration's (runout.params.ParamSpec.prior, docs/backanalysis.md);
# a parameter without a prior needs --prior.
# volume_sigma [log10] is never fitted: given, or runout.inference.errors.VOLUME_SIGMA.
# tau_site [log10] is never fitted: the between-site term of a prediction for a new site,
# given (--tau) or drawn from TAU_SITE.
# balance_sigma [m3] is never fitted: given, or runout.balance.BALANCE_SIGMA (one bin's volume).
ERROR_RANGES = {"sigma": (0.0, 2.0, True), "nu": (1.0, 1000.0, False), "volume_sigma": (0.0, 2.0, True), "tau_site": (0.0, 2.0, False),
                "balance_sigma": (0.0, 1e9, True)}
# sigma [log10]: the residual scales of the 13 regressions of Corominas (1996), Table 1
# (geometric mean 0.159, log-sd 0.42; runout.inference.errors.published_sigma recomputes them).
# Until 2026-12-18 it was loguniform(0.01, 1); give that with --prior to reproduce older results.
SIGMA_PUBLISHED = "lognormal(0.159, 0.42)"
# tau_site [log10]: the between-site spread of log10 L, log-normal with the geometric mean of
# (a) the between-class spread of Corominas (1996), Table 1 (0.114) and (b) the shipped
# catalogue's between-group spread (0.040) as median, half their log distance as log-sd
# (runout.inference.errors.between_site_tau recomputes them; docs/backanalysis.md).
TAU_SITE = "lognormal(0.068, 0.52)"
ERROR_PRIORS = {
    "sigma": SIGMA_PUBLISHED,
    "nu": "gamma(2, 0.1)",  # Juarez & Steel (2010), J. Business & Economic Statistics 28(1), 52-66
}
SIGMA_RANGE = ERROR_RANGES["sigma"][:2]
SIGMA_PRIOR = ERROR_PRIORS["sigma"]


def default_prior(name: str) -> str | None:
    """The default prior of a parameter, ``sigma`` or ``nu``.

    Parameters
    ----------
    name : str
        The quantity.

    Returns
    -------
    str or None
        Its prior as text (docs/distributions.md), or None: it needs ``--prior``.
    """
    return ERROR_PRIORS[name] if name in ERROR_PRIORS else getattr(PARAMETERS.get(name), "prior", None)


def _bounds(name: str) -> tuple[float, float, bool, bool] | None:
    """``(low, high, low open, high open)`` of a rule field (``rule.NAME``) or an error
    quantity (:data:`ERROR_RANGES`); None for a parameter (its :class:`runout.params.ParamSpec`)."""
    if name.startswith("rule."):
        from ..events import EventRule

        lo, hi, closed = EventRule.RANGES[name[5:]]
        return lo, hi, not closed, not closed
    if name in ERROR_RANGES:
        lo, hi, lo_open = ERROR_RANGES[name]
        return lo, hi, lo_open, False
    return None


def check_given(name: str, value, option: str, unit: str = "") -> float:
    """A given (not fitted) value of an error quantity, refused outside its allowed range.

    Parameters
    ----------
    name : str
        ``sigma``, ``nu`` or ``volume_sigma``.
    value : float
        The value given, in the quantity's units.
    option : str
        The option that gave it (``sigma`` for ``--sigma``), named in a refusal.
    unit : str
        Its unit as said in a refusal (``log10 units``).

    Returns
    -------
    float
        The value.

    Raises
    ------
    runout.params.ParameterError
        Not a number, or outside the allowed range (the message names ``--OPTION``).
    """
    lo, hi = allowed_range(name)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (lo <= value <= hi):
        raise ParameterError(f"--{option} {value!r} is outside the allowed range {range_text(name)}" + (f" ({unit})" if unit else ""))
    return float(value)


def allowed_range(name: str) -> tuple[float, float]:
    """The closed interval a prior of ``name`` is truncated to.

    Parameters
    ----------
    name : str
        A parameter, ``sigma``, ``nu``, ``volume_sigma``, or a rule field ``rule.FIELD``.

    Returns
    -------
    tuple of float
        ``(low, high)`` in the quantity's user units; an open end is the next
        floating-point number inside it.
    """
    b = _bounds(name)
    if b is not None:
        return closed_interval(*b)
    spec = PARAMETERS[name]
    return closed_interval(spec.lo, spec.hi, spec.lo_open, spec.hi_open)


def range_text(name: str) -> str:
    """The allowed range of a quantity as printed, open ends as parentheses.

    Parameters
    ----------
    name : str
        A parameter, an error quantity, or ``rule.FIELD``.

    Returns
    -------
    str
        ``(0, 89]``, not the floating-point neighbours :func:`allowed_range` uses.
    """
    b = _bounds(name)
    return interval_text(*b) if b is not None else PARAMETERS[name].range_text()


def parse_prior(name: str, text: str) -> Distribution:
    """A prior from its spelling (docs/distributions.md), truncated to the allowed range.

    Parameters
    ----------
    name : str
        A parameter, ``sigma``, ``nu``, or a field of the event rule as ``rule.FIELD``
        (``--rule-prior FIELD=...``).
    text : str
        ``KIND(a, b)`` (or ``KIND(ARG=a, ARG=b)``), ``KIND`` a family with a density
        (:data:`runout.distributions.DENSITIES`).

    Returns
    -------
    Distribution
        The prior; a bad one is refused with one line naming the option, the parameter and
        what is allowed.
    """
    opt = f"--rule-prior {name[5:]}" if name.startswith("rule.") else f"--prior {name}"
    lo, hi = allowed_range(name)
    return parse(name, text, lo, hi, where=f"{opt}={text!r}", kinds=DENSITIES, within=True,
                 allowed=f"the allowed range of {name.removeprefix('rule.')!r}, {range_text(name)}")


def priors_for(names: list[str], given: dict[str, str]) -> dict[str, Distribution]:
    """A prior for each of ``names``: the given text, else :func:`default_prior`.

    Parameters
    ----------
    names : list of str
        The fitted quantities.
    given : dict
        ``{name: text}`` from ``--prior``; a name not in ``names`` is refused.

    Returns
    -------
    dict
        ``{name: Distribution}``.

    Raises
    ------
    runout.params.ParameterError
        A given prior of a quantity not fitted, a fitted one without a prior, or a bad prior.
    """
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
