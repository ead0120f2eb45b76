"""Integration of the equation of motion, stopping, slide-back and the result.

The state is ``y = (x, v, E_coll, E_fr)``: centroid travel [m], velocity [m/s] and the
two dissipated energies [J], integrated alongside so that the energy budget
``Ep + Ek + Egt + Ecoll + Efr = E(0)`` is an independent check of the integration.  With
entrainment (:mod:`runout.entrainment`) it gains ``E_join`` and ``E_in`` [J], and the budget
``... + E_join - E_in``; the zones' edges are events.
SciPy's ``solve_ivp`` (LSODA, ``rtol = 1e-10`` by default; it switches to BDF where the
collisional drag makes the equation stiff) integrates between events:
the path's ends, the start of the endless last segment (the never-stop rule), and the
speed falling to zero (then static friction is checked: rest, or slide-back in
the direction of the net force).  Maxima (``v_max``, ``s_s,max``) are located on the
dense output and refined with a bounded scalar search.  The phase boundaries (where the
front or rear meets a kink) are not events: the forces are continuous there and the error
control steps through them.  On a path of more than ``ENGINE_COMPILED_VERTICES`` vertices the
right-hand side is the compiled kernel of :mod:`runout.stepper` (the same source).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from . import entrainment, outcome
from . import rheology as rheo
from .scenario import Scenario
from .geometry import Profile, phase_at

from .numerics import ENGINE_MAX_SEGMENTS as MAX_SEGMENTS
from .numerics import ENGINE_METHOD as METHOD
from .numerics import ENGINE_COMPILED_VERTICES as COMPILED_VERTICES
from .numerics import ENGINE_RTOL, SAMPLE_DT, WORK_BUDGET, WORK_PER_BOUNDARY, WORK_PER_SEGMENT


class _WorkBudget(Exception):
    """The force evaluations of a run exceeded its budget."""


class _NonFinite(Exception):
    """The forces of a state were not finite (the run cannot be followed further)."""




@dataclass
class Result:
    """Time series and summary of one run.

    Arrays (all of the same length, SI units): ``t`` [s], ``x`` [m] centroid position on the
    path, ``v`` [m/s], ``a`` [m/s^2], ``s_b``, ``s_s``, ``H`` [m], ``r`` [-], ``phase``,
    ``at_bound`` (the dispersive thickness is at its bound, modelling choice 4),
    ``Ep, Ek, Egt, Ecoll, Efr`` [J].
    """

    model: str
    label: str
    scenario: Scenario
    series: dict[str, np.ndarray]
    summary: dict
    extra: dict = field(default_factory=dict)

    @property
    def params(self):
        return self.scenario.params

    @property
    def profile(self) -> Profile:
        return self.scenario.profile()

    @property
    def crown_to_front(self) -> tuple[float, float]:
        """Horizontal distance and drop [m] from the crown (upper rear corner of the initial block) to the final front."""
        return self.summary["crown_to_front_horizontal_m"], self.summary["crown_to_front_drop_m"]

    def __getattr__(self, name):
        series = self.__dict__.get("series", {})
        if name in series:
            return series[name]
        raise AttributeError(name)


def derived_constants(rh: rheo.Rheology, scenario: Scenario, rtol: float) -> dict:
    """The rheology's derived constants for one scenario (V-M ``Mbar`` by eq. 45-47)."""

    def run_general(_mask):
        return [simulate(scenario, "general", rtol=rtol).summary["s_s_max_m"]]

    return rh.derive(scenario.si(), run_general)


def simulate(case_or_scenario="paper-fig8", model: str = "general", rtol: float = ENGINE_RTOL, **overrides) -> Result:
    """Run one model on one case.

    Parameters
    ----------
    case_or_scenario : str or Scenario or Params or mapping
        A built-in case name (``runout cases``), a TOML case file, a :class:`Scenario`, a
        :class:`Params` (on the default two planes), or a mapping of parameter overrides.
    model : a name of the rheology registry (``general``, ``coulomb``, ``voellmy``)
    rtol : float
        Relative tolerance of the integrator (absolute tolerances scale with it).
    **overrides
        Parameter overrides (user units: degrees for angles); ``theta``, ``alpha``, ``L``
        change a two-plane path.

    Returns
    -------
    Result
        The time series (SI units: ``t`` [s], ``x`` [m], ``v`` [m/s], the thicknesses [m],
        the energies [J]) and the summary (keys and units: :data:`runout.outcome.OUTPUTS`).

    References
    ----------
    .. [1] The paper: *Modeling of runout length of high-speed granular masses*, eq. 12 (the
       power balance divided by ``v`` is the equation of motion integrated here) and eqs.
       45-47 for the C-M and V-M (docs/model.md).
    """
    from .cases import resolve

    scenario = resolve(case_or_scenario, overrides)
    rh = rheo.get(model)
    if not (0.0 < rtol < 1e-2):
        raise ValueError(f"rtol = {rtol!r} is outside the allowed range (0, 1e-2)")
    extra = derived_constants(rh, scenario, rtol)
    return integrate(rh, scenario, extra, rtol)


def integrate(rh: rheo.Rheology, scenario: Scenario, extra: dict, rtol: float = ENGINE_RTOL, si=None) -> Result:
    """Integrate rheology ``rh`` on a scenario (the core of :func:`simulate`).  ``si``
    replaces the scenario's SI parameters (the limit switches of the G-M tests).

    Floating-point and LSODA warnings are not printed: a run that cannot be followed ends
    with an end code and a message (``outcome.FAILED``, ``outcome.WORK``)."""
    import warnings

    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        return _integrate(rh, scenario, extra, rtol, si)


def _integrate(rh, scenario, extra, rtol, si):
    p = si or scenario.si()
    profile = scenario.profile()
    T = profile.table
    c = rheo.pack(p, extra.get("Mbar", 0.0), profile.curvature, dilation=rh.can("shear_zone"))[0]
    dilated = bool(c[rheo.C_dilated])
    Z = entrainment.member_table(scenario.entrainment, profile, p.V, p.Omega / p.l, dilated, p.E_s)  # None: the mass is constant
    c0 = c.copy()
    every = profile.boundaries(p.l)  # where the front or rear meets a kink
    # The integrator does not restart at kinks: the forces are continuous there (only their
    # slope jumps) and LSODA's error control steps through them.  Measured on a noisy
    # 10,000-point profile: restarting at every kink of 0.01 rad or more took 4-14 times
    # as long and closed the energy budget 3-9 times less well.  It restarts where the block
    # starts the endless last segment (the never-stop rule) and at the path's ends.
    boundaries = [float(every[-1])] if every.size else []
    # with entrainment, the rate jumps where a zone's entrainment starts and ends: events too;
    # the never-stop rule applies once the last zone lies behind
    z_edges = [float(e) for e in entrainment.edges(Z)] if Z is not None else []
    boundaries = sorted(set(boundaries + z_edges))
    x0 = profile.start
    zbar0 = float(profile.block(x0, p.l)[0])
    L_scale = max(abs(profile.toe - x0), p.l)
    E_scale = max(p.m0 * p.g * max(zbar0, p.H), 1.0)
    atol = np.array([1e-3 * rtol * L_scale, 1e-3 * rtol * 10.0] + [rtol * 1e-2 * E_scale] * (2 if Z is None else 4))
    v_floor = float(c[rheo.C_v_floor])
    last_b = max(float(every[-1]) if every.size else -math.inf, max(z_edges, default=-math.inf))
    x_lo, x_hi = profile.centroid_range(p.l)  # the path's ends (a bounded profile): the run ends there (OFF_PATH)
    check_never = profile.final_descends() and not profile.bounded  # an endless last segment only
    bnd_arr = np.asarray(boundaries, dtype=float)

    def terms(x, u):
        return rheo.evaluate(rh, x, u, c, T)

    def along(x, u, xf):
        """The terms at states ``(x, u)`` with the eroded ground ending at ``xf`` (arrays)."""
        if Z is None:
            return terms(x, u)
        x, u, xf = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (x, u, xf)))
        rows = []
        for xi, ui, fi in zip(x.ravel(), u.ravel(), xf.ravel()):
            entrainment.set_mass(Z, c, c0, float(xi), float(fi), 0.0)
            rows.append(terms(xi, ui))
        return rheo.Terms(*(np.array([getattr(r, f.name) for r in rows]).reshape(x.shape) for f in fields(rheo.Terms)))

    if T.shape[1] > COMPILED_VERTICES:
        # a long path: the same kernel and path averages, compiled (runout.stepper), since
        # LSODA's steps through thousands of small kinks are otherwise Python-bound
        from . import stepper

        compiled = stepper.motion_function(rh, c, T)

        def motion(x, u, s):
            r = compiled(x, s * u, s)
            return r[0], r[1], r[2], r[6], r[7]
    else:
        def motion(x, u, s):
            Tq = terms(x, u)
            return (float((Tq.F_drive - s * (Tq.F_fr + Tq.F_coll)) / Tq.inertia), float(Tq.F_coll) * u, float(Tq.F_fr) * u,
                    float(Tq.inertia), float(Tq.Ep))

    budget = WORK_BUDGET + WORK_PER_BOUNDARY * len(every)
    work = {"n": 0, "t": 0.0, "y": None}

    def forces_at_rest(x):
        if Z is not None:
            entrainment.set_mass(Z, c, c0, x, x_f, 0.0)
        Tq = terms(x, 0.0)
        return float(Tq.F_drive), float(Tq.F_fr), float(Tq.F_coll)

    t, x = 0.0, x0
    x_f = x0  # the furthest centroid position reached: the end of the eroded ground (runout.entrainment)
    v = max(p.v0, v_floor)
    code = outcome.RUNNING
    if v > 0.0:
        s = 1.0
    else:
        s, held = outcome.rest_rule(*forces_at_rest(x))
        if held:
            code = outcome.START_HELD if held == 1 else outcome.START_HELD_COLL
        v = s * v_floor
    if code == outcome.RUNNING and s > 0 and check_never and x >= last_b and _never_stops(terms, x, abs(v)):
        code = outcome.NEVER_STOPS  # the block starts wholly on the endless last segment
    y = np.array([x, v] + [0.0] * (atol.size - 2))
    pieces: list[tuple[float, float, object, float]] = []  # (t0, t1, dense solution, end of the eroded ground at t0)
    vmax_points: list[float] = [abs(v)]
    skip_boundary: float | None = None
    n_reversals = 0
    detail = ""

    for _ in range(MAX_SEGMENTS):
        if code != outcome.RUNNING:
            break
        x_f = max(x_f, float(y[0]))  # the centroid moves one way within a segment: its furthest point is an end

        def rhs(_t, yy, s=s, x_f=x_f):
            work["n"] += 1
            if work["n"] > budget:
                work["t"], work["y"] = _t, yy
                raise _WorkBudget
            x_, v_ = float(yy[0]), float(yy[1])
            if not (math.isfinite(x_) and math.isfinite(v_)):
                work["t"], work["y"] = _t, yy
                raise _NonFinite
            u = abs(v_)
            if Z is None:
                a, p_coll, p_fr, _i, _ep = motion(x_, u, s)
                out = [v_, a, p_coll, p_fr]
            else:
                e_s = entrainment.set_mass(Z, c, c0, x_, x_f, s)
                a, p_coll, p_fr, inertia, ep = motion(x_, u, s)
                a, p_join, p_in = entrainment.joining(a, e_s, u, s, inertia, ep)
                out = [v_, a, p_coll, p_fr, p_join, p_in]
            if not (math.isfinite(a) and math.isfinite(p_coll) and math.isfinite(p_fr)):
                work["t"], work["y"] = _t, yy
                raise _NonFinite
            return np.array(out)

        # the stop lies a hair below the restart speed s v_floor, so that a segment starting
        # at the floor never begins on its own stop event
        v_stop = v_floor * (1.0 - 1e-9)

        def ev_stop(_t, yy, s=s, v_stop=v_stop):
            return s * yy[1] - v_stop

        ev_stop.terminal, ev_stop.direction = True, -1
        events = [ev_stop]
        # the events of this segment: the next boundary in the direction of motion (the motion
        # keeps its direction until the speed reaches zero, which ends the segment), and the
        # path's end on that side; so the cost of a step does not grow with the vertices
        k = int(np.searchsorted(bnd_arr, y[0], side="right")) if s > 0 else int(np.searchsorted(bnd_arr, y[0], side="left")) - 1
        if 0 <= k < bnd_arr.size and skip_boundary is not None and bnd_arr[k] == skip_boundary:
            k += 1 if s > 0 else -1
        bnames = [float(bnd_arr[k])] if 0 <= k < bnd_arr.size else []
        if Z is not None and s > 0 and x_f - y[0] > 1e-12 * max(1.0, abs(x_f)) and entrainment.rate(Z, x_f) > 0.0 \
                and not (bnames and bnames[0] <= x_f):
            bnames = [x_f]  # forward again over eroded ground: entrainment resumes at x_f
        end = x_hi if s > 0 else x_lo
        if math.isfinite(end) and not (bnames and (bnames[0] < end if s > 0 else bnames[0] > end)):
            bnames = [end]  # the path's end comes first (a boundary beyond it is never reached)
        for bnd in bnames:
            def ev_b(_t, yy, bnd=bnd):
                return yy[0] - bnd

            ev_b.terminal, ev_b.direction = True, s
            events.append(ev_b)

        x_start, from_rest = float(y[0]), v_floor > 0.0 and abs(y[1]) == v_floor
        work["n"] += WORK_PER_SEGMENT
        t_seg, y_seg = t, y.copy()
        try:
            sol = solve_ivp(rhs, (t, p.t_max), y, method=METHOD, rtol=rtol, atol=atol, events=events, dense_output=True)
        except _WorkBudget:
            code = outcome.WORK
            t, y = float(work["t"]), np.array(work["y"], dtype=float)  # the last state evaluated, within a step
            detail = f" ({budget} force evaluations; reported: the last state evaluated, t = {t:.6g} s, x = {y[0]:.6g} m, v = {y[1]:.3g} m/s)"
            break
        except _NonFinite:
            code = outcome.FAILED
            t, y = float(work["t"]), np.array(work["y"], dtype=float)
            detail = f" (at t = {t:.6g} s, x = {y[0]:.6g} m: the forces are not finite there)"
            if not np.all(np.isfinite(y)):  # report the last finite state: this segment's start
                t, y = t_seg, y_seg
            break
        if sol.status < 0:
            code, detail = outcome.FAILED, f" (at t = {sol.t[-1]:.6g} s: {sol.message})"
            t, y = float(sol.t[-1]), sol.y[:, -1].copy()
            break
        pieces.append((t, float(sol.t[-1]), sol.sol, x_f))
        vmax_points.append(abs(sol.y[1, -1]))
        t, y = float(sol.t[-1]), sol.y[:, -1].copy()
        skip_boundary = None
        if sol.status == 0:
            code, detail = outcome.T_MAX, f" (t_max = {p.t_max:g} s, v = {y[1]:.3g} m/s)"
            break
        if sol.t_events[0].size:  # speed reached zero (or v_eps)
            y[1] = s * v_floor
            s_new, held = outcome.rest_rule(*forces_at_rest(y[0]))
            if not held and from_rest and s_new == s and abs(y[0] - x_start) <= 1e-12 * (abs(x_start) + p.l):
                code = outcome.STALLED  # set off again from the same place, it would stall again
                break
            if held:
                code = outcome.REST if held == 1 else outcome.REST_COLL
                y[1] = 0.0 if not dilated else y[1]
            else:
                if s_new != s:
                    n_reversals += 1
                s = s_new
                y[1] = s * v_floor
            continue
        if Z is not None:
            entrainment.set_mass(Z, c, c0, float(y[0]), x_f, 0.0)  # the mass now, for the rules below
        for i, bnd in enumerate(bnames):
            if sol.t_events[1 + i].size:
                y[0] = bnd
                skip_boundary = bnd
                if bnd == (x_hi if s > 0 else x_lo):
                    code = outcome.OFF_PATH
                elif s > 0 and bnd == last_b and check_never and _never_stops(terms, bnd + p.l, abs(y[1])):
                    code = outcome.NEVER_STOPS
                break
    else:
        code = outcome.SEGMENTS

    x_f = max(x_f, float(y[0]))
    series = _sample(along, p, profile, pieces, y, x_f, Z)
    E = outcome.budget_sum(series)
    residual = outcome.energy_residual(float(np.max(np.abs(E - E[0]))), float(series["Ep"][0]), float(E[0] - series["Ep"][0]), p.m0 * p.g * p.H)
    maxima = {}
    for key, out in rh.maxima.items():
        def of(Y, xf, term=out.term):
            return np.asarray(getattr(along(Y[0], np.abs(Y[1]), np.maximum(xf, Y[0])), rheo.TERMS[term]), float)

        # at the end state too: it is the only one when every piece has zero length
        maxima[key] = max(_refined_max(pieces, of), float(np.reshape(of(y[:, None], x_f), -1)[0]))
    vmax = float(max(_refined_max(pieces, lambda Y, xf: np.abs(Y[1])), max(vmax_points)))
    Mbar = extra.get("Mbar") if extra.get("Mbar_source") else None
    geo = list(outcome.end_geometry(x0, float(y[0]), p.l, p.H, profile.toe, T))
    geo[5] += profile.z_datum  # the front's elevation, in the profile's own datum
    phase = phase_at(float(y[0]), p.l, T)
    cols = outcome.summary_columns(rh, x0, float(y[0]), t, vmax, maxima, code, n_reversals, residual, geo, phase, Mbar,
                                   extra.get("Mbar_source"), details=[detail], detached=bool(np.any(series["detached"])),
                                   x_range=(min(float(np.min(series["x"])), x0), max(float(np.max(series["x"])), x0)),
                                   volumes=(float(p.V), float(series["V"][-1])))
    summary = outcome.row(cols)
    summary["shear_zone_bound_reached"] = bool(np.any(series["at_bound"]))
    summary["energies_at_end_J"] = {k: float(series[k][-1]) for k, _sign in outcome.BUDGET}
    return Result(rh.name, rh.label, scenario, series, summary, extra)


def _never_stops(terms, x_on_last, v_entry) -> bool:
    """The never-stop rule (:func:`runout.outcome.keeps_moving`) on the grid of speeds up to the entry speed."""
    u = np.array([outcome.grid_speed(v_entry, q) for q in range(outcome.NEVER_STOP_GRID)])
    Tq = terms(np.full(u.shape, x_on_last), u)
    return bool(np.any(outcome.keeps_moving(Tq.F_drive, Tq.F_fr, Tq.F_coll)))


def _sample(along, p, profile, pieces, y_end, x_f_end, Z):
    """The time series (:class:`Result`): states on the dense output every ``SAMPLE_DT``, the
    terms there (``along(x, u, x_f)``, the eroded ground ending at ``x_f``), the volume and
    mass (zone table ``Z``, :mod:`runout.entrainment`; ``None``: constant)."""
    ts, ys, fs = [], [], []
    for t0, t1, dense, xf0 in pieces:
        if t1 <= t0:
            continue
        tt = np.linspace(t0, t1, max(2, int(math.ceil((t1 - t0) / SAMPLE_DT)) + 1))
        ts.append(tt)
        ys.append(dense(tt))
        fs.append(np.maximum(xf0, ys[-1][0]))
    if not ts:
        ts, ys, fs = [np.array([0.0])], [y_end[:, None]], [np.array([x_f_end])]
    t = np.concatenate(ts)
    Y = np.concatenate(ys, axis=1)
    xf = np.concatenate(fs)
    # exact end state (v set to 0 at a stop, x snapped to a boundary)
    Y[:, -1] = y_end
    xf[-1] = x_f_end
    x, v = Y[0], Y[1]
    s = np.sign(v)
    T = along(x, np.abs(v), xf)
    a = np.where(s != 0, (T.F_drive - s * (T.F_fr + T.F_coll)) / T.inertia, 0.0)
    if Z is None:
        V = np.full(x.shape, float(p.V))
        E_join, E_in = np.zeros(x.shape), np.zeros(x.shape)
    else:
        V = float(p.V) * entrainment.growth_along(Z, xf)[0]
        a = a - s * entrainment.rate(Z, x) * (s > 0) * (x >= xf) * v * v
        E_join, E_in = Y[4], Y[5]
    m = float(p.rho_b) * V
    Ek = 0.5 * m * v * v
    return {
        "t": t,
        "x": x,
        "v": v,
        "a": a,
        "s_b": np.asarray(T.s_b, float),
        "s_s": np.asarray(T.s_s, float),
        "H": np.asarray(T.height, float),
        "r": np.asarray(T.r, float),
        "phase": profile.phase(x, p.l).astype(int),
        "at_bound": np.asarray(T.at_bound, bool) & (np.asarray(T.r, float) > 0),
        "detached": np.asarray(T.detached, bool),
        "Ep": np.asarray(T.Ep, float),
        "Ek": Ek,
        "Egt": np.asarray(T.Egt, float),
        "Ecoll": Y[2],
        "Efr": Y[3],
        "Ejoin": E_join,
        "Ein": E_in,
        "V": V,
        "m": m,
    }


def _refined_max(pieces, key_fn):
    """Maximum of ``key_fn(state)`` over the dense solution, refined around the best sample."""
    best = -np.inf
    for t0, t1, dense, xf0 in pieces:
        if t1 <= t0:
            continue
        tt = np.linspace(t0, t1, max(3, int((t1 - t0) / SAMPLE_DT) + 1))
        vals = key_fn(dense(tt), xf0)
        i = int(np.argmax(vals))
        best = max(best, float(vals[i]))
        lo, hi = tt[max(i - 1, 0)], tt[min(i + 1, len(tt) - 1)]
        if hi > lo:
            res = minimize_scalar(lambda tq: -float(key_fn(dense(np.array([tq])), xf0)[0]), bounds=(lo, hi), method="bounded", options={"xatol": 1e-9 * max(1.0, hi)})
            best = max(best, -float(res.fun))
    return best
