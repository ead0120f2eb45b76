"""The batch stepper: every member integrated by compiled Dormand-Prince 5(4) with its own step.

One loop per member (Numba, members spread over the cores).  The forces are not written
here: :func:`_deriv` evaluates the path averages with :func:`runout.geometry.block_average`
and the rheology's own kernel (selected at compile time by its
:attr:`~runout.rheology.Rheology.dispatch_id`), and the rest, never-stop and summary rules
are those of :mod:`runout.outcome`, the same functions the single-run engine calls.  What
lives here are the step rules, each found by measurement (docs/batch.md):

* a step that would cross a boundary (a centroid position where the front or rear is on a
  kink of the path, :meth:`runout.geometry.Profile.boundaries`, any number of them) is
  shortened to end on it;
* past a stop, inside a trial step, the forces are continued smoothly (the kernels take a
  signed speed), so the kink of ``|v|`` does not spoil the error estimate; the stop is
  located on the root of the cubic Hermite interpolant of ``v``;
* the next step is held to ``h |da/dv| <= STIFF_HRHO`` (stiffness detection as in Hairer
  and Wanner's DOPRI5), a step beyond twice that rejected;
* after a member's first restart from rest it is integrated at ``RESTART_TIGHTEN * rtol``.

The start, the events (the landing points, the path's ends, the never-stop position), the
rest and never-stop rules and the absolute tolerances are the run plan's
(:mod:`runout.plan`), which the engine follows too.  The mass is a law plugged in: every
stage calls :func:`runout.entrainment.set_mass` and :func:`runout.entrainment.mass_rates`
(the engine's functions), which with zones set the mass-following constants and add the
joining term (``E_join - E_in`` is then a fifth state, outside the error norm); without
zones (``Z = None``) a specialisation of its own is compiled in which they are constants.

``NUMBA_DISABLE_JIT=1`` runs the same code as plain Python (slow; for debugging).
"""

from __future__ import annotations

import warnings

import numpy as np

from . import _jit

_jit.enable_numba()

import numba  # noqa: E402
from numba.core import types  # noqa: E402
from numba.extending import overload  # noqa: E402

from . import entrainment  # noqa: E402
from . import outcome  # noqa: E402
from . import rheology as rheo  # noqa: E402
from ._dopri import A as _TAB_A  # noqa: E402
from ._dopri import B as _TAB_B
from ._dopri import E as _TAB_E
from .geometry import ROW_DZ, ROW_S, block_average, phase_at  # noqa: E402
from .outcome import end_geometry, energy_residual, grid_speed, keeps_moving  # noqa: E402
from .plan import atol_scales, never_stop_due, start_rule, stop_rule  # noqa: E402
from .plan import plan as plan_of  # noqa: E402

# The GNU OpenMP layer aborts a process that forks after using it (multiprocessing's
# default on Linux); Numba's own work-queue layer does not.
numba.config.THREADING_LAYER = "workqueue"
# Inlining at the IR level trips a pedantic internal check of Numba's ("variable ... is not
# in scope", about a value defined in both arms of a branch) that its message itself calls
# harmless; the results are tested against the engine.
warnings.filterwarnings("ignore", category=numba.core.errors.NumbaIRAssumptionWarning)

from .numerics import RESTART_TIGHTEN, STIFF_HRHO  # noqa: E402  (runout.numerics: each with its reason)

# outputs per member
F_T, F_X, F_V, F_ECOLL, F_EFR, F_VMAX, F_TRACK, F_RESID, F_DETACHED, F_XMIN, F_XMAX, F_LNV = range(12)
F_GEO = 12  # then the rows of outcome.end_geometry
N_F = F_GEO + outcome.N_GEOMETRY
I_CODE, I_REV, I_HANDOFF, I_STEPS, I_REJECTED, I_PHASE = range(6)
N_I = 6


def call_kernel(kid, u, zbar, dzdx, cbar, dcbar, kbar, c):
    """The kernel of the rheology with dispatch id ``kid`` (compiled: chosen at compile time).

    Parameters
    ----------
    kid : int
        The rheology's dispatch id (:attr:`runout.rheology.Rheology.dispatch_id`) [-].
    u, zbar, dzdx, cbar, dcbar, kbar : float
        The kernel's state and path arguments (:data:`runout.rheology.KERNEL_DOC`): speed
        [m/s], the path's averages over the block and their derivatives [-], [1/m].
    c : numpy.ndarray
        The member's packed constants (:func:`runout.rheology.pack`).

    Returns
    -------
    tuple
        The kernel's forces and terms, as :data:`runout.rheology.KERNEL_DOC` lists them.
    """
    return rheo.kernel_by_id(kid)(u, zbar, dzdx, cbar, dcbar, kbar, c)


@overload(call_kernel, jit_options={"error_model": "numpy"}, inline="always")
def _call_kernel_overload(kid, u, zbar, dzdx, cbar, dcbar, kbar, c):
    if not isinstance(kid, types.IntegerLiteral):
        return None
    fn = rheo.kernel_by_id(kid.literal_value)

    def impl(kid, u, zbar, dzdx, cbar, dcbar, kbar, c):
        return fn(u, zbar, dzdx, cbar, dcbar, kbar, c)

    return impl


_NJ = dict(cache=True, error_model="numpy")


@numba.njit(**_NJ)
def _terms(kid, x, u, c, T):
    """:data:`runout.rheology.TERMS` of the rheology ``kid`` at ``(x, u)``."""
    numba.literally(kid)
    zbar, dzdx, cbar, dcbar, _h, kbar = block_average(x, c[rheo.C_l], T)
    return call_kernel(kid, u, zbar, dzdx, cbar, dcbar, kbar, c)


@numba.njit(inline="always", **_NJ)
def _motion(tm, s, u, track):
    """``(dv/dt, F_coll u, F_fr u, Ep + E_gt, tracked term, detached, inertia, Ep)`` from the terms ``tm`` moving in direction ``s``."""
    a = (tm[rheo.T_F_DRIVE] - s * (tm[rheo.T_F_FR] + tm[rheo.T_F_COLL])) / tm[rheo.T_INERTIA]
    tr = tm[track] if track >= 0 else 0.0
    return a, tm[rheo.T_F_COLL] * u, tm[rheo.T_F_FR] * u, tm[rheo.T_EP] + tm[rheo.T_EGT], tr, tm[rheo.T_DETACHED], tm[rheo.T_INERTIA], tm[rheo.T_EP]


@numba.njit(inline="always", **_NJ)
def _deriv_inline(kid, track, x, v, s, c, T):
    """:func:`_motion` at ``(x, v)`` (``u = s v``, the speed along the motion, negative only past a
    stop inside a trial step), geometry and kernel inlined: the stepper's hot path."""
    u = s * v
    zbar, dzdx, cbar, dcbar, _h, kbar = block_average(x, c[rheo.C_l], T)
    return _motion(call_kernel(kid, u, zbar, dzdx, cbar, dcbar, kbar, c), s, u, track)


@numba.njit(inline="always", **_NJ)
def _deriv_grow(kid, track, x, v, s, c, c0, T, Z, D, x_f):
    """:func:`_deriv_inline` with the mass law (:mod:`runout.entrainment`; zone table ``Z``,
    ``None``: the mass is constant, and none of this is compiled): the mass-following
    constants of ``c`` set for the eroded ground ending at ``x_f`` [m], the joining term in
    ``dv/dt``, and ``dE_join/dt - dE_in/dt + dE_dep/dt`` [W] as a fourth rate (``D``: ``None``
    where no member of the batch deposits, and deposition is not compiled).  Returns ``(dv/dt, F_coll u,
    F_fr u, net entrainment power, Ep + E_gt, tracked term, detached)``."""
    e_s = entrainment.set_mass(Z, c, c0, x, x_f, s)
    a, pc, pf, e, tr, det, inertia, ep = _deriv_inline(kid, track, x, v, s, c, T)
    a, p_join, p_in, p_dep = entrainment.mass_rates(Z, D, a, e_s, abs(v), s, inertia, ep)
    return a, pc, pf, p_join - p_in + p_dep, e, tr, det


@numba.njit(**_NJ)
def _deriv_grow_call(kid, track, x, v, s, c, c0, T, Z, D, x_f):
    """:func:`_deriv_grow` as a function of its own (the stepper's rarely taken paths)."""
    numba.literally(kid)
    return _deriv_grow(kid, track, x, v, s, c, c0, T, Z, D, x_f)


@numba.njit(**_NJ)
def _deriv(kid, track, x, v, s, c, T):
    """:func:`_deriv_inline` as a function of its own (the stepper's rarely taken paths)."""
    numba.literally(kid)
    return _motion(_terms(kid, x, s * v, c, T), s, s * v, track)


@numba.njit(**_NJ)
def _herm(y0, d0, y1, d1, h, th):
    th2 = th * th
    th3 = th2 * th
    return (2 * th3 - 3 * th2 + 1) * y0 + (th3 - 2 * th2 + th) * h * d0 + (-2 * th3 + 3 * th2) * y1 + (th3 - th2) * h * d1


@numba.njit(**_NJ)
def _first_root(f0, d0, f1, d1, h):
    """Fraction of the step where the Hermite interpolant of a positive-then-negative f reaches 0."""
    lo, hi = 0.0, 1.0
    for _ in range(32):
        mid = 0.5 * (lo + hi)
        if _herm(f0, d0, f1, d1, h, mid) > 0:
            lo = mid
        else:
            hi = mid
    return hi


_A = np.zeros((7, 6))  # row 6: the fifth-order weights, stage 7 is the new point (FSAL)
for _st in range(1, 7):
    _A[_st, :_st] = _TAB_A[_st]
_B = np.array(_TAB_B[:6])
_E = np.array(_TAB_E)


@numba.njit(**_NJ)
def _step_track_max(kid, track, y0, k0, y1, k1, h, c, T, Z, c0, x_f):
    """Largest tracked term on one step: 9 Hermite samples of (x, v), refined by a parabola
    (with entrainment, each at its own mass: the eroded ground ended at ``x_f`` when the step
    began; ``c`` is left at the mass of the last sample)."""
    numba.literally(kid)
    best, jbest = -np.inf, 0
    vals = np.empty(9)
    for q in range(9):
        thq = q / 8.0
        xq = _herm(y0[0], k0[0], y1[0], k1[0], h, thq)
        uq = abs(_herm(y0[1], k0[1], y1[1], k1[1], h, thq))
        entrainment.set_mass(Z, c, c0, xq, x_f, 0.0)
        vals[q] = _terms(kid, xq, uq, c, T)[track]
        if vals[q] > best:
            best, jbest = vals[q], q
    if 0 < jbest < 8:
        f0, f1, f2 = vals[jbest - 1], vals[jbest], vals[jbest + 1]
        den = f0 - 2 * f1 + f2
        if den < 0:
            off = 0.5 * (f0 - f2) / den
            if abs(off) <= 1.0:
                best = max(best, f1 - 0.125 * (f2 - f0) ** 2 / den)
    return best


@numba.njit(**_NJ)
def _never_stops(kid, x_on_last, v_entry, c, T):
    """The never-stop rule of runout.outcome on its grid of speeds."""
    numba.literally(kid)
    for q in range(outcome.NEVER_STOP_GRID):
        tm = _terms(kid, x_on_last, grid_speed(v_entry, q), c, T)
        if keeps_moving(tm[rheo.T_F_DRIVE], tm[rheo.T_F_FR], tm[rheo.T_F_COLL]):
            return True
    return False


# a member's plan (runout.plan.Plan), one row per member: the path's ends, the never-stop
# position, the initial centroid and the toe [m]
PL_XLO, PL_XHI, PL_NEVER, PL_X0, PL_TOE = range(5)
N_PL = 5


@numba.njit(**_NJ)
def _start(kid, track, c, T, PL, rtol, y, atol):
    """The start of a member (:mod:`runout.plan`): the state ``y`` and the absolute tolerances
    ``atol`` set; returns ``(s, code, checked, E0, Ep0, tol_b, tracked term)`` (the start rule
    and, on the last segment, the never-stop rule)."""
    numba.literally(kid)
    x0, l, H, v0 = PL[PL_X0], c[rheo.C_l], c[rheo.C_H], c[rheo.C_v0]
    tm0 = _terms(kid, x0, abs(v0), c, T)
    Ep0 = tm0[rheo.T_EP]
    E0 = Ep0 + tm0[rheo.T_EGT] + 0.5 * c[rheo.C_m0] * v0 * v0
    zbar0 = block_average(x0, l, T)[0]
    atol[0], atol[1], atol[2] = atol_scales(rtol, x0, PL[PL_TOE], l, zbar0, H, c[rheo.C_m0], c[rheo.C_g])
    atol[3] = atol[2]
    y[:] = 0.0
    y[0] = x0
    s, v, code = start_rule(v0, c[rheo.C_v_floor], tm0[rheo.T_F_DRIVE], tm0[rheo.T_F_FR], tm0[rheo.T_F_COLL])
    y[1] = v
    checked = False
    if never_stop_due(code, s, x0, PL[PL_NEVER]):
        checked = True
        if _never_stops(kid, x0, v0, c, T):
            code = outcome.NEVER_STOPS
    return s, code, checked, E0, Ep0, 1e-9 * max(abs(PL[PL_TOE] - x0), l), tm0[track] if track >= 0 else 0.0


@numba.njit(inline="always", **_NJ)
def _stages(kid, track, y, K, y_new, hh, s, c, c0, T, Z, D, x_f, ns, b_aims, x_clamp, b_side):
    """Stages 2-7 of a Dormand-Prince step of size ``hh`` from ``y`` (slopes in ``K``), the
    fifth-order ``y_new``; returns ``(v at stage 6, Ep + E_gt, tracked term, detached)`` at the new point."""
    vs, e_new, tr_new, det_new = 0.0, 0.0, 0.0, 0.0
    for st in range(1, 7):  # stages 2-7 (7: the new point, FSAL); only x and v feed the forces
        ax, av = 0.0, 0.0
        for j in range(st):
            ax += _A[st, j] * K[j, 0]
            av += _A[st, j] * K[j, 1]
        if st < 6:
            vs = y[1] + hh * av
        xs, vst = y[0] + hh * ax, y[1] + hh * av
        if b_aims > 0:
            # a step aimed at a boundary sees the forces of the near side only (the engine
            # restarts there): the forces may jump at a boundary (the curvature under the
            # block), and the stages at t + h may fall a hair beyond it
            xs = min(xs, x_clamp) if b_side > 0 else max(xs, x_clamp)
        K[st, 0] = vst
        K[st, 1], K[st, 2], K[st, 3], K[st, 4], e_new, tr_new, det_new = _deriv_grow(kid, track, xs, vst, s, c, c0, T, Z, D, x_f)
    for cc in range(ns):
        acc = 0.0
        for j in range(6):
            acc += _B[j] * K[j, cc]
        y_new[cc] = y[cc] + hh * acc
    return vs, e_new, tr_new, det_new


@numba.njit(inline="always", **_NJ)
def _error(y, y_new, K, hh, vs, atol, rt):
    """The error norm of the step and the stiffness limit ``h_stiff`` of the next one: ``|da/dv|``
    from the last two stages, both at t + h (the estimate with which the DOPRI5 code of Hairer
    and Wanner detects stiffness; near the stability limit of the explicit pair its error
    estimate is unreliable)."""
    dv6 = abs(y_new[1] - vs)
    h_stiff = STIFF_HRHO * dv6 / abs(K[6, 1] - K[5, 1]) if K[6, 1] != K[5, 1] and dv6 > 0.0 else np.inf
    err = 0.0
    for cc in range(4):
        e = 0.0
        for j in range(7):
            e += _E[j] * K[j, cc]
        sc = atol[cc] + rt * max(abs(y[cc]), abs(y_new[cc]))
        err += (hh * e / sc) ** 2
    err = np.sqrt(err / 4.0)
    if not np.isfinite(err):
        err = 1e10
    return err, h_stiff


@numba.njit(inline="always", **_NJ)
def _boundary_hit(B, y, y_new, K, hh, tol_b):
    """The path averages have kinks at the boundaries: whether the step crosses one (it is then
    shortened to end on it, whatever its error, so that no step straddles a kink); returns
    ``(hit, side, boundary, fraction of the step at which it is reached)``."""
    nb = B.shape[0]
    if y_new[0] > y[0]:
        kb = np.searchsorted(B, y[0] + tol_b, side="right")
        bk = B[kb] if kb < nb else np.inf
        hit = bk < y_new[0] - tol_b
    else:
        kb = np.searchsorted(B, y[0] - tol_b, side="left") - 1
        bk = B[kb] if kb >= 0 else -np.inf
        hit = bk > y_new[0] + tol_b
    th = 0.0
    if hit:
        d0, d1 = y[0] - bk, y_new[0] - bk
        sg = 1.0 if d1 > 0.0 else -1.0
        th = _first_root(-sg * d0, -sg * K[0, 0], -sg * d1, -sg * K[6, 0], hh)
    return hit, 1.0 if y_new[0] > y[0] else -1.0, bk, th


@numba.njit(inline="always", **_NJ)
def _speed_max(y, y_new, K, hh, s, vmax):
    """The greatest speed up to the end of an accepted step (sampled inside it where it peaks)."""
    vm = max(abs(y[1]), abs(y_new[1]))
    if s * K[0, 1] > 0 and s * K[6, 1] < 0:
        for q in range(33):
            vm = max(vm, abs(_herm(y[1], K[0, 1], y_new[1], K[6, 1], hh, q / 32.0)))
    return max(vmax, vm)


@numba.njit(inline="always", **_NJ)
def _track_max(kid, track, y, y_new, K, hh, c, c0, T, Z, x_f, tr_new, trmax, tr_start, rising, have_prev, prev, ph, px_f):
    """The tracked term at the step's end; where it starts to fall after rising, a local maximum
    lies in this step or the previous one (``prev``: its ``y0, k0, y1, k1``, size ``ph``): both
    are sampled on their Hermite interpolants (and the first step, which may start at a
    maximum).  Returns the new ``trmax``."""
    trmax = max(trmax, tr_new)
    if tr_new < tr_start and (rising or not have_prev):
        trmax = max(trmax, _step_track_max(kid, track, y, K[0], y_new, K[6], hh, c, T, Z, c0, x_f))
        if have_prev:
            trmax = max(trmax, _step_track_max(kid, track, prev[0], prev[1], prev[2], prev[3], ph, c, T, Z, c0, px_f))
        entrainment.set_mass(Z, c, c0, y_new[0], max(x_f, y_new[0]), 0.0)  # back to the mass at the step's end
    for cc in range(4):
        prev[0, cc], prev[1, cc], prev[2, cc], prev[3, cc] = y[cc], K[0, cc], y_new[cc], K[6, cc]
    return trmax


@numba.njit(**_NJ)
def _never_stop_end(kid, y, y_new, K, hh, ns, c, c0, T, Z, last_b, t, x_f, max_dev, E0):
    """The step carries the block wholly onto the endless last segment at ``last_b``: where
    the never-stop rule holds, the run ends exactly there.  Returns ``(ends, t, x_f, max_dev)``."""
    numba.literally(kid)
    if not _never_stops(kid, last_b + c[rheo.C_l], abs(y_new[1]), c, T):
        return False, t, x_f, max_dev
    th = _first_root(last_b - y[0], -K[0, 0], last_b - y_new[0], -K[6, 0], hh)
    for cc in range(1, ns):
        y_new[cc] = _herm(y[cc], K[0, cc], y_new[cc], K[6, cc], hh, th)
    y_new[0] = last_b
    y[:] = y_new
    t = t + th * hh
    x_f = max(x_f, y[0])
    entrainment.set_mass(Z, c, c0, y[0], x_f, 0.0)
    tm = _terms(kid, y[0], abs(y[1]), c, T)
    max_dev = max(max_dev, abs(tm[rheo.T_EP] + tm[rheo.T_EGT] + 0.5 * c[rheo.C_m0] * y[1] * y[1] + y[2] + y[3] + y[4] - E0))
    return True, t, x_f, max_dev


@numba.njit(inline="always", **_NJ)
def _passages(y, y_new, K, hh, t, PX, PT, PV):
    """The passages of a step (x is monotone within it), on its Hermite interpolant, as the boundaries are found."""
    xa, xb = y[0], y_new[0]
    ka = np.searchsorted(PX, min(xa, xb), side="right")
    kb = np.searchsorted(PX, max(xa, xb), side="right")
    for k in range(ka, kb):
        d0, d1 = xa - PX[k], xb - PX[k]
        sg = 1.0 if d1 > 0.0 else -1.0
        th = _first_root(-sg * d0, -sg * K[0, 0], -sg * d1, -sg * K[6, 0], hh)
        if not PT[k] == PT[k]:  # NaN: the first passage
            PT[k] = t + th * hh
        PV[k] = max(PV[k], abs(_herm(y[1], K[0, 1], y_new[1], K[6, 1], hh, th)))


@numba.njit(**_NJ)
def _landed(kid, y, c, c0, T, Z, x_f, s, max_dev, E0):
    """The speed reached zero: :func:`runout.plan.stop_rule`.  Returns ``(code, s_new, max_dev)``."""
    numba.literally(kid)
    y[1] = 0.0
    entrainment.set_mass(Z, c, c0, y[0], x_f, 0.0)
    tm = _terms(kid, y[0], 0.0, c, T)
    code, s_new = stop_rule(tm[rheo.T_F_DRIVE], tm[rheo.T_F_FR], tm[rheo.T_F_COLL], s, False)
    return code, s_new, max(max_dev, abs(tm[rheo.T_EP] + tm[rheo.T_EGT] + y[2] + y[3] + y[4] - E0))


@numba.njit(**_NJ)
def _finish(kid, c0, T, PL, Z, y, out_f, out_i, t, vmax, trmax, max_dev, E0, Ep0, detached, xmin, xmax, x_f, counts):
    """Write a member's outputs (:data:`F_T` ..., :data:`I_CODE` ...); ``c0`` its initial
    constants, ``counts`` its ``(code, reversals, handed off, steps, rejected)``."""
    numba.literally(kid)
    l, H, x0 = c0[rheo.C_l], c0[rheo.C_H], PL[PL_X0]
    out_f[F_T], out_f[F_X], out_f[F_V], out_f[F_ECOLL], out_f[F_EFR] = t, y[0], y[1], y[2], y[3]
    out_f[F_VMAX], out_f[F_TRACK] = vmax, trmax
    out_f[F_RESID] = energy_residual(max_dev, Ep0, E0 - Ep0, c0[rheo.C_m0] * c0[rheo.C_g] * H)
    out_f[F_DETACHED] = detached
    out_f[F_XMIN], out_f[F_XMAX] = min(xmin, y[0]), max(xmax, y[0])
    out_f[F_LNV] = np.log(entrainment.growth(Z, max(x_f, y[0]))[0])
    geo = end_geometry(x0, y[0], l, H, PL[PL_TOE], T)
    for k in range(outcome.N_GEOMETRY):
        out_f[F_GEO + k] = geo[k]
    out_i[I_CODE], out_i[I_REV], out_i[I_HANDOFF], out_i[I_STEPS], out_i[I_REJECTED] = counts
    out_i[I_PHASE] = phase_at(y[0], l, T)


@numba.njit(**_NJ)
def _member(kid, track, c0, T, B, PL, Z, D, rtol, step_budget, PX, PT, PV, out_f, out_i):
    """Dormand-Prince 5(4) for one member with the batch rules (module docstring), between the
    events of its plan (``PL``, :data:`PL_XLO` ...; ``B`` the landing points, :mod:`runout.plan`).

    ``Z``: the member's zone table (:func:`runout.entrainment.zone_table`; ``None``: a constant
    mass); the mass law adds ``E_join - E_in`` as a fifth state, outside the error norm.
    ``D``: ``None`` where no member of the batch deposits (a specialisation without the
    deposition's branch, :func:`runout.entrainment.law_rates`), else any array.
    ``PX``: centroid positions [m], ascending, where the member's passages are recorded: the
    time of the first passage goes to ``PT`` (NaN: never) and the greatest speed of any
    passage to ``PV`` [m/s], both on the step's Hermite interpolant (empty: none).  The outputs
    go to the rows ``out_f``, ``out_i``."""
    numba.literally(kid)
    c = entrainment.mass_constants(Z, c0)  # the constants that follow the mass change in a copy
    y, y_new, K, atol, prev = np.zeros(5), np.zeros(5), np.zeros((7, 5)), np.empty(4), np.zeros((4, 4))
    s, code, checked, E0, Ep0, tol_b, tr_start = _start(kid, track, c, T, PL, rtol, y, atol)
    ns = 4 + entrainment.mass_states(Z)  # the state: x, v, E_coll, E_fr (and E_join - E_in)
    t_max, nb, last_b, x0 = c[rheo.C_t_max], B.shape[0], PL[PL_NEVER], PL[PL_X0]
    t, h, rt, aiming, steps, rejected, reversals, handoff = 0.0, 1e-2, rtol, False, 0, 0, 0, 0
    vmax, trmax, max_dev, xmin, xmax, x_f, detached = abs(y[1]), max(0.0, tr_start), 0.0, x0, x0, x0, 0.0
    b_aims, h_resume, x_clamp, b_side, b_target = 0, 0.0, 0.0, 1.0, 0.0
    ph, have_prev, rising, px_f = 0.0, False, True, x0
    if code == outcome.RUNNING:
        K[0, 0] = y[1]
        K[0, 1], K[0, 2], K[0, 3], K[0, 4], _e, _tr, _dt = _deriv_grow_call(kid, track, y[0], y[1], s, c, c0, T, Z, D, x_f)
    while code == outcome.RUNNING:
        if steps >= step_budget:
            handoff = 1
            break
        hh = min(h, t_max - t)
        vs, e_new, tr_new, det_new = _stages(kid, track, y, K, y_new, hh, s, c, c0, T, Z, D, x_f, ns, b_aims, x_clamp, b_side)
        err, h_stiff = _error(y, y_new, K, hh, vs, atol, rt)
        steps += 1
        factor = min(5.0, max(0.2, 0.9 * max(err, 1e-10) ** -0.2))
        if b_aims < 4 and err < 1e3 and nb > 0:
            hit, side, bk, th = _boundary_hit(B, y, y_new, K, hh, tol_b)
            if hit:
                b_side, b_target, x_clamp = side, bk, bk - side * tol_b
                if b_aims == 0:
                    h_resume = hh * min(factor, 1.0)
                h = hh * max(th, 1e-6) * (1.0 + 1e-9)
                b_aims += 1
                continue
        if hh > 2.0 * h_stiff:
            err = max(err, 1.1)
            factor = min(factor, h_stiff / hh)
        if err > 1.0:
            rejected += 1
            h = hh * max(factor, 0.2)
            continue
        sv = s * y_new[1]
        crossed = sv < 0.0
        landed = (aiming or crossed) and abs(sv) <= 1e-7 * max(1.0, vmax)
        if crossed and not landed:
            th = _first_root(s * y[1], s * K[0, 1], sv, s * K[6, 1], hh)
            h = hh * max(th, 1e-6) * (1.0 + 1e-9)
            aiming = True
            continue
        # accepted step: maxima inside it
        vmax = _speed_max(y, y_new, K, hh, s, vmax)
        xmin, xmax = min(xmin, y_new[0]), max(xmax, y_new[0])
        if track >= 0:
            trmax = _track_max(kid, track, y, y_new, K, hh, c, c0, T, Z, x_f, tr_new, trmax, tr_start, rising, have_prev, prev, ph, px_f)
            rising, tr_start, ph, px_f, have_prev = tr_new >= tr_start, tr_new, hh, x_f, True
        if s > 0 and not checked and y[0] <= last_b < y_new[0]:
            checked = True
            ends, t, x_f, max_dev = _never_stop_end(kid, y, y_new, K, hh, ns, c, c0, T, Z, last_b, t, x_f, max_dev, E0)
            if ends:  # ended exactly where the block moves wholly onto the last segment
                code = outcome.NEVER_STOPS
                break
        if PX.shape[0] > 0:
            _passages(y, y_new, K, hh, t, PX, PT, PV)
        for cc in range(ns):
            y[cc] = y_new[cc]
            K[0, cc] = K[6, cc]
        t = t + hh
        x_f = max(x_f, y[0])
        max_dev = max(max_dev, abs(e_new + 0.5 * c[rheo.C_m0] * y[1] * y[1] + y[2] + y[3] + y[4] - E0))
        detached = max(detached, det_new)
        on_b = b_aims > 0
        b_aims = 0
        if on_b and abs(y[0] - b_target) <= 2.0 * tol_b:
            if (b_side > 0 and b_target == PL[PL_XHI]) or (b_side < 0 and b_target == PL[PL_XLO]):
                y[0] = b_target
                code = outcome.OFF_PATH
                break
            # on the boundary: the forces of the far side start the next step
            K[0, 1], K[0, 2], K[0, 3], K[0, 4], _e, _tr, _dt = _deriv_grow_call(kid, track, b_target + b_side * tol_b, y[1], s, c, c0, T, Z, D, x_f)
        if landed:
            aiming = False
            code, s_new, max_dev = _landed(kid, y, c, c0, T, Z, x_f, s, max_dev, E0)
            if code != outcome.RUNNING:
                break
            reversals += 1 if s_new != s else 0
            s, h = s_new, 1e-3
            if rt == rtol:  # the motion restarts from rest: from here on, RESTART_TIGHTEN x rtol
                rt = rtol * RESTART_TIGHTEN
                for cc in range(4):
                    atol[cc] *= RESTART_TIGHTEN
            K[0, 0] = y[1]
            K[0, 1], K[0, 2], K[0, 3], K[0, 4], _e, _tr, _dt = _deriv_grow_call(kid, track, y[0], y[1], s, c, c0, T, Z, D, x_f)
            continue
        if t >= t_max * (1 - 1e-12):
            code = outcome.T_MAX
            break
        h = min(hh * factor, max(h_stiff, hh * 0.2))
        if on_b:
            h = max(h, h_resume)  # the size the step had before it was shortened
            h_resume = 0.0
    _finish(kid, c0, T, PL, Z, y, out_f, out_i, t, vmax, trmax, max_dev, E0, Ep0, detached, xmin, xmax, x_f,
            (code, reversals, handoff, steps, rejected))


@numba.njit(parallel=True, **_NJ)
def _members(kid, track, P, TAB, TOFF, TNV, BND, BOFF, BNB, PLAN, rtol, step_budget, res_f, res_i, PXS, PTS, PVS, POFF, PNN, ZM, DEP):
    numba.literally(kid)
    for i in numba.prange(P.shape[0]):
        T = TAB[:, TOFF[i]:TOFF[i] + TNV[i]]
        B = BND[BOFF[i]:BOFF[i] + BNB[i]]
        a, b = POFF[i], POFF[i] + PNN[i]
        if ZM is None:  # a constant mass: a specialisation of its own (the branch is pruned at compile time)
            _member(kid, track, P[i], T, B, PLAN[i], None, None, rtol, step_budget, PXS[a:b], PTS[a:b], PVS[a:b], res_f[i], res_i[i])
        elif DEP is None:  # no member deposits: the law without deposition's branch (pruned as above)
            _member(kid, track, P[i], T, B, PLAN[i], ZM[i], None, rtol, step_budget, PXS[a:b], PTS[a:b], PVS[a:b], res_f[i], res_i[i])
        else:
            _member(kid, track, P[i], T, B, PLAN[i], ZM[i], DEP[i], rtol, step_budget, PXS[a:b], PTS[a:b], PVS[a:b], res_f[i], res_i[i])


_ENTRY: dict = {}


def _run_members(kid, *args):
    """:func:`_members` for dispatch id ``kid``.  Numba compiles (or loads from its cache) one
    specialisation per id and per kind of its last two arguments (the zone tables, or ``None``:
    no entrainment; the same tables where a member deposits, or ``None``); a call from Python
    first types ``kid`` as a plain integer, which the dispatcher must reject before it retries
    with the literal, so the specialisation found is kept, under both keys, and called
    directly from then on."""
    key = (kid, args[-2] is None, args[-1] is None)
    fn = _ENTRY.get(key)
    if fn is not None:
        return fn(kid, *args)
    _members(kid, *args)
    if not numba.config.DISABLE_JIT:
        want = (numba.typeof(args[-2]), numba.typeof(args[-1]))
        for sig, cres in _members.overloads.items():
            if isinstance(sig[0], types.IntegerLiteral) and sig[0].literal_value == kid and tuple(sig[-2:]) == want:
                _ENTRY[key] = cres.entry_point
    return None


def integrate(rh, P: np.ndarray, profiles, index: np.ndarray, rtol: float, step_budget: int, passages=None, zones=None):
    """Every member (rows of the constants ``P``, :func:`runout.rheology.pack`) on its path
    ``profiles[index[i]]`` (:class:`runout.geometry.Profile`), by the compiled stepper.

    Returns ``(res_f, res_i)``: per member the float outputs ``t, x, v, E_coll, E_fr, vmax,
    tracked maximum, energy residual`` and the six rows of :func:`runout.outcome.end_geometry`;
    the integer outputs ``end code, reversals, handed_off, steps, rejected steps, final phase``.

    ``passages``: per member, centroid positions [m] (ascending) at which to record the first
    passage time [s] and the greatest passage speed [m/s]; then a third value is returned,
    ``(times, speeds)`` as lists of arrays (NaN and 0 where the member never passed).

    ``zones``: ``(tables, which)``, zone tables (:func:`runout.entrainment.zone_table`) and for
    each member the index of its own; or ``None`` (no entrainment).  ``res_f[:, F_LNV]`` is
    ``ln(V / V0)`` at the end.  The steps land on the zones' edges, and the never-stop rule
    waits until the last one lies behind.

    Parameters
    ----------
    rh : runout.rheology.Rheology
        The rheology.
    P : numpy.ndarray
        The members' packed constants, one row each [SI].
    profiles : sequence of runout.geometry.Profile
        The paths.
    index : numpy.ndarray
        Each member's path, an index into ``profiles`` [-].
    rtol : float
        Relative tolerance of the embedded Runge-Kutta pair [-].
    step_budget : int
        Most steps a member may take [-].
    passages : sequence of numpy.ndarray, optional
        Per member, centroid positions [m] at which to record passage times and speeds.
    zones : tuple, optional
        ``(tables, which)``: the zone tables and each member's one; None: no entrainment.

    Returns
    -------
    tuple
        ``(res_f, res_i)``, or ``(res_f, res_i, (times [s], speeds [m/s]))`` with ``passages``.
    """
    n = P.shape[0]
    nz = max((z.shape[1] for z in zones[0]), default=0) if zones is not None else 0
    if nz:
        padded = np.zeros((len(zones[0]), entrainment.N_ZROWS, nz))
        for u, z in enumerate(zones[0]):
            padded[u, :, :z.shape[1]] = z
            padded[u, entrainment.Z_A:entrainment.Z_C + 1, z.shape[1]:] = np.inf  # padding: zones never reached
        which = np.asarray(zones[1], dtype=np.int64)
        ZM = np.ascontiguousarray(padded[which])
    else:
        ZM = None
    index = np.asarray(index, dtype=np.int64)
    tables = [p.table for p in profiles]
    nv = np.array([t.shape[1] for t in tables], dtype=np.int64)
    toff = np.concatenate([[0], np.cumsum(nv)[:-1]]).astype(np.int64)
    TAB = np.ascontiguousarray(np.concatenate(tables, axis=1))
    # the plan depends on the block length and the zones: one per (path, l, zone table) (runout.plan)
    l = P[:, rheo.C_l]
    table_edges = [entrainment.edges(z) for z in zones[0]] if nz else [None]
    keys = np.stack([index.astype(float), l, which.astype(float) if nz else np.zeros(n)], axis=1)
    uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
    plans = [plan_of(profiles[int(k)], float(lk), table_edges[int(e)]) for k, lk, e in uniq]
    lists = [pl.landings for pl in plans]
    sizes = np.array([b.size for b in lists], dtype=np.int64)
    offs = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
    BND = np.concatenate(lists) if lists else np.zeros(0)
    inverse = inverse.reshape(-1)
    PLAN = np.zeros((n, N_PL))
    PLAN[:, PL_XLO] = np.array([pl.x_lo for pl in plans], dtype=float)[inverse]
    PLAN[:, PL_XHI] = np.array([pl.x_hi for pl in plans], dtype=float)[inverse]
    PLAN[:, PL_NEVER] = np.array([pl.never_from for pl in plans], dtype=float)[inverse]
    PLAN[:, PL_X0] = np.array([p.start for p in profiles], dtype=float)[index]
    PLAN[:, PL_TOE] = np.array([p.toe for p in profiles], dtype=float)[index]
    res_f = np.zeros((n, N_F))
    res_i = np.zeros((n, N_I), dtype=np.int64)
    if passages is None:
        PXS, PNN = np.zeros(0), np.zeros(n, dtype=np.int64)
    else:
        PXS = np.ascontiguousarray(np.concatenate([np.asarray(p, dtype=float) for p in passages]) if n else np.zeros(0))
        PNN = np.array([len(p) for p in passages], dtype=np.int64)
    POFF = np.concatenate([[0], np.cumsum(PNN)[:-1]]).astype(np.int64)
    PTS, PVS = np.full(PXS.size, np.nan), np.zeros(PXS.size)
    track = next(iter(rh.maxima.values())).term if rh.maxima else -1  # at most one (runout.rheology.register)
    _run_members(rh.dispatch_id, track, np.ascontiguousarray(P, dtype=float), TAB, np.ascontiguousarray(toff[index]), np.ascontiguousarray(nv[index]),
                 np.ascontiguousarray(BND, dtype=float), np.ascontiguousarray(offs[inverse]), np.ascontiguousarray(sizes[inverse]),
                 PLAN, float(rtol), int(step_budget), res_f, res_i, PXS, PTS, PVS, POFF, PNN, ZM,
                 ZM if ZM is not None and np.any(ZM[:, entrainment.Z_E] < 0.0) else None)  # deposition compiled only where a rate is negative
    if passages is None:
        return res_f, res_i
    cuts = np.concatenate([[0], np.cumsum(PNN)])
    return res_f, res_i, ([PTS[cuts[k]:cuts[k + 1]] for k in range(n)], [PVS[cuts[k]:cuts[k + 1]] for k in range(n)])


def motion_function(rh, c, T):
    """``f(x, v, s) -> (dv/dt, F_coll u, F_fr u, ..., inertia, Ep)``: :func:`_deriv` of ``rh`` for one
    member's constants ``c`` and path table ``T``, callable from Python at about 1 us a call
    (the single-run engine's right-hand side on long paths).

    The compiled overload is taken directly: a Python call that goes through the literal
    dispatch of ``kid`` costs about 25 ms.

    Parameters
    ----------
    rh : runout.rheology.Rheology
        The rheology.
    c : numpy.ndarray
        The member's packed constants (:func:`runout.rheology.pack`).
    T : numpy.ndarray
        The path's table (:attr:`runout.geometry.Profile.table`).

    Returns
    -------
    callable
        ``f(x [m], v [m/s], s [-])`` returning the derivative and the terms of :func:`_deriv`.
    """
    kid = rh.dispatch_id
    c, T = np.ascontiguousarray(c, dtype=float), np.ascontiguousarray(T, dtype=float)
    _deriv(kid, -1, float(T[ROW_S, 0]), 0.0, 1.0, c, T)  # compiles, or loads from the cache
    entry = next(cres.entry_point for sig, cres in _deriv.overloads.items()
                 if getattr(sig[0], "literal_value", None) == kid and sig[5] == numba.typeof(c) and sig[6] == numba.typeof(T))

    def f(x, v, s):
        return entry(kid, -1, x, v, s, c, T)

    return f


def terms(rh, x, u, c, T):
    """The compiled kernel of ``rh`` at scalars ``(x, u)`` for constants ``c`` and path table ``T`` (tests).

    Parameters
    ----------
    rh : runout.rheology.Rheology
        The rheology (its dispatch id chooses the kernel).
    x : float
        The block's centroid on the path [m].
    u : float
        Its speed [m/s].
    c : array_like
        The run's constants (:mod:`runout.rheology`'s layout).
    T : array_like
        The path table.

    Returns
    -------
    tuple of float
        :data:`runout.rheology.TERMS` at ``(x, u)``, in their units.
    """
    return _terms(rh.dispatch_id, float(x), float(u), np.ascontiguousarray(c, dtype=float), np.ascontiguousarray(T))
