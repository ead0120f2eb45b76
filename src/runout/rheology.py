"""The rheologies: one registry that every solver obeys.

A :class:`Rheology` is one entry with

* ``params``: the parameters of :data:`runout.params.SPECS` its kernel reads;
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
from typing import Callable

import numpy as np

from . import physics
from ._jit import jitable
from .params import SI

# -- the constant vector of a member ----------------------------------------------------
CONSTANTS = ("l", "m0", "g", "H", "Omega", "rho_b", "rho_s_zone", "tan_phi_b", "gamma_w", "d_w", "K", "eta", "v_crit", "d_p",
             "y_ref", "C_coll", "q1l2", "split", "s_s_frozen", "dilated", "Mbar", "v0", "t_max", "v_floor", "curvature", "s_s_min")
(C_L, C_M0, C_G, C_H, C_OMEGA, C_RHO_B, C_RHO_SZ, C_TAN_PHI_B, C_GAMMA_W, C_D_W, C_K, C_ETA, C_V_CRIT, C_D_P,
 C_Y_REF, C_COLL, C_Q1L2, C_SPLIT, C_SS_FROZEN, C_DILATED, C_MBAR, C_V0, C_T_MAX, C_V_FLOOR, C_CURV, C_SS_MIN) = range(len(CONSTANTS))
N_CONSTANTS = len(CONSTANTS)

TERMS = ("inertia", "F_drive", "F_fr", "F_coll", "Ep", "Egt", "s_b", "s_s", "r", "at_bound", "detached")
T_INERTIA, T_F_DRIVE, T_F_FR, T_F_COLL, T_EP, T_EGT, T_S_B, T_S_S, T_R, T_AT_BOUND, T_DETACHED = range(len(TERMS))


def pack(p: SI, Mbar=0.0, curvature=False, dilation=True) -> np.ndarray:
    """Member constants as an ``(N, N_CONSTANTS)`` array (one row per member) from SI values
    (floats, or arrays over ``N`` members), the V-M coefficient ``Mbar`` [kg/m], whether
    the path's curvature loads the base (the centripetal term, docs/paths.md) and whether
    the rheology has a shear zone that can dilate (``dilation``; :meth:`Rheology.reads`
    ``rho_s_zone``): without one, ``rho_s_zone`` and ``v_eps`` change nothing."""
    n_shape = np.broadcast(*(np.asarray(getattr(p, f)) for f in ("l", "H", "phi_b", "e", "d_p", "rho_b"))).shape
    n = int(np.prod(n_shape)) if n_shape else 1
    q1l2 = physics.dispersive_coefficient(p.a_i, p.rho_s, p.d_p, p.phi, p.rho_b, p.g, 1.0) * p.lam**2  # eq. 10 at cos = 1
    dilated = (np.asarray(p.rho_s_zone) < np.asarray(p.rho_b)) & bool(dilation)
    values = {
        "l": p.l, "m0": p.m0, "g": p.g, "H": p.H, "Omega": p.Omega, "rho_b": p.rho_b, "rho_s_zone": p.rho_s_zone,
        "tan_phi_b": p.tan_phi_b, "gamma_w": p.gamma_w, "d_w": p.d_w, "K": p.K, "eta": p.eta, "v_crit": p.v_crit,
        "d_p": p.d_p, "y_ref": p.y_ref, "C_coll": p.C_coll, "q1l2": q1l2, "split": 1.0 if p.split else 0.0,
        "s_s_frozen": -1.0 if p.s_s_frozen is None else p.s_s_frozen, "dilated": 1.0 * dilated, "Mbar": Mbar,
        "v0": p.v0, "t_max": p.t_max, "v_floor": np.where(dilated, p.v_eps, 0.0), "curvature": 1.0 * np.asarray(curvature),
        "s_s_min": np.asarray(p.shear_grains) * np.asarray(p.d_p),
    }
    P = np.empty((n, N_CONSTANTS))
    for k, name in enumerate(CONSTANTS):
        P[:, k] = np.broadcast_to(np.asarray(values[name], dtype=float).reshape(-1) if np.ndim(values[name]) else float(values[name]), (n,))
    return P


# -- the kernels --------------------------------------------------------------------------
@jitable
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
    """
    m0, g, H, Omega, rho_b, rho_sz = c[C_M0], c[C_G], c[C_H], c[C_OMEGA], c[C_RHO_B], c[C_RHO_SZ]
    eta, v_crit, d_p, y_ref, C, K = c[C_ETA], c[C_V_CRIT], c[C_D_P], c[C_Y_REF], c[C_COLL], c[C_K]
    cn, detached = physics.normal_load_cosine(cbar, kbar * c[C_CURV], u, g)
    r = np.copysign(physics.splitting_r(u, eta, v_crit), u) * c[C_SPLIT]
    b_max = H - (rho_sz / rho_b) * d_p  # modelling choice 4: at least r d_p of shear zone
    b, db_dv, capped = physics.dispersive_thickness(u, c[C_Q1L2] / cn, y_ref, b_max)  # Q1 ~ 1/(normal load), eq. 10
    s_b, s_s = physics.thicknesses(r, b, H, rho_b, rho_sz)
    if c[C_SS_FROZEN] >= 0.0:
        F_coll = physics.collision_M(C, c[C_SS_FROZEN]) * u * u
    else:
        # s_s / v = (r/v) (H - b) rho_b / rho_sz, finite as v -> 0; with the option
        # shear_grains, eq. 38 takes max(s_s, s_min) (physics.shear_zone_over_speed)
        ss_over_v = physics.shear_zone_over_speed(physics.splitting_r_over_v(u, eta, v_crit) * (H - b) * (rho_b / rho_sz), u, c[C_SS_MIN])
        F_coll = C / (ss_over_v * ss_over_v)
    p_w = physics.pore_pressure(c[C_GAMMA_W], H, c[C_D_W], cn)
    F_fr = physics.friction_general(rho_b, g, s_b, Omega, cn, 1.0 - r, p_w, c[C_TAN_PHI_B])
    F_drive = -m0 * g * dzdx
    inertia = m0 + K + 0.0 * u
    Ep = m0 * g * zbar + 0.0 * u
    if c[C_DILATED] > 0.0:
        P = physics.column_moment(s_b, s_s, rho_b, rho_sz, Omega, g)
        P0 = 0.5 * g * Omega * rho_b * H * H
        P_sb = physics.column_moment_dsb(s_b, rho_b, rho_sz, Omega, g)
        dr_dv = physics.splitting_dr_dv(u, eta, v_crit) * c[C_SPLIT]
        dsb_dv = dr_dv * (b - H) + r * db_dv
        dsb_dx = r * (1.0 - 1.0 * capped) * (-b * dcbar / cbar)
        inertia = inertia + cbar * P_sb * dsb_dv / u
        F_drive = F_drive - (dcbar * (P - P0) + cbar * P_sb * dsb_dx)
        Ep = Ep + cbar * (P - P0)
    return inertia, F_drive, F_fr, F_coll, Ep, 0.5 * K * u * u, s_b, s_s, r, 1.0 * capped, detached


@jitable
def voellmy_kernel(u, zbar, dzdx, cbar, dcbar, kbar, c):
    """Voellmy (V-M) and Coulomb (C-M, ``Mbar = 0``) models, eq. 45.

    ``m a = W sin(zeta) - (W cos(zeta) - U) tan(phi_b) - Mbar v^2`` with ``U = p_w Omega``
    (eq. 40, 43), slopes weighted by eq. 27; forces [N], ``Mbar`` [kg/m].  Even in ``u``.
    """
    m0, g, H = c[C_M0], c[C_G], c[C_H]
    zero = 0.0 * u
    cn, detached = physics.normal_load_cosine(cbar, kbar * c[C_CURV], u, g)
    p_w = physics.pore_pressure(c[C_GAMMA_W], H, c[C_D_W], cn)
    F_fr = physics.friction_coulomb(m0, g, cn, p_w, c[C_OMEGA], c[C_TAN_PHI_B]) + zero
    return (m0 + zero, -m0 * g * dzdx + zero, F_fr, c[C_MBAR] * u * u, m0 * g * zbar + zero, zero, H + zero, zero, zero, zero, detached + zero)


# -- derived constants --------------------------------------------------------------------
def no_derived(p: SI, run_general) -> dict:
    """No derived constants: ``Mbar`` unused (0) and not reported."""
    return {"Mbar": np.zeros(np.shape(p.l)), "Mbar_source": None}


def coulomb_derived(p: SI, run_general) -> dict:
    """The C-M is eq. 45 with ``Mbar = 0``."""
    return {"Mbar": np.zeros(np.shape(p.l)), "Mbar_source": "C-M (Mbar = 0)"}


def voellmy_derived(p: SI, run_general) -> dict:
    """``Mbar`` [kg/m] of eq. 45: given; from ``xi`` by eq. 46; else by eq. 47 from a G-M run of
    the same member (``run_general(mask)`` returns its ``s_s,max`` [m] for the members of ``mask``).
    Arrays over members (NaN = not given) or floats / None for one member."""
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
            from .params import ParameterError

            raise ParameterError("Mbar by eq. 47 needs a G-M run in which a shear zone forms, but the G-M mass does not move; give Mbar or xi")
        C = np.broadcast_to(np.asarray(p.C_coll, dtype=float), shape)[need47]
        out = np.array(out, dtype=float)
        out[need47] = physics.mbar_eq47(C, s_s_max)
        source[need47] = [f"eq. 47 (G-M s_s,max = {s:.4g} m)" for s in s_s_max]
    if not shape:
        return {"Mbar": float(out), "Mbar_source": str(source[()])}
    return {"Mbar": out, "Mbar_source": source}


# -- the registry ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Rheology:
    """One rheology (see the module docstring)."""

    name: str
    label: str
    description: str
    kernel: Callable
    params: tuple[str, ...]
    derive: Callable = no_derived
    maxima: dict = field(default_factory=dict)  # summary key -> index into TERMS
    dispatch_id: int = 0

    def reads(self, name: str) -> bool:
        """Whether the kernel or the derived constants read parameter ``name``."""
        return name in self.params

    @property
    def column_prefix(self) -> str:
        """Prefix of this rheology's columns in an ensemble table (``gm``, ``cm``, ``vm``)."""
        return self.label.replace("-", "").lower()


REGISTRY: dict[str, Rheology] = {}
_BY_ID: dict[int, Callable] = {}

_COMMON = ("l", "H", "Omega", "rho_b", "phi_b", "d_w", "gamma_w", "g", "v0", "t_max")


def _dispatch_id(name: str, kernel: Callable) -> int:
    """A 62-bit integer from the rheology's name, its kernel's name and the source of the
    modules it is built from (its own, runout.physics, runout.geometry, runout.outcome,
    runout.rheology)."""
    h = hashlib.sha256(name.encode())
    h.update(getattr(kernel, "__qualname__", repr(kernel)).encode())
    files = {getattr(sys.modules.get(kernel.__module__), "__file__", None), physics.__file__, __file__}
    from . import geometry, outcome

    files.update((geometry.__file__, outcome.__file__))  # the stepper's compiled callees (Numba's cache watches only the caller's file)
    for f in sorted(f for f in files if f):
        with open(f, "rb") as fh:
            h.update(fh.read())
    return int.from_bytes(h.digest()[:8], "little") >> 2


def register(name: str, label: str, description: str, kernel: Callable, params: tuple[str, ...], derive: Callable = no_derived,
             maxima: dict | None = None) -> Rheology:
    """Add a rheology to the registry; every solver (engine, batch, ensemble) then runs it."""
    if name in REGISTRY:
        raise ValueError(f"rheology {name!r} registered twice")
    rh = Rheology(name, label, description, kernel, tuple(params), derive, dict(maxima or {}), _dispatch_id(name, kernel))
    REGISTRY[name] = rh
    _BY_ID[rh.dispatch_id] = kernel
    return rh


def unregister(name: str) -> None:
    """Remove a rheology (tests register toy rheologies and remove them again)."""
    rh = REGISTRY.pop(name)
    _BY_ID.pop(rh.dispatch_id, None)


def kernel_by_id(dispatch_id: int) -> Callable:
    return _BY_ID[dispatch_id]


def get(name: str) -> Rheology:
    try:
        return REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown model {name!r}; choose one of: {', '.join(REGISTRY)}") from None


register("general", "G-M", "General Model: Bagnold shear zone, collisions, granular temperature (eqs. 6-44)", general_kernel,
         _COMMON + ("e", "beta", "d_p", "rho_s", "nu_s", "nu_max", "a_i", "phi", "eta", "v_crit", "omega", "rho_s_zone", "y_ref", "shear_grains", "v_eps"),
         no_derived, {"s_s_max_m": T_S_S})
register("coulomb", "C-M", "Coulomb model: eq. 45 with Mbar = 0", voellmy_kernel, _COMMON, coulomb_derived)
register("voellmy", "V-M", "Voellmy model: eq. 45 with Mbar from the input, from xi (eq. 46) or from a G-M run (eq. 47)", voellmy_kernel,
         _COMMON + ("Mbar", "xi"), voellmy_derived)


# -- the engine's evaluation: the same kernel on NumPy arrays -------------------------------
@dataclass(frozen=True)
class Terms:
    """Forces [N], inertia [kg], stored energies [J] and state of the mass (arrays)."""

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
        return self.s_b + self.s_s


def evaluate(rh: Rheology, x, u, c: np.ndarray, table: np.ndarray) -> Terms:
    """:attr:`Rheology.kernel` on NumPy arrays: centroid positions ``x`` [m], speeds along the
    motion ``u`` [m/s], one member's constants ``c`` (a row of :func:`pack`) and the path
    table (:attr:`runout.geometry.Profile.table`)."""
    from .geometry import block_average

    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float) + 0.0 * x
    zbar, dzdx, cbar, dcbar, _h, kbar = block_average(x + 0.0 * u, c[C_L], table)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # over: the shear-zone floor at rest, by design
        out = rh.kernel(u, zbar, dzdx, cbar, dcbar, kbar, c)
    out = [np.asarray(o, dtype=float) for o in out]
    out[T_AT_BOUND] = out[T_AT_BOUND] > 0.5
    out[T_DETACHED] = out[T_DETACHED] > 0.5
    return Terms(*out)
