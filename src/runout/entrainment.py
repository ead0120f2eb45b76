"""Entrainment: the mass grows where the path is erodible (docs/entrainment.md).

A zone of the path grows the volume at a rate ``E_s`` [1/m] of centroid travel,
``dV/ds = E_s V`` (McDougall and Hungr 2005), while the block's **centroid** is over it and
moves onto ground it has not covered before: the rule of this module, in one place.  So
the volume is a function of the furthest centroid position reached, ``x_f``:
``V(x_f) = V0 exp(sum_k E_k |[A_k, C_k] cut at x_f|)``, where zone ``k`` runs over the path
coordinates ``[A_k, C_k]``: its own interval, less what lies behind the initial centroid,
and ended where its maximum erodible depth is used up.  On the way back over eroded ground
(a slide-back) and on the way forward again up to ``x_f`` nothing more is taken.

The constants of a member that follow the mass (:func:`grow`) are the mass ``m0``, the
height ``H = V / Omega`` (the basal area is kept), the granular-temperature inertia ``K``
(proportional to the mass, eq. 36) and the depth of the water table ``d_w``: entrained
material from a saturated zone adds to the saturated height at the base, dry material
adds to the dry height, so ``d_w`` grows by the dry part of the growth.

Material joins at rest: the momentum of the moving inertia ``I`` is shared with it, so the
equation of motion gains ``-E_s u^2`` (in the direction of motion) where the block takes
fresh ground, and the energy budget gains two terms of its own: the loss of joining,
``dE_join/dt = I E_s u^3 / 2``, and the potential energy the entrained mass brings,
``dE_in/dt = (Ep / m) dm/dt`` (exact where ``Ep`` is proportional to the mass at a given
position: every rheology but a dilated G-M, which entrainment refuses).

Deposition is the same law with a negative rate (:func:`deposition_spans`): on fresh ground
less steep than the critical slope ``S_c = tan(theta_dep)``, ``dV/ds = -D_s (1 - (S/S_c)^2) V``
(Carretier et al. 2016; Keck et al. 2024), one span per segment of the path, none on erodible
ground.  Deposited material leaves with the block's velocity: no force, ``dv/dt`` unchanged,
and the budget gains ``dE_dep/dt = (I u^2 / 2 + Ep) |e| u``, the kinetic and potential
energy it carries away (:func:`exchange`).

References
----------
.. [1] O. Hungr (1995), A model for the runout analysis of rapid flow slides, debris flows,
   and avalanches, Can. Geotech. J. 32, 610-623, doi:10.1139/t95-063 (DAN; entrainment as a
   volume growth along the path).
.. [2] S. McDougall and O. Hungr (2005), Dynamic modelling of entrainment in rapid
   landslides, Can. Geotech. J. 42, 1437-1448, doi:10.1139/t05-064 (the natural exponential
   growth rate ``E_s = ln(V_f / V_0) / S``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any, Iterable, Mapping

import numpy as np

from ._jit import jitable
from .geometry import ROW_PSI
from .params import PARAMETERS, ParameterError
from .rheology import grow

# the rows of a member's zone table (:func:`zone_table`), one column per zone
Z_A, Z_C, Z_E, Z_SAT, Z_VA, Z_SATB, Z_EROB, Z_DEPB = range(8)
N_ZROWS = 8



@dataclass(frozen=True)
class Zone:
    """One erodible zone of the path.

    Parameters
    ----------
    start : float
        Horizontal path position of the block's centroid where the zone starts [m] (measured
        like ``front_x_m``).
    end : float
        Where it ends [m], greater than ``start``.
    E_s : float, optional
        The zone's growth rate [1/m] (``dV/ds = E_s V``).
    final_volume : float, optional
        The volume after the whole zone [m^3] (instead of ``E_s``; McDougall and Hungr 2005).
    max_depth : float, optional
        Caps what the zone can give [m]: depth times the strip the block's width ``Omega / l``
        sweeps over it.
    saturated : bool, optional
        Whether the entrained material is saturated.
    """

    start: float
    end: float
    E_s: float | None = None
    final_volume: float | None = None
    max_depth: float | None = None
    saturated: bool = False

    def table(self) -> dict[str, Any]:
        """The zone as a case file's ``[[entrainment]]`` table.

        Returns
        -------
        dict
            The keys that are set, in the zone's units ([m], [1/m], [m^3]).
        """
        return {k: v for k, v in asdict(self).items() if v is not None}


KEYS = tuple(f.name for f in fields(Zone))  # a case file's [[entrainment]] keys
RATE = "E_s"  # the parameter that gives the rate of the zones that give none of their own
E_S_RANGE = (float(PARAMETERS[RATE].lo), float(PARAMETERS[RATE].hi))  # 1/m: a zone's own E_s has the parameter's range
DEPTH_MAX = 1e4  # m: the largest erodible depth (a zone's max_depth, a depth column or raster)
# The largest growth V / V0 [-] the zones of a member may allow (docs/entrainment.md, "The bound
# on the growth"): the block keeps its basal area, so its height grows by the same factor, and a
# hundredfold growth is ten times the largest the default prior of E_s covers (10).  A judgement.
MAX_GROWTH = 100.0


def _number(value, key, where, lo, hi, lo_open, unit):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or value < lo or (lo_open and value == lo) or value > hi:
        rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"
        raise ParameterError(f"{where}: {key} = {value!r} must be a finite number in {rng} {unit}".rstrip())
    return float(value)


def zones_from_tables(tables: Any, where: str) -> tuple[Zone, ...]:
    """Zones from a case file's ``[[entrainment]]`` tables, checked.

    Parameters
    ----------
    tables : list of mapping or mapping
        The tables (one per zone).
    where : str
        Where they stand, for messages.

    Returns
    -------
    tuple of Zone
        The zones, in order.

    Raises
    ------
    runout.params.ParameterError
        An unknown or missing key, a value out of range, both ``E_s`` and ``final_volume``, or
        zones that overlap or are out of order (each message names the zone, 1-based, the key
        and the allowed range).
    """
    if isinstance(tables, Mapping):
        tables = [tables]
    if not isinstance(tables, (list, tuple)):
        raise ParameterError(f"{where}: entrainment must be one table per zone ([[entrainment]])")
    zones = []
    for k, t in enumerate(tables, 1):
        w = f"{where} [[entrainment]] zone {k}"
        if not isinstance(t, Mapping):
            raise ParameterError(f"{w}: a zone is a table with {', '.join(KEYS)}")
        unknown = [key for key in t if key not in KEYS]
        if unknown:
            raise ParameterError(f"{w}: unknown key {unknown[0]!r}; a zone takes {', '.join(KEYS)}")
        for key in ("start", "end"):
            if key not in t:
                raise ParameterError(f"{w}: {key} is missing (horizontal path position of the centroid [m], as front_x_m)")
        start = _number(t["start"], "start", w, -1e9, 1e9, False, "m")
        end = _number(t["end"], "end", w, -1e9, 1e9, False, "m")
        if not end > start:
            raise ParameterError(f"{w}: end = {end:g} m must be greater than start = {start:g} m")
        if "E_s" in t and "final_volume" in t:
            raise ParameterError(f"{w}: give one of E_s [1/m] and final_volume [m^3] (or neither: the parameter E_s then applies)")
        E_s = _number(t["E_s"], "E_s", w, *E_S_RANGE, False, "1/m") if "E_s" in t else None
        final = _number(t["final_volume"], "final_volume", w, 0.0, 1e12, True, "m^3") if "final_volume" in t else None
        depth = _number(t["max_depth"], "max_depth", w, 0.0, DEPTH_MAX, True, "m") if "max_depth" in t else None
        sat = t.get("saturated", False)
        if not isinstance(sat, bool):
            raise ParameterError(f"{w}: saturated = {sat!r} must be true or false")
        zones.append(Zone(start, end, E_s, final, depth, sat))
    for k in range(1, len(zones)):
        if zones[k].start < zones[k - 1].end:
            raise ParameterError(f"{where} [[entrainment]]: zones {k} and {k + 1} overlap or are out of order "
                                 f"(zone {k + 1} starts at {zones[k].start:g} m, before zone {k} ends at {zones[k - 1].end:g} m)")
    return tuple(zones)


def takes_rate(zones: Iterable[Zone]) -> bool:
    """Whether the parameter :data:`RATE` changes a run on these zones.

    It does where some zone gives neither its own ``E_s`` nor a ``final_volume``.

    Parameters
    ----------
    zones : iterable of Zone
        A scenario's zones.

    Returns
    -------
    bool
        True where some zone takes the parameter's rate.
    """
    return any(z.E_s is None and z.final_volume is None for z in zones)


def unused_rate(E_s, taken: bool, why: str) -> str | None:
    """The note that the rate :data:`RATE` is given but changes nothing, else None.

    Not an error: a case's defaults may carry ``E_s`` (a calibrated value) for the runs that
    have erodible ground.  The commands say it in their notes (``runout run`` on stderr, the
    flow's summary, ``map.json``).

    Parameters
    ----------
    E_s : float or numpy.ndarray or None
        The run's ``E_s`` [1/m], or the members' (drawn; NaN: not given); None: not given.
    taken : bool
        Whether some ground takes it (:func:`takes_rate` of the zones; an erodible raster).
    why : str
        Why none does, for the note (what the run lacks).

    Returns
    -------
    str or None
        The one-line note, naming the parameter.
    """
    given = np.asarray([] if E_s is None else E_s, dtype=float).reshape(-1)
    given = given[np.isfinite(given)]
    if taken or not given.size:
        return None
    lo, hi = float(given.min()), float(given.max())
    value = f"{lo:g} 1/m" if lo == hi else f"{lo:g} to {hi:g} 1/m (drawn)"
    return f"{RATE} = {value} has no effect: {why}"


DEPTH_COLUMN = "erodible_depth"  # the optional third column of a profile CSV [m]; a DEM case's raster key of the same name


def zones_from_depth(x, z, depth, saturated: bool = False, where: str = "erodible depth") -> tuple[Zone, ...]:
    """The entrainment zones of an erodible depth [m] given at the vertices of a path.

    The depth is given at the vertices ``(x, z)`` [m] (a profile CSV's column, a raster
    sampled along a DEM transect) and is linear between them. Each run of vertices with a positive depth is one zone, from the last vertex before it
    with none to the first after it (where the interpolated depth is positive), with the
    rate of the parameter ``E_s`` and ``max_depth`` the run's mean depth along the path:
    ``int depth ds / (zone length)``, so the zone's cap (:func:`zone_table`) is the volume
    of the erodible layer under the strip the block's width sweeps, ``int depth ds x Omega/l``.
    Within a run the cap is the run's total: where the depth varies along it the block
    takes at ``E_s`` until the run's volume is used up (docs/entrainment.md).

    Parameters
    ----------
    x, z : array_like
        The path's vertices: horizontal position and elevation [m].
    depth : array_like
        The erodible depth at each vertex [m], finite, in ``[0, DEPTH_MAX]``.
    saturated : bool
        Whether the entrained material is saturated.
    where : str
        What the depth came from, for the messages.

    Returns
    -------
    tuple of Zone
        One zone per run of positive depth, in order along the path.

    Raises
    ------
    runout.params.ParameterError
        A depth that is not finite or is outside ``[0, DEPTH_MAX]`` [m], naming the first
        such vertex.
    """
    x, z, d = (np.asarray(a, dtype=float) for a in (x, z, depth))
    bad = np.flatnonzero(~np.isfinite(d) | (d < 0.0) | (d > DEPTH_MAX))
    if bad.size:
        k = int(bad[0])
        raise ParameterError(f"{where}: {DEPTH_COLUMN} = {float(d[k]):g} m at x = {x[k]:g} m must be a finite depth in [0, {DEPTH_MAX:g}] m")
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(z)))])
    cuts = np.flatnonzero(np.diff(np.concatenate([[0], (d > 0.0).astype(int), [0]])))  # each run's first point, and one past its last
    layer = np.concatenate([[0.0], np.cumsum(0.5 * (d[1:] + d[:-1]) * np.diff(s))])  # int depth ds from the first point [m^2]
    zones = []
    for first, end in zip(cuts[::2], cuts[1::2]):
        a, b = max(first - 1, 0), min(end, d.size - 1)
        if b > a:  # a path of one point has no length to erode
            zones.append(Zone(float(x[a]), float(x[b]), max_depth=float(layer[b] - layer[a]) / float(s[b] - s[a]), saturated=bool(saturated)))
    return tuple(zones)


def zone_table(zones: Iterable[Zone], profile, x0: float, V0: float, width: float, E_s: float | None = None,
               deposition: tuple | None = None) -> np.ndarray:
    """The table of a member's zones on a profile, one column per zone.

    Per zone (rows ``Z_*``): the path coordinates ``A, C`` [m] over which the centroid
    entrains (the zone, less what lies behind the initial centroid ``x0``, ended where its
    ``max_depth`` is used up), the rate ``E`` [1/m], whether it is saturated (1.0, 0.0),
    ``V(A) / V0`` [-], the saturated growth ``V_sat / V0`` [-] and the eroded and deposited
    volumes over ``V0`` [-] of the zones before it (so that :func:`growth` looks one zone
    up).  A zone with ``final_volume`` gets ``E = ln(V_f / V(A)) / (C - A)``, ``V(A)`` the
    volume entering it; one that gives neither its rate nor its final volume, the member's
    parameter ``E_s``.  With ``deposition``, the spans of :func:`deposition_spans` between the
    erodible zones are columns of a negative rate ``E = -D`` whose saturated row is the
    water column's share of the height entering, ``(H - d_w) / H``: deposited material
    leaves as a slice of the whole column, so the water table keeps its relative depth.

    Parameters
    ----------
    zones : iterable of Zone
        The zones, in order along the path, not overlapping.
    profile : runout.geometry.Profile
        The path.
    x0 : float
        Path coordinate of the initial centroid [m].
    V0 : float
        Initial volume [m^3].
    width : float
        The block's width ``Omega / l`` [m].
    E_s : float, optional
        The member's parameter ``E_s`` [1/m] (None or NaN: not set).
    deposition : tuple, optional
        ``(D_s [1/m], theta_dep [rad], H [m], d_w [m])``: the deposition law's parameters and
        the member's initial height and water table (None, or ``D_s = 0``: no deposition).

    Returns
    -------
    ndarray
        ``(N_ZROWS, zones)``.

    Raises
    ------
    runout.params.ParameterError
        Zones out of order, off the path or behind the initial centroid, a final volume not
        above the volume entering, or no rate.

    References
    ----------
    .. [1] McDougall, S. and Hungr, O. (2005), Dynamic modelling of entrainment in rapid landslides, Can. Geotech. J. 42, 1437-1448, doi:10.1139/t05-064.
    """
    zones = tuple(zones)
    for k in range(1, len(zones)):
        if zones[k].start < zones[k - 1].end:
            raise ParameterError(f"entrainment zones {k} and {k + 1} overlap or are out of order (zone {k + 1} starts at "
                                 f"{zones[k].start:g} m, before zone {k} ends at {zones[k - 1].end:g} m)")
    spans = []
    for k, z in enumerate(zones, 1):
        try:
            a, b = profile.s_at_h(z.start, f"entrainment zone {k} start"), profile.s_at_h(z.end, f"entrainment zone {k} end")
        except ValueError as err:
            raise ParameterError(str(err)) from None
        a = max(a, x0)
        if not b > a:
            raise ParameterError(f"entrainment zone {k} ({z.start:g} to {z.end:g} m) lies behind the block's initial centroid: "
                                 "the block takes only fresh ground ahead of it (docs/entrainment.md)")
        spans.append((a, b, k, z))
    D_s, f_w = 0.0, 0.0
    if deposition is not None and deposition[0] > 0.0:
        D_s, theta_dep, H0, d_w0 = (float(v) for v in deposition)
        f_w = (H0 - d_w0) / H0
        spans += [(a, b, 0, -r) for a, b, r in deposition_spans(profile, x0, D_s, math.tan(theta_dep), [sp[:2] for sp in spans])]
        spans.sort(key=lambda sp: sp[0])
    cols = []
    ln_v = 0.0
    for a, b, k, z in spans:
        if k == 0:  # a deposition span: its rate is z (< 0)
            cols.append((a, b, z, 0.0, math.exp(ln_v)))
            ln_v += z * (b - a)
            continue
        E, c = _zone_rate(k, z, a, b, V0 * math.exp(ln_v), width, E_s)
        cols.append((a, c, E, 1.0 if z.saturated else 0.0, math.exp(ln_v)))
        check_growth(k, z, E, a, b, ln_v, ln_v + E * (c - a), V0, width)
        ln_v += E * (c - a)
    return _running_sums(cols, f_w)


def _zone_rate(k, z, a, b, V_a, width, E_s):
    """The rate ``E`` [1/m] of erodible zone ``k`` over ``[a, b]`` [m] entered at volume ``V_a``
    [m^3], and where its ``max_depth`` is used up, ``c`` [m] (:func:`zone_table`)."""
    if z.final_volume is not None:
        if not z.final_volume > V_a:
            raise ParameterError(f"entrainment zone {k}: final_volume = {z.final_volume:g} m^3 must exceed the volume "
                                 f"entering it, {V_a:.6g} m^3")
        E = math.log(z.final_volume / V_a) / (b - a)
        if not E_S_RANGE[0] <= E <= E_S_RANGE[1]:
            raise ParameterError(f"entrainment zone {k} ({z.start:g} to {z.end:g} m): final_volume = {z.final_volume:g} m^3 implies "
                                 f"E_s = ln(V_f / V_in) / S = {E:.3g} 1/m over its {b - a:.4g} m of path, outside the range of E_s "
                                 f"[{E_S_RANGE[0]:g}, {E_S_RANGE[1]:g}] 1/m (docs/entrainment.md)")
    elif z.E_s is not None:
        E = float(z.E_s)
    elif E_s is not None and np.isfinite(E_s):
        E = float(E_s)
    else:
        raise ParameterError(f"entrainment zone {k} gives neither E_s nor final_volume, and the parameter E_s is not set "
                             f"(allowed: [{E_S_RANGE[0]:g}, {E_S_RANGE[1]:g}] 1/m)")
    c = b
    if z.max_depth is not None and E > 0.0:
        cap = z.max_depth * (b - a) * width
        c = min(b, a + math.log1p(cap / V_a) / E)
    return E, c


def _running_sums(cols, f_w):
    """The zone table from its columns ``(A, C, E, saturated, V(A) / V0)``: the running sums of
    the saturated growth, the eroded and the deposited volume over ``V0`` before each zone;
    ``f_w`` the initial water column's share of the height, ``(H - d_w) / H`` [-]."""
    table = np.zeros((N_ZROWS, len(cols)))
    sat = ero = dep = 0.0
    for k, col in enumerate(cols):
        table[:Z_SATB, k] = col
        table[Z_SATB, k] = sat  # the saturated growth of the zones before (what growth() adds up, in its order)
        table[Z_EROB, k], table[Z_DEPB, k] = ero, dep
        try:
            grown = math.exp(table[Z_E, k] * (table[Z_C, k] - table[Z_A, k]))
        except OverflowError:  # as in compiled code (and NumPy): the growth overflows to inf
            grown = math.inf
        if table[Z_E, k] < 0.0:  # deposition: the water column leaves in proportion, h_w -> h_w V / V(A)
            table[Z_SAT, k] = (f_w + sat) / table[Z_VA, k]
            dep += table[Z_VA, k] * (1.0 - grown)
        else:
            with np.errstate(invalid="ignore", over="ignore"):
                ero += table[Z_VA, k] * (grown - 1.0)
        with np.errstate(invalid="ignore", over="ignore"):  # a dry zone's 0 x inf is NaN, as where growth() added it up
            sat += table[Z_SAT, k] * table[Z_VA, k] * (grown - 1.0)
    return table


def deposition_spans(profile, x0: float, D_s: float, S_c: float, taken=()) -> list[tuple[float, float, float]]:
    """Where along a path the block deposits, and at which rate: one span per segment.

    The volume decreases with the centroid's travel ``s`` on ground less steep than the
    critical slope ``S_c``,

        dV/ds = -D_s (1 - (S / S_c)^2) V      for 0 < S < S_c,      -D_s V for S <= 0,

    with ``S = tan(psi)`` the slope of the path's segment under the centroid (positive
    descending).  ``1 / D_s`` is the transport length on level ground: the deposition law of
    Carretier et al. (2016), whose slope factor ``1 - (S/S_c)^2`` is the "L metric" of
    Campforts et al. (2020) that Keck et al. (2024) use to deposit a mass-wasting runout with
    a critical slope.  On adverse ground (a run-up) the full rate applies.  Erodible ground
    (``taken``) erodes and does not deposit: the spans leave it out.

    Parameters
    ----------
    profile : runout.geometry.Profile
        The path (an unbounded last segment goes on without end).
    x0 : float
        Path coordinate of the initial centroid [m]: ground behind it is not fresh.
    D_s : float
        Deposition rate on level ground [1/m], > 0.
    S_c : float
        Critical slope ``tan(theta_dep)`` [-], > 0.
    taken : iterable of (float, float)
        Path intervals [m] of the erodible zones, where nothing deposits.

    Returns
    -------
    list of (float, float, float)
        ``(a [m], b [m], rate [1/m])``, in order along the path, not overlapping.

    References
    ----------
    .. [1] S. Carretier, P. Martinod, M. Reich and Y. Godderis (2016), Modelling sediment clasts
       transport during landscape evolution, Earth Surf. Dynam. 4, 237-251, doi:10.5194/esurf-4-237-2016.
    .. [2] B. Campforts, C. M. Shobe, P. Steer et al. (2020), HyLands 1.0: a hybrid landscape
       evolution model to simulate the impact of landslides and landslide-derived sediment on
       landscape evolution, Geosci. Model Dev. 13, 3863-3886, doi:10.5194/gmd-13-3863-2020.
    .. [3] J. R. Keck, E. Istanbulluoglu, B. Campforts, G. Tucker and A. Horner-Devine (2024), A
       landslide runout model for sediment transport, landscape evolution, and hazard assessment
       applications, Earth Surf. Dynam. 12, 1165-1191, doi:10.5194/esurf-12-1165-2024.
    """
    S = np.tan(profile.table[ROW_PSI][:-1])
    rate = D_s * np.where(S <= 0.0, 1.0, np.maximum(1.0 - (S / S_c) ** 2, 0.0))
    lo, hi = profile.s[:-1].astype(float), profile.s[1:].astype(float)
    if not profile.bounded:
        hi[-1] = math.inf
    cuts = sorted(taken)
    spans = []
    for a, b, r in zip(lo, hi, rate):
        a = max(float(a), x0)
        if not (r > 0.0 and b > a):
            continue
        for ta, tb in cuts:  # what is left of [a, b] outside the erodible intervals
            if tb <= a or ta >= b:
                continue
            if ta > a:
                spans.append((a, float(ta), float(r)))
            a = max(a, float(tb))
            if a >= b:
                break
        if b > a:
            spans.append((a, float(b), float(r)))
    return spans


def check_growth(k: int, zone: Zone, E: float, a: float, b: float, ln_before: float, ln_after: float, V0: float, width: float) -> None:
    """Refuse a zone through which the volume could grow beyond :data:`MAX_GROWTH` times V0.

    The growth counted is what the whole zone could give (docs/entrainment.md, the bound on
    the growth).

    Parameters
    ----------
    k : int
        The zone's number (1-based), for the message.
    zone : Zone
        The zone.
    E : float
        Its rate [1/m] (its own, implied by its final volume, or the parameter ``E_s``).
    a, b : float
        The path coordinates [m] over which the centroid could entrain (before the cap).
    ln_before, ln_after : float
        ``ln(V / V0)`` [-] entering the zone and after it (with its cap).
    V0 : float
        The initial volume [m^3].
    width : float
        The block's width ``Omega / l`` [m].

    Raises
    ------
    ParameterError
        One line naming the zone, its rate and the allowed range of ``E_s`` (or of its
        ``final_volume``), and the ``max_depth`` that would bound it.
    """
    ln_max = math.log(MAX_GROWTH)
    if ln_after <= ln_max:
        return
    room = ln_max - ln_before  # what is left of ln(MAX_GROWTH) when the block enters the zone
    head = f"entrainment zone {k} ({zone.start:g} to {zone.end:g} m)"
    if zone.final_volume is not None:
        raise ParameterError(f"{head}: final_volume = {zone.final_volume:g} m^3 would make the volume {math.exp(ln_after):.3g} times the "
                             f"initial {V0:.6g} m^3, more than the allowed {MAX_GROWTH:g} times: give at most "
                             f"{V0 * MAX_GROWTH:.6g} m^3 (docs/entrainment.md)")
    depth = V0 * math.exp(ln_before) * math.expm1(room) / ((b - a) * width) if room > 0.0 else 0.0
    raise ParameterError(f"{head}: E_s = {E:.3g} 1/m over its {b - a:.4g} m of path would make the volume {math.exp(min(ln_after, 700.0)):.3g} "
                         f"times the initial {V0:.6g} m^3, more than the allowed {MAX_GROWTH:g} times: on this zone E_s must be in "
                         f"[0, {max(room, 0.0) / (b - a):.3g}] 1/m, or max_depth at most {depth:.3g} m (docs/entrainment.md)")


def _no_growth(Z, x):
    return 1.0, 0.0


@jitable(absent=_no_growth)
def growth(Z, x):
    """The growth of the volume and of its saturated part at the end of the eroded ground.

    Zones wholly behind ``x`` give their totals (the table's running sums); the one that holds
    it, found by a binary search over the zones' starts, its part so far: one exponential,
    whatever the number of zones (the cost per stage of both drivers).

    Parameters
    ----------
    Z : numpy.ndarray or None
        The zone table (:func:`zone_table`); ``None``: the mass is constant.
    x : float
        The furthest centroid position reached [m].

    Returns
    -------
    tuple of float
        ``(V / V0, V_sat / V0)`` [-]: ``V(x) = V0 exp(sum_k E_k |[A_k, C_k] cut at x|)`` and
        the saturated part of what was entrained; ``(1, 0)`` for a constant mass.

    References
    ----------
    .. [1] McDougall, S. and Hungr, O. (2005), Dynamic modelling of entrainment in rapid
       landslides, Can. Geotech. J. 42, 1437-1448, doi:10.1139/t05-064.
    """
    if Z is None:
        return 1.0, 0.0
    return _grown(Z, _zone_before(Z, x), x)


@jitable
def _zone_before(Z, x):
    """The last zone that starts before ``x`` [m] (-1: none), as ``searchsorted(A, x) - 1``
    (a NaN ``x`` after every zone), by a bisection written out: one comparison for one zone."""
    lo, hi = 0, Z.shape[1]
    while lo < hi:
        mid = (lo + hi) >> 1
        if not x <= Z[Z_A, mid]:
            lo = mid + 1
        else:
            hi = mid
    return lo - 1


@jitable
def _grown(Z, k, x):
    """:func:`growth` at ``x`` [m] with ``k`` the last zone that starts before it (-1: none)."""
    if k < 0:
        return 1.0, 0.0
    grown = math.exp(Z[Z_E, k] * (min(x, Z[Z_C, k]) - Z[Z_A, k]))
    return Z[Z_VA, k] * grown, Z[Z_SATB, k] + Z[Z_SAT, k] * Z[Z_VA, k] * (grown - 1.0)


def growth_along(Z, x) -> tuple[np.ndarray, np.ndarray]:
    """:func:`growth` at each of several positions.

    Parameters
    ----------
    Z : numpy.ndarray
        The zone table (:func:`zone_table`).
    x : array_like
        Furthest centroid positions reached [m].

    Returns
    -------
    tuple of numpy.ndarray
        ``(V / V0, V_sat / V0)`` [-], each of the shape of ``x``.
    """
    out = np.array([growth(Z, float(xi)) for xi in np.ravel(x)]).reshape(-1, 2)
    return out[:, 0].reshape(np.shape(x)), out[:, 1].reshape(np.shape(x))


def exchanged_along(Z, x) -> tuple[np.ndarray, np.ndarray]:
    """The volumes eroded and deposited up to each of several ends of the eroded ground.

    Parameters
    ----------
    Z : numpy.ndarray
        The zone table (:func:`zone_table`).
    x : array_like
        Furthest centroid positions reached [m].

    Returns
    -------
    tuple of numpy.ndarray
        ``(V_eroded / V0, V_deposited / V0)`` [-], each of the shape of ``x``: the zones wholly
        behind ``x`` give their running sums (rows ``Z_EROB``, ``Z_DEPB``), the one that holds
        it its part so far, ``V(A) (exp(E (min(x, C) - A)) - 1)`` (with the sign of its rate).
    """
    x = np.asarray(x, dtype=float)
    if Z.shape[1] == 0:
        return np.zeros(x.shape), np.zeros(x.shape)
    k = np.searchsorted(Z[Z_A], x, side="left") - 1  # the last zone that starts before x, as _zone_before
    kc = np.maximum(k, 0)
    with np.errstate(invalid="ignore", over="ignore"):
        part = Z[Z_VA, kc] * np.expm1(Z[Z_E, kc] * (np.minimum(x, Z[Z_C, kc]) - Z[Z_A, kc]))
    inside = k >= 0
    eroded = np.where(inside, Z[Z_EROB, kc] + np.where(Z[Z_E, kc] > 0.0, part, 0.0), 0.0)
    deposited = np.where(inside, Z[Z_DEPB, kc] - np.where(Z[Z_E, kc] < 0.0, part, 0.0), 0.0)
    return eroded, deposited


@jitable
def rate(Z, x):
    """The entrainment rate of the zone that holds a centroid position.

    The zone is found by a binary search over the zones' starts (the zones of a table do not
    overlap): the cost does not grow with their number.

    Parameters
    ----------
    Z : numpy.ndarray
        The zone table (:func:`zone_table`).
    x : float
        The centroid position [m].

    Returns
    -------
    float
        ``E_s`` [1/m] of the zone ``[A, C)`` that holds ``x``; 0 outside the zones.
    """
    return _rate_from(Z, _zone_before(Z, x), x)


@jitable
def _rate_from(Z, k, x):
    """:func:`rate` at ``x`` [m] with ``k`` the last zone that starts before it (-1: none):
    the zone that holds ``x`` is ``k``, or the next where it starts at ``x``."""
    if k + 1 < Z.shape[1] and not x < Z[Z_A, k + 1]:
        k += 1
    if k >= 0 and x < Z[Z_C, k]:
        return Z[Z_E, k]
    return 0.0


def rate_along(Z, x) -> np.ndarray:
    """:func:`rate` at each of several positions.

    Parameters
    ----------
    Z : numpy.ndarray
        The zone table (:func:`zone_table`).
    x : array_like
        Centroid positions [m].

    Returns
    -------
    numpy.ndarray
        ``E_s`` [1/m] at each position (0 outside the zones).
    """
    x = np.asarray(x, dtype=float)
    k = np.searchsorted(Z[Z_A], x, side="right") - 1
    kc = np.maximum(k, 0)
    return np.where((k >= 0) & (x < Z[Z_C, kc]), Z[Z_E, kc], 0.0)


def edges(Z: np.ndarray) -> np.ndarray:
    """Path coordinates where the growth rate jumps (the zones' entrainment starts and ends), sorted.

    Parameters
    ----------
    Z : ndarray
        A zone table (:func:`zone_table`).

    Returns
    -------
    ndarray
        Path coordinates [m].
    """
    return np.unique(np.concatenate([Z[Z_A], Z[Z_C]])) if Z.shape[1] else np.zeros(0)


def _no_mass_change(Z, c, c0, x, x_f, s):
    return 0.0


@jitable(absent=_no_mass_change)
def set_mass(Z, c, c0, x, x_f, s):
    """Set the constants that follow the mass, and return the rate of entrainment now.

    Parameters
    ----------
    Z : numpy.ndarray or None
        The zone table (:func:`zone_table`); ``None``: the mass is constant (nothing is set).
    c : numpy.ndarray
        The constants of the run (:func:`runout.rheology.pack`), set in place by
        :func:`runout.rheology.grow` (mass, height, granular inertia, water table).
    c0 : numpy.ndarray
        The initial constants.
    x : float
        The centroid position [m].
    x_f : float
        The end of the eroded ground [m] (the furthest centroid position reached).
    s : float
        The direction of motion (+1, -1; 0: at rest).

    Returns
    -------
    float
        The rate ``E_s`` [1/m] at which the block entrains now (negative: deposits): where it
        moves forward (``s > 0``) onto fresh ground (``x >= x_f``) inside a zone, else 0.
    """
    if Z is None:
        return 0.0
    x_e = max(x, x_f)
    k = _zone_before(Z, x_e)  # one search for both: the rate matters only where x_e is x
    g, sat = _grown(Z, k, x_e)
    grow(c, c0, g, sat)
    if s > 0.0 and x >= x_f:
        return _rate_from(Z, k, x)
    return 0.0  # a rate (finite, >= 0) times 0


@jitable
def joining(a, e_s, u, s, inertia, ep):
    """Material joining at rest: the acceleration and the two power terms of the budget.

    The moving inertia ``I`` shares its momentum with the mass taken at ``dm/dt = E_s m u``,
    so the acceleration gains ``-s E_s u^2``; the joining dissipates ``I E_s u^3 / 2`` and the
    new mass brings its potential energy, ``(Ep / m) dm/dt = Ep E_s u``.

    Parameters
    ----------
    a : float
        The acceleration without the joining term [m/s^2].
    e_s : float
        The entrainment rate now [1/m].
    u : float
        The speed along the motion [m/s].
    s : float
        The direction of motion (+1, -1).
    inertia : float
        The moving inertia [kg/m].
    ep : float
        The potential energy at the current mass [J/m].

    Returns
    -------
    tuple of float
        ``(dv/dt [m/s^2], dE_join/dt [W/m], dE_in/dt [W/m])``.

    References
    ----------
    .. [1] McDougall, S. and Hungr, O. (2005), Dynamic modelling of entrainment in rapid
       landslides, Can. Geotech. J. 42, 1437-1448, doi:10.1139/t05-064.
    """
    return a - s * e_s * u * u, 0.5 * inertia * e_s * u * u * u, ep * e_s * u


@jitable
def exchange(a, e, u, s, inertia, ep):
    """The mass law's rates where the block takes fresh ground: joining or deposition.

    A positive rate is entrainment (:func:`joining`).  A negative one is deposition at
    ``dm/dt = e m u``: the deposited material leaves with the block's own velocity, so it
    takes its momentum with it and exerts no force on the block, ``d(I v)/dt = F + v dI/dt``
    gives ``I dv/dt = F`` (the acceleration is unchanged), and it carries away its kinetic
    energy and its potential energy, ``dE_dep/dt = (I u^2 / 2 + Ep) |e| u``.

    Parameters
    ----------
    a : float
        The acceleration without the mass law [m/s^2].
    e : float
        The rate now [1/m] (:func:`set_mass`): > 0 entrainment, < 0 deposition.
    u, s : float
        The speed along the motion [m/s] and its direction (+1, -1).
    inertia, ep : float
        The moving inertia [kg/m] and the potential energy [J/m] at the current mass.

    Returns
    -------
    tuple of float
        ``(dv/dt [m/s^2], dE_join/dt, dE_in/dt, dE_dep/dt [W/m])``.

    References
    ----------
    .. [1] S. McDougall and O. Hungr (2005), Dynamic modelling of entrainment in rapid
       landslides, Can. Geotech. J. 42, 1437-1448, doi:10.1139/t05-064 (joining).
    .. [2] The momentum of a body that loses mass at its own velocity (a variable-mass system
       whose lost mass has zero relative velocity): docs/entrainment.md, deposition.
    """
    if e < 0.0:
        return a, 0.0, 0.0, (0.5 * inertia * u * u + ep) * (-e) * u
    a, p_join, p_in = joining(a, e, u, s, inertia, ep)
    return a, p_join, p_in, 0.0


def _no_deposit(D, a, e, u, s, inertia, ep):
    a, p_join, p_in = joining(a, e, u, s, inertia, ep)
    return a, p_join, p_in, 0.0


@jitable(absent=_no_deposit)
def law_rates(D, a, e, u, s, inertia, ep):
    """:func:`exchange`, or, where nothing deposits (``D`` is ``None``), :func:`joining` alone.

    Compiled code without deposition (``D`` typed ``None``: no member's rate is negative) has
    no branch on the sign of the rate; the results are those of :func:`exchange` for a rate
    ``>= 0``, to the bit.

    Parameters
    ----------
    D : object or None
        ``None`` where the rate is never negative; anything else (the zone table) where it may be.
    a, e, u, s, inertia, ep : float
        As :func:`exchange` takes them ([m/s^2], [1/m], [m/s], [-], [kg/m], [J/m]).

    Returns
    -------
    tuple of float
        :func:`exchange`'s ``(dv/dt [m/s^2], dE_join/dt, dE_in/dt, dE_dep/dt [W/m])``.
    """
    if D is None:  # in Python; compiled code with D typed None runs _no_deposit instead
        a, p_join, p_in = joining(a, e, u, s, inertia, ep)
        return a, p_join, p_in, 0.0
    return exchange(a, e, u, s, inertia, ep)


def _no_join(Z, D, a, e_s, u, s, inertia, ep):
    return a, 0.0, 0.0, 0.0


@jitable(absent=_no_join)
def mass_rates(Z, D, a, e_s, u, s, inertia, ep):
    """The mass law's part of the rates: :func:`law_rates`, or ``(a, 0, 0, 0)`` for a constant mass.

    Parameters
    ----------
    Z : numpy.ndarray or None
        The zone table (:func:`zone_table`).
    D : object or None
        ``None`` where no rate is negative (:func:`law_rates`).
    a : float
        The acceleration without the joining term [m/s^2].
    e_s : float
        The rate now [1/m] (:func:`set_mass`; < 0: deposition).
    u, s : float
        The speed along the motion [m/s] and its direction (+1, -1).
    inertia, ep : float
        The moving inertia [kg/m] and the potential energy [J/m] at the current mass.

    Returns
    -------
    tuple of float
        ``(dv/dt [m/s^2], dE_join/dt, dE_in/dt, dE_dep/dt [W/m])``.
    """
    if Z is None:
        return a, 0.0, 0.0, 0.0
    return law_rates(D, a, e_s, u, s, inertia, ep)


def _no_states(Z):
    return 0


@jitable(absent=_no_states)
def mass_states(Z):
    """The number of energy states the mass law adds to the stepper's state.

    Parameters
    ----------
    Z : numpy.ndarray or None
        The zone table (:func:`zone_table`), or ``None`` (a constant mass).

    Returns
    -------
    int
        1 with zones (``E_join - E_in`` [J/m]), 0 for a constant mass.
    """
    if Z is None:
        return 0
    return 1


def _same_constants(Z, c0):
    return c0


@jitable(absent=_same_constants)
def mass_constants(Z, c0):
    """The constants a member runs with.

    Parameters
    ----------
    Z : numpy.ndarray or None
        The zone table (:func:`zone_table`), or ``None`` (a constant mass).
    c0 : numpy.ndarray
        The initial constants (:func:`runout.rheology.pack`).

    Returns
    -------
    numpy.ndarray
        A copy of ``c0`` where the mass follows the zones (:func:`set_mass` changes it),
        ``c0`` itself where it is constant.
    """
    if Z is None:
        return c0
    return c0.copy()


class MassLaw:
    """The single-run engine's view of the mass law of one run.

    The same functions as the batch stepper's: constant (``Z = None``) or entrainment over
    the zone table ``Z``.

    Parameters
    ----------
    Z : numpy.ndarray or None
        The zone table (:func:`member_table`).
    c, c0 : numpy.ndarray
        The constants the run uses (changed in place with the mass) and their initial values.
    """

    def __init__(self, Z, c, c0):
        self.Z, self.c, self.c0 = Z, c, c0
        self.deposits = Z is not None and bool(np.any(Z[Z_E] < 0.0))
        self.n_states = 0 if Z is None else 3 if self.deposits else 2  # E_join, E_in (and E_dep) [J/m]

    def edges(self):
        """Where the rate jumps.

        Returns
        -------
        numpy.ndarray or None
            The zones' edges [m] (:func:`edges`), sorted; ``None`` for a constant mass.
        """
        return None if self.Z is None else edges(self.Z)

    def set(self, x, x_f, s):
        """:func:`set_mass` on the run's constants.

        Parameters
        ----------
        x : float
            The centroid position [m].
        x_f : float
            The end of the eroded ground [m].
        s : float
            The direction of motion (+1, -1; 0: at rest).

        Returns
        -------
        float
            The entrainment rate now, ``E_s`` [1/m].
        """
        return set_mass(self.Z, self.c, self.c0, x, x_f, s)

    def rates(self, a, e_s, u, s, inertia, ep):
        """The mass law's part of the rates (:func:`joining`, with deposition :func:`exchange`).

        Parameters
        ----------
        a : float
            The acceleration without the joining term [m/s^2].
        e_s : float
            The entrainment rate now [1/m] (:meth:`set`).
        u, s : float
            The speed along the motion [m/s] and its direction (+1, -1).
        inertia, ep : float
            The moving inertia [kg/m] and the potential energy [J/m] at the current mass.

        Returns
        -------
        tuple
            ``(dv/dt [m/s^2], powers)``: ``powers`` the rates of the law's states,
            ``(dE_join/dt, dE_in/dt)`` [W/m] (and ``dE_dep/dt`` where the law deposits), or
            ``()`` for a constant mass.
        """
        if self.Z is None:
            return a, ()
        if self.deposits:
            a, p_join, p_in, p_dep = exchange(a, e_s, u, s, inertia, ep)
            return a, (p_join, p_in, p_dep)
        a, p_join, p_in = joining(a, e_s, u, s, inertia, ep)
        return a, (p_join, p_in)

    def resumes_at(self, x_f, x, s):
        """Where moving forward takes fresh ground again (an event: the rate jumps there).

        Parameters
        ----------
        x_f : float
            The end of the eroded ground [m].
        x : float
            The centroid position [m].
        s : float
            The direction of motion (+1, -1).

        Returns
        -------
        float or None
            ``x_f`` [m] where it lies ahead, inside a zone (of entrainment or deposition); else ``None``.
        """
        if self.Z is None or not (s > 0 and x_f - x > 1e-12 * max(1.0, abs(x_f)) and rate(self.Z, x_f) != 0.0):
            return None
        return x_f

    def eroded(self, V0, x_f):
        """The volume eroded up to the end of the eroded ground (:func:`exchanged_along`).

        Parameters
        ----------
        V0 : float
            The initial volume [m^3].
        x_f : float
            The end of the eroded ground [m].

        Returns
        -------
        float
            The eroded volume [m^3] (0 for a constant mass).
        """
        return 0.0 if self.Z is None else float(V0) * float(exchanged_along(self.Z, x_f)[0])

    def terms_along(self, terms, x, u, xf):
        """The rheology's terms along states, each at its own mass.

        Parameters
        ----------
        terms : callable
            ``terms(x, u)``: the terms (:class:`runout.rheology.Terms`) at the current mass.
        x, u : array_like
            Centroid positions [m] and speeds [m/s].
        xf : array_like
            The ends of the eroded ground [m].

        Returns
        -------
        runout.rheology.Terms
            The terms, arrays of the shape of ``x``.
        """
        if self.Z is None:
            return terms(x, u)
        from dataclasses import fields

        from .rheology import Terms

        x, u, xf = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (x, u, xf)))
        rows = []
        for xi, ui, fi in zip(x.ravel(), u.ravel(), xf.ravel()):
            self.set(float(xi), float(fi), 0.0)
            rows.append(terms(xi, ui))
        return Terms(*(np.array([getattr(r, f.name) for r in rows]).reshape(x.shape) for f in fields(Terms)))

    def series(self, V0, x, xf, s, v, a, Y):
        """The volume, acceleration and the law's energies along a time series.

        Parameters
        ----------
        V0 : float
            The initial volume [m^3].
        x, xf : numpy.ndarray
            Centroid positions and the ends of the eroded ground [m].
        s, v, a : numpy.ndarray
            Directions, velocities [m/s] and accelerations without the joining term [m/s^2].
        Y : numpy.ndarray
            The integrated states (rows ``x, v, E_coll, E_fr`` and, with zones, ``E_join, E_in``
            and, where the law deposits, ``E_dep``).

        Returns
        -------
        tuple of numpy.ndarray
            ``(V [m^3], a [m/s^2], E_join [J/m], E_in [J/m], V_dep [m^3], E_dep [J/m])``, the
            joining term added to ``a`` where the block takes fresh ground of an erodible zone;
            ``V_dep`` the volume deposited along the path so far.
        """
        zero = np.zeros(x.shape)
        if self.Z is None:
            return np.full(x.shape, float(V0)), a, zero, zero, zero, zero
        V = float(V0) * growth_along(self.Z, xf)[0]
        a = a - s * np.maximum(rate_along(self.Z, x), 0.0) * (s > 0) * (x >= xf) * v * v
        if not self.deposits:
            return V, a, Y[4], Y[5], zero, zero
        return V, a, Y[4], Y[5], float(V0) * exchanged_along(self.Z, xf)[1], Y[6]


def member_table(zones, profile, V0: float, width: float, dilated: bool, E_s: float | None = None, deposition: tuple | None = None):
    """The zone table of one member on a profile, from its initial centroid; None without zones.

    Parameters
    ----------
    zones : iterable of Zone
        The zones.
    profile : runout.geometry.Profile
        The path (its ``start`` is the initial centroid).
    V0 : float
        The member's volume [m^3].
    width : float
        Its width ``Omega / l`` [m].
    dilated : bool
        Whether its shear zone is dilated (refused).
    E_s : float, optional
        Its parameter ``E_s`` [1/m], the rate of the zones that give none (None or NaN: not set).
    deposition : tuple, optional
        ``(D_s [1/m], theta_dep [rad], H [m], d_w [m])`` (:func:`zone_table`); None or
        ``D_s = 0``: no deposition.

    Returns
    -------
    ndarray or None
        The table (:func:`zone_table`), or None (no zones and no deposition).

    Raises
    ------
    runout.params.ParameterError
        A dilated shear zone with zones or deposition, or a zone table that cannot be built.
    """
    deposits = deposition is not None and deposition[0] > 0.0
    if not zones and not deposits:
        return None
    if dilated:
        raise ParameterError(f"{'entrainment' if zones else 'deposition (D_s > 0)'} with a dilated shear zone (rho_s_zone < rho_b) is not "
                             "supported: its column energy does not change in proportion to the mass, so the budget term of the "
                             "mass taken or left would be wrong; give rho_s_zone = none")
    Z = zone_table(zones, profile, profile.start, float(V0), float(width), E_s, deposition if deposits else None)
    return Z if Z.shape[1] else None  # deposition on ground that is all steeper than its critical slope: a constant mass
