"""Compiled (Numba) path of the batch solver: the force balance and a per-member integrator.

The equations are not copied: :func:`_force_terms` calls the functions of
:mod:`runout.physics` and :mod:`runout.geometry` themselves (compiled through
``runout._jit.jitable``).  What is written here again is their assembly into the force
balance of :func:`runout.models.general_terms` and :func:`runout.models.voellmy_terms`
(standard G-M: no dilation, no limit switches) and the batch solver's integration rules
(:mod:`runout.batch`); :func:`rhs` and :func:`shear_zone_thickness` expose the assembly
so that ``tests/test_fast.py`` holds it equal to the NumPy kernels, and
``tests/test_batch.py`` holds both integrators to the single-run engine.  Without Numba,
:data:`AVAILABLE` is False and the batch solver uses its NumPy integrator.
"""

from __future__ import annotations

import numpy as np

from ._dopri import A as _BATCH_A, B as _BATCH_B, E as _BATCH_E
from .geometry import planes_cos_mean_sc, planes_slope_sc
from .params import SI
from .physics import (
    dispersive_coefficient,
    dispersive_thickness,
    friction_coulomb,
    friction_general,
    pore_pressure,
    splitting_r,
    splitting_r_over_v,
    thicknesses,
)

try:  # pragma: no cover - depends on the environment
    import numba

    # The GNU OpenMP layer aborts a process that forks after using it (multiprocessing's
    # default on Linux); Numba's own work-queue layer does not.
    numba.config.THREADING_LAYER = "workqueue"
    AVAILABLE = True
except ImportError:  # pragma: no cover
    numba = None
    AVAILABLE = False

FIELDS = ("theta", "alpha", "L", "l", "eta", "v_crit", "a_i", "rho_s", "d_p", "phi", "rho_b", "g", "lam", "H",
          "rho_s_zone", "y_ref", "C_coll", "gamma_w", "d_w", "Omega", "tan_phi_b", "m0", "K")


def supported(p: SI) -> bool:
    """Whether the compiled kernels apply (Numba present, standard G-M terms)."""
    return AVAILABLE and not p.dilated and p.split and p.s_s_frozen is None


def pack(p: SI, Mbar) -> np.ndarray:
    """Member constants as one ``(ROWS, N)`` array: the fields of :data:`FIELDS`, ``Mbar``, ``t_max``, ``v0``, then derived constants."""
    n_shape = np.shape(p.theta)
    rows = [np.asarray(getattr(p, f), dtype=float) for f in FIELDS]
    theta, alpha = np.asarray(p.theta, float), np.asarray(p.alpha, float)
    q1l2 = dispersive_coefficient(p.a_i, p.rho_s, p.d_p, p.phi, p.rho_b, p.g, 1.0) * p.lam**2
    rows += [np.asarray(Mbar, float), np.asarray(p.t_max, float), np.asarray(p.v0, float), np.sin(theta), np.cos(theta), np.sin(alpha), np.cos(alpha), np.asarray(q1l2, float)]
    return np.ascontiguousarray(np.vstack([np.broadcast_to(r, n_shape) for r in rows]))


T_MAX, V0, SIN_T, COS_T, SIN_A, COS_A, Q1L2 = range(len(FIELDS) + 1, len(FIELDS) + 8)
# stiffness limit: the next step is held to h |da/dv| <= STIFF_HRHO, and a step beyond twice
# that (past the real stability limit of Dormand-Prince 5(4), about 3.3) is rejected
STIFF_HRHO = 1.5
# A member that comes to rest and moves again (slide-back, or a restart down-path) passes
# the error of each stop on to the next; after its first restart it is integrated at this
# fraction of rtol (measured: without it, members that stop a hundred times close their
# energy budget only to ~2e-4 at rtol 1e-6).
RESTART_TIGHTEN = 0.1
GRID = 400  # speeds of the never-stop check, as runout.solver.NEVER_STOP_GRID
MESSAGES = {
    0: "",
    1: "static resistance holds at the start: the mass does not move",
    2: "at rest: static resistance holds",
    3: "the mass never stops on slope 2: the net force is not negative at every speed below the entry speed",
    4: "t_max reached while the mass was still moving",
}

if AVAILABLE:  # pragma: no branch

    @numba.njit(cache=True)
    def _force_terms(general, x, u, P, i):
        """``(F_drive, F_fr, F_coll, inertia)`` of member ``i`` at travel ``x``, speed ``u`` along the motion."""
        L, l = P[2, i], P[3, i]
        rho_b, g, H, gamma_w, d_w, Omega, tan_phi_b, m0 = P[10, i], P[11, i], P[13, i], P[17, i], P[18, i], P[19, i], P[20, i], P[21, i]
        cb = planes_cos_mean_sc(x, P[COS_T, i], P[COS_A, i], L, l)
        F_drive = -m0 * g * planes_slope_sc(x, P[SIN_T, i], P[SIN_A, i], L, l)
        p_w = pore_pressure(gamma_w, H, d_w, cb)
        if not general:
            return F_drive, friction_coulomb(m0, g, cb, p_w, Omega, tan_phi_b), P[23, i] * u * u, m0
        eta, v_crit, d_p = P[4, i], P[5, i], P[8, i]
        rho_sz, y_ref, C, K = P[14, i], P[15, i], P[16, i], P[22, i]
        # r is odd in the speed (eq. 6 with a signed argument): for u < 0, reached only inside
        # a trial step that overshoots a stop, this continues the forces smoothly through
        # v = 0, so the step's error estimate and the interpolated stop do not see the kink
        # of |v|.  Physical states have u >= 0 and are unaffected.
        r = np.copysign(splitting_r(u, eta, v_crit), u)
        q1l2 = P[Q1L2, i] / cb  # eq. 10: Q1 is inversely proportional to cos(zeta)
        b, _db, _capped = dispersive_thickness(u, q1l2, y_ref, H - (rho_sz / rho_b) * d_p)
        s_b, _s_s = thicknesses(r, b, H, rho_b, rho_sz)
        F_coll = 0.0
        if C > 0.0:
            v_over_ss = (rho_sz / rho_b) / (splitting_r_over_v(u, eta, v_crit) * (H - b))
            F_coll = C * v_over_ss**2
        F_fr = friction_general(rho_b, g, s_b, Omega, cb, 1.0 - r, p_w, tan_phi_b)
        return F_drive, F_fr, F_coll, m0 + K

    @numba.njit(cache=True)
    def _ss(x, u, P, i):
        L, l, eta, v_crit = P[2, i], P[3, i], P[4, i], P[5, i]
        d_p, rho_b, H, rho_sz, y_ref = P[8, i], P[10, i], P[13, i], P[14, i], P[15, i]
        cb = planes_cos_mean_sc(x, P[COS_T, i], P[COS_A, i], L, l)
        r = splitting_r(u, eta, v_crit)
        q1l2 = P[Q1L2, i] / cb
        b, _db, _capped = dispersive_thickness(u, q1l2, y_ref, H - (rho_sz / rho_b) * d_p)
        return thicknesses(r, b, H, rho_b, rho_sz)[1]

    @numba.njit(cache=True)
    def _deriv(general, x, v, s, P, i):
        """``(dv/dt, F_coll u, F_fr u)`` at ``(x, v)`` moving in direction ``s``; ``dx/dt = v``."""
        u = s * v  # speed along the motion; >= 0 except past a stop inside a trial step
        F_drive, F_fr, F_coll, inertia = _force_terms(general, x, u, P, i)
        return (F_drive - s * (F_fr + F_coll)) / inertia, F_coll * u, F_fr * u

    @numba.njit(cache=True)
    def _deriv_into(general, y, s, P, i, K, row):
        K[row, 0] = y[1]
        K[row, 1], K[row, 2], K[row, 3] = _deriv(general, y[0], y[1], s, P, i)

    @numba.njit(cache=True)
    def _forces_loop(general, x, v, s, P, out):
        for i in range(x.shape[0]):
            out[0, i] = v[i]
            out[1, i], out[2, i], out[3, i] = _deriv(general, x[i], v[i], s[i], P, i)

    @numba.njit(cache=True)
    def _shear_zone(x, u, cols, P, out):
        for k in range(x.shape[0]):
            out[k] = _ss(x[k], u[k], P, cols[k])

    @numba.njit(cache=True)
    def _herm(y0, d0, y1, d1, h, th):
        th2 = th * th
        th3 = th2 * th
        return (2 * th3 - 3 * th2 + 1) * y0 + (th3 - 2 * th2 + th) * h * d0 + (-2 * th3 + 3 * th2) * y1 + (th3 - th2) * h * d1

    @numba.njit(cache=True)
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

    # Dormand-Prince 5(4), the same tableau as runout.batch
    _A = np.zeros((6, 6))
    for _st in range(1, 6):
        _A[_st, :_st] = _BATCH_A[_st]
    _B = np.array(_BATCH_B[:6])
    _E = np.array(_BATCH_E)

    @numba.njit(cache=True)
    def _step_ss_max(y0, k0, y1, k1, h, P, i):
        """Largest s_s on one step: 9 Hermite samples of (x, v), refined by a parabola."""
        best, jbest = -1.0, 0
        vals = np.empty(9)
        for q in range(9):
            thq = q / 8.0
            vals[q] = _ss(_herm(y0[0], k0[0], y1[0], k1[0], h, thq), abs(_herm(y0[1], k0[1], y1[1], k1[1], h, thq)), P, i)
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

    @numba.njit(cache=True)
    def _member(general, P, i, rtol, step_budget, res_f, res_i):
        """Dormand-Prince 5(4) for member ``i`` with the batch solver's rules (see runout.batch)."""
        theta, alpha, L, l, H, g, m0 = P[0, i], P[1, i], P[2, i], P[3, i], P[13, i], P[11, i], P[21, i]
        t_max, v0 = P[T_MAX, i], P[V0, i]
        b2 = L + 0.5 * l
        atol = np.empty(4)
        atol[0] = 1e-3 * rtol * max(L, l)
        atol[1] = 1e-3 * rtol * 10.0
        e_scale = max(m0 * g * max(L * np.sin(theta), H), 1.0)
        atol[2] = 1e-2 * rtol * e_scale
        atol[3] = atol[2]
        rt = rtol
        y = np.zeros(4)
        y[1] = v0
        t, s = 0.0, 1.0
        stopped, never, handoff, code, reversals, rejected = 0, 0, 0, 0, 0, 0
        vmax, ssmax = abs(v0), 0.0
        if v0 == 0.0:
            F_drive, F_fr, F_coll, _in = _force_terms(general, 0.0, 0.0, P, i)
            if abs(F_drive) <= F_fr + F_coll:
                stopped, code = 1, 1
            else:
                s = 1.0 if F_drive > 0 else -1.0
        K = np.empty((7, 4))
        y_new = np.empty(4)
        h, aiming, checked3, steps = 1e-2, False, False, 0
        b1, tol_b, b_aims, h_resume = L - 0.5 * l, 1e-9 * max(L, l), 0, 0.0
        ss_start = _ss(0.0, abs(v0), P, i) if general else 0.0
        py0, pk0, py1, pk1 = np.zeros(4), np.zeros(4), np.zeros(4), np.zeros(4)
        ph, have_prev, rising = 0.0, False, True
        if code == 0:
            _deriv_into(general, y, s, P, i, K, 0)
        while code == 0:
            if steps >= step_budget:
                handoff = 1
                break
            hh = min(h, t_max - t)
            for st in range(1, 6):  # stages 2-6; the energies do not feed back, so only x and v
                ax, av = 0.0, 0.0
                for j in range(st):
                    ax += _A[st, j] * K[j, 0]
                    av += _A[st, j] * K[j, 1]
                xs, vs = y[0] + hh * ax, y[1] + hh * av
                K[st, 0] = vs
                K[st, 1], K[st, 2], K[st, 3] = _deriv(general, xs, vs, s, P, i)
            for c in range(4):
                acc = 0.0
                for j in range(6):
                    acc += _B[j] * K[j, c]
                y_new[c] = y[c] + hh * acc
            _deriv_into(general, y_new, s, P, i, K, 6)
            # stiffness: |da/dv| from the last two stages, both at t + h (the estimate with which the
            # DOPRI5 code of Hairer and Wanner detects stiffness); near the stability limit of the
            # explicit pair its error estimate is unreliable
            dv6 = abs(y_new[1] - vs)
            h_stiff = STIFF_HRHO * dv6 / abs(K[6, 1] - K[5, 1]) if K[6, 1] != K[5, 1] and dv6 > 0.0 else np.inf
            err = 0.0
            for c in range(4):
                e = 0.0
                for j in range(7):
                    e += _E[j] * K[j, c]
                sc = atol[c] + rt * max(abs(y[c]), abs(y_new[c]))
                err += (hh * e / sc) ** 2
            err = np.sqrt(err / 4.0)
            if not np.isfinite(err):
                err = 1e10
            steps += 1
            factor = min(5.0, max(0.2, 0.9 * max(err, 1e-10) ** -0.2))
            # the path averages have kinks at the phase boundaries: a step that crosses one
            # is shortened to end on it (whatever its error), so that no step straddles a kink
            hit = False
            if b_aims < 4 and err < 1e3:
                for bk in (b1, b2):
                    d0, d1 = y[0] - bk, y_new[0] - bk
                    if d0 * d1 < 0.0 and abs(d0) > tol_b and abs(d1) > tol_b:
                        sg = 1.0 if d1 > 0.0 else -1.0
                        th = _first_root(-sg * d0, -sg * K[0, 0], -sg * d1, -sg * K[6, 0], hh)
                        if b_aims == 0:
                            h_resume = hh * min(factor, 1.0)
                        h = hh * max(th, 1e-6) * (1.0 + 1e-9)
                        hit = True
                        break
            if hit:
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
            vm = max(abs(y[1]), abs(y_new[1]))
            if s * K[0, 1] > 0 and s * K[6, 1] < 0:
                for q in range(33):
                    vm = max(vm, abs(_herm(y[1], K[0, 1], y_new[1], K[6, 1], hh, q / 32.0)))
            vmax = max(vmax, vm)
            if general:
                # s_s at the step's end; where it starts to fall after rising, a local maximum
                # lies in this step or the previous one: both are sampled on their Hermite
                # interpolants (and the first step, which may start at a maximum)
                ss_end = _ss(y_new[0], abs(y_new[1]), P, i)
                ssmax = max(ssmax, ss_end)
                if ss_end < ss_start and (rising or not have_prev):
                    ssmax = max(ssmax, _step_ss_max(y, K[0], y_new, K[6], hh, P, i))
                    if have_prev:
                        ssmax = max(ssmax, _step_ss_max(py0, pk0, py1, pk1, ph, P, i))
                rising = ss_end >= ss_start
                ss_start = ss_end
                for c in range(4):
                    py0[c], pk0[c], py1[c], pk1[c] = y[c], K[0, c], y_new[c], K[6, c]
                ph = hh
                have_prev = True
            x_old = y[0]
            if s > 0 and alpha < 0 and not checked3 and x_old <= b2 < y_new[0]:
                checked3 = True
                for q in range(GRID):
                    u = abs(y_new[1]) * q / (GRID - 1)
                    F_drive, F_fr, F_coll, _in = _force_terms(general, b2 + l, u, P, i)
                    if F_drive - F_fr - F_coll >= 0.0:
                        never = 1
                        break
                if never:
                    th = _first_root(b2 - y[0], -K[0, 0], b2 - y_new[0], -K[6, 0], hh)
                    for c in range(1, 4):
                        y_new[c] = _herm(y[c], K[0, c], y_new[c], K[6, c], hh, th)
                    y_new[0] = b2
                    y[:] = y_new
                    t = t + th * hh
                    code = 3
                    break
            for c in range(4):
                y[c] = y_new[c]
                K[0, c] = K[6, c]
            t = t + hh
            on_b = b_aims > 0
            b_aims = 0
            if landed:
                y[1] = 0.0
                aiming = False
                F_drive, F_fr, F_coll, _in = _force_terms(general, y[0], 0.0, P, i)
                if abs(F_drive) <= F_fr + F_coll:
                    stopped, code = 1, 2
                    break
                s_new = 1.0 if F_drive > 0 else -1.0
                if s_new != s:
                    reversals += 1
                s = s_new
                h = 1e-3
                if rt == rtol:  # the motion restarts from rest: from here on, RESTART_TIGHTEN x rtol
                    rt = rtol * RESTART_TIGHTEN
                    for c in range(4):
                        atol[c] *= RESTART_TIGHTEN
                _deriv_into(general, y, s, P, i, K, 0)
                continue
            if t >= t_max * (1 - 1e-12):
                code = 4
                break
            h = min(hh * factor, max(h_stiff, hh * 0.2))
            if on_b:
                h = max(h, h_resume)  # the size the step had before it was shortened
                h_resume = 0.0
        res_f[i, 0], res_f[i, 1], res_f[i, 2], res_f[i, 3], res_f[i, 4] = t, y[0], y[1], y[2], y[3]
        res_f[i, 5], res_f[i, 6] = vmax, ssmax
        res_i[i, 0], res_i[i, 1], res_i[i, 2], res_i[i, 3], res_i[i, 4] = stopped, never, reversals, handoff, code
        res_i[i, 5], res_i[i, 6] = steps, rejected

    @numba.njit(cache=True, parallel=True)
    def _members(general, P, rtol, step_budget, res_f, res_i):
        for i in numba.prange(P.shape[1]):
            _member(general, P, i, rtol, step_budget, res_f, res_i)


def integrate(model: str, P: np.ndarray, rtol: float, step_budget: int):
    """Every member of the packed array ``P`` (see :func:`pack`) integrated by compiled code.

    Returns ``(res_f, res_i)``: per member ``t, x, v, E_coll, E_fr, vmax, s_s,max`` and
    ``stopped, never_stops, reversals, handed_off, message code, steps, rejected steps``.
    """
    n = P.shape[1]
    res_f = np.zeros((n, 7))
    res_i = np.zeros((n, 7), dtype=np.int64)
    _members(model == "general", P, float(rtol), int(step_budget), res_f, res_i)
    return res_f, res_i


def shear_zone_thickness(x, u, cols, P) -> np.ndarray:
    """``s_s`` [m] at travel ``x`` and speed ``u`` of member ``cols`` (flat arrays), as :func:`runout.models.shear_zone`."""
    out = np.empty(x.shape[0])
    _shear_zone(np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(u, dtype=float), np.ascontiguousarray(cols, dtype=np.int64), P, out)
    return out


def rhs(model: str, x, v, s, P) -> np.ndarray:
    """``(v, a, F_coll |v|, F_fr |v|)`` for every member, shape ``(4, N)``."""
    out = np.empty((4, x.shape[0]))
    x, v, s = (np.ascontiguousarray(a, dtype=float) for a in (x, v, s))
    _forces_loop(model == "general", x, v, s, P, out)
    return out
