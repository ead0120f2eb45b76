"""One typed parameter set: every parameter with its unit, default, allowed range and meaning.

Users give angles in degrees; :meth:`Params.si` converts them once and computes the
derived quantities (``V = Omega H``, ``m0 = rho_b V``, ``k``, ``K``, ``lambda``, ...),
which are never entered.  Validation happens before any computation and names the
parameter, the value and the allowed range.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field, make_dataclass
from typing import Any, Callable, Mapping

import numpy as np

from . import physics
from .catalogue import CATALOGUE


class ParameterError(ValueError):
    """An input parameter is unknown, of the wrong type or out of its allowed range."""


class MemberParameterError(ParameterError):
    """Member ``member`` of a set of parameter columns breaks a rule (``detail`` says which).

    Parameters
    ----------
    member : int
        The member's index in the columns [-].
    detail : str
        The scalar rules' message for that member; the error reads ``member N: detail``.
    """

    def __init__(self, member: int, detail: str):
        super().__init__(f"member {member}: {detail}")
        self.member, self.detail = member, detail


def interval_text(lo, hi, lo_open: bool, hi_open: bool) -> str:
    """An interval as printed: ``(0, 89]``, ``[1, 1000]``.

    Parameters
    ----------
    lo, hi : float or str
        The bounds, in the parameter's unit; a number is written by ``format`` ``g``, a
        string as it is.
    lo_open, hi_open : bool
        Whether each bound is excluded (a parenthesis) or included (a bracket).

    Returns
    -------
    str
        The interval's text.
    """
    lo, hi = (v if isinstance(v, str) else f"{v:g}" for v in (lo, hi))
    return f"{'(' if lo_open else '['}{lo}, {hi}{')' if hi_open else ']'}"


@dataclass(frozen=True)
class ParamSpec:
    """The one declaration of a parameter: every table, record and check derives from it.

    Parameters
    ----------
    name, unit : str
        The parameter's name and its unit in user terms (``deg`` for angles).
    default : float or None
        Its value when nothing gives it (``None``: not given, for an optional parameter).
    lo, hi : float or None
        Bounds of the allowed range (``None``: unbounded), in its unit.
    meaning : str
        What it means (one line for the tables).
    lo_open, hi_open : bool
        Whether the bounds are excluded.
    optional : bool
        Whether ``None`` ("not given") is allowed.
    range_note : str or None
        The range as text where it depends on other parameters (checked by the cross rules).
    read_by : tuple of str or None
        The rheologies (:mod:`runout.rheology` names) whose kernel or derived constants read
        it; ``None``: every rheology (the block, the bulk material, water, the run).
    angle : bool
        Given in degrees; the SI record (:func:`to_si`) holds radians.
    none_means : str or None
        The parameter whose value ``None`` stands for in the SI record (``rho_s_zone``: ``rho_b``).
    words : mapping
        Named values: a word and the function of the other (validated) values it stands for,
        e.g. ``d_w = "dry"`` is ``H``.
    fit_bounds : tuple or None
        ``runout calibrate``'s default search interval (user units); ``None``: the allowed range.
    log_scale : bool
        Calibration searches the interval in ``log`` (a scale over decades).
    prior : str or None
        The default prior of a back-analysis (``KIND(a, b)``, :mod:`runout.inference.priors`).
    alternative : str or None
        A parameter that gives the same quantity another way (``Mbar`` and ``xi``, eq. 46):
        giving one unsets the other (:func:`merged`), and both given is an error.
    """

    name: str
    unit: str
    default: float | None
    lo: float | None
    hi: float | None
    meaning: str
    lo_open: bool = False
    hi_open: bool = False
    optional: bool = False  # ``None`` allowed
    range_note: str | None = None  # a range that depends on other parameters
    read_by: tuple[str, ...] | None = None
    angle: bool = False
    none_means: str | None = None
    words: Mapping[str, Callable[[Mapping[str, Any]], float]] = field(default_factory=dict, compare=False)
    fit_bounds: tuple[float, float] | None = None
    log_scale: bool = False
    prior: str | None = None
    alternative: str | None = None

    def range_text(self) -> str:
        """The allowed range as text, e.g. ``(0, 89]``; words and ``none`` appended.

        Returns
        -------
        str
            The range, as the tables and the error messages print it.
        """
        if self.range_note:
            text = self.range_note
        else:
            lo = "-inf" if self.lo is None else format_value(self.lo)
            hi = "inf" if self.hi is None else format_value(self.hi)
            text = interval_text(lo, hi, self.lo_open or self.lo is None, self.hi_open or self.hi is None)
        if self.words:
            text += ", " + ", ".join(f'"{w}"' for w in self.words)
        return text + (" or none" if self.optional else "")

    def reads(self, rheology: str) -> bool:
        """Whether a rheology reads this parameter (:attr:`read_by`).

        Parameters
        ----------
        rheology : str
            A registry name (:data:`runout.rheology.REGISTRY`).

        Returns
        -------
        bool
            Whether its kernel or derived constants read it.
        """
        return self.read_by is None or rheology in self.read_by


def format_value(value: float | None) -> str:
    """A value as ``%g`` text with as many digits as it needs (6 at least) to read back exactly.

    So a printed value can be entered again (``41.613987418926335``, ``1e+06``, ``0.05``).

    Parameters
    ----------
    value : float or None
        The value, in its parameter's user unit.

    Returns
    -------
    str
        The shortest ``%g`` text from 6 digits on that reads back to the same float;
        ``none`` for None.
    """
    if value is None:
        return "none"
    value = float(value)
    for digits in range(6, 18):  # %g at its default precision, more digits only where needed
        text = f"{value:.{digits}g}"
        if float(text) == value or not math.isfinite(value):
            return text
    return repr(value)


GAMMA_W_MIN = 1000.0  # N/m^3: the lightest pore fluid other than none (0)
_TAN_PHI_DEFAULT = 0.32  # Bagnold's inertial regime, tan(phi) = 0.32 (docs/modelling-choices.md)
_GM = ("general",)  # parameters of the G-M's shear zone and grains
_VM = ("voellmy",)

for _spec in [
    # the block (Fig. 1)
    ParamSpec("l", "m", 100.0, 0.0, 1e5, "length of the block along the path", lo_open=True),
    ParamSpec("Omega", "m^2", 750.0, 0.0, 1e10, "basal area of the block", lo_open=True),
    ParamSpec("H", "m", 25.0, 0.0, 1e4, "initial total height of the mass (s_b at rest)", lo_open=True),
    # bulk material and water
    ParamSpec("rho_b", "kg/m^3", 2105.0, 1000.0, 3500.0, "bulk density of the mass (block)"),
    ParamSpec("phi_b", "deg", 18.0, 0.0, 89.0, "basal (dynamic) friction angle", lo_open=True, angle=True, fit_bounds=(5.0, 40.0),
         prior="uniform(2, 40)"),
    ParamSpec("d_w", "m", 0.0, None, None, 'depth of the water table below the top: 0 or "saturated", H or "dry", <0 excess pressure (eq. 40)',
         range_note="[d_w,min, H], d_w,min = H (1 - rho_b g / gamma_w) (eq. 41)",
         words={"dry": lambda v: v["H"], "saturated": lambda v: 0.0}),
    ParamSpec("gamma_w", "N/m^3", 10000.0, 0.0, 15000.0, "unit weight of the pore fluid: 0 (none), else at least 1000 (a tenth of water's; lighter fluids are gases, use 0)", range_note="0 or [1000, 15000]"),
    # grains and shear zone
    ParamSpec("e", "-", 0.3, 0.0, 1.0, "restitution coefficient of the grains", read_by=_GM, fit_bounds=(0.0, 0.99), prior="uniform(0.05, 0.95)"),
    ParamSpec("beta", "-", 1.75, 0.0, 2.0, "coefficient of eq. 37, k = (1 - e^2) beta^2 / 4 must stay below 1", read_by=_GM, fit_bounds=(0.1, 1.99)),
    ParamSpec("d_p", "m", 0.05, 0.0, 10.0, "characteristic grain diameter; below H", lo_open=True, range_note="(0, min(10, H))", read_by=_GM,
         fit_bounds=(0.005, 0.5), log_scale=True, prior="loguniform(0.005, 1)"),
    ParamSpec("rho_s", "kg/m^3", 2650.0, 1000.0, 6000.0, "density of the grains (solid phase)", read_by=_GM),
    ParamSpec("nu_s", "-", 0.67, 0.0, 1.0, "solid fraction of the shear zone; below nu_max", lo_open=True, hi_open=True, range_note="(0, nu_max)", read_by=_GM),
    ParamSpec("nu_max", "-", 0.74, 0.0, 1.0, "maximum solid fraction (close packing)", lo_open=True, hi_open=True, read_by=_GM),
    ParamSpec("a_i", "-", 0.042, 0.0, 1.0, "Bagnold coefficient of dispersive pressure (Bagnold 1954; Takahashi 1981)", lo_open=True, read_by=_GM,
         prior="loguniform(0.005, 0.5)"),
    ParamSpec("phi", "deg", math.degrees(math.atan(_TAN_PHI_DEFAULT)), 0.0, 89.0, "internal dynamic friction angle of the grains (eq. 1)", lo_open=True,
         read_by=_GM, angle=True),
    ParamSpec("eta", "s/m", 0.02, 0.005, 0.5, "steepness of the splitting function r(v), eq. 6 (paper range)", read_by=_GM, fit_bounds=(0.005, 0.5),
         prior="uniform(0.005, 0.5)"),
    ParamSpec("v_crit", "m/s", 20.0, 0.0, 200.0, "speed at which collisions take over, eq. 6", read_by=_GM, fit_bounds=(0.0, 100.0), prior="uniform(1, 100)"),
    ParamSpec("omega", "-", 1.0, 0.0, 10.0, "Zhang-Foda coefficient, eq. 38", lo_open=True, read_by=_GM),
    ParamSpec("rho_s_zone", "kg/m^3", None, 1000.0, 3500.0, "bulk density of the shear zone; none = rho_b (no dilation); at most rho_b, at least 1000 (nu rho_s with rock grains at a strongly dilated nu = 0.4)",
         optional=True, range_note="[1000, rho_b]", read_by=_GM, none_means="rho_b"),
    ParamSpec("y_ref", "m", 1.0, 0.0, 1000.0, "depth over which the speed v is sheared in eq. 1 (du/dy = v / y_ref); at least one grain, d_p", lo_open=True,
         range_note="[d_p, 1000]", read_by=_GM, prior="loguniform(0.05, 50)"),
    ParamSpec("shear_grains", "-", 0.0, 0.0, 100.0, "least shear-zone thickness in the collision law, in grain diameters: eq. 38 uses max(s_s, shear_grains d_p); 0 = the paper's form (collisional resistance finite at rest)",
         read_by=_GM, prior="uniform(0, 20)"),
    # Coulomb / Voellmy
    ParamSpec("Mbar", "kg/m", None, 0.0, 1e16, "Voellmy coefficient of eq. 45; none: from xi if given, else from a G-M run by eq. 47", optional=True, read_by=_VM,
         fit_bounds=(1e2, 1e9), log_scale=True, prior="loguniform(1e3, 1e9)", alternative="xi"),
    ParamSpec("xi", "m/s^2", None, 0.0, 1e6, "Voellmy turbulence coefficient; gives Mbar = rho_b g Omega / xi (eq. 46)", lo_open=True, optional=True, read_by=_VM,
         fit_bounds=(10.0, 1e4), log_scale=True, prior="loguniform(50, 5000)", alternative="Mbar"),
    # entrainment (runout.entrainment, docs/entrainment.md)
    ParamSpec("E_s", "1/m", None, 0.0, 1.0, "entrainment rate of the [[entrainment]] zones that give neither E_s nor final_volume "
         "(dV/ds = E_s V, McDougall and Hungr 2005); none: every zone gives its own", optional=True, fit_bounds=(0.0, 0.01),
         # the back-analysis prior: E_s = ln(V_f / V_0) / S for growths V_f / V_0 of 1.1 to 10 over zones of
         # S = 10 km to 100 m spans ln(1.1) / 1e4 = 1e-5 to ln(10) / 100 = 0.023 1/m; uniform in log over that (a judgement)
         prior="loguniform(1e-5, 0.02)"),
    # deposition (runout.entrainment, docs/entrainment.md): the transport-length law of Carretier et al. (2016), the
    # L metric of Campforts et al. (2020) and Keck et al. (2024)
    ParamSpec("D_s", "1/m", 0.0, 0.0, 1.0, "deposition rate on level ground: dV/ds = -D_s (1 - (S/S_c)^2) V where the path's slope "
         "S = tan(slope) is below S_c = tan(theta_dep), -D_s V on level and adverse ground (Carretier et al. 2016; Keck et al. 2024); "
         "0: no deposition", fit_bounds=(0.0, 0.05),
         # the back-analysis prior: 1 / D_s is the transport length on level ground; 20 m to 10 km (a judgement)
         prior="loguniform(1e-4, 0.05)"),
    ParamSpec("theta_dep", "deg", 10.0, 0.0, 60.0, "critical slope angle of deposition: the mass deposits where the path is less steep "
         "(Keck et al. 2024's critical slope; debris flows deposit below about 10 deg, Hungr et al. 1984)", lo_open=True, angle=True,
         fit_bounds=(1.0, 30.0), prior="uniform(1, 30)"),
    # physical constant and run control
    ParamSpec("g", "m/s^2", physics.G_STANDARD, 0.1, 30.0, "gravitational acceleration (at least 0.1: Ceres has 0.28)"),
    ParamSpec("v0", "m/s", 0.0, 0.0, 500.0, "initial speed of the centroid, down-path"),
    ParamSpec("v_eps", "m/s", 1e-3, 0.0, 1.0, "start and rest speed used only with a dilated shear zone (rho_s_zone < rho_b), where the inertia is singular at v = 0",
         lo_open=True, read_by=_GM),
    ParamSpec("t_max", "s", 3600.0, 0.0, 1e6, "longest simulated time; a run that reaches it ends unstopped with a message", lo_open=True),
]:
    CATALOGUE.add_parameter(_spec)

# The path of the paper's two planes (Fig. 1): not material parameters, the parameters of
# one kind of path (runout.paths.planes); a case file gives them in its [path] table.
for _spec in [
    ParamSpec("theta", "deg", 30.0, 0.0, 90.0, "path (two planes): slope angle of the runout slope (slope 1)", lo_open=True, hi_open=True, angle=True),
    ParamSpec("alpha", "deg", 0.0, -90.0, 90.0, "path (two planes): slope angle of slope 2: >0 rises (run-up), <0 descends; must exceed -theta", lo_open=True,
         hi_open=True, range_note="(-theta, 90)", angle=True),
    ParamSpec("L", "m", 1000.0, 0.0, 1e6, "path (two planes): distance along slope 1 from the initial centroid to the toe; at least l/2", lo_open=True,
         range_note="[l/2, 1e6]"),
]:
    CATALOGUE.add_parameter(_spec, path=True)

# The catalogue's read-only tables (runout.catalogue), with the plugins' parameters once loaded:
PARAMETERS: Mapping[str, ParamSpec] = CATALOGUE.parameters  # the material, block and run parameters
PLANES_PARAMETERS: Mapping[str, ParamSpec] = CATALOGUE.path_parameters  # the two-plane path's
ALL_PARAMETERS: Mapping[str, ParamSpec] = CATALOGUE.all_parameters  # every name a two-plane case takes, for tables and --set


@dataclass(frozen=True)
class Derived:
    """A quantity computed from the parameters, never entered.

    Parameters
    ----------
    name : str
        Its field name in the :data:`SI` record.
    unit : str
        Its SI unit, as text (``"kg"``, ``"-"``).
    meaning : str
        What it is, with the paper's equation where it comes from one.
    fn : callable
        ``fn(v)`` of the mapping ``v`` of SI values (angles in radians) and the derived
        quantities before it; floats or arrays over members.
    shown : str or None, optional
        Its name in ``runout params``' derived list (None: not shown).
    """

    name: str
    unit: str
    meaning: str
    fn: Callable[[Mapping[str, Any]], Any]
    shown: str | None = None


# in the order they are computed (each may read those before it)
DERIVED: tuple[Derived, ...] = (
    Derived("V", "m^3", "volume, Omega H", lambda v: v["Omega"] * v["H"], "V"),
    Derived("m0", "kg", "mass, rho_b V (eq. 3)", lambda v: v["rho_b"] * v["V"], "m0"),
    Derived("k", "-", "k = (1 - e^2) beta^2 / 4 (eq. 37)", lambda v: physics.restitution_k(v["e"], v["beta"]), "k"),
    Derived("K", "kg", "granular-temperature inertia K = k / (1 - k) m0 (eq. 36, corrected)", lambda v: physics.granular_temperature_K(v["k"], v["m0"]), "K"),
    Derived("lam", "-", "linear concentration (Bagnold 1954)", lambda v: physics.linear_concentration(v["nu_s"], v["nu_max"]), "lambda"),
    Derived("C_coll", "kg m", "collision coefficient, M = C / s_s^2 (eq. 38)",
            lambda v: physics.collision_coefficient(v["e"], v["rho_s"], v["nu_s"], v["d_p"], v["omega"], v["Omega"])),
    Derived("tan_phi_b", "-", "tan(phi_b)", lambda v: np.tan(v["phi_b"])),
    Derived("d_w_min", "m", "least water-table depth, zero effective stress (eq. 41)",
            lambda v: physics.d_w_min(v["H"], v["rho_b"], v["g"], v["gamma_w"]), "d_w_min"),
    Derived("dilated", "-", "whether any member's shear zone is dilated (rho_s_zone < rho_b)",
            lambda v: bool(np.any(np.asarray(v["rho_s_zone"]) < np.asarray(v["rho_b"])))),
)

# Limit switches of the SI record (not user parameters): they show that C-M and V-M are
# special cases of the G-M.  split=False sets r = 0 in the load split (eqs. 4, 8, 42); a
# fixed s_s_frozen [m] replaces the dynamic shear zone in the collisional term (eq. 38).
SWITCHES = {"split": True, "s_s_frozen": None}

SI: type = None  # type: ignore[assignment]  # made by _make_si from the declarations


def _make_si() -> type:
    """The SI record: one field per material parameter, per derived quantity and per switch."""
    names = [*PARAMETERS, *(d.name for d in DERIVED)]
    fields_ = [(n, Any) for n in names] + [(n, Any, field(default=v)) for n, v in SWITCHES.items()]
    cls = make_dataclass("SI", fields_, frozen=True)
    cls.__doc__ = ("Material, block and run parameters in SI units (angles in rad) with the derived quantities "
                   "(:data:`DERIVED`) and the limit switches (:data:`SWITCHES`); made from :data:`PARAMETERS`.")
    cls.__module__ = __name__
    return cls


def declare(spec: ParamSpec) -> ParamSpec:
    """Add a material parameter (a rheology's own, e.g. from a plugin) to the catalogue.

    Every table of :mod:`runout.catalogue`, record, check and the kernels' constant vector
    (its index is ``runout.rheology.constant_index(spec.name)``) then have it.

    Parameters
    ----------
    spec : ParamSpec
        Its declaration.

    Returns
    -------
    ParamSpec
        ``spec``.

    Raises
    ------
    ValueError
        If the name is taken (by a parameter, a derived quantity, a switch or a run constant).
    """
    global SI
    if spec.name in {d.name for d in DERIVED} or spec.name in SWITCHES:
        raise ValueError(f"parameter {spec.name!r} declared twice")
    CATALOGUE.add_parameter(spec)
    SI = _make_si()
    return spec


def undeclare(name: str) -> None:
    """Remove a parameter added by :func:`declare` (tests); it must be the last one declared.

    Parameters
    ----------
    name : str
        The parameter's name.
    """
    global SI
    CATALOGUE.remove_parameter(name)
    SI = _make_si()


SI = _make_si()


def merged(base: Mapping[str, Any], changes: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` values overridden by ``changes``, a changed parameter unsetting its alternative.

    A changed parameter with an :attr:`ParamSpec.alternative` that ``changes`` does not give
    unsets it (``xi`` given to a case with ``Mbar`` replaces ``Mbar``).

    Parameters
    ----------
    base : Mapping of str to object
        The values before (user units).
    changes : Mapping of str to object
        The values that replace them (user units; None or ``"none"`` unsets nothing else).

    Returns
    -------
    dict of str to object
        The merged values, not yet validated.
    """
    out = {**base, **changes}
    for name, value in changes.items():
        spec = ALL_PARAMETERS.get(name)
        if spec is not None and spec.alternative and spec.alternative not in changes and value is not None \
                and not (isinstance(value, str) and value.strip().lower() in ("none", "")):
            out[spec.alternative] = None
    return out


def _word(spec: ParamSpec, value: Any) -> str | None:
    """The word of ``spec.words`` that ``value`` is (case and blanks aside), or None."""
    if isinstance(value, str) and spec.words:
        w = value.strip().lower()
        return w if w in spec.words else None
    return None


def _check_value(name: str, value: Any, spec: ParamSpec | None = None) -> float | None:
    """``value`` of parameter ``name`` (declared by ``spec``, by default its declaration) as a
    float in its allowed range (``None`` if optional and not given); a word of
    :attr:`ParamSpec.words` must be resolved before."""
    spec = ALL_PARAMETERS[name] if spec is None else spec
    if value is None or (isinstance(value, str) and value.strip().lower() in ("none", "")):
        if spec.optional:
            return None
        raise ParameterError(f"parameter {name!r} needs a number in {spec.unit}, allowed range {spec.range_text()}; got none")
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        if isinstance(value, str):
            try:
                value = float(value)
            except ValueError:
                raise ParameterError(
                    f"parameter {name!r} must be a number in {spec.unit} (allowed range {spec.range_text()}); got {value!r}"
                ) from None
        else:
            raise ParameterError(
                f"parameter {name!r} must be a number in {spec.unit} (allowed range {spec.range_text()}); got {type(value).__name__} {value!r}"
            )
    try:
        value = float(value)  # NumPy scalars (float32, int64, ...) too
    except OverflowError:
        raise ParameterError(f"parameter {name!r} = {value!r:.40} is too large for a float; allowed range {spec.range_text()} {spec.unit}") from None
    if not math.isfinite(value):
        raise ParameterError(f"parameter {name!r} = {value} is not finite; allowed range {spec.range_text()} {spec.unit}")
    bad_lo = spec.lo is not None and (value <= spec.lo if spec.lo_open else value < spec.lo)
    bad_hi = spec.hi is not None and (value >= spec.hi if spec.hi_open else value > spec.hi)
    if bad_lo or bad_hi:
        raise ParameterError(f"parameter {name!r} = {format_value(value)} {spec.unit} is outside the allowed range {spec.range_text()}")
    return value


def _checked(values: Mapping[str, Any]) -> dict[str, float | None]:
    """Every material parameter checked against its own range: the plain values first, then
    the words (``d_w = "dry"``), which read the checked plain values."""
    specs = PARAMETERS.items()  # one look-up of the catalogue's table
    raw = {name: values.get(name, spec.default) for name, spec in specs}
    words = {name: w for name, spec in specs if (w := _word(spec, raw[name])) is not None}
    out = {name: _check_value(name, raw[name], spec) for name, spec in specs if name not in words}
    for name, w in words.items():
        out[name] = _check_value(name, PARAMETERS[name].words[w](out))
    return {name: out[name] for name, _ in specs}


def _known(name: str) -> None:
    if name in PLANES_PARAMETERS:
        raise ParameterError(f"parameter {name!r} belongs to the two-plane path, not to the material table: give it in the case's [path] table, with --set, or to runout.simulate")
    if name not in PARAMETERS:
        raise ParameterError(f"unknown parameter {name!r}; known parameters: {', '.join(ALL_PARAMETERS)}")


@dataclass(frozen=True)
class Params:
    """A validated set of material, block and run parameters in user units (degrees for angles, SI otherwise).

    The path is not part of it (see :mod:`runout.geometry` and :class:`runout.scenario.Scenario`).

    Build it with :meth:`from_mapping` (or :func:`runout.cases.get_case`); every field is
    listed in :data:`PARAMETERS` with its unit, default and allowed range.

    Parameters
    ----------
    values : Mapping of str to float or None, optional
        Every parameter of :data:`PARAMETERS` by name, in its user unit (default: the
        defaults); validated on construction (each range, then the cross rules).
    """

    values: Mapping[str, float | None] = field(default_factory=lambda: {n: s.default for n, s in PARAMETERS.items()})

    def __post_init__(self):
        known = PARAMETERS.keys()
        for name in self.values:
            if name not in known:
                _known(name)  # the message
        checked = _checked(self.values)
        check_rules(checked)
        object.__setattr__(self, "values", checked)

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any] | None = None, base: "Params | None" = None) -> "Params":
        """Defaults (or ``base``) overridden by ``mapping`` (:func:`merged`); unknown names are errors.

        Parameters
        ----------
        mapping : Mapping of str to object, optional
            Parameter values by name, in user units (words such as ``d_w = "dry"`` allowed).
        base : Params, optional
            The values overridden (default: the defaults).

        Returns
        -------
        Params
            The validated parameters.
        """
        known = PARAMETERS.keys()
        for name in mapping or {}:
            if name not in known:
                _known(name)  # the message
        return cls(merged((base or cls()).values, mapping or {}))

    def replace(self, **changes: Any) -> "Params":
        """These parameters with some changed (:meth:`from_mapping` with ``base=self``).

        Parameters
        ----------
        **changes
            Parameter values by name, in user units.

        Returns
        -------
        Params
            The validated parameters.
        """
        return Params.from_mapping(changes, base=self)

    def __getattr__(self, name: str):
        values = object.__getattribute__(self, "values")
        if name in values:
            return values[name]
        raise AttributeError(name)

    def as_dict(self) -> dict[str, float | None]:
        """The values as a plain dict.

        Returns
        -------
        dict of str to float or None
            Every parameter's value in its user unit (degrees for angles).
        """
        return dict(self.values)

    def si(self) -> SI:
        """SI values (angles converted once, here) and derived quantities.

        Returns
        -------
        SI
            The SI record (:func:`to_si`).
        """
        return to_si(self.values)

    def derived(self) -> dict[str, float]:
        """Derived quantities shown to users, in SI units.

        Returns
        -------
        dict of str to float
            Each :class:`Derived` with a ``shown`` name, by that name, in its SI unit
            (``V`` [m^3], ``m0`` [kg], ``k`` [-], ``K`` [kg], ``lambda`` [-], ``d_w_min`` [m]).
        """
        s = self.si()
        return {d.shown: getattr(s, d.name) for d in DERIVED if d.shown}


def to_si(values: Mapping[str, Any]) -> "SI":
    """The SI record (:data:`SI`) from validated user values.

    The values may be floats (one parameter set) or arrays over members (the batch
    solver).  Angles (:attr:`ParamSpec.angle`) are converted to radians here only; ``None`` (or
    NaN in a column) of a parameter with :attr:`ParamSpec.none_means` takes that parameter's
    value; then the :data:`DERIVED` quantities are computed in order.

    Parameters
    ----------
    values : Mapping of str to float or array_like
        Validated user values (degrees for angles); a parameter missing takes its default.

    Returns
    -------
    SI
        The SI record (angles in radians) with the derived quantities.
    """
    v = {name: values.get(name, spec.default) for name, spec in PARAMETERS.items()}
    for name, spec in PARAMETERS.items():
        if spec.angle:
            v[name] = np.radians(v[name])
    for name, spec in PARAMETERS.items():
        if spec.none_means is not None:
            x = v[name]
            if x is None:
                v[name] = v[spec.none_means]
            elif np.ndim(x):
                v[name] = np.where(np.isnan(x), v[spec.none_means], x)
    for d in DERIVED:
        v[d.name] = d.fn(v)
    return SI(**v)


@dataclass(frozen=True)
class CrossRule:
    """A rule that involves more than one parameter, declared once (:func:`declare_rule`).

    :func:`check_rules` runs it on one member's values and :func:`validate_columns` on
    columns of many.

    Parameters
    ----------
    reads : tuple of str
        The values it reads; it applies wherever all of them are given (a rule of the
        two-plane path's parameters only where the path is two planes).
    broken : callable
        ``broken(v) -> bool or bool array``: where the rule is broken, on floats or on arrays
        over members (user units; ``NaN`` for "none", which every rule accepts: a comparison
        with ``NaN`` is false).
    message : callable
        ``message(v) -> str``: the one-line error for one member that breaks it (its values:
        floats, ``None`` for "none"), naming the parameter, its value and the allowed range.
    """

    reads: tuple[str, ...]
    broken: Callable[[Mapping[str, Any]], Any]
    message: Callable[[Mapping[str, Any]], str]


def declare_rule(rule: CrossRule) -> CrossRule:
    """Add a cross rule to the catalogue (checked after the built-in ones, in order).

    Parameters
    ----------
    rule : CrossRule
        The rule.

    Returns
    -------
    CrossRule
        ``rule``.
    """
    CATALOGUE.add_cross_rule(rule)
    return rule


def _d_w_message(v) -> str:
    dmin = physics.d_w_min(v["H"], v["rho_b"], v["g"], v["gamma_w"])
    return (f"parameter 'd_w' = {format_value(v['d_w'])} m is outside the allowed range [d_w,min, H] = [{format_value(dmin)}, {format_value(v['H'])}] m "
            '(or "dry", d_w = H, or "saturated", d_w = 0) '
            f"(eq. 41: d_w,min = H (1 - rho_b g / gamma_w) with rho_b = {format_value(v['rho_b'])} kg/m^3, g = {format_value(v['g'])} m/s^2, "
            f"gamma_w = {format_value(v['gamma_w'])} N/m^3)")


for _rule in (
    CrossRule(("d_p", "H"), lambda v: v["d_p"] >= v["H"],
              lambda v: f"parameter 'd_p' = {v['d_p']:g} m is outside the allowed range (0, H) = (0, {v['H']:g}) m"),
    CrossRule(("nu_s", "nu_max"), lambda v: v["nu_s"] >= v["nu_max"],
              lambda v: f"parameter 'nu_s' = {v['nu_s']:g} is outside the allowed range (0, nu_max) = (0, {v['nu_max']:g})"),
    CrossRule(("e", "beta"), lambda v: physics.restitution_k(v["e"], v["beta"]) >= 1.0,  # eq. 36-37
              lambda v: f"parameters 'e' = {v['e']:g} and 'beta' = {v['beta']:g} give k = (1 - e^2) beta^2 / 4 = "
                        f"{physics.restitution_k(v['e'], v['beta']):g}; k must be below 1 (eq. 36-37)"),
    CrossRule(("d_w", "H", "rho_b", "g", "gamma_w"),  # eq. 41
              lambda v: (v["d_w"] < physics.d_w_min(v["H"], v["rho_b"], v["g"], v["gamma_w"])) | (v["d_w"] > v["H"]), _d_w_message),
    CrossRule(("rho_s_zone", "rho_b"), lambda v: v["rho_s_zone"] > v["rho_b"],  # none (NaN) compares False
              lambda v: f"parameter 'rho_s_zone' = {v['rho_s_zone']:g} kg/m^3 is outside the allowed range [{PARAMETERS['rho_s_zone'].lo:g}, rho_b] = "
                        f"[{PARAMETERS['rho_s_zone'].lo:g}, {v['rho_b']:g}] kg/m^3"),
    CrossRule(("gamma_w",), lambda v: (v["gamma_w"] > 0.0) & (v["gamma_w"] < GAMMA_W_MIN),
              lambda v: f"parameter 'gamma_w' = {v['gamma_w']:g} N/m^3 is outside the allowed range 0 or [{GAMMA_W_MIN:g}, 15000] N/m^3 "
                        "(a pore fluid lighter than a tenth of water is a gas: give 0)"),
    CrossRule(("y_ref", "d_p"), lambda v: v["y_ref"] < v["d_p"],
              lambda v: f"parameter 'y_ref' = {v['y_ref']:g} m is outside the allowed range [d_p, 1000] = [{v['d_p']:g}, 1000] m: "
                        "the velocity gradient of eq. 1 spans at least one grain"),
    CrossRule(("Mbar", "xi"), lambda v: (v["Mbar"] == v["Mbar"]) & (v["xi"] == v["xi"]),  # both given (not NaN); eq. 46: one or the other
              lambda v: "parameters 'Mbar' and 'xi' both given: give one of them (Mbar = rho_b g Omega / xi, eq. 46)"),
    # the two-plane path (the block starts on slope 1, slope 2 descends more gently)
    CrossRule(("alpha", "theta"), lambda v: v["alpha"] <= -v["theta"],
              lambda v: f"parameter 'alpha' = {v['alpha']:g} deg is outside the allowed range (-theta, 90) = ({-v['theta']:g}, 90) deg: "
                        "slope 2 must descend more gently than slope 1"),
    CrossRule(("L", "l"), lambda v: v["L"] < 0.5 * v["l"],
              lambda v: f"parameter 'L' = {v['L']:g} m is outside the allowed range [l/2, 1e6] = [{0.5 * v['l']:g}, 1e6] m: "
                        "the block must start on slope 1"),
):
    declare_rule(_rule)


def check_rules(values: Mapping[str, Any]) -> None:
    """Check one member's values against every cross rule that applies, in declaration order.

    A rule applies where all the values it reads are given.

    Parameters
    ----------
    values : mapping
        Validated user values (floats; ``None`` for "none").

    Raises
    ------
    ParameterError
        At the first rule broken, with its message.
    """
    numeric = None
    for rule in CATALOGUE.cross_rules:
        if all(n in values for n in rule.reads):
            numeric = numeric or {k: (math.nan if x is None else x) for k, x in values.items()}  # NaN: none
            if rule.broken(numeric):
                raise ParameterError(rule.message(values))


def check_planes(values: Mapping[str, Any], l: float) -> dict[str, float]:
    """The parameters of a two-plane path, validated.

    Parameters
    ----------
    values : mapping
        ``theta, alpha`` [deg] and ``L`` [m] (user units); missing ones take their defaults.
    l : float
        The block length [m] (the block must start on slope 1).

    Returns
    -------
    dict
        The validated values.

    Raises
    ------
    ParameterError
        For an unknown name, a value out of its range or a broken cross rule.
    """
    for name in values:
        if name not in PLANES_PARAMETERS:
            raise ParameterError(f"unknown parameter {name!r} of a two-plane path; known: {', '.join(PLANES_PARAMETERS)}")
    v = {name: _check_value(name, values.get(name, spec.default)) for name, spec in PLANES_PARAMETERS.items()}
    check_rules({**v, "l": l})
    return v


def check_member(values: Mapping[str, Any]) -> tuple["Params", dict[str, float] | None]:
    """A flat parameter set validated: the :class:`Params` and the two planes' values.

    Parameters
    ----------
    values : Mapping of str to object
        Materials, and ``theta, alpha`` [deg] and ``L`` [m] of a two-plane path if any is
        given, in user units.

    Returns
    -------
    tuple of (Params, dict or None)
        The validated parameters, and the planes' values (:func:`check_planes`) or None
        when none is given.
    """
    mat = {k: v for k, v in values.items() if k not in PLANES_PARAMETERS}
    params = Params(mat)
    given = {k: v for k, v in values.items() if k in PLANES_PARAMETERS}
    return params, (check_planes(given, params.l) if given else None)


def validate_columns(values: Mapping[str, Any], planes: bool | None = None) -> dict[str, np.ndarray]:
    """Many parameter sets at once, validated as columns.

    With ``planes`` (by default: when any of ``theta, alpha, L`` is given) the members run
    on two planes of their own and those columns are validated and returned too.  The rules
    are those of :func:`check_member` (each parameter's range from :data:`PARAMETERS`, then the
    cross-checks), applied to whole arrays.  The first member that breaks one is reported
    with the scalar rules' own message, prefixed by its index.

    Parameters
    ----------
    values : Mapping of str to array_like
        User-unit values as columns (arrays over members, or scalars shared by all);
        defaults for what is missing.
    planes : bool, optional
        Whether the members run on two planes of their own (``theta, alpha, L`` columns);
        by default when any of them is given.

    Returns
    -------
    dict of str to numpy.ndarray
        One float array per parameter, in user units (``NaN`` = none for the optional ones).

    Raises
    ------
    ParameterError
        An unknown parameter (or a planes parameter without ``planes``), columns of more
        than one dimension or of different lengths, a missing value of a required
        parameter, or a value that is not a number.
    MemberParameterError
        A member out of a range or breaking a cross rule, with its index.
    RuntimeError
        The column checks and the scalar rules disagree on a member (an internal error).
    """
    if planes is None:
        planes = any(name in PLANES_PARAMETERS for name in values)
    specs = ALL_PARAMETERS if planes else PARAMETERS
    for name in values:
        if name not in specs:
            if name in PLANES_PARAMETERS:
                raise ParameterError(f"parameter {name!r} belongs to a two-plane path; these members run on a given path")
            raise ParameterError(f"unknown parameter {name!r}; known parameters: {', '.join(specs)}")
    lengths = {name: np.shape(v)[0] for name, v in values.items() if np.ndim(v) == 1}
    if any(np.ndim(v) > 1 for v in values.values()):
        raise ParameterError("parameter columns must be scalars or one-dimensional arrays")
    if len(set(lengths.values())) > 1:
        raise ParameterError(f"parameter columns differ in length: {lengths}")
    n = next(iter(lengths.values())) if lengths else 1
    cols: dict[str, np.ndarray] = {}
    words = {name: w for name, spec in specs.items() if (w := _word(spec, values.get(name))) is not None}
    for name, spec in specs.items():
        if name in words:
            continue
        raw = values.get(name, spec.default)
        if raw is None or (np.ndim(raw) == 1 and np.asarray(raw).dtype == object and any(r is None for r in raw)):
            if not spec.optional:
                raise ParameterError(f"parameter {name!r} needs a number in {spec.unit}, allowed range {spec.range_text()}; got none")
            raw = np.nan if raw is None else [np.nan if r is None else r for r in raw]
        try:
            col = np.asarray(raw, dtype=float)
        except (TypeError, ValueError):
            raise ParameterError(f"parameter {name!r} must be a number in {spec.unit} (allowed range {spec.range_text()})") from None
        cols[name] = np.array(np.broadcast_to(col, (n,)))
    for name, w in words.items():  # a word shared by all members, e.g. d_w = "dry": each member's own H
        cols[name] = np.array(np.broadcast_to(np.asarray(specs[name].words[w](cols), dtype=float), (n,)))
    cols = {name: cols[name] for name in specs}
    bad = np.zeros(n, dtype=bool)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        for name, spec in specs.items():
            a = cols[name]
            given = ~np.isnan(a) if spec.optional else np.ones(n, dtype=bool)
            bad |= given & ~np.isfinite(a)
            if spec.lo is not None:
                bad |= given & ((a <= spec.lo) if spec.lo_open else (a < spec.lo))
            if spec.hi is not None:
                bad |= given & ((a >= spec.hi) if spec.hi_open else (a > spec.hi))
        for rule in CATALOGUE.cross_rules:  # the same rules as one member's (check_rules), on whole columns
            if all(n in cols for n in rule.reads):
                bad |= np.asarray(rule.broken(cols), dtype=bool)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        member = {name: (None if np.isnan(a[i]) and specs[name].optional else float(a[i])) for name, a in cols.items()}
        try:
            check_member(member)
        except ParameterError as exc:
            raise MemberParameterError(i, str(exc)) from None
        raise RuntimeError(f"internal error: member {i} fails the column checks but passes the scalar rules: {member}")
    return cols


def member_values(cols: Mapping[str, np.ndarray], i: int) -> dict[str, float | None]:
    """Member ``i`` of validated columns as a flat mapping of user values (``NaN`` -> none).

    Parameters
    ----------
    cols : Mapping of str to numpy.ndarray
        Columns from :func:`validate_columns` (user units).
    i : int
        The member's index [-].

    Returns
    -------
    dict of str to float or None
        Its values; an optional parameter's NaN is None.
    """
    return {name: (None if ALL_PARAMETERS[name].optional and np.isnan(a[i]) else float(a[i])) for name, a in cols.items()}


def member_params(cols: Mapping[str, np.ndarray], i: int) -> "Params":
    """The materials of member ``i`` of validated columns as a :class:`Params`.

    Parameters
    ----------
    cols : Mapping of str to numpy.ndarray
        Columns from :func:`validate_columns` (user units).
    i : int
        The member's index [-].

    Returns
    -------
    Params
        Its parameters of :data:`PARAMETERS` (the planes' columns left out).
    """
    return Params({k: v for k, v in member_values(cols, i).items() if k in PARAMETERS})


def params_markdown() -> str:
    """The parameter table of every name a two-plane case takes, as Markdown (docs/parameters.md is this, tested).

    Returns
    -------
    str
        A Markdown table (name, unit, default, allowed range, meaning), ending in a newline.
    """
    lines = ["| name | unit | default | allowed range | meaning |", "|---|---|---|---|---|"]
    for r in params_table({n: s.default for n, s in ALL_PARAMETERS.items()}):
        lines.append(f"| `{r['name']}` | {r['unit']} | {r['default']} | {r['range']} | {r['meaning']} |")
    return "\n".join(lines) + "\n"


def params_table(values: Mapping[str, Any] | None = None) -> list[dict[str, str]]:
    """Rows of the parameter table (name, unit, value, range, meaning) for flat user values.

    Parameters
    ----------
    values : Mapping of str to object, optional
        Materials, and the planes parameters when the path is two planes, in user units
        (default: the defaults of :class:`Params`); names not in it are left out.

    Returns
    -------
    list of dict of str to str
        One row per parameter, in the catalogue's order: ``name``, ``unit``, ``value``,
        ``default`` (:func:`format_value`), ``range`` and ``meaning``.
    """
    values = values if values is not None else Params().values
    rows = []
    for name, spec in ALL_PARAMETERS.items():
        if name not in values:
            continue
        value = values[name]
        rows.append(
            {
                "name": name,
                "unit": spec.unit,
                "value": format_value(value),
                "default": format_value(spec.default),
                "range": spec.range_text(),
                "meaning": spec.meaning,
            }
        )
    return rows


__all__ = ["Params", "ParameterError", "ParamSpec", "PARAMETERS", "PLANES_PARAMETERS", "ALL_PARAMETERS", "DERIVED", "SI", "declare", "format_value", "params_table",
           "validate_columns", "member_params", "member_values", "check_member", "check_planes", "MemberParameterError",
           "CrossRule", "declare_rule", "check_rules", "undeclare"]
