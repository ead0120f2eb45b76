"""The three rheologies as a registry of models sharing one kernel interface.

A model's kernel ``terms(x, v, p, path, extra)`` is pure (arrays in, arrays out) and
returns every force and energy term at centroid position ``x`` [m] and velocity ``v``
[m/s], so that the solver, the energy budget and later vectorised ensembles use one
implementation of each equation.  The equation of motion follows from the power
balance (eq. 12) divided by ``v``:

``inertia * a = F_drive - sign(v) (F_fr + F_coll)``

with ``F_drive`` the gravity (and, for a dilated shear zone, column) force,
``F_fr >= 0`` basal friction and ``F_coll = M v^2 >= 0`` the collisional (Voellmy:
turbulent) resistance.  The dissipated powers are ``F_fr |v|`` and ``F_coll |v|``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import physics
from .geometry import Path
from .params import SI


@dataclass(frozen=True)
class Terms:
    """Forces [N], inertia [kg], stored energies [J] and state of the mass at ``(x, v)``."""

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

    @property
    def height(self):
        return self.s_b + self.s_s


def shear_zone(x, u, p: SI, path: Path):
    """The G-M's load split and thicknesses at travel ``x`` [m] and speed ``u = |v|`` [m/s] (eqs. 6-10).

    ``u < 0`` (only past a stop inside a trial step of the batch solver, see
    ``general_terms(continued=True)``) gives the odd continuation of eq. 6, ``r(-u) = -r(u)``.

    Returns ``(cbar, r, b, db/du, capped, s_b, s_s)``: weighted cosine [-], splitting [-],
    dispersive thickness [m] and its derivative [s], whether ``b`` is at its bound, block
    and shear-zone thicknesses [m].
    """
    cb = path.cos_mean(x)
    r = np.copysign(physics.splitting_r(u, p.eta, p.v_crit), u) if p.split else np.zeros_like(u)
    q1l2 = physics.dispersive_coefficient(p.a_i, p.rho_s, p.d_p, p.phi, p.rho_b, p.g, cb) * p.lam**2
    b_max = p.H - (p.rho_s_zone / p.rho_b) * p.d_p
    b, db_dv, capped = physics.dispersive_thickness(u, q1l2, p.y_ref, b_max)
    s_b, s_s = physics.thicknesses(r, b, p.H, p.rho_b, p.rho_s_zone)
    return cb, r, b, db_dv, capped, s_b, s_s


def general_terms(x, v, p: SI, path: Path, extra: dict | None = None, continued: bool = False) -> Terms:
    """General Model (G-M) at ``(x, v)``: eqs. 6-10, 15-27, 34-44.

    Forces [N]: gravity ``-m0 g dzbar/dx`` (eq. 27 weighting), friction of the block
    (eq. 44), collisions ``M v^2`` with ``M = C / s_s^2`` (eq. 38) evaluated as
    ``C (v/s_s)^2`` so that the ``0/0`` at ``v -> 0`` never occurs.  Inertia [kg]:
    ``m0 + K`` (``K`` from the corrected eq. 36) plus, for a dilated shear zone
    (``rho_s_zone < rho_b``), the velocity-dependent term of the column potential (eqs.
    15-18), ``cbar (dP/ds_b)(ds_b/dv) / v``, which is singular at ``v = 0``.
    Energies [J]: ``Ep = m0 g zbar + cbar (P - P0)`` (elevation from the toe; ``P`` the
    column moment, ``P0`` its value at rest), ``E_gt = K v^2 / 2``.

    ``continued=True`` takes ``v`` as the speed along the motion, ``s v``, and continues the
    forces smoothly to ``s v < 0`` (the odd continuation of eq. 6): the batch solver's trial
    steps past a stop use it, so that the kink of ``|v|`` does not spoil their error estimate.
    Physical states (``s v >= 0``) give the same terms either way.
    """
    u = np.asarray(v, dtype=float) if continued else np.abs(np.asarray(v, dtype=float))
    x = np.asarray(x, dtype=float)
    cb, r, b, db_dv, capped, s_b, s_s = shear_zone(x, u, p, path)
    if p.s_s_frozen is not None:
        F_coll = physics.collision_M(p.C_coll, p.s_s_frozen) * u * u
    else:
        # v / s_s = (rho_sz/rho_b) / ((r/v) (H - b)), finite as v -> 0
        with np.errstate(divide="ignore"):
            v_over_ss = (p.rho_s_zone / p.rho_b) / (physics.splitting_r_over_v(u, p.eta, p.v_crit) * (p.H - b))
        F_coll = np.where(p.C_coll > 0.0, p.C_coll * v_over_ss**2, 0.0)  # C = 0: no collisions (limit)
    p_w = physics.pore_pressure(p.gamma_w, p.H, p.d_w, cb)
    F_fr = physics.friction_general(p.rho_b, p.g, s_b, p.Omega, cb, 1.0 - r, p_w, p.tan_phi_b)
    F_drive = -p.m0 * p.g * path.slope(x)
    inertia = p.m0 + p.K + np.zeros_like(u)
    Ep = p.m0 * p.g * path.elevation(x)
    if p.dilated:
        dc = path.dcos_mean(x)
        P = physics.column_moment(s_b, s_s, p.rho_b, p.rho_s_zone, p.Omega, p.g)
        P0 = 0.5 * p.g * p.Omega * p.rho_b * p.H**2
        P_sb = physics.column_moment_dsb(s_b, p.rho_b, p.rho_s_zone, p.Omega, p.g)
        dr_dv = physics.splitting_dr_dv(u, p.eta, p.v_crit) if p.split else np.zeros_like(u)
        dsb_dv = dr_dv * (b - p.H) + r * db_dv
        dsb_dx = r * np.where(capped, 0.0, -b * dc / cb)
        with np.errstate(divide="ignore", invalid="ignore"):
            inertia = inertia + cb * P_sb * dsb_dv / u
        F_drive = F_drive - (dc * (P - P0) + cb * P_sb * dsb_dx)
        Ep = Ep + cb * (P - P0)
    return Terms(inertia, F_drive, F_fr, F_coll, Ep, 0.5 * p.K * u * u, s_b, s_s, r, capped)


def voellmy_terms(x, v, p: SI, path: Path, extra: dict | None = None, continued: bool = False) -> Terms:
    """Voellmy (V-M) and Coulomb (C-M, ``Mbar = 0``) models, eq. 45.

    ``m a = W sin(zeta) - (W cos(zeta) - U) tan(phi_b) - Mbar v^2`` with ``U = p_w Omega``
    (eq. 40, 43), slopes weighted by eq. 27.  Forces [N], ``Mbar`` [kg/m] from ``extra``.
    The terms are even in ``v``, so ``continued`` (see :func:`general_terms`) changes nothing.
    """
    u = np.abs(np.asarray(v, dtype=float))
    x = np.asarray(x, dtype=float)
    Mbar = (extra or {}).get("Mbar", 0.0)
    cb = path.cos_mean(x)
    p_w = physics.pore_pressure(p.gamma_w, p.H, p.d_w, cb)
    F_fr = physics.friction_coulomb(p.m0, p.g, cb, p_w, p.Omega, p.tan_phi_b)
    zero = np.zeros_like(u)
    return Terms(
        inertia=p.m0 + zero,
        F_drive=-p.m0 * p.g * path.slope(x),
        F_fr=F_fr + zero,
        F_coll=Mbar * u * u,
        Ep=p.m0 * p.g * path.elevation(x) + zero,
        Egt=zero,
        s_b=p.H + zero,
        s_s=zero,
        r=zero,
        at_bound=zero.astype(bool),
    )


def static_forces(x, p: SI, path: Path, terms=None, extra: dict | None = None):
    """Driving force and the resistance that holds the mass at rest [N].

    At rest ``r = 0``, so the G-M's block carries the whole weight and the full pore
    pressure, exactly as in C-M/V-M.  The G-M's collisional force ``M v^2`` does not
    vanish as ``v -> 0+`` (``s_s`` vanishes like ``v``): its limit adds to the static
    friction, so a mass whose net driving force is below ``F_fr + F_coll(0+)`` cannot
    start.  ``terms`` is the model kernel (default: the Coulomb one, no such limit).
    """
    T = (terms or voellmy_terms)(x, 0.0, p, path, extra)
    return float(T.F_drive), float(T.F_fr + T.F_coll)


@dataclass(frozen=True)
class Model:
    """A rheology: its name, label and kernel."""

    name: str
    label: str
    terms: Callable[..., Terms]
    description: str


MODELS: dict[str, Model] = {}


def register(model: Model) -> Model:
    if model.name in MODELS:
        raise ValueError(f"model {model.name!r} registered twice")
    MODELS[model.name] = model
    return model


register(Model("general", "G-M", general_terms, "General Model: Bagnold shear zone, collisions, granular temperature (eqs. 6-44)"))
register(Model("coulomb", "C-M", voellmy_terms, "Coulomb model: eq. 45 with Mbar = 0"))
register(Model("voellmy", "V-M", voellmy_terms, "Voellmy model: eq. 45 with Mbar from the input, from xi (eq. 46) or from a G-M run (eq. 47)"))


def get_model(name: str) -> Model:
    try:
        return MODELS[name]
    except KeyError:
        raise ValueError(f"unknown model {name!r}; choose one of: {', '.join(MODELS)}") from None
