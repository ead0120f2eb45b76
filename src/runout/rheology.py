"""The rheologies: one registry that every solver obeys.

A :class:`Rheology` is one entry with

* ``params``: the parameters of :data:`runout.params.PARAMETERS` its kernel reads;
* ``kernel``: its force kernel, a :func:`runout._jit.jitable` function
  ``kernel(u, zbar, dzdx, cbar, dcbar, kbar, c)`` of the speed along the motion ``u`` [m/s],
  the block averages of the path (:func:`runout.geometry.block_average`) and the member's
  constant vector ``c`` (layout :data:`CONSTANTS`, built by :func:`pack`).  It returns
  :data:`TERMS`: inertia [kg], driving force, friction and collisional (Voellmy:
  turbulent) resistance [N], potential and granular-temperature energies [J], block and
  shear-zone thicknesses [m], load split ``r`` [-], whether ``b`` is at its bound and
  whether the centripetal load has lifted the mass off the ground (1.0 or 0.0).  The
  single-run engine calls it on NumPy arrays (:func:`evaluate`); the compiled batch
  stepper (:mod:`runout.stepper`) calls the same function on scalars;
* ``derive``: its derived constants (V-M's ``Mbar`` by eq. 45-47);
* ``maxima``: the extra maxima it tracks (the G-M's ``s_s,max``);
* ``dispatch_id``: the integer by which compiled code selects the kernel, a hash of the
  rheology's name and of the source of the modules that define it, so a changed kernel
  never reuses stale compiled code.

The equation of motion, the same for all, is the power balance (eq. 12) divided by ``v``:
``inertia * a = F_drive - sign(v) (F_fr + F_coll)`` with ``F_fr, F_coll >= 0``.  Kernels
take ``u`` signed: ``u < 0`` happens only past a stop inside a trial step of the batch
stepper, where a kernel must continue its forces smoothly (for the G-M, eq. 6 is odd in
``u``); physical states have ``u = |v| >= 0``.
"""

from __future__ import annotations

import hashlib
import sys
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from . import physics
from ._jit import jitable
from .catalogue import CATALOGUE
from .params import PARAMETERS, ParameterError

# -- the constant vector of a member ----------------------------------------------------
# A member's constants are one float vector ``c``, of the catalogue's layout
# (runout.catalogue.ConstantLayout): first the run constants below (functions of the SI
# record and of the run: the V-M coefficient in force, the centripetal switch, whether the
# shear zone dilates), then every material parameter of runout.params.PARAMETERS in
# declaration order, SI units (angles in rad, none as NaN).  A parameter declared later
# (runout.params.declare, e.g. by a plugin) is appended, so no index ever moves.  The index
# of each built-in constant is the module attribute ``C_<name>`` below, a plain integer that
# compiled code reads as a compile-time constant; a plugin's kernel asks constant_index.


@dataclass(frozen=True)
class RunContext:
    """What a run adds to the SI record (:func:`pack` reads it).

    Parameters
    ----------
    Mbar : float or numpy.ndarray
        The eq. 45 coefficient in force [kg/m].
    curvature : bool or numpy.ndarray
        Whether the path's curvature loads the base (the centripetal term).
    dilated : bool or numpy.ndarray
        Whether the shear zone is dilated (``rho_s_zone < rho_b`` and a rheology that has a
        shear zone).
    """

    Mbar: object
    curvature: object
    dilated: object


RUN_CONSTANTS: dict[str, Callable] = {
    "m0": lambda p, r: p.m0,
    "K": lambda p, r: p.K,
    "tan_phi_b": lambda p, r: p.tan_phi_b,
    "C_coll": lambda p, r: p.C_coll,
    "q1l2": lambda p, r: physics.dispersive_coefficient(p.a_i, p.rho_s, p.d_p, p.phi, p.rho_b, p.g, 1.0) * p.lam**2,  # eq. 10 at cos = 1
    "split": lambda p, r: 1.0 if p.split else 0.0,
    "s_s_frozen": lambda p, r: -1.0 if p.s_s_frozen is None else p.s_s_frozen,
    "dilated": lambda p, r: 1.0 * r.dilated,
    "Mbar": lambda p, r: r.Mbar,  # in force: given, from xi (eq. 46), by eq. 47, or 0 (C-M)
    "v_floor": lambda p, r: np.where(r.dilated, p.v_eps, 0.0),
    "curvature": lambda p, r: 1.0 * np.asarray(r.curvature),
    "s_s_min": lambda p, r: np.asarray(p.shear_grains) * np.asarray(p.d_p),
}
CATALOGUE.set_run_constants(tuple(RUN_CONSTANTS))

# The built-in layout as named indices: the run constants, then the built-in parameters
# (checked against the catalogue's layout, derived from the declarations, just below).
(C_m0, C_K, C_tan_phi_b, C_C_coll, C_q1l2, C_split, C_s_s_frozen, C_dilated, C_Mbar, C_v_floor, C_curvature, C_s_s_min,
 C_l, C_Omega, C_H, C_rho_b, C_phi_b, C_d_w, C_gamma_w, C_e, C_beta, C_d_p, C_rho_s, C_nu_s, C_nu_max, C_a_i, C_phi, C_eta,
 C_v_crit, C_omega, C_rho_s_zone, C_y_ref, C_shear_grains, C_xi, C_E_s, C_D_s, C_theta_dep, C_g, C_v0, C_v_eps, C_t_max) = range(41)


def _check_builtin_layout() -> None:
    """Refuse to import if the named indices above and the declarations disagree (a parameter
    declared, removed or moved without its index)."""
    names = CATALOGUE.layout.names
    named = {k[2:]: v for k, v in globals().items() if k.startswith("C_") and isinstance(v, int)}
    if named != {n: i for i, n in enumerate(names)}:
        raise RuntimeError(f"runout.rheology: the named constant indices C_* do not match the layout of the declarations {names}")


_check_builtin_layout()


def constant_index(name: str) -> int:
    """Index of a constant in a member's vector (built-in or a plugin's parameter).

    Parameters
    ----------
    name : str
        A run constant (:data:`RUN_CONSTANTS`) or a material parameter.

    Returns
    -------
    int
        Its index (for a built-in, equal to ``C_<name>``).
    """
    return CATALOGUE.layout.index(name)


def __getattr__(name: str):
    """``CONSTANTS`` (the names of the layout, plugins' parameters included) and ``N_CONSTANTS``."""
    if name == "CONSTANTS":
        return CATALOGUE.layout.names
    if name == "N_CONSTANTS":
        return len(CATALOGUE.layout)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


TERMS = ("inertia", "F_drive", "F_fr", "F_coll", "Ep", "Egt", "s_b", "s_s", "r", "at_bound", "detached")
T_INERTIA, T_F_DRIVE, T_F_FR, T_F_COLL, T_EP, T_EGT, T_S_B, T_S_S, T_R, T_AT_BOUND, T_DETACHED = range(len(TERMS))


def pack(p, Mbar=0.0, curvature=False, dilation=True) -> np.ndarray:
    """Member constants as an ``(N, N_CONSTANTS)`` array (one row per member, layout :data:`CONSTANTS`).

    Parameters
    ----------
    p : runout.params.SI
        SI values: floats, or arrays over ``N`` members.
    Mbar : float or array
        The eq. 45 coefficient in force [kg/m].
    curvature : bool or array
        Whether the path's curvature loads the base (the centripetal term, docs/paths.md).
    dilation : bool
        Whether the rheology has a shear zone that can dilate (:attr:`Rheology.shear_zone`);
        without one, ``rho_s_zone`` and ``v_eps`` change nothing.

    Returns
    -------
    numpy.ndarray
        The constants, SI (angles in rad, none as NaN), shape ``(N, N_CONSTANTS)``; ``N``
        is 1 for floats.
    """
    n_shape = np.broadcast(*(np.asarray(getattr(p, f)) for f in ("l", "H", "phi_b", "e", "d_p", "rho_b"))).shape
    n = int(np.prod(n_shape)) if n_shape else 1
    ctx = RunContext(Mbar, curvature, (np.asarray(p.rho_s_zone) < np.asarray(p.rho_b)) & bool(dilation))
    names = CATALOGUE.layout.names
    P = np.empty((n, len(names)))
    for k, name in enumerate(names):
        value = RUN_CONSTANTS[name](p, ctx) if name in RUN_CONSTANTS else getattr(p, name)
        value = np.nan if value is None else value
        P[:, k] = np.broadcast_to(np.asarray(value, dtype=float).reshape(-1) if np.ndim(value) else float(value), (n,))
    return P


@jitable
def grow(c, c0, g, sat):
    """Set in ``c`` the constants of a member that follow its mass (entrainment).

    They are set from the initial ones ``c0`` for the volume ``V = g V0``
    (:mod:`runout.entrainment`), of which ``sat V0`` entered saturated: the mass ``m0`` and the granular-temperature inertia ``K``
    (eq. 36, proportional to it) scale with ``V``; the height ``H = V / Omega`` grows (the
    basal area is kept); the water table's depth ``d_w`` grows by the dry part of the growth
    (saturated material adds to the saturated height at the base, eq. 40).  Every other
    constant stays.

    Parameters
    ----------
    c : numpy.ndarray
        The member's constant vector, SI (:data:`CONSTANTS`), changed in place.
    c0 : numpy.ndarray
        Its initial constants, SI.
    g : float
        The growth ``V / V0`` [-].
    sat : float
        The saturated volume entered, over ``V0`` [-].

    References
    ----------
    .. [1] docs/entrainment.md and docs/modelling-choices.md (entrainment).
    """
    dH = c0[C_H] * (g - 1.0)
    c[C_m0] = c0[C_m0] * g
    c[C_K] = c0[C_K] * g
    c[C_H] = c0[C_H] + dH
    c[C_d_w] = c0[C_d_w] + dH - c0[C_H] * sat


# -- the kernels --------------------------------------------------------------------------
# The arguments and the returned terms of every force kernel, documented once: a kernel's
# docstring says {arguments} in its Parameters and {terms} in its Returns (kernel_doc).
KERNEL_DOC = {
    "arguments": """u : float or numpy.ndarray
        Speed along the motion [m/s], signed (``u < 0`` only inside a trial step past a stop).
    zbar : float or numpy.ndarray
        Mean elevation of the block's base above the toe [m] (:func:`runout.geometry.block_average`).
    dzdx : float or numpy.ndarray
        Its derivative along the path [-] (minus the weighted sine of the slope, eq. 27).
    cbar : float or numpy.ndarray
        Weighted cosine of the slope under the block [-].
    dcbar : float or numpy.ndarray
        Its derivative along the path [1/m].
    kbar : float or numpy.ndarray
        Mean curvature of the path under the block [1/m] (positive where concave).
    c : numpy.ndarray
        The member's constant vector, SI (layout :data:`CONSTANTS`, a row of :func:`pack`).""",
    "terms": """tuple of float or numpy.ndarray
        The :data:`TERMS` in their order: inertia [kg], ``F_drive``, ``F_fr``, ``F_coll``
        [N], ``Ep``, ``Egt`` [J], ``s_b``, ``s_s`` [m], ``r`` [-], ``at_bound`` and
        ``detached`` (1.0 or 0.0).""",
}


def kernel_doc(fn: Callable) -> Callable:
    """Fill a force kernel's docstring with the sections all kernels share (:data:`KERNEL_DOC`).

    Parameters
    ----------
    fn : callable
        A kernel ``kernel(u, zbar, dzdx, cbar, dcbar, kbar, c)`` whose docstring holds
        ``{arguments}`` and ``{terms}``.

    Returns
    -------
    callable
        ``fn`` itself, its ``__doc__`` filled in (the code is not touched).
    """
    if fn.__doc__:  # None under python -OO
        fn.__doc__ = fn.__doc__.format(**KERNEL_DOC)
    return fn


@jitable
@kernel_doc
def general_kernel(u, zbar, dzdx, cbar, dcbar, kbar, c):
    """General Model (G-M) at speed ``u`` [m/s] on the path averages: eqs. 6-10, 15-27, 34-44.

    Forces [N]: gravity ``-m0 g dzbar/dx`` (eq. 27 weighting), friction of the block (eq.
    44: block weight less the pore-pressure resultant, eq. 42), collisions ``M v^2`` with
    ``M = C / s_s^2`` (eq. 38) evaluated as ``C / (s_s/v)^2``, finite as ``v -> 0`` (with the
    option ``shear_grains``, ``s_s`` floored at ``shear_grains d_p``: zero at rest).  Inertia
    [kg]: ``m0 + K`` (``K`` from the corrected eq. 36) plus, for a dilated shear zone
    (``rho_s_zone < rho_b``), the velocity-dependent term of the column potential (eqs.
    15-18), ``cbar (dP/ds_b)(ds_b/dv) / v``, singular at ``v = 0`` (single-run engine only).
    Energies [J]: ``Ep = m0 g zbar + cbar (P - P0)`` (elevation above the toe; ``P`` the
    column moment, ``P0`` its value at rest), ``E_gt = K v^2 / 2``.  ``r`` is odd in ``u``
    (smooth continuation past a stop); ``split = 0`` sets ``r = 0`` and ``s_s_frozen >= 0``
    fixes the shear zone in eq. 38 (the limits in which the G-M becomes the C-M and V-M).

    Parameters
    ----------
    {arguments}

    Returns
    -------
    {terms}

    References
    ----------
    .. [1] The paper (docs/references.md), eqs. 6-10, 15-27 and 34-44.
    """
    m0, g, H, Omega, rho_b, rho_sz = c[C_m0], c[C_g], c[C_H], c[C_Omega], c[C_rho_b], c[C_rho_s_zone]
    eta, v_crit, d_p, y_ref, C, K = c[C_eta], c[C_v_crit], c[C_d_p], c[C_y_ref], c[C_C_coll], c[C_K]
    cn, detached = physics.normal_load_cosine(cbar, kbar * c[C_curvature], u, g)
    r = np.copysign(physics.splitting_r(u, eta, v_crit), u) * c[C_split]
    b_max = H - (rho_sz / rho_b) * d_p  # modelling choice 4: at least r d_p of shear zone
    b, db_dv, capped = physics.dispersive_thickness(u, c[C_q1l2] / cn, y_ref, b_max)  # Q1 ~ 1/(normal load), eq. 10
    s_b, s_s = physics.thicknesses(r, b, H, rho_b, rho_sz)
    if c[C_s_s_frozen] >= 0.0:
        F_coll = physics.collision_M(C, c[C_s_s_frozen]) * u * u
    else:
        # s_s / v = (r/v) (H - b) rho_b / rho_sz, finite as v -> 0; with the option
        # shear_grains, eq. 38 takes max(s_s, s_min) (physics.shear_zone_over_speed)
        ss_over_v = physics.shear_zone_over_speed(physics.splitting_r_over_v(u, eta, v_crit) * (H - b) * (rho_b / rho_sz), u, c[C_s_s_min])
        F_coll = C / (ss_over_v * ss_over_v)
    F_coll = F_coll * (1.0 - detached)  # off the ground (a convex bend taken fast): no basal resistance at all, collisions included
    p_w = physics.pore_pressure(c[C_gamma_w], H, c[C_d_w], cn)
    F_fr = physics.friction_general(rho_b, g, s_b, Omega, cn, 1.0 - r, p_w, c[C_tan_phi_b])
    F_drive = -m0 * g * dzdx
    inertia = m0 + K + 0.0 * u
    Ep = m0 * g * zbar + 0.0 * u
    if c[C_dilated] > 0.0:
        P = physics.column_moment(s_b, s_s, rho_b, rho_sz, Omega, g)
        P0 = 0.5 * g * Omega * rho_b * H * H
        P_sb = physics.column_moment_dsb(s_b, rho_b, rho_sz, Omega, g)
        dr_dv = physics.splitting_dr_dv(u, eta, v_crit) * c[C_split]
        dsb_dv = dr_dv * (b - H) + r * db_dv
        dsb_dx = r * (1.0 - 1.0 * capped) * (-b * dcbar / cbar)
        inertia = inertia + cbar * P_sb * dsb_dv / u
        F_drive = F_drive - (dcbar * (P - P0) + cbar * P_sb * dsb_dx)
        Ep = Ep + cbar * (P - P0)
    return inertia, F_drive, F_fr, F_coll, Ep, 0.5 * K * u * u, s_b, s_s, r, 1.0 * capped, detached


@jitable
@kernel_doc
def voellmy_kernel(u, zbar, dzdx, cbar, dcbar, kbar, c):
    """Voellmy (V-M) and Coulomb (C-M, ``Mbar = 0``) models, eq. 45.

    ``m a = W sin(zeta) - (W cos(zeta) - U) tan(phi_b) - Mbar v^2`` with ``U = p_w Omega``
    (eq. 40, 43), slopes weighted by eq. 27; forces [N], ``Mbar`` [kg/m].  Even in ``u``.

    Parameters
    ----------
    {arguments}

    Returns
    -------
    {terms}
        ``Egt``, ``s_s``, ``r`` and ``at_bound`` are 0 and ``s_b`` is ``H``.

    References
    ----------
    .. [1] The paper (docs/references.md), eqs. 27, 40, 43 and 45.
    """
    m0, g, H = c[C_m0], c[C_g], c[C_H]
    zero = 0.0 * u
    cn, detached = physics.normal_load_cosine(cbar, kbar * c[C_curvature], u, g)
    p_w = physics.pore_pressure(c[C_gamma_w], H, c[C_d_w], cn)
    F_fr = physics.friction_coulomb(m0, g, cn, p_w, c[C_Omega], c[C_tan_phi_b]) + zero
    F_turb = c[C_Mbar] * u * u * (1.0 - detached)  # off the ground: no basal resistance at all, the turbulent term included
    return (m0 + zero, -m0 * g * dzdx + zero, F_fr, F_turb, m0 * g * zbar + zero, zero, H + zero, zero, zero, zero, detached + zero)


# -- derived constants --------------------------------------------------------------------
def no_derived(p, run_general) -> dict:
    """No derived constants: ``Mbar`` unused (0) and not reported.

    Parameters
    ----------
    p : runout.params.SI
        The SI record (floats, or arrays over members).
    run_general : callable
        Not called (the signature of every ``derive``).

    Returns
    -------
    dict
        ``Mbar``: zeros of the members' shape [kg/m]; ``Mbar_source``: None.
    """
    return {"Mbar": np.zeros(np.shape(p.l)), "Mbar_source": None}


def coulomb_derived(p, run_general) -> dict:
    """The C-M is eq. 45 with ``Mbar = 0``.

    Parameters
    ----------
    p : runout.params.SI
        The SI record (floats, or arrays over members).
    run_general : callable
        Not called (the signature of every ``derive``).

    Returns
    -------
    dict
        ``Mbar``: zeros of the members' shape [kg/m]; ``Mbar_source``: ``"C-M (Mbar = 0)"``.

    References
    ----------
    .. [1] The paper (docs/references.md), eq. 45.
    """
    return {"Mbar": np.zeros(np.shape(p.l)), "Mbar_source": "C-M (Mbar = 0)"}


def voellmy_derived(p, run_general) -> dict:
    """``Mbar`` [kg/m] of eq. 45: given, from ``xi`` by eq. 46, else by eq. 47 from a G-M run.

    Parameters
    ----------
    p : runout.params.SI
        The SI record: arrays over members (NaN = not given) or floats / None for one member.
    run_general : callable
        ``run_general(mask)`` returns the ``s_s,max`` [m] of a G-M run of the same members,
        for the members of the boolean ``mask``.

    Returns
    -------
    dict
        ``Mbar`` [kg/m] (a float for one member, else an array) and ``Mbar_source``, where
        each came from (``given``, ``from xi (eq. 46)``, ``eq. 47 (G-M s_s,max = ... m)``).

    Raises
    ------
    runout.params.ParameterError
        Eq. 47 is needed but the G-M run forms no shear zone (``s_s,max`` not positive).

    References
    ----------
    .. [1] The paper (docs/references.md), eqs. 45-47; eq. 46 after Federico and Favata (2011).
    """
    Mbar = np.asarray(np.nan if p.Mbar is None else p.Mbar, dtype=float)
    xi = np.asarray(np.nan if p.xi is None else p.xi, dtype=float)
    shape = np.broadcast(Mbar, xi, np.asarray(p.l)).shape
    Mbar, xi = np.broadcast_to(Mbar, shape), np.broadcast_to(xi, shape)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(np.isnan(Mbar), physics.mbar_from_xi(p.rho_b, p.g, p.Omega, xi), Mbar)
    source = np.where(np.isnan(Mbar), np.where(np.isnan(xi), "", "from xi (eq. 46)"), "given").astype(object)
    need47 = np.isnan(Mbar) & np.isnan(xi)
    if need47.any():
        s_s_max = np.asarray(run_general(need47), dtype=float)
        if np.any(~(s_s_max > 0.0)):
            raise ParameterError("Mbar by eq. 47 needs a G-M run in which a shear zone forms, but the G-M mass does not move; give Mbar or xi")
        C = np.broadcast_to(np.asarray(p.C_coll, dtype=float), shape)[need47]
        out = np.array(out, dtype=float)
        out[need47] = physics.mbar_eq47(C, s_s_max)
        source[need47] = [f"eq. 47 (G-M s_s,max = {s:.4g} m)" for s in s_s_max]
    if not shape:
        return {"Mbar": float(out), "Mbar_source": str(source[()])}
    return {"Mbar": out, "Mbar_source": source}


# -- the registry ---------------------------------------------------------------------------
# What a rheology can do, asked of the registry (never guessed from its name or parameters):
CAPABILITIES = {
    "shear_zone": "a basal shear zone of its own thickness (the G-M): a dilated shear zone (rho_s_zone < rho_b) and v_eps apply, "
                  "the thickness plot is drawn",
    "turbulent_drag": "a velocity-squared drag Mbar v^2 of eq. 45 whose coefficient is reported (the V-M)",
}


@dataclass(frozen=True)
class Rheology:
    """One rheology (see the module docstring); :func:`register` makes one.

    Parameters
    ----------
    name : str
        Registry name (``--model``).
    label : str
        Short label (``G-M``); its lower-case letters prefix the ensemble's columns.
    description : str
        One line for help texts.
    kernel : callable
        The force kernel, a :func:`runout._jit.jitable` function (module docstring).
    derive : callable, optional
        Its derived constants, ``derive(p, run_general) -> {"Mbar": ..., "Mbar_source": ...}``.
    maxima : dict, optional
        The extra maxima it tracks, summary key -> :class:`runout.outcome.Output` with
        ``term`` the index into :data:`TERMS` (at most one: the batch stepper tracks one).
    capabilities : frozenset of str, optional
        Names of :data:`CAPABILITIES`.
    paper : bool, optional
        One of the paper's three models, which ``--model all`` runs (a plugin's rheology
        runs when named).
    dispatch_id : int, optional
        The integer by which compiled code selects the kernel.
    borrows : callable, optional
        ``borrows(values) -> name or None``: the rheology whose run ``derive`` takes for
        these parameter values (user units).
    """

    name: str
    label: str
    description: str
    kernel: Callable
    derive: Callable = no_derived
    maxima: dict = field(default_factory=dict)
    capabilities: frozenset = frozenset()
    paper: bool = False
    dispatch_id: int = 0
    borrows: Callable[[Mapping[str, Any]], str | None] = field(default=lambda values: None, compare=False)

    @property
    def params(self) -> tuple[str, ...]:
        """The parameters it reads, from their declarations (:attr:`runout.params.ParamSpec.read_by`)."""
        return tuple(n for n, s in PARAMETERS.items() if s.reads(self.name))

    def reads(self, name: str) -> bool:
        """Whether the kernel or the derived constants read parameter ``name``.

        Parameters
        ----------
        name : str
            A parameter.

        Returns
        -------
        bool
            Whether ``name`` is in :data:`runout.params.PARAMETERS` and declared read by
            this rheology.
        """
        return name in PARAMETERS and PARAMETERS[name].reads(self.name)

    def reads_with(self, name: str, values: Mapping[str, Any]) -> bool:
        """Whether a run of these parameter values reads parameter ``name``.

        Parameters
        ----------
        name : str
            A parameter.
        values : mapping
            The run's values (user units; ``None`` for "none").

        Returns
        -------
        bool
            :meth:`reads`, or whether the rheology whose run its derived constants take for
            these values (:attr:`borrows`: the V-M's ``Mbar`` by eq. 47 from a G-M run) reads it.
        """
        other = self.borrows(values)
        return self.reads(name) or (other is not None and get(other).reads(name))

    def can(self, capability: str) -> bool:
        """Whether it has ``capability`` (a key of :data:`CAPABILITIES`).

        Parameters
        ----------
        capability : str
            A key of :data:`CAPABILITIES`.

        Returns
        -------
        bool
            Whether the rheology declared it.

        Raises
        ------
        ValueError
            An unknown capability (the message lists the known ones).
        """
        if capability not in CAPABILITIES:
            raise ValueError(f"unknown capability {capability!r}; known: {', '.join(CAPABILITIES)}")
        return capability in self.capabilities

    @property
    def column_prefix(self) -> str:
        """Prefix of this rheology's columns in an ensemble table (``gm``, ``cm``, ``vm``)."""
        return self.label.replace("-", "").lower()

    def outputs(self):
        """Its summary outputs: the common ones of :data:`runout.outcome.OUTPUTS` and its maxima.

        Returns
        -------
        tuple of runout.outcome.Output
            The common outputs, then its maxima.
        """
        from .outcome import OUTPUTS

        return (*OUTPUTS, *self.maxima.values())


REGISTRY: Mapping[str, Rheology] = CATALOGUE.rheologies  # read-only; register and unregister change it
_BY_ID: dict[int, Callable] = {}


def _dispatch_id(name: str, kernel: Callable) -> int:
    """A 62-bit integer from the rheology's name, its kernel's name, the constant layout and
    the source of the modules it is built from (its own, runout.physics, runout.geometry,
    runout.outcome, runout.numerics, runout.rheology)."""
    h = hashlib.sha256(name.encode())
    h.update(getattr(kernel, "__qualname__", repr(kernel)).encode())
    h.update(" ".join(CATALOGUE.layout.names).encode())
    files = {getattr(sys.modules.get(kernel.__module__), "__file__", None), physics.__file__, __file__}
    from . import geometry, numerics, outcome

    # the stepper's compiled callees and settings (Numba's cache watches only the caller's file)
    files.update((geometry.__file__, outcome.__file__, numerics.__file__))
    for f in sorted(f for f in files if f):
        with open(f, "rb") as fh:
            h.update(fh.read())
    return int.from_bytes(h.digest()[:8], "little") >> 2


def register(name: str, label: str, description: str, kernel: Callable, derive: Callable = no_derived, maxima: dict | None = None,
             capabilities=(), paper: bool = False, borrows: Callable[[Mapping[str, Any]], str | None] | None = None) -> Rheology:
    """Add a rheology to the registry; every solver (engine, batch, ensemble) then runs it.

    Parameters
    ----------
    name, label, description : str
        Registry name (``--model``), short label (``G-M``; its lower-case letters prefix the
        ensemble's columns) and one line for help texts.
    kernel : callable
        The force kernel, a :func:`runout._jit.jitable` function (module docstring).
    derive : callable
        Its derived constants, ``derive(p, run_general) -> {"Mbar": ..., "Mbar_source": ...}``.
    maxima : dict
        At most one tracked maximum: summary key -> :class:`runout.outcome.Output` with ``term``.
    capabilities : iterable of str
        Keys of :data:`CAPABILITIES`.
    paper : bool
        One of the paper's models (run by ``--model all``); plugins leave it False.
    borrows : callable, optional
        ``borrows(values) -> name or None``: the rheology whose run ``derive`` takes for these
        parameter values (user units), whose parameters the run then reads too (the V-M's
        ``Mbar`` by eq. 47 from a G-M run when neither ``Mbar`` nor ``xi`` is given).

    Returns
    -------
    Rheology
        The registered rheology.

    Raises
    ------
    ValueError
        For a name taken, more than one maximum, a maximum that is not a new output with a
        term, or an unknown capability.
    """
    from .outcome import OUTPUTS

    if name in REGISTRY:
        raise ValueError(f"rheology {name!r} registered twice")
    maxima = dict(maxima or {})
    if len(maxima) > 1:
        raise ValueError(f"rheology {name!r}: the batch stepper tracks one maximum per rheology; got {', '.join(maxima)}")
    for key, out in maxima.items():
        if out.key != key or out.term is None or not 0 <= out.term < len(TERMS):
            raise ValueError(f"rheology {name!r}: maximum {key!r} needs an Output of that key with term, an index into TERMS")
        if key in {o.key for o in OUTPUTS}:
            raise ValueError(f"rheology {name!r}: maximum {key!r} is already a common output")
    caps = frozenset(capabilities)
    unknown = caps - set(CAPABILITIES)
    if unknown:
        raise ValueError(f"rheology {name!r}: unknown capabilities {sorted(unknown)}; known: {', '.join(CAPABILITIES)}")
    rh = Rheology(name, label, description, kernel, derive, maxima, caps, paper, _dispatch_id(name, kernel), borrows or Rheology.borrows)
    CATALOGUE.add_rheology(rh)
    _BY_ID[rh.dispatch_id] = kernel
    return rh


def unregister(name: str) -> None:
    """Remove a rheology (tests register toy rheologies and remove them again).

    Parameters
    ----------
    name : str
        Its registry name.
    """
    rh = CATALOGUE.remove_rheology(name)
    _BY_ID.pop(rh.dispatch_id, None)


def kernel_by_id(dispatch_id: int) -> Callable:
    """The kernel of a registered rheology by its dispatch id.

    Parameters
    ----------
    dispatch_id : int
        A :attr:`Rheology.dispatch_id`.

    Returns
    -------
    callable
        Its force kernel.
    """
    return _BY_ID[dispatch_id]


def get(name: str) -> Rheology:
    """The rheology of registry name ``name`` (the plugins loaded first, :mod:`runout.catalogue`).

    Parameters
    ----------
    name : str
        A name of :data:`REGISTRY` (``general``, ``coulomb``, ``voellmy``, a plugin's).

    Returns
    -------
    Rheology
        The rheology.

    Raises
    ------
    ValueError
        If there is none of that name (the message lists the names).
    """
    try:
        return REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown model {name!r}; choose one of: {', '.join(REGISTRY)}") from None


def paper_models() -> list[str]:
    """The paper's models, which ``--model all`` runs.

    Returns
    -------
    list of str
        The registry names of the rheologies with ``paper``, in the registry's order.
    """
    return [n for n, r in REGISTRY.items() if r.paper]


def _builtins() -> None:
    from .outcome import Output

    register("general", "G-M", "General Model: Bagnold shear zone, collisions, granular temperature (eqs. 6-44)", general_kernel,
             no_derived, {"s_s_max_m": Output("s_s_max_m", "m", "max shear zone s_s", "{:.3f}", observable=True, term=T_S_S)},
             capabilities=("shear_zone",), paper=True)
    register("coulomb", "C-M", "Coulomb model: eq. 45 with Mbar = 0", voellmy_kernel, coulomb_derived, paper=True)
    register("voellmy", "V-M", "Voellmy model: eq. 45 with Mbar from the input, from xi (eq. 46) or from a G-M run (eq. 47)", voellmy_kernel,
             voellmy_derived, capabilities=("turbulent_drag",), paper=True, borrows=_eq47_borrows)


def _eq47_borrows(values: Mapping[str, Any]) -> str | None:
    """The V-M takes ``Mbar`` by eq. 47 from a G-M run when neither ``Mbar`` nor ``xi`` is given."""
    return "general" if values.get("Mbar") is None and values.get("xi") is None else None


_builtins()


# -- plugins ------------------------------------------------------------------------------
PLUGIN_GROUP = "runout.rheologies"


def load_plugins(rescan: bool = False) -> dict[str, str]:
    """The plugins of the group ``runout.rheologies``, loaded once.

    A package installed beside runout declares one; calling it registers its rheologies and
    parameters.  The catalogue's one loader loads them (:meth:`runout.catalogue.Catalogue.load`,
    which loads the path plugins too); any look-up in a table of the catalogue loads them,
    so this call is never needed first.

    Parameters
    ----------
    rescan : bool
        Scan the entry points again (a package installed since; tests).

    Returns
    -------
    dict
        Entry point name -> ``loaded`` or the error it raised (reported once on stderr).
    """
    return CATALOGUE.plugins(PLUGIN_GROUP, rescan)


def unread(models, given: Mapping[str, Any], values: Mapping[str, Any]) -> list[str]:
    """The parameters of ``given`` that none of ``models`` reads in a run of ``values``.

    Parameters
    ----------
    models : iterable of str
        Registry names of the rheologies that run.
    given : iterable of str
        The parameters the user set (``--set``, keyword arguments of :func:`runout.simulate`).
    values : mapping
        All the run's values (user units), for what a rheology borrows (:meth:`Rheology.reads_with`).

    Returns
    -------
    list of str
        The material parameters given and read by none of them (path parameters are read by all).
    """
    rhs = [get(m) for m in models]
    return [n for n in given if n in PARAMETERS and not any(rh.reads_with(n, values) for rh in rhs)]


def refuse_unread(models, given, values, where: str = "--set") -> None:
    """Refuse a parameter set by the user that none of the models run reads (it would change nothing).

    Parameters
    ----------
    models : iterable of str
        Registry names of the rheologies that run.
    given : iterable of str
        The parameters the user set.
    values : mapping
        All the run's values (user units).
    where : str
        How the user set them, for the message.

    Raises
    ------
    ParameterError
        Naming the first such parameter, the models run and those that read it.
    """
    models = list(models)
    for name in unread(models, given, values):
        readers = [m for m, rh in REGISTRY.items() if rh.reads_with(name, values)]
        raise ParameterError(f"{where}: parameter {name!r} is not read by {', '.join(models)}, so it would change nothing; "
                             f"it is read by {', '.join(readers) or 'no model'}")


# -- the engine's evaluation: the same kernel on NumPy arrays -------------------------------
@dataclass(frozen=True)
class Terms:
    """Forces [N], inertia [kg], stored energies [J] and state of the mass (arrays).

    Parameters
    ----------
    inertia : numpy.ndarray
        Inertia of the equation of motion [kg].
    F_drive : numpy.ndarray
        Driving force [N].
    F_fr : numpy.ndarray
        Friction [N], at least 0.
    F_coll : numpy.ndarray
        Collisional (Voellmy: turbulent) resistance [N], at least 0.
    Ep : numpy.ndarray
        Potential energy [J].
    Egt : numpy.ndarray
        Granular-temperature energy [J].
    s_b : numpy.ndarray
        Block thickness [m].
    s_s : numpy.ndarray
        Shear-zone thickness [m].
    r : numpy.ndarray
        Load split [-].
    at_bound : numpy.ndarray
        Whether the dispersive thickness is at its bound (bool).
    detached : numpy.ndarray
        Whether the centripetal load has lifted the mass off the ground (bool).
    """

    inertia: np.ndarray
    F_drive: np.ndarray
    F_fr: np.ndarray
    F_coll: np.ndarray
    Ep: np.ndarray
    Egt: np.ndarray
    s_b: np.ndarray
    s_s: np.ndarray
    r: np.ndarray
    at_bound: np.ndarray
    detached: np.ndarray

    @property
    def height(self):
        """Total height of the mass, ``s_b + s_s`` [m]."""
        return self.s_b + self.s_s


def evaluate(rh: Rheology, x, u, c: np.ndarray, table: np.ndarray) -> Terms:
    """:attr:`Rheology.kernel` on NumPy arrays.

    Parameters
    ----------
    rh : Rheology
        The rheology.
    x : float or array_like
        Centroid positions, path coordinate [m].
    u : float or array_like
        Speeds along the motion [m/s].
    c : numpy.ndarray
        One member's constants, SI (a row of :func:`pack`).
    table : numpy.ndarray
        The path table (:attr:`runout.geometry.Profile.table`).

    Returns
    -------
    Terms
        The kernel's terms at each point, ``at_bound`` and ``detached`` as booleans.
    """
    from .geometry import block_average

    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float) + 0.0 * x
    zbar, dzdx, cbar, dcbar, _h, kbar = block_average(x + 0.0 * u, c[C_l], table)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # over: the shear-zone floor at rest, by design
        out = rh.kernel(u, zbar, dzdx, cbar, dcbar, kbar, c)
    out = [np.asarray(o, dtype=float) for o in out]
    out[T_AT_BOUND] = out[T_AT_BOUND] > 0.5
    out[T_DETACHED] = out[T_DETACHED] > 0.5
    return Terms(*out)
