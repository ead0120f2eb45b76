"""Many members at once: adaptive integration over parameter sets.

Every member gets a Dormand-Prince 5(4) pair with its own step size and error control,
stop events located by stepping onto the root of the cubic Hermite interpolant of ``v``,
and the single-run engine's rest, slide-back and never-stop rules (the never-stop rule is
the engine's own function).  Two paths: by default the compiled per-member integrator of
:mod:`runout.fast` (Numba, members spread over the cores, forces assembled from the
functions of :mod:`runout.physics` and :mod:`runout.geometry`); with ``compiled=False``
or without Numba, :func:`_integrate_numpy`, which advances all members together with the
NumPy kernels of :mod:`runout.models`.  Both follow the same step rules: a step that
would cross a phase boundary (a kink of the path averages) is shortened to end on it,
trial steps past a stop see the forces continued smoothly (``continued=True``), and the
next step is held to ``h |da/dv| <= 1.5`` where the equation turns stiff, and a member
is integrated at ``rtol / 10`` after its first restart from rest.  The two are
tested against each other and both against the single-run engine.  Summaries carry the
keys of ``runout run --json``; :func:`run_columns` returns them as columns.

Limits: a dilated shear zone (``rho_s_zone < rho_b``) is refused (its inertia is
singular at rest and needs the single-run engine's ``v_eps`` treatment).
"""

from __future__ import annotations

from dataclasses import fields
from operator import itemgetter
from typing import Sequence

import numpy as np

from . import fast, physics
from ._dopri import A as _A, B as _B, E as _E
from .geometry import TwoPlanes
from .models import get_model
from .params import SI, SPECS, Params, ParameterError, member_params, to_si, validate_columns
from .solver import never_stops_on_slope2

_SI_FIELDS = [f.name for f in fields(SI)]


def member_columns(params: Sequence[Params]) -> dict[str, np.ndarray]:
    """The user-unit values of validated parameter sets as float columns (none -> NaN)."""
    plain = [k for k in SPECS if not SPECS[k].optional]
    cols = dict(zip(plain, np.array([itemgetter(*plain)(m.values) for m in params], dtype=float).T))
    for k in SPECS:
        if SPECS[k].optional:
            cols[k] = np.array([np.nan if m.values[k] is None else m.values[k] for m in params], dtype=float)
    return cols


def columns_si(cols: dict[str, np.ndarray]) -> SI:
    """One :class:`SI` with arrays over members from validated columns (:func:`runout.params.validate_columns`)."""
    p = to_si(cols)
    if p.dilated:
        raise ParameterError("the batch solver does not support a dilated shear zone (rho_s_zone < rho_b); use runout.simulate")
    return p


def stack_si(params: Sequence[Params]) -> SI:
    """One :class:`SI` whose fields are arrays over members."""
    return columns_si(validate_columns(member_columns(params)))


def _take(p: SI, idx, shape=None) -> SI:
    """Members ``idx`` of a stacked :class:`SI` (optionally reshaped for broadcasting)."""
    out = {}
    for name in _SI_FIELDS:
        v = getattr(p, name)
        if isinstance(v, np.ndarray):
            v = v[idx]
            if shape is not None:
                v = v.reshape(shape)
        out[name] = v
    return SI(**out)


def _path(p: SI) -> TwoPlanes:
    return TwoPlanes(theta=p.theta, alpha=p.alpha, L=p.L, l=p.l)


def _rhs(mdl, p, path, Mbar, x, v, s):
    """``(v, a, F_coll u, F_fr u)`` over members from the NumPy kernels, ``u = s v`` the speed
    along the motion (continued smoothly past a stop, see ``general_terms(continued=True)``)."""
    u = s * v
    T = mdl.terms(x, u, p, path, {"Mbar": Mbar}, continued=True)
    a = (T.F_drive - s * (T.F_fr + T.F_coll)) / T.inertia
    return np.stack([v, a, T.F_coll * u, T.F_fr * u])


def _hermite(y0, d0, y1, d1, h, th):
    """Cubic Hermite interpolant on a step of size ``h`` at fraction ``th``."""
    th2, th3 = th * th, th * th * th
    return (2 * th3 - 3 * th2 + 1) * y0 + (th3 - 2 * th2 + th) * h * d0 + (-2 * th3 + 3 * th2) * y1 + (th3 - th2) * h * d1


def _root_fraction(v0, a0, v1, a1, h, n=32):
    """Fraction in (0, 1] where the Hermite interpolant of ``s v`` first reaches zero (bisection)."""
    lo = np.zeros_like(v0)
    hi = np.ones_like(v0)
    for _ in range(n):
        mid = 0.5 * (lo + hi)
        pos = _hermite(v0, a0, v1, a1, h, mid) > 0
        lo = np.where(pos, mid, lo)
        hi = np.where(pos, hi, mid)
    return hi


def _step_max_shear_zone(p, sel, y0, y1, k0, k1, h, n=9):
    """Largest ``s_s`` on each selected step: Hermite samples of (x, v), refined by a parabola."""
    from .models import shear_zone

    th = np.linspace(0.0, 1.0, n)[:, None]
    hs = h[sel]
    xs = _hermite(y0[0, sel], k0[0, sel], y1[0, sel], k1[0, sel], hs, th)
    vs = _hermite(y0[1, sel], k0[1, sel], y1[1, sel], k1[1, sel], hs, th)
    ps = _take(p, sel, shape=(1, -1))
    ss = np.asarray(shear_zone(xs, np.abs(vs), ps, _path(ps))[6], float)
    jmax = np.argmax(ss, axis=0)
    j = np.clip(jmax, 1, n - 2)
    cols = np.arange(ss.shape[1])
    f0, f1, f2 = ss[j - 1, cols], ss[j, cols], ss[j + 1, cols]
    denom = f0 - 2 * f1 + f2
    with np.errstate(divide="ignore", invalid="ignore"):
        offset = 0.5 * (f0 - f2) / denom  # vertex position in units of the sample spacing
        peak = f1 - 0.125 * (f2 - f0) ** 2 / denom
    interior = (jmax == j) & (denom < 0) & (np.abs(offset) <= 1.0) & np.isfinite(peak)
    return np.maximum(np.max(ss, axis=0), np.where(interior, peak, -np.inf))


# Default relative tolerance, chosen by measurement (bench/accuracy_batch.py): both
# integrators step onto the phase boundaries, continue the forces past a stop, limit the
# step where the equation turns stiff and tighten rtol after a restart; at 1e-6 the worst
# measured deviation from the engine is 3.8e-5 in travel and 3.2e-5 in duration
# (required: 1e-4 and 1e-3).
DEFAULT_RTOL = 1e-6
# Steps after which a member is handed to the single-run engine.  A compiled step costs
# about 0.5 us, so even 1e5 steps (a stiff member held to h |da/dv| <= 1.5) cost less than
# one engine run; the NumPy integrator loops over all members at once, and a few long
# members would keep that loop turning for all of them.
DEFAULT_STEP_BUDGET = 100_000
DEFAULT_STEP_BUDGET_NUMPY = 1000


def simulate_batch(members: Sequence[Params], model: str = "general", rtol: float | None = None, step_budget: int | None = None, max_steps: int = 2_000_000, compiled: bool = True) -> list[dict]:
    """Run ``model`` on every parameter set of ``members``; return one summary dict per member.

    Keys: those of ``runout run --json`` (``travel_m, front_beyond_toe_m, horizontal_m,
    drop_m, reach_angle_deg, vmax_ms, duration_s, stopped, never_stops,
    energy_residual, reversals, s_s_max_m, Mbar_kg_per_m``), ``message`` and
    ``handed_off``.  See :func:`run_columns`, which this wraps, for the arguments.
    """
    if len(members) == 0:
        return []
    cols = run_columns(member_columns(members), model, rtol, step_budget, max_steps, compiled)
    keys = list(cols)
    return [dict(zip(keys, row)) for row in zip(*(cols[k].tolist() for k in keys))]


def run_columns(values, model: str = "general", rtol: float | None = None, step_budget: int | None = None, max_steps: int = 2_000_000, compiled: bool = True) -> dict[str, np.ndarray]:
    """Run ``model`` on many parameter sets given as columns; return the summaries as columns.

    ``values`` maps parameter names to arrays over members (or scalars shared by all),
    in user units as in :data:`runout.params.SPECS`; missing parameters take their defaults.
    Every member is validated (:func:`runout.params.validate_columns`) before anything runs.
    Returns one array per summary key (those of :func:`simulate_batch`).

    A member that needs more than ``step_budget`` explicit steps (by default
    :data:`DEFAULT_STEP_BUDGET` compiled, :data:`DEFAULT_STEP_BUDGET_NUMPY` NumPy; a stiff
    member, where the collisional or turbulent drag relaxes the speed much faster than the
    motion changes) leaves the batch and is finished by the single-run engine (LSODA,
    which switches to BDF); ``handed_off`` says so.
    ``compiled``: the Numba kernels of :mod:`runout.fast` where they apply (same
    equations, measured faster); ``False`` forces the NumPy kernels.  ``rtol``: relative
    tolerance of the integrator, by default :data:`DEFAULT_RTOL`.
    """
    if rtol is not None and not (0.0 < rtol < 1e-2):
        raise ValueError(f"rtol = {rtol!r} is outside the allowed range (0, 1e-2)")
    cols = values if isinstance(values, _Validated) else _Validated(validate_columns(values))
    mdl = get_model(model)
    p_all = columns_si(cols)
    use_fast = compiled and fast.supported(p_all)
    if rtol is None:
        rtol = DEFAULT_RTOL
    if step_budget is None:
        step_budget = DEFAULT_STEP_BUDGET if use_fast else DEFAULT_STEP_BUDGET_NUMPY
    n = p_all.theta.shape[0]
    if model == "coulomb":
        Mbar_all = np.zeros(n)
    elif model == "voellmy":
        Mbar_all = np.where(np.isnan(p_all.Mbar), physics.mbar_from_xi(p_all.rho_b, p_all.g, p_all.Omega, np.where(np.isnan(p_all.xi), 1.0, p_all.xi)), p_all.Mbar)
        need47 = np.isnan(p_all.Mbar) & np.isnan(p_all.xi)
        if need47.any():
            idx = np.flatnonzero(need47)
            gm = run_columns(_Validated({k: v[idx] for k, v in cols.items()}), "general", rtol, step_budget, max_steps, compiled)
            ssmax = gm["s_s_max_m"]
            if np.any(ssmax <= 0):
                raise ValueError("Mbar by eq. 47 needs a G-M run in which a shear zone forms; give Mbar or xi for the members whose G-M mass does not move")
            Mbar_all[idx] = physics.mbar_eq47(p_all.C_coll[idx], ssmax)
    else:
        Mbar_all = np.zeros(n)
    path_all = _path(p_all)

    if use_fast:
        rf, ri = fast.integrate(mdl.name, fast.pack(p_all, Mbar_all), rtol, step_budget)
        t, y, vmax, ssmax = rf[:, 0], rf[:, 1:5].T.copy(), rf[:, 5], rf[:, 6]
        stopped, never, reversals, handoff = ri[:, 0] == 1, ri[:, 1] == 1, ri[:, 2], ri[:, 3] == 1
        message = np.array([fast.MESSAGES[c] for c in range(len(fast.MESSAGES))], dtype=object)[ri[:, 4]]
    else:
        t, y, stopped, never, reversals, vmax, ssmax, message, handoff = _integrate_numpy(mdl, p_all, path_all, Mbar_all, rtol, step_budget, max_steps)

    out = _summaries(mdl, p_all, path_all, Mbar_all, t, y, stopped, never, reversals, vmax, ssmax, message)
    out["handed_off"] = handoff.copy()
    if handoff.any():
        from .solver import simulate

        for i in np.flatnonzero(handoff):
            member = member_params(cols, i)
            if model == "voellmy":
                member = member.replace(Mbar=float(Mbar_all[i]), xi=None)
            res = simulate(member, model)
            for k in out:
                if k in res.summary:
                    out[k][i] = res.summary[k]
    return out


class _Validated(dict):
    """Columns that have passed :func:`runout.params.validate_columns`."""


def _integrate_numpy(mdl, p_all, path_all, Mbar_all, rtol, step_budget, max_steps):
    """The NumPy integrator: all members advance together, each with its own step."""
    n = p_all.theta.shape[0]
    b1_all, b2_all = path_all.boundaries()
    # state
    t = np.zeros(n)
    y = np.zeros((4, n))
    y[1] = p_all.v0
    s = np.ones(n)
    done = np.zeros(n, bool)
    stopped = np.zeros(n, bool)
    never = np.zeros(n, bool)
    checked3 = np.zeros(n, bool)
    reversals = np.zeros(n, int)
    vmax = np.abs(y[1]).copy()
    ssmax = np.zeros(n)
    message = np.array([""] * n, dtype=object)

    # start: static check for members at rest
    rest = y[1] == 0
    if rest.any():
        T0 = mdl.terms(np.zeros(n), np.zeros(n), p_all, path_all, {"Mbar": Mbar_all})
        holds = np.abs(T0.F_drive) <= T0.F_fr + T0.F_coll
        start_stop = rest & holds
        stopped |= start_stop
        done |= start_stop
        message[start_stop] = "static resistance holds at the start: the mass does not move"
        s = np.where(rest & ~holds, np.sign(T0.F_drive), s)
    E_scale = np.maximum(p_all.m0 * p_all.g * np.maximum(p_all.L * np.sin(p_all.theta), p_all.H), 1.0)
    atol = np.stack([1e-3 * rtol * np.maximum(p_all.L, p_all.l), np.full(n, 1e-3 * rtol * 10.0), 1e-2 * rtol * E_scale, 1e-2 * rtol * E_scale])
    rt = np.full(n, float(rtol))  # per member: tightened after its first restart (fast.RESTART_TIGHTEN)
    h = np.full(n, 1e-2)
    aiming = np.zeros(n, bool)
    tol_b_all = 1e-9 * np.maximum(p_all.L, p_all.l)
    b_aims = np.zeros(n, int)
    h_resume = np.zeros(n)
    steps = np.zeros(n, int)
    handoff = np.zeros(n, bool)

    idx = np.flatnonzero(~done)
    p = _take(p_all, idx)
    path = _path(p)
    Mbar = Mbar_all[idx]
    k1 = _rhs(mdl, p, path, Mbar, y[0, idx], y[1, idx], s[idx]) if idx.size else None

    for _ in range(max_steps):
        if idx.size == 0:
            break
        yi, ti, hi, si = y[:, idx], t[idx], h[idx], s[idx]
        hi = np.minimum(hi, p.t_max - ti)
        ks = [k1]
        for st in range(1, 6):  # stages 2-6; stage 7 is the new point itself (FSAL)
            yst = yi + hi * sum(a * kk for a, kk in zip(_A[st], ks))
            ks.append(_rhs(mdl, p, path, Mbar, yst[0], yst[1], si))
        y_new = yi + hi * sum(b * kk for b, kk in zip(_B[:6], ks))
        k7 = _rhs(mdl, p, path, Mbar, y_new[0], y_new[1], si)
        ks.append(k7)
        err_vec = hi * sum(e * kk for e, kk in zip(_E, ks))
        scale = atol[:, idx] + rt[idx] * np.maximum(np.abs(yi), np.abs(y_new))
        with np.errstate(over="ignore", invalid="ignore"):
            err = np.sqrt(np.mean((err_vec / scale) ** 2, axis=0))
        err = np.where(np.isfinite(err), err, 1e10)
        factor = np.clip(0.9 * np.where(err > 0, err, 1e-10) ** -0.2, 0.2, 5.0)
        # the rules of runout.fast: a step that crosses a phase boundary is shortened to end
        # on it; the next step is held to h |da/dv| <= STIFF_HRHO, one beyond twice that rejected
        ba = b_aims[idx]
        can_aim = (ba < 4) & (err < 1e3)
        hit = np.zeros(idx.size, bool)
        th_b = np.ones(idx.size)
        for bk in (b1_all[idx], b2_all[idx]):
            d0, d1 = yi[0] - bk, y_new[0] - bk
            tol_b = tol_b_all[idx]
            cross = can_aim & ~hit & (d0 * d1 < 0.0) & (np.abs(d0) > tol_b) & (np.abs(d1) > tol_b)
            if cross.any():
                sg = np.where(d1 > 0.0, 1.0, -1.0)
                th_b = np.where(cross, _root_fraction(-sg * d0, -sg * ks[0][0], -sg * d1, -sg * k7[0], hi), th_b)
                hit |= cross
        if hit.any():
            h_resume[idx] = np.where(hit & (ba == 0), hi * np.minimum(factor, 1.0), h_resume[idx])
            b_aims[idx] = ba + hit
        dv6, da6 = np.abs(y_new[1] - yst[1]), np.abs(k7[1] - ks[5][1])
        with np.errstate(divide="ignore", invalid="ignore"):
            h_stiff = np.where((da6 > 0.0) & (dv6 > 0.0), fast.STIFF_HRHO * dv6 / da6, np.inf)
        too_stiff = ~hit & (hi > 2.0 * h_stiff)
        err = np.where(too_stiff, np.maximum(err, 1.1), err)
        factor = np.where(too_stiff, np.minimum(factor, h_stiff / hi), factor)
        ok = ~hit & (err <= 1.0)

        sv_new = si * y_new[1]
        crossed = ok & (sv_new < 0.0)
        landed = ok & (aiming[idx] | crossed) & (np.abs(sv_new) <= 1e-7 * np.maximum(1.0, vmax[idx]))
        retry = crossed & ~landed
        accept = ok & ~retry
        # aim the next step at the stop
        if retry.any():
            th = _root_fraction(si[retry] * yi[1, retry], si[retry] * ks[0][1, retry], sv_new[retry], si[retry] * k7[1, retry], hi[retry])
            new_h = hi.copy()
            new_h[retry] = hi[retry] * np.maximum(th, 1e-6) * (1.0 + 1e-9)
            aim = aiming[idx]
            aim[retry] = True
            aiming[idx] = aim
            h_next = np.where(retry, new_h, np.where(ok, hi * factor, hi * np.maximum(factor, 0.2)))
        else:
            h_next = np.where(ok, hi * factor, hi * np.maximum(factor, 0.2))
        h_next = np.where(accept, np.minimum(h_next, np.maximum(h_stiff, 0.2 * hi)), h_next)
        h_next = np.where(hit, hi * np.maximum(th_b, 1e-6) * (1.0 + 1e-9), h_next)
        on_b = accept & (b_aims[idx] > 0)
        if on_b.any():  # back to the size the step had before it was shortened
            h_next = np.where(on_b, np.maximum(h_next, h_resume[idx]), h_next)
        b_aims[idx] = np.where(accept, 0, b_aims[idx])

        # vmax inside accepted steps (Hermite interpolant of v where the acceleration changes sign)
        a0, a1 = ks[0][1], k7[1]
        turn = accept & (si * a0 > 0) & (si * a1 < 0)
        vm = np.maximum(np.abs(yi[1]), np.abs(y_new[1]))
        if turn.any():
            ths = np.linspace(0.0, 1.0, 33)[:, None]
            vv = _hermite(yi[1, turn], a0[turn], y_new[1, turn], a1[turn], hi[turn], ths)
            vm[turn] = np.maximum(vm[turn], np.max(np.abs(vv), axis=0))
        vmax[idx] = np.where(accept, np.maximum(vmax[idx], vm), vmax[idx])
        if mdl.name == "general" and accept.any():
            ssmax[idx[accept]] = np.maximum(ssmax[idx[accept]], _step_max_shear_zone(p, accept, yi, y_new, ks[0], k7, hi))

        # commit accepted steps
        y_commit = np.where(accept, y_new, yi)
        t_commit = np.where(accept, ti + hi, ti)
        k1_next = np.where(accept, k7, ks[0])
        local_done = np.zeros(idx.size, bool)

        if landed.any():
            y_commit[1, landed] = 0.0
            aim = aiming[idx]
            aim[landed] = False
            aiming[idx] = aim
            lp = _take(p, landed)
            T0 = mdl.terms(y_commit[0, landed], np.zeros(landed.sum()), lp, _path(lp), {"Mbar": Mbar[landed]})
            holds = np.abs(T0.F_drive) <= T0.F_fr + T0.F_coll
            li = np.flatnonzero(landed)
            rest_i = li[holds]
            move_i = li[~holds]
            local_done[rest_i] = True
            gi = idx[rest_i]
            stopped[gi] = True
            message[gi] = "at rest: static resistance holds"
            s_new = np.sign(T0.F_drive[~holds])
            gm = idx[move_i]
            reversals[gm] += (s_new != s[gm]).astype(int)
            s[gm] = s_new
            first = gm[rt[gm] == rtol]
            rt[first] = rtol * fast.RESTART_TIGHTEN
            atol[:, first] *= fast.RESTART_TIGHTEN
            si = s[idx]
            h_next[li] = 1e-3
            # restart derivative for the moving ones
            if move_i.size:
                mp = _take(p, move_i)
                k1_next[:, move_i] = _rhs(mdl, mp, _path(mp), Mbar[move_i], y_commit[0, move_i], y_commit[1, move_i], si[move_i])

        # never-stop check as the block leaves the toe onto a descending slope 2
        b2 = b2_all[idx]
        enter3 = accept & ~local_done & (si > 0) & (yi[0] <= b2) & (y_commit[0] > b2) & (p.alpha < 0) & ~checked3[idx]
        if enter3.any():
            ei = np.flatnonzero(enter3)
            checked3[idx[ei]] = True
            ep = _take(p, ei, shape=(-1, 1))
            bad = never_stops_on_slope2(mdl, ep, _path(ep), {"Mbar": Mbar[ei][:, None]}, b2[ei] + p.l[ei], y_commit[1, ei])
            ni = ei[bad]
            if ni.size:  # end exactly where the block leaves the toe, as the single-run engine does
                th = _root_fraction(b2[ni] - yi[0, ni], -yi[1, ni], b2[ni] - y_commit[0, ni], -y_commit[1, ni], hi[ni])
                for comp, dcomp in ((1, 1), (2, 2), (3, 3)):
                    y_commit[comp, ni] = _hermite(yi[comp, ni], ks[0][dcomp, ni], y_new[comp, ni], k7[dcomp, ni], hi[ni], th)
                y_commit[0, ni] = b2[ni]
                t_commit[ni] = ti[ni] + th * hi[ni]
            local_done[ni] = True
            never[idx[ni]] = True
            message[idx[ni]] = "the mass never stops on slope 2: the net force is not negative at every speed below the entry speed"

        steps[idx] += 1
        stiff = ~local_done & (steps[idx] > step_budget)
        if stiff.any():
            local_done |= stiff
            handoff[idx[stiff]] = True
        out_of_time = ~local_done & (t_commit >= p.t_max * (1 - 1e-12))
        if out_of_time.any():
            local_done |= out_of_time
            message[idx[out_of_time]] = "t_max reached while the mass was still moving"

        y[:, idx] = y_commit
        t[idx] = t_commit
        h[idx] = h_next
        if local_done.any():
            done[idx[local_done]] = True
            keep = ~local_done
            idx = idx[keep]
            p = _take(p, keep)
            path = _path(p)
            Mbar = Mbar[keep]
            k1 = k1_next[:, keep]
        else:
            k1 = k1_next
    else:
        raise RuntimeError(f"batch integration did not finish in {max_steps} steps")
    return t, y, stopped, never, reversals, vmax, ssmax, message, handoff


def _summaries(mdl, p, path, Mbar, t, y, stopped, never, reversals, vmax, ssmax, message):
    x = y[0]
    Tend = mdl.terms(x, y[1], p, path, {"Mbar": Mbar})
    T0 = mdl.terms(np.zeros_like(x), p.v0, p, path, {"Mbar": Mbar})
    E0 = T0.Ep + 0.5 * p.m0 * p.v0**2 + T0.Egt
    E = Tend.Ep + 0.5 * p.m0 * y[1] ** 2 + Tend.Egt + y[2] + y[3]
    Ep0 = T0.Ep
    front = x + 0.5 * p.l
    h_front, z_front = path.point(front)
    h_rear, z_rear = path.point(-0.5 * p.l)
    h_crown = h_rear - p.H * np.sin(p.theta)
    z_crown = z_rear + p.H * np.cos(p.theta)
    reach = np.degrees(np.arctan2(z_crown - z_front, h_front - h_crown))
    horizontal = path.horizontal(x) - path.horizontal(np.zeros_like(x))
    drop = path.elevation(np.zeros_like(x)) - path.elevation(x)
    with np.errstate(divide="ignore", invalid="ignore"):
        residual = np.where(Ep0 != 0, np.abs(E - E0) / np.abs(Ep0), np.abs(E - E0))
    n = x.size
    return {
        "model": np.full(n, mdl.label, dtype=object),
        "travel_m": x.astype(float),
        "front_beyond_toe_m": front - p.L,
        "horizontal_m": horizontal,
        "drop_m": drop,
        "reach_angle_deg": reach,
        "vmax_ms": vmax.astype(float),
        "duration_s": t.astype(float),
        "stopped": np.asarray(stopped, bool),
        "never_stops": np.asarray(never, bool),
        "energy_residual": residual,
        "reversals": np.asarray(reversals, np.int64),
        "s_s_max_m": ssmax.astype(float) if mdl.name == "general" else np.zeros(n),
        "Mbar_kg_per_m": np.asarray(Mbar, float).astype(object) if mdl.name != "general" else np.full(n, None, dtype=object),
        "message": np.asarray(message, dtype=object),
    }
