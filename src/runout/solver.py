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
from dataclasses import dataclass, field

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
from .numerics import ENGINE_RTOL, SAMPLE_DT, WORK_BUDGET, WORK_PER_BOUNDARY, WORK_PER_SEGMENT, check_rtol
from .plan import atol_scales, never_stop_due, start_rule, stop_rule
from .plan import plan as plan_of


class _WorkBudget(Exception):
    """The force evaluations of a run exceeded its budget."""


class _NonFinite(Exception):
    """The forces of a state were not finite (the run cannot be followed further)."""




@dataclass
class Result:
    """Time series and summary of one run.

    The series are also attributes (``result.v``): all of the same length, SI units: ``t``
    [s], ``x`` [m] centroid position on the path, ``v`` [m/s], ``a`` [m/s^2], ``s_b``,
    ``s_s``, ``H`` [m], ``r`` [-], ``phase``, ``at_bound`` (the dispersive thickness is at
    its bound, modelling choice 4), ``Ep, Ek, Egt, Ecoll, Efr`` [J] (and ``Ejoin, Ein`` [J],
    ``V`` [m^3], ``m`` [kg] with entrainment; :data:`runout.io.TIMESERIES_COLUMNS`).

    Parameters
    ----------
    model : str
        The rheology's registry name.
    label : str
        Its label (``G-M``, ``C-M``, ``V-M``).
    scenario : runout.scenario.Scenario
        The path and the parameters of the run.
    series : dict of str to ndarray
        The time series, by name.
    summary : dict
        The summary, keys and units as :data:`runout.outcome.OUTPUTS`.
    extra : dict, optional
        The rheology's derived constants (the V-M's ``Mbar`` [kg/m] and its origin).
    """

    model: str
    label: str
    scenario: Scenario
    series: dict[str, np.ndarray]
    summary: dict
    extra: dict = field(default_factory=dict)

    @property
    def params(self):
        """The run's parameters (:attr:`scenario`'s).
        """
        return self.scenario.params

    @property
    def profile(self) -> Profile:
        """The path the run saw, a :class:`runout.geometry.Profile` (lengths [m]).
        """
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
    """The rheology's derived constants for one scenario (the V-M's ``Mbar`` by eqs. 45-47).

    Parameters
    ----------
    rh : runout.rheology.Rheology
        The rheology.
    scenario : runout.scenario.Scenario
        The scenario.
    rtol : float
        Relative tolerance of a G-M run, where one is needed (eq. 47 reads its ``s_s,max``).

    Returns
    -------
    dict
        The constants by name (``Mbar`` [kg/m], ``Mbar_source``).
    """

    def run_general(_mask):
        return [simulate(scenario, "general", rtol=rtol).summary["s_s_max_m"]]

    return rh.derive(scenario.si(), run_general)


def simulate(scenario: Scenario, model: str = "general", rtol: float = ENGINE_RTOL) -> Result:
    """Run one model on one scenario (:func:`runout.simulate` takes a case name and overrides).

    Parameters
    ----------
    scenario : Scenario
        The path and the parameters (:func:`runout.cases.resolve` makes one of a case).
    model : str, optional
        A name of the rheology registry (``general``, ``coulomb``, ``voellmy``).
    rtol : float, optional
        Relative tolerance of the integrator [-] (absolute tolerances scale with it).

    Returns
    -------
    Result
        The time series (SI units: ``t`` [s], ``x`` [m], ``v`` [m/s], the thicknesses [m],
        the energies [J]) and the summary (keys and units: :data:`runout.outcome.OUTPUTS`).

    Raises
    ------
    TypeError
        ``scenario`` is not a :class:`~runout.scenario.Scenario` (a case name goes to
        :func:`runout.simulate`).
    ValueError
        An unknown ``model``, or ``rtol`` outside its range (from
        :func:`runout.rheology.get` and :func:`runout.numerics.check_rtol`).

    References
    ----------
    .. [1] The paper: *Modeling of runout length of high-speed granular masses*, eq. 12 (the
       power balance divided by ``v`` is the equation of motion integrated here) and eqs.
       45-47 for the C-M and V-M (docs/model.md).
    """
    if not isinstance(scenario, Scenario):
        raise TypeError(f"runout.solver.simulate runs a Scenario; got {type(scenario).__name__} (runout.simulate takes a case name or file)")
    rh = rheo.get(model)
    check_rtol(rtol)
    extra = derived_constants(rh, scenario, rtol)
    return integrate(rh, scenario, extra, rtol)


def start_forces(result: Result) -> tuple[float, float, float]:
    """The forces on a run's block at rest at its start: what :func:`runout.plan.start_rule` weighed.

    Parameters
    ----------
    result : Result
        The run.

    Returns
    -------
    tuple of float
        ``(F_drive, F_fr, F_coll)`` [N/m]: the driving force (gravity along the path, with
        the centripetal and pore-pressure terms of the rheology), the friction and the
        collisional resistance at ``v -> 0+`` (the G-M's; 0 for the others), at the initial
        centroid.
    """
    rh = rheo.get(result.model)
    run = _Run(rh, result.scenario, result.extra, ENGINE_RTOL, None)
    return run.forces_at_rest(run.x0)


def integrate(rh: rheo.Rheology, scenario: Scenario, extra: dict, rtol: float = ENGINE_RTOL, si=None) -> Result:
    """Integrate rheology ``rh`` on a scenario (the core of :func:`simulate`).

    Floating-point and LSODA warnings are not printed: a run that cannot be followed ends
    with an end code and a message (``outcome.FAILED``, ``outcome.WORK``).

    Parameters
    ----------
    rh : runout.rheology.Rheology
        The model.
    scenario : Scenario
        The path and the parameters.
    extra : dict
        The derived constants of the run (:func:`derived_constants`; ``Mbar`` [kg/m] among
        them).
    rtol : float, optional
        Relative tolerance of the integrator [-], not checked here.
    si : runout.params.SI, optional
        SI parameters that replace the scenario's (the limit switches of the G-M tests).

    Returns
    -------
    Result
        The time series and the summary, as :func:`simulate` returns them.

    References
    ----------
    .. [1] The paper (docs/references.md), eq. 12: the power balance divided by ``v``, the
       equation of motion integrated here.
    """
    import warnings

    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        return _integrate(rh, scenario, extra, rtol, si)


class _Run:
    """One run of the engine: its constants, plan (:mod:`runout.plan`), mass law
    (:class:`runout.entrainment.MassLaw`), force functions and the state it has reached."""

    def __init__(self, rh, scenario, extra, rtol, si):
        p = self.p = si or scenario.si()
        profile = self.profile = scenario.profile()
        T = self.T = profile.table
        c = self.c = rheo.pack(p, extra.get("Mbar", 0.0), profile.curvature, dilation=rh.can("shear_zone"))[0]
        self.rh, self.rtol = rh, rtol
        self.dilated = bool(c[rheo.C_dilated])
        Z = entrainment.member_table(scenario.entrainment, profile, p.V, p.Omega / p.l, self.dilated, p.E_s,
                                     (p.D_s, p.theta_dep, p.H, p.d_w))  # None: the mass is constant
        self.law = entrainment.MassLaw(Z, c, c.copy())
        # The integrator does not restart at kinks: the forces are continuous there (only their
        # slope jumps) and LSODA's error control steps through them.  Measured on a noisy
        # 10,000-point profile: restarting at every kink of 0.01 rad or more took 4-14 times
        # as long and closed the energy budget 3-9 times less well.  It restarts where the block
        # starts the endless last segment (the never-stop rule), at the zones' edges (the rate
        # jumps) and at the path's ends (runout.plan).
        self.plan = plan_of(profile, p.l, self.law.edges())
        self.x0 = profile.start
        zbar0 = float(profile.block(self.x0, p.l)[0])
        a_x, a_v, a_e = atol_scales(rtol, self.x0, profile.toe, p.l, zbar0, p.H, p.m0, p.g)
        self.atol = np.array([a_x, a_v] + [a_e] * (2 + self.law.n_states))
        self.v_floor = float(c[rheo.C_v_floor])
        self.budget = WORK_BUDGET + WORK_PER_BOUNDARY * len(profile.boundaries(p.l))
        self.work = {"n": 0, "t": 0.0, "y": None}
        self.motion = self._motion_function()
        # the state reached: time [s], state vector, direction, eroded ground's end [m], end code
        self.t, self.y, self.s, self.x_f, self.code = 0.0, None, 1.0, self.x0, outcome.RUNNING
        self.pieces: list[tuple[float, float, object, float]] = []  # (t0, t1, dense solution, end of the eroded ground at t0)
        self.vmax_points: list[float] = []
        self.skip_boundary: float | None = None
        self.n_reversals, self.detail = 0, ""

    def terms(self, x, u):
        return rheo.evaluate(self.rh, x, u, self.c, self.T)

    def along(self, x, u, xf):
        """The terms at states ``(x, u)`` with the eroded ground ending at ``xf`` (arrays)."""
        return self.law.terms_along(self.terms, x, u, xf)

    def _motion_function(self):
        """``motion(x, u, s) -> (dv/dt, F_coll u, F_fr u, inertia, Ep)`` at the current mass."""
        if self.T.shape[1] > COMPILED_VERTICES:
            # a long path: the same kernel and path averages, compiled (runout.stepper), since
            # LSODA's steps through thousands of small kinks are otherwise Python-bound
            from . import stepper

            compiled = stepper.motion_function(self.rh, self.c, self.T)

            def motion(x, u, s):
                r = compiled(x, s * u, s)
                return r[0], r[1], r[2], r[6], r[7]
            return motion
        terms = self.terms

        def motion(x, u, s):
            Tq = terms(x, u)
            return (float((Tq.F_drive - s * (Tq.F_fr + Tq.F_coll)) / Tq.inertia), float(Tq.F_coll) * u, float(Tq.F_fr) * u,
                    float(Tq.inertia), float(Tq.Ep))
        return motion

    def forces_at_rest(self, x):
        self.law.set(x, self.x_f, 0.0)
        Tq = self.terms(x, 0.0)
        return float(Tq.F_drive), float(Tq.F_fr), float(Tq.F_coll)

    def start(self):
        """The start state (:func:`runout.plan.start_rule`, and the never-stop rule at the start)."""
        p, x = self.p, self.x0
        s, v, code = start_rule(p.v0, self.v_floor, *(self.forces_at_rest(x) if not max(p.v0, self.v_floor) > 0.0 else (0.0, 0.0, 0.0)))
        if never_stop_due(code, s, x, self.plan.never_from) and _never_stops(self.terms, x, abs(v)):
            code = outcome.NEVER_STOPS  # the block starts wholly on the endless last segment
        self.s, self.code = s, code
        self.y = np.array([x, v] + [0.0] * (self.atol.size - 2))
        self.vmax_points.append(abs(v))

    def rhs(self, s, x_f):
        """The right-hand side of one segment (direction ``s``, eroded ground ending at ``x_f``)."""
        work, budget, motion, law = self.work, self.budget, self.motion, self.law

        def rhs(_t, yy):
            work["n"] += 1
            if work["n"] > budget:
                work["t"], work["y"] = _t, yy
                raise _WorkBudget
            x_, v_ = float(yy[0]), float(yy[1])
            if not (math.isfinite(x_) and math.isfinite(v_)):
                work["t"], work["y"] = _t, yy
                raise _NonFinite
            u = abs(v_)
            e_s = law.set(x_, x_f, s)
            a, p_coll, p_fr, inertia, ep = motion(x_, u, s)
            a, powers = law.rates(a, e_s, u, s, inertia, ep)
            if not (math.isfinite(a) and math.isfinite(p_coll) and math.isfinite(p_fr)):
                work["t"], work["y"] = _t, yy
                raise _NonFinite
            return np.array([v_, a, p_coll, p_fr, *powers])
        return rhs

    def events(self):
        """The events of the next segment: the stop, and the first of the next restart point in
        the direction of motion, the point where entrainment resumes, and the path's end (the
        motion keeps its direction until the speed reaches zero, which ends the segment; so the
        cost of a step does not grow with the vertices).  Returns ``(events, positions)``."""
        s, y, bnd_arr = self.s, self.y, self.plan.restarts
        # the stop lies a hair below the restart speed s v_floor, so that a segment starting
        # at the floor never begins on its own stop event
        v_stop = self.v_floor * (1.0 - 1e-9)

        def ev_stop(_t, yy):
            return s * yy[1] - v_stop

        ev_stop.terminal, ev_stop.direction = True, -1
        events = [ev_stop]
        k = int(np.searchsorted(bnd_arr, y[0], side="right")) if s > 0 else int(np.searchsorted(bnd_arr, y[0], side="left")) - 1
        if 0 <= k < bnd_arr.size and self.skip_boundary is not None and bnd_arr[k] == self.skip_boundary:
            k += 1 if s > 0 else -1
        bnames = [float(bnd_arr[k])] if 0 <= k < bnd_arr.size else []
        resume = self.law.resumes_at(self.x_f, y[0], s)
        if resume is not None and not (bnames and bnames[0] <= resume):
            bnames = [resume]  # forward again over eroded ground: entrainment resumes at x_f
        end = self.plan.x_hi if s > 0 else self.plan.x_lo
        if math.isfinite(end) and not (bnames and (bnames[0] < end if s > 0 else bnames[0] > end)):
            bnames = [end]  # the path's end comes first (a boundary beyond it is never reached)
        for bnd in bnames:
            def ev_b(_t, yy, bnd=bnd):
                return yy[0] - bnd

            ev_b.terminal, ev_b.direction = True, s
            events.append(ev_b)
        return events, bnames

    def segment(self):
        """Advance to the next event (LSODA); sets the end code where the run ends."""
        self.x_f = max(self.x_f, float(self.y[0]))  # the centroid moves one way within a segment: its furthest point is an end
        events, bnames = self.events()
        s, y, t, work = self.s, self.y, self.t, self.work
        x_start, from_rest = float(y[0]), self.v_floor > 0.0 and abs(y[1]) == self.v_floor
        work["n"] += WORK_PER_SEGMENT
        y_seg = y.copy()
        try:
            sol = solve_ivp(self.rhs(s, self.x_f), (t, self.p.t_max), y, method=METHOD, rtol=self.rtol, atol=self.atol,
                            events=events, dense_output=True)
        except _WorkBudget:
            self.code = outcome.WORK
            self.t, self.y = float(work["t"]), np.array(work["y"], dtype=float)  # the last state evaluated, within a step
            self.detail = (f" ({self.budget} force evaluations; reported: the last state evaluated, t = {self.t:.6g} s, "
                           f"x = {self.y[0]:.6g} m, v = {self.y[1]:.3g} m/s)")
            return
        except _NonFinite:
            self.code = outcome.FAILED
            self.t, self.y = float(work["t"]), np.array(work["y"], dtype=float)
            self.detail = f" (at t = {self.t:.6g} s, x = {self.y[0]:.6g} m: the forces are not finite there)"
            if not np.all(np.isfinite(self.y)):  # report the last finite state: this segment's start
                self.t, self.y = t, y_seg
            return
        if sol.status < 0:
            self.code, self.detail = outcome.FAILED, f" (at t = {sol.t[-1]:.6g} s: {sol.message})"
            self.t, self.y = float(sol.t[-1]), sol.y[:, -1].copy()
            return
        self.pieces.append((t, float(sol.t[-1]), sol.sol, self.x_f))
        self.vmax_points.append(abs(sol.y[1, -1]))
        self.t, self.y = float(sol.t[-1]), sol.y[:, -1].copy()
        self.skip_boundary = None
        if sol.status == 0:
            self.code, self.detail = outcome.T_MAX, f" (t_max = {self.p.t_max:g} s, v = {self.y[1]:.3g} m/s)"
        elif sol.t_events[0].size:  # speed reached zero (or v_eps)
            self.stopped(x_start, from_rest)
        else:
            self.law.set(float(self.y[0]), self.x_f, 0.0)  # the mass now, for the rules below
            for i, bnd in enumerate(bnames):
                if sol.t_events[1 + i].size:
                    self.on_boundary(bnd)
                    break

    def stopped(self, x_start, from_rest):
        """The speed reached zero: :func:`runout.plan.stop_rule`."""
        y, s = self.y, self.s
        y[1] = s * self.v_floor
        stalled = from_rest and abs(y[0] - x_start) <= 1e-12 * (abs(x_start) + self.p.l)
        code, s_new = stop_rule(*self.forces_at_rest(y[0]), s, stalled)
        if code == outcome.STALLED:
            self.code = code  # set off again from the same place, it would stall again
        elif code != outcome.RUNNING:
            self.code = code
            y[1] = 0.0 if not self.dilated else y[1]
        else:
            if s_new != s:
                self.n_reversals += 1
            self.s = s_new
            y[1] = s_new * self.v_floor

    def on_boundary(self, bnd):
        """The segment ended on the event at ``bnd`` [m]: the path's end, or the never-stop rule."""
        y, s = self.y, self.s
        y[0] = bnd
        self.skip_boundary = bnd
        if bnd == (self.plan.x_hi if s > 0 else self.plan.x_lo):
            self.code = outcome.OFF_PATH
        elif s > 0 and bnd == self.plan.never_from and _never_stops(self.terms, bnd + self.p.l, abs(y[1])):
            self.code = outcome.NEVER_STOPS


def _integrate(rh, scenario, extra, rtol, si):
    run = _Run(rh, scenario, extra, rtol, si)
    run.start()
    for _ in range(MAX_SEGMENTS):
        if run.code != outcome.RUNNING:
            break
        run.segment()
    else:
        run.code = outcome.SEGMENTS
    return _result(run, rh, scenario, extra)


def _result(run, rh, scenario, extra) -> Result:
    """The :class:`Result` of a finished run: the time series, the maxima and the summary."""
    p, profile, pieces, y, x0, T = run.p, run.profile, run.pieces, run.y, run.x0, run.T
    x_f = max(run.x_f, float(y[0]))
    series = _sample(run.along, p, profile, pieces, y, x_f, run.law)
    E = outcome.budget_sum(series)
    residual = outcome.energy_residual(float(np.max(np.abs(E - E[0]))), float(series["Ep"][0]), float(E[0] - series["Ep"][0]), p.m0 * p.g * p.H)
    maxima = {}
    for key, out in rh.maxima.items():
        def of(Y, xf, term=out.term):
            return np.asarray(getattr(run.along(Y[0], np.abs(Y[1]), np.maximum(xf, Y[0])), rheo.TERMS[term]), float)

        # at the end state too: it is the only one when every piece has zero length
        maxima[key] = max(_refined_max(pieces, of), float(np.reshape(of(y[:, None], x_f), -1)[0]))
    vmax = float(max(_refined_max(pieces, lambda Y, xf: np.abs(Y[1])), max(run.vmax_points)))
    Mbar = extra.get("Mbar") if extra.get("Mbar_source") else None
    geo = list(outcome.end_geometry(x0, float(y[0]), p.l, p.H, profile.toe, T))
    geo[5] += profile.z_datum  # the front's elevation, in the profile's own datum
    phase = phase_at(float(y[0]), p.l, T)
    cols = outcome.summary_columns(rh, x0, float(y[0]), run.t, vmax, maxima, run.code, run.n_reversals, residual, geo, phase, Mbar,
                                   extra.get("Mbar_source"), details=[run.detail], detached=bool(np.any(series["detached"])),
                                   x_range=(min(float(np.min(series["x"])), x0), max(float(np.max(series["x"])), x0)),
                                   volumes=(float(p.V), float(series["V"][-1]), float(series["Vdep"][-1]), run.law.eroded(float(p.V), x_f)))
    summary = outcome.row(cols)
    summary["shear_zone_bound_reached"] = bool(np.any(series["at_bound"]))
    summary["energies_at_end_J"] = {k: float(series[k][-1]) for k, _sign in outcome.BUDGET}
    return Result(rh.name, rh.label, scenario, series, summary, extra)


def _never_stops(terms, x_on_last, v_entry) -> bool:
    """The never-stop rule (:func:`runout.outcome.keeps_moving`) on the grid of speeds up to the entry speed."""
    u = np.array([outcome.grid_speed(v_entry, q) for q in range(outcome.NEVER_STOP_GRID)])
    Tq = terms(np.full(u.shape, x_on_last), u)
    return bool(np.any(outcome.keeps_moving(Tq.F_drive, Tq.F_fr, Tq.F_coll)))


def _sample(along, p, profile, pieces, y_end, x_f_end, law):
    """The time series (:class:`Result`): states on the dense output every ``SAMPLE_DT``, the
    terms there (``along(x, u, x_f)``, the eroded ground ending at ``x_f``), the volume and
    mass (the mass law ``law``, :class:`runout.entrainment.MassLaw`)."""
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
    V, a, E_join, E_in, V_dep, E_dep = law.series(p.V, x, xf, s, v, a, Y)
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
        "Edep": E_dep,
        "V": V,
        "Vdep": V_dep,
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
