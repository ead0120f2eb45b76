"""The observation error of a back-analysis: how an observed runout scatters about the model's.

For event ``i`` the residual ``r_i = y_i - y(theta; event i)`` (``y = log10 L``, or
``log10(H/L)``) is independent across events, with scale ``sigma`` [log10 units] and one of:

* ``normal``: ``r ~ Normal(0, sigma)``;
* ``student``: ``r = sigma t``, ``t`` Student-t with ``nu`` degrees of freedom (a robust
  likelihood: one badly predicted event costs ``log(1 + z^2 / nu)`` rather than ``z^2 / 2``).
  ``nu`` is given, or fitted with the prior of Juarez & Steel (2010), ``gamma(2, 0.1)``.

Each error model is one row of :data:`ERRORS`; nothing else branches on its name.  The same
object gives the likelihood (:meth:`ErrorModel.logpdf`) and the predictive's draws
(:meth:`ErrorModel.draw`), so the two cannot disagree.

``SIGMA_PUBLISHED``, the default prior of ``sigma``, is informative, from published scatter: the 13
regressions of Corominas (1996), Table 1 (``runout/data/corominas1996_table1.csv``) each
give a 95% limit ``CL`` on ``log10(H/L)`` from ``N`` cases; ``s = CL / t(0.975, N - 2)``
is the residual scale of each.  Their geometric mean is 0.159 and the sd of ``ln s`` 0.42
(:func:`published_sigma` recomputes both).  Since ``H`` is fixed, the scatter of
``log10(H/L)`` is that of ``log10 L``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import special, stats

from ..params import ParameterError
from .priors import SIGMA_PUBLISHED  # noqa: F401  (re-exported: the default prior of sigma, published_sigma() rounded; tested against it)


def published_sigma() -> tuple[float, float]:
    """The residual scale of the published reach-angle regressions, its geometric mean and spread.

    The residual scales are ``CL / t(0.975, N - 2)`` of the 13 rows of Corominas (1996),
    Table 1.

    Returns
    -------
    gmean : float
        Their geometric mean [log10 units].
    sd_ln : float
        The standard deviation of their natural logarithm [-].

    References
    ----------
    .. [1] Corominas, J. (1996), The angle of reach as a mobility index for small and large
       landslides, Canadian Geotechnical Journal 33, 260-271, Table 1.
    """
    from ..empirical import corominas_table

    s = np.array([row.CL / stats.t.ppf(0.975, row.N - 2) for row in corominas_table()])
    return float(np.exp(np.mean(np.log(s)))), float(np.std(np.log(s), ddof=1))


# The volumes [log10 m3] over which the class relations of Corominas (1996) are compared:
# 1e5 to 1e9 m3, the decades spanning the shipped catalogue's 1e5 to 4.5e8 m3.
COROMINAS_LOG10_V = np.linspace(5.0, 9.0, 9)
# The catalogue columns that class a site before it moves (Mitchell et al. 2019): its path's
# confinement and energy dissipation, what it runs over, its source rock.
SITE_COLUMNS = ("Confinement", "E_Dissipation", "Substrate", "Source_Geo")


def corominas_between_class(log10_v: np.ndarray = COROMINAS_LOG10_V) -> float:
    """The spread between the path classes of Corominas (1996), Table 1, beyond their fitting noise.

    Within each landslide type with two path classes or more, the class relations
    ``log10(H/L) = A + B log10 V`` are compared at each volume: their pooled between-class
    variance about the type's mean, less the mean variance of a class's fitted mean
    ``s^2 / N`` (``s = CL / t(0.975, N - 2)``), averaged over the volumes (a method of moments).

    Parameters
    ----------
    log10_v : ndarray, optional
        The volumes compared at [log10 m3].

    Returns
    -------
    float
        The between-class standard deviation of ``log10(H/L)`` [log10 units].

    References
    ----------
    .. [1] Corominas, J. (1996), The angle of reach as a mobility index for small and large
       landslides, Canadian Geotechnical Journal 33, 260-271, Table 1.
    """
    from ..empirical import corominas_table

    types: dict[str, list] = {}
    for row in corominas_table():
        if row.path != "All":
            types.setdefault(row.landslide_type, []).append(row)
    ss, dof, noise = np.zeros(np.size(log10_v)), 0, []
    for rows in types.values():
        if len(rows) < 2:
            continue
        y = np.array([r.A + r.B * np.asarray(log10_v, float) for r in rows])
        ss += np.sum((y - y.mean(axis=0)) ** 2, axis=0)
        dof += len(rows) - 1
        noise += [(r.CL / stats.t.ppf(0.975, r.N - 2)) ** 2 / r.N for r in rows]
    return float(math.sqrt(max(float(np.mean(ss / dof)) - float(np.mean(noise)), 0.0)))


def group_spread(catalogue, column: str) -> tuple[float, int]:
    """The between-group variance of a catalogue's runouts, from its groups held out in turn.

    Each group of ``column`` is held out; ``log10(H/L) = a + b log10 V`` is fitted by least
    squares on the others and the held-out events' mean residual taken. The method of
    moments of a one-way random-effects layout with unequal groups then gives
    ``tau^2 = (MSB - s^2) / n0``: ``MSB`` the between-group mean square of those means,
    ``s`` the residual scale of the fit on all events, ``n0 = (N - sum n_g^2 / N) / (k - 1)``.
    Events without a value in the column are left out.

    Parameters
    ----------
    catalogue : runout.events.Catalogue
        The events, with ``H`` and ``L``.
    column : str
        A column of the catalogue.

    Returns
    -------
    tau2 : float
        The estimate [log10 units^2]; may be negative (no spread beyond the noise).
    groups : int
        The number of groups.

    References
    ----------
    .. [1] Searle, S. R., Casella, G. and McCulloch, C. E. (1992), Variance Components,
       Wiley, section 3.6 (the unbalanced one-way ANOVA estimator).
    """
    ev = [e for e in catalogue.events if e.attr(column) is not None]
    g = np.array([e.attr(column) for e in ev])
    x = np.log10([e.V for e in ev])
    y = np.log10([e.H / e.L for e in ev])
    b, a = np.polyfit(x, y, 1)
    s2 = float(np.sum((y - a - b * x) ** 2) / (y.size - 2))
    classes = catalogue.classes(column)
    means, ns = [], []
    for c in classes:
        te = g == c
        bb, aa = np.polyfit(x[~te], y[~te], 1)
        means.append(float(np.mean(y[te] - aa - bb * x[te])))
        ns.append(int(te.sum()))
    m, n = np.array(means), np.array(ns, float)
    N, k = n.sum(), n.size
    msb = float(np.sum(n * (m - np.sum(n * m) / N) ** 2) / (k - 1))
    n0 = (N - np.sum(n * n) / N) / (k - 1)
    return (msb - s2) / n0, k


def between_site_tau(catalogue=None) -> tuple[float, float, float, float]:
    """The prior of the between-site term ``tau``: its two estimates and the log-normal they make.

    (a) :func:`corominas_between_class`; (b) the shipped catalogue's groups,
    :func:`group_spread` over :data:`SITE_COLUMNS`, their ``tau^2`` averaged (negative
    estimates kept, so that the mean is unbiased). The prior is log-normal with the geometric
    mean of (a) and (b) as median and half their log distance as sd: each estimate lies one
    sd from the median.

    Parameters
    ----------
    catalogue : runout.events.Catalogue, optional
        The catalogue of (b) (default: the built-in ``canada``).

    Returns
    -------
    tau_a, tau_b : float
        The two estimates [log10 units].
    median : float
        The prior's median [log10 units].
    sd_ln : float
        The sd of its natural logarithm [-].
    """
    from ..events import read_catalogue

    cat = read_catalogue("canada") if catalogue is None else catalogue
    tau_a = corominas_between_class()
    t2 = [group_spread(cat, c)[0] for c in SITE_COLUMNS if any(e.attr(c) is not None for e in cat.events)]
    tau_b = math.sqrt(max(float(np.mean(t2)), 0.0))
    return tau_a, tau_b, math.sqrt(tau_a * tau_b), 0.5 * abs(math.log(tau_a / tau_b))


@dataclass(frozen=True)
class ErrorModel:
    """One observation-error model (a row of :data:`ERRORS`).

    Parameters
    ----------
    name : str
        Its name (``--error``).
    shape : tuple of str
        Its shape parameters beyond sigma (fitted unless given), e.g. ``("nu",)``.
    doc : str
        A one-line description.
    """

    name: str
    shape: tuple[str, ...]  # its shape parameters beyond sigma (fitted unless given)
    doc: str

    def logpdf(self, r: np.ndarray, sigma: np.ndarray, nu: np.ndarray | None = None) -> np.ndarray:
        """Log density of residuals with scale ``sigma`` (and, for the Student-t, ``nu``), pointwise.

        Parameters
        ----------
        r : ndarray
            Residuals ``(rows, events)`` [log10].
        sigma : ndarray
            Scale of each row ``(rows,)``, or of each residual ``(rows, events)`` [log10].
        nu : ndarray, optional
            Degrees of freedom of each row ``(rows,)`` [-] (Student-t only).

        Returns
        -------
        ndarray
            ``(rows, events)`` log densities [log of 1/log10 units].
        """
        s = _rows(sigma)
        z = r / s
        if not self.shape:
            return -0.5 * z * z - np.log(s) - 0.5 * math.log(2.0 * math.pi)
        v = np.asarray(nu, float)[:, None]
        return (special.gammaln(0.5 * (v + 1.0)) - special.gammaln(0.5 * v) - 0.5 * np.log(v * math.pi) - np.log(s)
                - 0.5 * (v + 1.0) * np.log1p(z * z / v))

    def draw(self, rng: np.random.Generator, shape: tuple[int, int], sigma: np.ndarray, nu: np.ndarray | None = None) -> np.ndarray:
        """Residuals for the predictive.

        Parameters
        ----------
        rng : numpy.random.Generator
            The random generator.
        shape : tuple of (int, int)
            ``(rows, events)``.
        sigma : ndarray
            Scale of each row ``(rows,)``, or of each residual ``shape`` [log10].
        nu : ndarray, optional
            Degrees of freedom of each row ``(rows,)`` [-] (Student-t only).

        Returns
        -------
        ndarray
            ``shape`` residuals [log10].
        """
        s = _rows(sigma)
        if not self.shape:
            return rng.standard_normal(shape) * s
        return rng.standard_t(np.broadcast_to(np.asarray(nu, float)[:, None], shape)) * s


def _rows(sigma) -> np.ndarray:
    """A scale per row ``(rows,)`` as a column ``(rows, 1)``; a scale per residual as it is."""
    s = np.asarray(sigma, float)
    return s[:, None] if s.ndim == 1 else s


ERRORS = {
    "normal": ErrorModel("normal", (), "Normal(0, sigma) in log10"),
    "student": ErrorModel("student", ("nu",), "sigma x Student-t(nu) in log10; nu given (--nu) or fitted, prior gamma(2, 0.1)"),
}


# The error of an observed final volume (a catalogue's final_volume_m3; entrainment), sd of
# log10 V_final about the model's: 0.1, a factor of 1.26 (95 %: 1.58). A stated judgement:
# a deposit's volume is measured no better than some 25 %, before bulking is accounted for.
# Normal, given (--volume-sigma), one for all events; docs/backanalysis.md.
VOLUME_SIGMA = 0.1


def get(name: str) -> ErrorModel:
    """An error model by name.

    Parameters
    ----------
    name : str
        A key of :data:`ERRORS`.

    Returns
    -------
    ErrorModel
        The model.

    Raises
    ------
    runout.params.ParameterError
        An unknown name (the message lists the choices).
    """
    try:
        return ERRORS[name]
    except KeyError:
        raise ParameterError(f"--error {name!r}: choose one of {', '.join(ERRORS)}") from None
