"""The basal resistance of the flow from the rheology registry: every kernel, no branch on a name.

A rheology's kernel (:mod:`runout.rheology`) gives the forces on a lumped block.  The flow
calls it on each cell as a **local closure**: the column of a cell is a block of its own,

* height ``H = h`` [m] (the thickness normal to the bed),
* basal area ``Omega = dx dy / cos(zeta)`` [m2] (the cell's area on the bed),
* mass ``m0 = rho_b h Omega`` [kg], and every other constant of the member's vector scaled
  with ``H`` and ``Omega`` as the parameters' own derivations scale it (below),
* moving at the local speed along the bed ``u = |u_t|``, on a bed of the cell's
  ``cbar = cos(zeta)`` and curvature ``kbar`` along the motion (``dcbar = 0``; gravity is
  the flow's own, so ``zbar = dzdx = 0``),

and the resistance per unit mass is ``f = (F_fr + F_coll) / m0`` [m/s2]: the basal shear
stress ``(F_fr + F_coll) / Omega`` over the column's ``rho_b h``.  For the C-M this is
``g n tan(phi_b) - p_w tan(phi_b) / (rho_b h)`` with the pore pressure of eq. 40 on the
column; for the V-M the turbulent term adds ``Mbar u^2 / m0``, i.e. ``rho_b g u^2 / xi`` of
basal stress with ``Mbar`` from ``xi`` (eq. 46); the G-M closure is in
docs/modelling-choices.md.

**How the constants follow the column.**  Each constant of :func:`runout.rheology.pack` is
taken as a power of the block's height and area, ``c_k(H, Omega) = c_k(H0, Omega0)
(H/H0)^a_k (Omega/Omega0)^b_k``; the exponents are measured once per run by packing the
member's own parameters with ``H`` and ``Omega`` doubled (the mass, ``K`` of eq. 36 and
``C_coll`` of eq. 38 follow by their derivations), and checked at a third point: a constant
that is not such a power is refused.  Two inputs are extensive and scale with the block:
the water table's depth ``d_w`` with ``H`` (the column keeps the block's saturated
fraction, eq. 40) and a given ``Mbar`` with ``Omega`` (eq. 45-46: ``Mbar = rho_b g Omega /
xi``).

References
----------
.. [1] The paper: eqs. 36, 38, 40, 43-47 (docs/model.md).
.. [2] docs/flow.md and docs/modelling-choices.md (the local closure).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numba
import numpy as np
from numba.core import types
from numba.extending import overload

from .. import _jit
from .. import params as prm
from .. import rheology as rheo

_jit.enable_numba()

from . import core  # noqa: E402

# Inlining the rheology's kernel at the IR level trips a pedantic internal check of Numba's ("variable ... is
# not in scope"), harmless by its own message (runout.stepper filters it too)
warnings.filterwarnings("ignore", category=numba.core.errors.NumbaIRAssumptionWarning)

#: inputs that are extensive in the block: scaled with the column's height or basal area
EXTENSIVE = {"d_w": "H", "Mbar": "Omega"}

#: header of a rheology law's constant vector: count n, H0 [m], Omega0 [m2], cell area [m2],
#: index of m0, count m of the scaled constants; then the n constants, the m indices and the
#: m exponents in H and in Omega
_HEAD = 6


def _refuse_eq47(_mask):
    raise prm.ParameterError("Mbar by eq. 47 needs a lumped G-M run; the flow needs Mbar or xi given (--set xi=... or --set Mbar=...)")


def _packed(rh, values, curvature: bool) -> np.ndarray:
    """The member's constant vector (:func:`runout.rheology.pack`) for user-unit ``values``."""
    si = prm.to_si(values)
    derived = rh.derive(si, _refuse_eq47)
    return rheo.pack(si, derived["Mbar"], curvature, dilation=rh.can("shear_zone"))[0]


def _scaled(values, fH: float, fO: float) -> dict:
    v = dict(values)
    v["H"] = values["H"] * fH
    v["Omega"] = values["Omega"] * fO
    for name, by in EXTENSIVE.items():
        if v.get(name) is not None:
            v[name] = values[name] * (fH if by == "H" else fO)
    return v


def column_exponents(rh, values, curvature: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The member's constants and their exponents in the block's height and area.

    Parameters
    ----------
    rh : runout.rheology.Rheology
        The rheology (its ``derive`` gives the derived constants).
    values : mapping
        The member's parameters in user units (:attr:`runout.params.Params.values`).
    curvature : bool
        The centripetal switch (the constant ``curvature``).

    Returns
    -------
    c0, a, b : arrays of :data:`runout.rheology.N_CONSTANTS`
        ``c_k(H, Omega) = c0_k (H/H0)^a_k (Omega/Omega0)^b_k`` [SI, -, -].

    Raises
    ------
    runout.params.ParameterError
        If a constant is not a power of ``H`` and ``Omega`` (checked at ``3 H0, 3 Omega0``).
    """
    c0 = _packed(rh, values, curvature)
    cH, cO = _packed(rh, _scaled(values, 2.0, 1.0), curvature), _packed(rh, _scaled(values, 1.0, 2.0), curvature)
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.where((c0 != 0) & np.isfinite(c0) & (cH != c0), np.log2(np.abs(cH / c0)), 0.0)
        b = np.where((c0 != 0) & np.isfinite(c0) & (cO != c0), np.log2(np.abs(cO / c0)), 0.0)
    c3 = _packed(rh, _scaled(values, 3.0, 3.0), curvature)
    expect = c0 * 3.0 ** a * 3.0 ** b
    bad = ~(np.isclose(c3, expect, rtol=1e-9, atol=0.0) | (np.isnan(c3) & np.isnan(expect)))
    if bad.any():
        names = ", ".join(rheo.CONSTANTS[k] for k in np.flatnonzero(bad))
        raise prm.ParameterError(f"model {rh.name!r}: the constants {names} are not powers of the block's height and area; "
                                 "the flow cannot map them to a column")
    return c0, a, b


@numba.njit(inline="always", error_model="numpy")
def _column_constants(h, cb, rc, scratch):
    """Fill ``scratch`` with the column's constants (:func:`column_impl`)."""
    n = int(rc[0])
    m = int(rc[5])
    if scratch[n] == 0.0:  # a fresh work array (zeros): the constants that do not scale, once
        for k in range(n):
            scratch[k] = rc[_HEAD + k]
        scratch[n] = 1.0
    if scratch[n + 1] != h or scratch[n + 2] != cb:  # a new column (the same one while its speed is solved for)
        scratch[n + 1] = h
        scratch[n + 2] = cb
        fh = h / rc[1]
        fo = rc[3] / (cb * rc[2])
        for q in range(m):
            k = int(rc[_HEAD + n + q])
            v = rc[_HEAD + k]
            a = rc[_HEAD + n + m + q]
            b = rc[_HEAD + n + 2 * m + q]
            if a != 0.0:  # (a power of 0 or 1 is the value itself: no pow)
                v *= fh if a == 1.0 else fh ** a
            if b != 0.0:
                v *= fo if b == 1.0 else fo ** b
            scratch[k] = v


def column_impl(kid: int):
    """The column law of the rheology of dispatch id ``kid``, for compiled code (:func:`runout.flow.core.law_call`).

    The column is a block of its own (module docstring): ``scratch`` (zeros at first) gets
    the member's constants, and those that scale are set for the column's ``H = h`` and
    ``Omega = dx dy / c`` whenever ``h`` or ``c`` change (not while its speed is solved
    for); then ``(F_fr + F_coll) / m0`` of the rheology's kernel.  ``kid`` is a compile-time
    constant, so Numba compiles and caches one specialisation per rheology on disk, as the
    batch stepper does (:attr:`runout.rheology.Rheology.dispatch_id`: a changed kernel has
    a new id).

    Parameters
    ----------
    kid : int
        The rheology's dispatch id.

    Returns
    -------
    callable
        ``impl(kid, s, h, cb, kb, rc, scratch)``, the resistance per unit mass [m/s^2] at the
        tangential speed ``s`` [m/s] of a column ``h`` [m] thick on a bed of ``cos(zeta) = cb``
        [-] and curvature ``kb`` [1/m] along the motion; ``rc`` the constants of
        :func:`basal_law`, ``scratch`` a work array of ``len(rc)`` floats.
    """
    kernel = rheo.kernel_by_id(kid)

    def impl(key, s, h, cb, kb, rc, scratch):
        _column_constants(h, cb, rc, scratch)
        out = kernel(s, 0.0, 0.0, cb, 0.0, kb, scratch)
        return (out[2] + out[3]) / scratch[int(rc[4])]

    return impl


@overload(core.law_call, inline="always", jit_options={"error_model": "numpy"})
def _column_law_overload(key, s, h, cb, kb, rc, scratch):
    """:func:`runout.flow.core.law_call` for a dispatch id that is a compile-time constant: :func:`column_impl`."""
    if isinstance(key, types.IntegerLiteral):
        return column_impl(key.literal_value)
    return None


@numba.njit(parallel=True, cache=True, error_model="numpy")
def _column_stage(kid, V, qx, qy, bx, by, hxx, hxy, hyy, c2, dt, rc, dissipated):
    """:func:`runout.flow.core.friction_stage` with the column law of rheology ``kid`` (:func:`column_impl`; cached)."""
    numba.literally(kid)
    core.friction_rows(V, qx, qy, bx, by, hxx, hxy, hyy, c2, dt, kid, rc, dissipated)


_ENTRY: dict = {}


@dataclass(frozen=True)
class ColumnLaw:
    """A registered rheology as the flow's basal law: what :func:`basal_law` returns as ``resist``.

    Its friction stage is compiled once per rheology and machine, and cached on disk
    (:func:`column_impl`); a law given as a Numba function instead runs through
    :func:`runout.flow.core.friction_stage`, compiled in each process.

    Parameters
    ----------
    kid : int
        The rheology's dispatch id (:attr:`runout.rheology.Rheology.dispatch_id`).
    """

    kid: int

    def friction_stage(self, V, qx, qy, bx, by, hxx, hxy, hyy, c2, dt, rc, dissipated) -> None:
        """The implicit basal resistance over ``dt`` [s], on ``q`` in place (:func:`runout.flow.core.friction_stage`).

        Parameters
        ----------
        V, qx, qy, bx, by, hxx, hxy, hyy, c2, dt, rc, dissipated : numpy.ndarray or float
            As :func:`runout.flow.core.friction_stage`'s ([m], [m^2/s], [-], [1/m], [-], [s]).
        """
        args = (V, qx, qy, bx, by, hxx, hxy, hyy, c2, dt, rc, dissipated)
        key = (self.kid, *(numba.typeof(a) for a in args))  # a window's views may be contiguous or not: one entry each
        fn = _ENTRY.get(key)
        if fn is not None:
            fn(self.kid, *args)
            return
        # the first call types kid as a plain integer, which numba.literally turns into a retry with the
        # literal; the specialisation found is kept and called directly from then on (as runout.stepper does)
        _column_stage(self.kid, *args)
        cres = None if numba.config.DISABLE_JIT else _column_stage.overloads.get((types.literal(self.kid), *key[1:]))
        if cres is not None:
            _ENTRY[key] = cres.entry_point


def basal_law(model: str, params: prm.Params, cell_area: float, curvature: bool = True):
    """The flow's basal resistance for a rheology of the registry, for :func:`runout.flow.solver.run`.

    Parameters
    ----------
    model : str
        A name of the rheology registry (``coulomb``, ``voellmy``, ``general``, a plugin's).
    params : runout.params.Params
        The member's parameters; its ``H`` and ``Omega`` are the reference block.
    cell_area : float
        The cells' horizontal area ``dx dy`` [m2].
    curvature : bool
        Whether the bed's curvature loads the base (the centripetal term).

    Returns
    -------
    resist : ColumnLaw
        The rheology's law (:func:`column_impl`), for :func:`runout.flow.solver.run`.
    rc : array
        Its constants: a header, the member's constants, the scaled ones' indices and exponents
        (at least one more float than the constants: the work array's flag).
    """
    rh = rheo.get(model)
    values = params.values
    c0, a, b = column_exponents(rh, values, curvature)
    scaled = np.flatnonzero((a != 0.0) | (b != 0.0))
    head = [float(len(c0)), float(values["H"]), float(values["Omega"]), float(cell_area), float(rheo.C_m0), float(scaled.size)]
    return ColumnLaw(rh.dispatch_id), np.concatenate([head, c0, scaled.astype(float), a[scaled], b[scaled]])
