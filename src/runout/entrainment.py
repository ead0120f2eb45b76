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
from .params import SPECS, ParameterError
from .rheology import grow

# the rows of a member's zone table (:func:`zone_table`), one column per zone
Z_A, Z_C, Z_E, Z_SAT, Z_VA = range(5)
N_ZROWS = 5



@dataclass(frozen=True)
class Zone:
    """One erodible zone: ``start``, ``end`` [m] horizontal path positions of the block's centroid
    (measured like ``front_x_m``), and either ``E_s`` [1/m] or ``final_volume`` [m^3] (the volume
    after the whole zone); ``max_depth`` [m] caps what it can give (depth x the strip the block's
    width ``Omega / l`` sweeps over it); ``saturated``: whether entrained material is saturated."""

    start: float
    end: float
    E_s: float | None = None
    final_volume: float | None = None
    max_depth: float | None = None
    saturated: bool = False

    def table(self) -> dict[str, Any]:
        """The zone as a case file's ``[[entrainment]]`` table (the keys that are set)."""
        return {k: v for k, v in asdict(self).items() if v is not None}


KEYS = tuple(f.name for f in fields(Zone))  # a case file's [[entrainment]] keys
E_S_RANGE = (float(SPECS["E_s"].lo), float(SPECS["E_s"].hi))  # 1/m: a zone's own E_s has the parameter's range


def _number(value, key, where, lo, hi, lo_open, unit):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or value < lo or (lo_open and value == lo) or value > hi:
        rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"
        raise ParameterError(f"{where}: {key} = {value!r} must be a finite number in {rng} {unit}".rstrip())
    return float(value)


def zones_from_tables(tables: Any, where: str) -> tuple[Zone, ...]:
    """Zones from a case file's ``[[entrainment]]`` tables, checked: each message names the
    zone (1-based), the key and the allowed range."""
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
        depth = _number(t["max_depth"], "max_depth", w, 0.0, 1e4, True, "m") if "max_depth" in t else None
        sat = t.get("saturated", False)
        if not isinstance(sat, bool):
            raise ParameterError(f"{w}: saturated = {sat!r} must be true or false")
        zones.append(Zone(start, end, E_s, final, depth, sat))
    for k in range(1, len(zones)):
        if zones[k].start < zones[k - 1].end:
            raise ParameterError(f"{where} [[entrainment]]: zones {k} and {k + 1} overlap or are out of order "
                                 f"(zone {k + 1} starts at {zones[k].start:g} m, before zone {k} ends at {zones[k - 1].end:g} m)")
    return tuple(zones)


DEPTH_COLUMN = "erodible_depth"  # the optional third column of a profile CSV [m]; a DEM case's raster key of the same name


def zones_from_depth(x, z, depth, saturated: bool = False, where: str = "erodible depth") -> tuple[Zone, ...]:
    """The zones of an erodible depth [m] given at the vertices ``(x, z)`` [m] of a path (a
    profile CSV's column, a raster sampled along a DEM transect), linear between them.

    Each run of vertices with a positive depth is one zone, from the last vertex before it
    with none to the first after it (where the interpolated depth is positive), with the
    rate of the parameter ``E_s`` and ``max_depth`` the run's mean depth along the path:
    ``int depth ds / (zone length)``, so the zone's cap (:func:`zone_table`) is the volume
    of the erodible layer under the strip the block's width sweeps, ``int depth ds x Omega/l``.
    Within a run the cap is the run's total: where the depth varies along it the block
    takes at ``E_s`` until the run's volume is used up (docs/entrainment.md)."""
    x, z, d = (np.asarray(a, dtype=float) for a in (x, z, depth))
    bad = np.flatnonzero(~np.isfinite(d) | (d < 0.0))
    if bad.size:
        k = int(bad[0])
        raise ParameterError(f"{where}: {DEPTH_COLUMN} = {d[k]!r} at x = {x[k]:g} m must be a finite depth >= 0 m")
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(z)))])
    cuts = np.flatnonzero(np.diff(np.concatenate([[0], (d > 0.0).astype(int), [0]])))  # each run's first point, and one past its last
    layer = np.concatenate([[0.0], np.cumsum(0.5 * (d[1:] + d[:-1]) * np.diff(s))])  # int depth ds from the first point [m^2]
    zones = []
    for first, end in zip(cuts[::2], cuts[1::2]):
        a, b = max(first - 1, 0), min(end, d.size - 1)
        if b > a:  # a path of one point has no length to erode
            zones.append(Zone(float(x[a]), float(x[b]), max_depth=float(layer[b] - layer[a]) / float(s[b] - s[a]), saturated=bool(saturated)))
    return tuple(zones)


def zone_table(zones: Iterable[Zone], profile, x0: float, V0: float, width: float, E_s: float | None = None) -> np.ndarray:
    """The ``(N_ZROWS, n)`` table of a member's zones on ``profile``: per zone the path
    coordinates ``A, C`` [m] over which the centroid entrains (the zone, less what lies behind
    the initial centroid ``x0``, ended where its ``max_depth`` is used up), the rate ``E`` [1/m],
    whether it is saturated (1.0, 0.0) and ``V(A) / V0``.  ``V0`` [m^3] the initial volume,
    ``width`` [m] the block's width ``Omega / l``.  A zone with ``final_volume`` gets
    ``E = ln(V_f / V(A)) / (C - A)`` (McDougall and Hungr 2005), ``V(A)`` the volume entering it;
    one that gives neither its rate nor its final volume, the member's parameter ``E_s`` [1/m]."""
    cols = []
    ln_v = 0.0
    for k, z in enumerate(zones, 1):
        try:
            a, b = profile.s_at_h(z.start, f"entrainment zone {k} start"), profile.s_at_h(z.end, f"entrainment zone {k} end")
        except ValueError as err:
            raise ParameterError(str(err)) from None
        a = max(a, x0)
        if not b > a:
            raise ParameterError(f"entrainment zone {k} ({z.start:g} to {z.end:g} m) lies behind the block's initial centroid: "
                                 "the block takes only fresh ground ahead of it (docs/entrainment.md)")
        V_a = V0 * math.exp(ln_v)
        if z.final_volume is not None:
            if not z.final_volume > V_a:
                raise ParameterError(f"entrainment zone {k}: final_volume = {z.final_volume:g} m^3 must exceed the volume "
                                     f"entering it, {V_a:.6g} m^3")
            E = math.log(z.final_volume / V_a) / (b - a)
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
        cols.append((a, c, E, 1.0 if z.saturated else 0.0, math.exp(ln_v)))
        ln_v += E * (c - a)
    table = np.zeros((N_ZROWS, len(cols)))
    for k, col in enumerate(cols):
        table[:, k] = col
    return table


@jitable
def growth(Z, x):
    """``(V / V0, V_sat / V0)`` at furthest centroid position ``x`` [m] (a float): the growth of
    the volume and the saturated part of what was entrained, for the zone table ``Z``
    (:func:`zone_table`).  Zones wholly behind ``x`` give their totals; the one that holds it,
    its part so far (one exponential: the batch stepper's cost per stage)."""
    g, sat = 1.0, 0.0
    for k in range(Z.shape[1]):
        if x <= Z[Z_A, k]:
            break
        grown = math.exp(Z[Z_E, k] * (min(x, Z[Z_C, k]) - Z[Z_A, k]))
        g = Z[Z_VA, k] * grown
        sat += Z[Z_SAT, k] * Z[Z_VA, k] * (grown - 1.0)
    return g, sat


def growth_along(Z, x) -> tuple[np.ndarray, np.ndarray]:
    """:func:`growth` at each of the positions ``x`` (an array)."""
    out = np.array([growth(Z, float(xi)) for xi in np.ravel(x)]).reshape(-1, 2)
    return out[:, 0].reshape(np.shape(x)), out[:, 1].reshape(np.shape(x))


@jitable
def rate(Z, x):
    """The rate ``E_s`` [1/m] where the centroid at ``x`` [m] takes fresh ground (0 outside the zones)."""
    e = 0.0 * x
    for k in range(Z.shape[1]):
        e = e + Z[Z_E, k] * ((x >= Z[Z_A, k]) & (x < Z[Z_C, k]))
    return e


def edges(Z: np.ndarray) -> np.ndarray:
    """Path coordinates [m] where the rate jumps (the zones' entrainment starts and ends), sorted."""
    return np.unique(np.concatenate([Z[Z_A], Z[Z_C]])) if Z.shape[1] else np.zeros(0)


@jitable
def set_mass(Z, c, c0, x, x_f, s):
    """Set the mass-following constants of ``c`` (:func:`runout.rheology.grow`, from the initial
    ``c0``) for the centroid at ``x`` [m] with the eroded ground ending at ``x_f`` [m]; return the
    rate ``E_s`` [1/m] at which it entrains now: where it moves forward (``s > 0``) onto fresh
    ground (``x >= x_f``) inside a zone, else 0.  Scalars (the engine and the batch stepper)."""
    g, sat = growth(Z, max(x, x_f))
    grow(c, c0, g, sat)
    return rate(Z, x) * (1.0 * (s > 0.0)) * (1.0 * (x >= x_f))


@jitable
def joining(a, e_s, u, s, inertia, ep):
    """Material joining at rest (McDougall and Hungr 2005): ``(dv/dt, dE_join/dt, dE_in/dt)``.

    The moving inertia ``I`` [kg] shares its momentum with the mass taken at ``dm/dt = E_s m u``,
    so the acceleration ``a`` [m/s^2] gains ``-s E_s u^2`` (``u`` [m/s] the speed along the motion,
    ``s`` its direction); the joining dissipates ``I E_s u^3 / 2`` [W] and the new mass brings its
    potential energy, ``(Ep / m) dm/dt = Ep E_s u`` [W] (``Ep`` [J] at the current mass).
    """
    return a - s * e_s * u * u, 0.5 * inertia * e_s * u * u * u, ep * e_s * u


def member_table(zones, profile, V0: float, width: float, dilated: bool, E_s: float | None = None):
    """The zone table (:func:`zone_table`) of one member on ``profile``, starting from its
    initial centroid, or ``None`` where there are no zones.  ``V0`` [m^3] its volume, ``width``
    [m] its ``Omega / l``; ``dilated``: whether its shear zone is dilated (refused); ``E_s``
    [1/m] its parameter ``E_s`` (the rate of the zones that give none; ``None`` or NaN: not set)."""
    if not zones:
        return None
    if dilated:
        raise ParameterError("entrainment with a dilated shear zone (rho_s_zone < rho_b) is not supported: its column energy "
                             "does not grow in proportion to the mass, so the budget term of the entrained mass would be wrong; "
                             "give rho_s_zone = none")
    return zone_table(zones, profile, profile.start, float(V0), float(width), E_s)
