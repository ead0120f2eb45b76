"""How a run ends and what it reports: one set of rules for the single-run engine and the batch.

* **Rest and restart** (:func:`rest_rule`): when the speed reaches zero, the mass stays at
  rest if the driving force does not exceed the resistance at rest, friction plus, for the
  G-M, the limit of its collisional force as ``v -> 0+`` (``M v^2`` with ``s_s`` vanishing
  like ``v``, see the model docs); otherwise it moves off in the direction of the driving
  force (a slide-back if that is up-path).
* **Never stopping** (:func:`keeps_moving`): once the block lies wholly on the last
  segment of the path (which continues without end), the forces depend on the speed only;
  if that segment descends and the net force is not negative at some speed between rest
  and the entry speed, the speed never falls below it, and the run ends there.
* **Summary** (:func:`end_geometry`, :func:`summary_columns`): travel, front position,
  the crown and the reach angle, the energy residual, the end message.

The scalar rules are :func:`runout._jit.jitable`: the compiled batch stepper calls the
same functions on scalars that the engine calls on NumPy values.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._jit import jitable
from .geometry import block_average, profile_point, profile_slope

# end codes and their messages, the same for the engine and the batch
RUNNING, START_HELD, START_HELD_COLL, REST, REST_COLL, NEVER_STOPS, T_MAX, SEGMENTS, STALLED, WORK, FAILED, OFF_PATH, BUDGET_OPEN = range(13)
# The largest energy residual [-] (:func:`energy_residual`) of a run reported as a result: a run
# whose budget is open by more is no result (end code BUDGET_OPEN; docs/numerics.md).  Runs of
# the built-in cases close it to 1e-10 (engine) and 1e-5 (batch); a residual of 1e-3 is a
# thousandth of the energy that drives the motion unaccounted for.
ENERGY_TOLERANCE = 1e-3
MESSAGES = {
    RUNNING: "",
    START_HELD: "static friction holds at the start: the mass does not move",
    START_HELD_COLL: "the G-M's collisional resistance at v -> 0+ (M v^2 with s_s vanishing like v) and friction exceed the driving force: the mass does not start",
    REST: "at rest: static friction holds",
    REST_COLL: "at rest: static friction holds (with the G-M's collisional resistance at v -> 0+)",
    NEVER_STOPS: "the mass never stops: on the last segment of the path the net force is not negative at some speed up to the entry speed, "
                 "so it slides on at a steady speed or faster; the run ends as the block moves wholly onto that segment",
    T_MAX: "t_max reached while the mass was still moving",
    SEGMENTS: "the segment budget of the run was used up (endless oscillation?)",
    STALLED: "at rest: set off from rest (at v_eps), the mass slows at once although the drive exceeds the static resistance "
             "(a dilated shear zone's velocity-dependent inertia and column forces near rest): it cannot get going",
    WORK: "the single-run engine's work budget was used up: the motion is too stiff to follow to its end",
    FAILED: "the single-run engine's integrator (LSODA) failed, or the forces became non-finite: the run could not be followed further",
    OFF_PATH: "the block reached an end of the path, still moving: the terrain is known no further, so the run ends there; "
              "the runout is at least this (extend the profile or the DEM transect)",
    BUDGET_OPEN: f"the energy budget does not close (residual above {ENERGY_TOLERANCE:g}): the integration lost track of the motion, "
                 "and its numbers are no result",
}
REST_CODES = (START_HELD, START_HELD_COLL, REST, REST_COLL, STALLED)
NOT_STARTED = (START_HELD, START_HELD_COLL)  # the mass held at its start: it did not move (runout run says why)
N_GEOMETRY = 8  # values returned by end_geometry
NEVER_STOP_GRID = 400
DETACHED_NOTE = "the mass left the ground at a convex bend (centripetal load above its weight): no friction there"  # speeds at which the never-stop rule checks the net force


@jitable(inline=False)
def rest_rule(F_drive, F_fr, F_coll):
    """What happens at zero speed: whether the mass stays at rest, and which way it moves off.

    Parameters
    ----------
    F_drive : float
        Driving force along the path [N] (the weight's component, positive down-path).
    F_fr : float
        Friction at rest [N] (not negative).
    F_coll : float
        The G-M's collisional resistance as ``v -> 0+`` [N] (0 for the C-M and V-M).

    Returns
    -------
    direction : float
        The sign of the driving force where the mass moves off (1.0 down-path, -1.0 up-path,
        a slide-back); 0.0 where it is held.
    held : int
        0 when the mass moves off, 1 when friction holds it, 2 when only friction plus the
        G-M's collisional limit hold it.

    References
    ----------
    .. [1] The paper (cited in full in docs/references.md), section 'Stopping' (friction opposes the motion; a slide-back where the drive exceeds it).
    .. [2] docs/model.md, the G-M's collisional limit at rest.
    """
    if abs(F_drive) <= F_fr:
        return 0.0, 1
    if abs(F_drive) <= F_fr + F_coll:
        return 0.0, 2
    return (1.0 if F_drive > 0.0 else -1.0), 0


@jitable(inline=False)
def keeps_moving(F_drive, F_fr, F_coll):
    """The never-stop criterion at one speed on the last segment: the net force is not negative.

    Parameters
    ----------
    F_drive : float
        Driving force along the path [N].
    F_fr : float
        Friction [N].
    F_coll : float
        Collisional (V-M: turbulent) resistance [N].

    Returns
    -------
    bool
        True if ``F_drive - F_fr - F_coll >= 0``.

    References
    ----------
    .. [1] docs/model.md (never stopping), and the paper's Fig. 11, whose descending counterslope motivates it.
    """
    return F_drive - F_fr - F_coll >= 0.0


@jitable(inline=False)
def grid_speed(v_entry, q):
    """Speed ``q`` of the never-stop grid, from 0 to the entry speed.

    Parameters
    ----------
    v_entry : float
        Speed as the block moves wholly onto the last segment [m/s].
    q : int
        Index of the grid point, ``0 .. NEVER_STOP_GRID - 1``.

    Returns
    -------
    float
        The speed [m/s].
    """
    return abs(v_entry) * q / (NEVER_STOP_GRID - 1)


@jitable(inline=False)
def end_geometry(x0, x_end, l, H, toe, T):
    """What a run's end position means on the path: front, displacement, drop, reach angle.

    The reach angle is from the crown, the upper rear corner of the initial block, to the
    final front.  The crown is the rear point of the base moved by ``H`` along the upward
    normal of the segment under it: with ``(dh/ds, dz/ds)`` the segment's unit tangent, the
    normal is ``(-dz/ds, dh/ds)``; on a slope descending in ``+x`` at angle ``theta`` that is
    ``H (sin theta, cos theta)``, down-path in plan.

    Parameters
    ----------
    x0 : float
        Initial centroid position, path coordinate [m].
    x_end : float
        Final centroid position [m].
    l : float
        Block length [m].
    H : float
        Block height [m].
    toe : float
        Path coordinate of the toe [m].
    T : ndarray
        The path's table (:attr:`runout.geometry.Profile.table`).

    Returns
    -------
    tuple of float
        Front beyond the toe [m], centroid horizontal displacement [m], centroid drop [m],
        reach angle [deg], front horizontal position [m], front elevation above the toe [m],
        crown-to-front horizontal distance [m] and drop [m] (``N_GEOMETRY`` values).

    References
    ----------
    .. [1] docs/cases.md (the crown fix): the reach angle from the crown, as in the compilations of H/L (Corominas 1996; Mitchell et al. 2019).
    .. [2] The paper (cited in full in docs/references.md), Fig. 1 (the block on two planes).
    """
    front = x_end + 0.5 * l
    h_f, z_f = profile_point(T, front)
    rear0 = x0 - 0.5 * l
    h_r, z_r = profile_point(T, rear0)
    cos_r, dz_r = profile_slope(T, rear0)
    h_c = h_r - H * dz_r  # upward normal (-dz/ds, dh/ds); dz/ds = -sin(slope) on a descent
    z_c = z_r + H * cos_r
    reach = np.degrees(np.arctan2(z_c - z_f, h_f - h_c))
    z0, _s0, _c0, _d0, hb0, _k0 = block_average(x0, l, T)
    z1, _s1, _c1, _d1, hb1, _k1 = block_average(x_end, l, T)
    return front - toe, hb1 - hb0, z0 - z1, reach, h_f, z_f, h_f - h_c, z_c - z_f


@jitable(inline=False)
def energy_residual(max_deviation, Ep0, E_other0, m0gH):
    """The energy residual ``max |sum of energies - E(0)| / E_scale`` with ``E_scale = max(|Ep(0)|, E_other(0), m0 g H)``.

    For a block that starts high above the toe (every built-in case) the scale is ``Ep(0)``;
    the other two keep the measure meaningful for a block that starts near the toe's level
    or with a large initial speed.

    Parameters
    ----------
    max_deviation : float
        ``max |sum of the budget - E(0)|`` over the run [J].
    Ep0 : float
        Potential energy above the toe at the start [J].
    E_other0 : float
        Kinetic and granular-temperature energy at the start [J].
    m0gH : float
        ``m0 g H``, the block's weight over its own height [J].

    Returns
    -------
    float
        The residual [-].

    References
    ----------
    .. [1] The paper (cited in full in docs/references.md), eq. 12 (the power balance whose integral the residual measures).
    """
    scale = max(abs(Ep0), abs(E_other0), abs(m0gH))
    return max_deviation / scale if scale > 0.0 else max_deviation


@dataclass(frozen=True)
class Output:
    """The one declaration of a summary output.

    Parameters
    ----------
    key : str
        Its key in a summary (``runout run --json``, the ensemble's columns); the suffix is the
        unit (``_m``, ``_ms``, ``_s``, ``_deg``, ``_m3``).
    unit : str
        Its unit (``""``: none).
    label : str
        Its name in tables and on axes.
    fmt : str, optional
        Its format in the ``runout run`` table; ``""``: not in the table.
    by : {"both", "engine"}, optional
        Who computes it: the engine and the batch, or the engine only (from the time series).
    member : bool, optional
        A column of the ensemble's member table (``<prefix>_<key>``).
    observable : bool, optional
        ``runout calibrate`` can fit a parameter to it.
    term : int, optional
        For a rheology's tracked maximum: the index into :data:`runout.rheology.TERMS`.
    """

    key: str
    unit: str
    label: str
    fmt: str = ""
    by: str = "both"
    member: bool = True
    observable: bool = False
    term: int | None = None

    def format(self, value) -> str:
        """A value in the table's format.

        Parameters
        ----------
        value : object
            The value (in :attr:`unit`).

        Returns
        -------
        str
            The formatted value; ``-`` where there is none.
        """
        if value is None or (isinstance(value, float) and not np.isfinite(value) and "e" not in self.fmt):
            return "-"
        return self.fmt.format(value)


# The energy budget: each term of the time series [J] and its sign in the sum that stays E(0)
# (stored and kinetic energies, what friction, collisions and the joining of entrained mass
# dissipated, less the potential energy the entrained mass brought; docs/entrainment.md).
BUDGET: tuple[tuple[str, float], ...] = (("Ep", 1.0), ("Ek", 1.0), ("Egt", 1.0), ("Ecoll", 1.0), ("Efr", 1.0), ("Ejoin", 1.0), ("Ein", -1.0), ("Edep", 1.0))


def budget_sum(series) -> np.ndarray:
    """The sum of the :data:`BUDGET` terms of a time series (constant in an exact run).

    Parameters
    ----------
    series : mapping
        The time series (``Ep``, ``Ek``, ... [J], by key).

    Returns
    -------
    ndarray
        The sum at each time [J].
    """
    return sum(sign * np.asarray(series[key], dtype=float) for key, sign in BUDGET)


# The common outputs of every rheology, in the order of the summary; a rheology adds its
# tracked maxima (runout.rheology.Rheology.maxima) after them.
OUTPUTS: tuple[Output, ...] = (
    Output("model", "", "model", member=False),
    Output("travel_m", "m", "centroid travel", "{:.1f}", observable=True),
    Output("furthest_m", "m", "furthest centroid travel", "{:.1f}", member=False),  # down-path, over the whole motion
    Output("rearmost_m", "m", "least centroid travel", "{:.1f}", member=False),  # < 0: it slid back past its start
    Output("front_beyond_toe_m", "m", "front beyond toe", "{:.1f}", observable=True),
    Output("horizontal_m", "m", "centroid horizontal", "{:.1f}", observable=True),
    Output("drop_m", "m", "centroid drop", "{:.1f}"),
    Output("reach_angle_deg", "deg", "reach angle", "{:.2f}", observable=True),
    Output("vmax_ms", "m/s", "max speed", "{:.2f}", observable=True),
    Output("duration_s", "s", "duration", "{:.1f}", observable=True),
    Output("stopped", "", "stopped", "{}"),
    Output("never_stops", "", "never stops"),
    Output("energy_residual", "-", "energy residual", "{:.1e}"),
    Output("final_phase", "", "final phase", member=False),
    Output("reversals", "", "slide-backs"),
    Output("front_x_m", "m", "front horizontal position", observable=True),
    Output("front_z_m", "m", "front elevation", observable=True, member=False),
    Output("crown_to_front_horizontal_m", "m", "crown to front, horizontal", observable=True),
    Output("crown_to_front_drop_m", "m", "crown to front, drop", observable=True, member=False),
    Output("detached", "", "left the ground", member=False),
    Output("volume_final_m3", "m^3", "final volume", "{:.4g}", observable=True),
    Output("entrained_m3", "m^3", "entrained volume", "{:.4g}", observable=True),
    Output("deposited_m3", "m^3", "deposited volume", "{:.4g}", observable=True),
    Output("Mbar_kg_per_m", "kg/m", "Voellmy coefficient Mbar", member=False),
    Output("Mbar_source", "", "origin of Mbar", member=False),
    Output("message", "", "why the run ended", member=False),
    Output("end_code", "", "end code"),
    Output("shear_zone_bound_reached", "", "dispersive thickness at its bound", by="engine", member=False),
    Output("energies_at_end_J", "J", "energies at the end", by="engine", member=False),
)


def summary_columns(rh, x0, x_end, t_end, vmax, extra_max, code, reversals, residual, geo, phase, Mbar, Mbar_source, details=None,
                    detached=False, x_range=None, volumes=None) -> dict:
    """The summary of many runs as columns, one entry per member (the engine passes one).

    The outputs of :data:`OUTPUTS` computed by both solvers, then the rheology's maxima.

    Parameters
    ----------
    rh : runout.rheology.Rheology
        The rheology.
    x0 : float or ndarray
        Initial centroid positions [m].
    x_end : float or ndarray
        Final centroid positions [m].
    t_end : float or ndarray
        Durations [s].
    vmax : float or ndarray
        Largest speeds [m/s].
    extra_max : mapping
        The rheology's tracked maxima (:attr:`runout.rheology.Rheology.maxima`), by key.
    code : int or ndarray of int
        End codes (:data:`MESSAGES`).
    reversals : int or ndarray of int
        Slide-backs.
    residual : float or ndarray
        Energy residuals [-] (:func:`energy_residual`).
    geo : array_like
        The rows of :func:`end_geometry` per member, ``(N_GEOMETRY, members)``.
    phase : int or ndarray of int
        The final phase (:func:`runout.geometry.phase_at`).
    Mbar : float or ndarray
        The Voellmy coefficient [kg/m] (None where not used).
    Mbar_source : str or ndarray
        Its origin.
    details : sequence of str, optional
        Text appended to each member's end message.
    detached : bool or ndarray of bool, optional
        Whether the centripetal load lifted the mass off the ground at some time.
    x_range : tuple of ndarray, optional
        The least and the greatest centroid position over the motion [m] (default: the start
        and the end).
    volumes : tuple of ndarray, optional
        The initial and final volumes, the volumes deposited along the path and eroded [m^3]
        (the mass law; default: none known, NaN).  The entrained volume is the growth
        ``V_final - V0`` where nothing deposited, else the eroded one.

    Returns
    -------
    dict of str to ndarray
        One column per output key.
    """
    n = np.size(x_end)

    def col(a, dtype=float):
        return np.array(np.broadcast_to(np.asarray(a, dtype=dtype), (n,)))

    geo = np.asarray(geo, dtype=float).reshape(N_GEOMETRY, n)
    code = budget_checked(col(code, np.int64), col(residual))
    messages = np.array([MESSAGES[int(c)] for c in code], dtype=object)
    if details is not None:
        messages = np.array([m + d for m, d in zip(messages, details)], dtype=object)
    detached = col(detached, bool)
    messages = np.array([m + ("; " if m else "") + DETACHED_NOTE if d else m for m, d in zip(messages, detached)], dtype=object)
    values = {
        "model": np.full(n, rh.label, dtype=object),
        "travel_m": col(x_end) - col(x0),
        "furthest_m": (np.maximum(col(x_end), col(x0)) if x_range is None else col(x_range[1])) - col(x0),
        "rearmost_m": (np.minimum(col(x_end), col(x0)) if x_range is None else col(x_range[0])) - col(x0),
        "front_beyond_toe_m": geo[0],
        "horizontal_m": geo[1],
        "drop_m": geo[2],
        "reach_angle_deg": geo[3],
        "vmax_ms": col(vmax),
        "duration_s": col(t_end),
        "stopped": np.isin(code, REST_CODES),
        "never_stops": code == NEVER_STOPS,
        "energy_residual": col(residual),
        "final_phase": col(phase, np.int64),
        "reversals": col(reversals, np.int64),
        "front_x_m": geo[4],
        "front_z_m": geo[5],
        "crown_to_front_horizontal_m": geo[6],
        "crown_to_front_drop_m": geo[7],
        "detached": detached,
        "volume_final_m3": col(np.nan if volumes is None else volumes[1]),
        "entrained_m3": col(np.nan if volumes is None else np.where(np.asarray(volumes[2]) > 0.0, volumes[3], np.asarray(volumes[1]) - np.asarray(volumes[0]))),
        "deposited_m3": col(np.nan if volumes is None else volumes[2]),
        "Mbar_kg_per_m": col(Mbar, object),
        "Mbar_source": col(Mbar_source, object),
        "message": messages,
        "end_code": code,
    }
    out = {o.key: values[o.key] for o in OUTPUTS if o.by == "both"}
    for key in rh.maxima:
        out[key] = col(extra_max[key])
    return out


def budget_checked(code: np.ndarray, residual: np.ndarray) -> np.ndarray:
    """The end codes ``code`` with :data:`BUDGET_OPEN` where the budget is open.

    Open: the energy residual [-] exceeds :data:`ENERGY_TOLERANCE`.  Runs that already end as
    not followed to their end (``WORK``, ``FAILED``) keep their codes: no run with an open
    budget is reported at rest.

    Parameters
    ----------
    code : numpy.ndarray
        End codes (:data:`MESSAGES`), one per run.
    residual : numpy.ndarray
        Energy residuals [-] (:func:`energy_residual`), one per run.

    Returns
    -------
    numpy.ndarray
        The end codes, checked.
    """
    open_ = (residual > ENERGY_TOLERANCE) & ~np.isin(code, (WORK, FAILED))
    return np.where(open_, BUDGET_OPEN, code)


def row(columns: dict, i: int = 0) -> dict:
    """Member ``i`` of summary columns as a plain dict (JSON-ready scalars).

    Parameters
    ----------
    columns : dict of str to array_like
        Summary columns, one value per member (each in its column's own unit).
    i : int, optional
        The member's index [-] (default 0, the first).

    Returns
    -------
    dict
        Each column's value for member ``i``, NumPy scalars turned into Python ones.
    """
    out = {}
    for k, v in columns.items():
        x = v[i]
        if isinstance(x, np.generic):
            x = x.item()
        out[k] = x
    return out
