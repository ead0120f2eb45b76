"""Many members at once: the compiled batch stepper on parameter columns, with summaries.

:func:`run_columns` validates parameter columns (:func:`runout.params.validate_columns`),
derives each rheology's constants (V-M ``Mbar`` by eq. 45-47), integrates every member with
the compiled stepper of :mod:`runout.stepper` (the rheology's own kernel, the rules of
:mod:`runout.outcome`) and returns the summaries as columns, with the keys of ``runout run
--json``.  The members run on one shared path (``path``, a :class:`runout.geometry.Profile`)
or, when none is given, on two planes of their own (columns ``theta, alpha, L``).

Limits: a dilated shear zone (``rho_s_zone < rho_b``) is refused (its inertia is
singular at rest and needs the single-run engine's ``v_eps`` treatment).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from . import rheology
from .paths import Given, parametric_kind
from .scenario import Scenario
from .geometry import Profile
from .params import ParameterError, check_member, member_values, to_si, validate_columns

from .numerics import BATCH_RTOL, STEP_BUDGET, check_rtol


class _Validated(dict):
    """Columns that have passed :func:`runout.params.validate_columns`."""


def member_columns(members: Sequence) -> dict[str, np.ndarray]:
    """Flat user values of scenarios (or :class:`Params`, on the default planes) as float columns.

    Parameters
    ----------
    members : sequence of Scenario or runout.params.Params
        The members, all with the same keys; a :class:`Params` runs on the default planes.

    Returns
    -------
    dict of str to numpy.ndarray
        One float column over members per key, in user units (as in
        :data:`runout.params.PARAMETERS`; degrees for the angles); an optional parameter that is
        none is NaN.
    """
    from operator import itemgetter

    from .params import ALL_PARAMETERS

    rows = [(m if isinstance(m, Scenario) else Scenario(parametric_kind()(), m)).values for m in members]
    keys = list(rows[0])
    plain = [k for k in keys if not ALL_PARAMETERS[k].optional]
    cols = dict(zip(plain, np.array([itemgetter(*plain)(r) for r in rows], dtype=float).T))
    for k in keys:
        if ALL_PARAMETERS[k].optional:
            cols[k] = np.array([np.nan if r[k] is None else r[k] for r in rows], dtype=float)
    return cols


def columns_si(cols: dict[str, np.ndarray], dilation: bool = True):
    """One SI record with arrays over members, from validated columns.

    Parameters
    ----------
    cols : dict of str to ndarray
        Columns that passed :func:`runout.params.validate_columns` (user units).
    dilation : bool, optional
        Whether the rheology has a shear zone that can dilate, which the batch cannot run.

    Returns
    -------
    runout.params.SI
        The SI record (angles in radians; derived quantities computed), arrays over members.

    Raises
    ------
    runout.params.ParameterError
        A dilated shear zone (``rho_s_zone < rho_b``) with ``dilation``.
    """
    p = to_si(cols)
    if p.dilated and dilation:
        raise ParameterError("the batch solver does not support a dilated shear zone (rho_s_zone < rho_b); use runout.simulate")
    return p


def _paths(cols, path, path_index):
    """The distinct paths and the path of each member."""
    n = cols["l"].shape[0]
    if isinstance(path, Profile):
        return [path], np.zeros(n, dtype=np.int64)
    if path is not None:
        index = np.asarray(path_index, dtype=np.int64).reshape(-1)
        if index.shape != (n,) or (n and not (0 <= index.min() and index.max() < len(path))):
            raise ValueError(f"path_index must give each of the {n} members a path in 0 .. {len(path) - 1}")
        return list(path), index
    return parametric_kind().profiles_from_columns(cols)


def simulate_batch(members: Sequence, model: str = "general", rtol: float | None = None, step_budget: int | None = None) -> list[dict]:
    """Run a model on every scenario of ``members``; one summary dict each.

    A wrapper of :func:`run_columns`.

    Parameters
    ----------
    members : sequence of runout.scenario.Scenario or runout.params.Params
        Two-plane scenarios or parameter sets.
    model : str, optional
        The rheology.
    rtol : float, optional
        The stepper's relative tolerance (default :data:`runout.numerics.BATCH_RTOL`).
    step_budget : int, optional
        Steps after which a member is handed to the single-run engine.

    Returns
    -------
    list of dict
        One summary per member, keys and units as ``runout run --json``
        (:data:`runout.outcome.OUTPUTS`).
    """
    if len(members) == 0:
        return []
    cols = run_columns(member_columns(members), model, rtol, step_budget)
    keys = list(cols)
    return [dict(zip(keys, row)) for row in zip(*(cols[k].tolist() for k in keys))]


def run_columns(values, model: str = "general", rtol: float | None = None, step_budget: int | None = None, path=None,
                path_index=None, passages=None, entrainment=None, along=None) -> dict[str, np.ndarray]:
    """Run ``model`` on many parameter sets given as columns; return the summaries as columns.

    Every member is validated before anything runs.  A member that needs more than
    ``step_budget`` steps (a stiff member whose drag relaxes the speed much faster than the
    motion changes) is handed off: the single-run engine (LSODA, :func:`runout.solver.integrate`)
    finishes it, and ``out["handed_off"]`` marks it.

    Parameters
    ----------
    values : Mapping of str to array_like
        Parameter names to arrays over members (or scalars shared by all), in user units as
        in :data:`runout.params.PARAMETERS` (degrees for the angles); missing parameters take
        their defaults.  Without ``path`` also the planes' ``theta, alpha`` [deg] and ``L``
        [m] (defaults from :data:`runout.params.PLANES_PARAMETERS`).
    model : str, optional
        A name of the rheology registry (``general``, ``coulomb``, ``voellmy``).
    rtol : float, optional
        The stepper's relative tolerance [-], by default :data:`runout.numerics.BATCH_RTOL`.
    step_budget : int, optional
        Steps a member may take before it is handed off [-], by default
        :data:`runout.numerics.STEP_BUDGET`.
    path : runout.geometry.Profile or sequence of Profile, optional
        None: every member runs on two planes of its own; a profile: all share it; a
        sequence of profiles: member ``i`` runs on ``path[path_index[i]]``.
    path_index : array_like of int, optional
        Each member's index into a sequence ``path`` [-].
    passages : list of array_like, optional
        Per member, the centroid positions [m] (ascending) at which the first passage time
        and the greatest passage speed are recorded (the hazard map's arrival and speed).
    entrainment : tuple of Zone or list of tuple of Zone, optional
        Erodible zones (:class:`runout.entrainment.Zone`, docs/entrainment.md): one tuple
        for every member, or a list of tuples, one per path.  Each member's zone table
        follows from its own volume and width.
    along : list of (array_like or None), optional
        One entry per path (one for a single ``path``): the bins' edges [m] of an along-path
        balance to report for its members (None: none; :func:`runout.balance.along_from_table`).

    Returns
    -------
    dict of str to numpy.ndarray
        One array over members per summary key (those of ``runout run --json`` except the
        time-series ones; units as in :data:`runout.outcome.OUTPUTS`), ``end_code`` and
        ``handed_off`` (bool); with ``passages`` also ``out["passages"] = (times, speeds)``,
        lists of arrays of the first passage times [s] and greatest passage speeds [m/s];
        with ``along`` also ``out["along"]``, per member ``(eroded, deposited)`` per bin [m^3]
        (None where its path has no bins).
    """
    from . import stepper

    if rtol is not None:
        check_rtol(rtol)
    rtol = BATCH_RTOL if rtol is None else rtol
    step_budget = STEP_BUDGET if step_budget is None else step_budget
    cols = values if isinstance(values, _Validated) else _Validated(validate_columns(values, planes=path is None))
    rh = rheology.get(model)
    p_all = columns_si(cols, rh.can("shear_zone"))

    def run_general(mask):
        sub = _Validated({k: v[mask] for k, v in cols.items()})
        sub_index = None if path_index is None else np.asarray(path_index)[mask]
        return run_columns(sub, "general", rtol, step_budget, path, sub_index, entrainment=entrainment)["s_s_max_m"]

    derived = rh.derive(p_all, run_general)
    Mbar = np.broadcast_to(np.asarray(derived["Mbar"], dtype=float), p_all.l.shape)
    profiles, index = _paths(cols, path, path_index)
    P = rheology.pack(p_all, Mbar, np.array([pr.curvature for pr in profiles])[index], dilation=rh.can("shear_zone"))
    zone_sets = _zone_sets(entrainment, len(profiles))
    if zone_sets is None and np.any(P[:, rheology.C_D_s] > 0.0):  # deposition without erodible zones: the law's tables all the same
        zone_sets = [()] * len(profiles)
    tables = _zone_tables(zone_sets, profiles, index, p_all, P) if zone_sets is not None else None
    rec = stepper.integrate(rh, P, profiles, index, rtol, step_budget, passages, tables)
    rf, ri = rec[0], rec[1]
    source = derived.get("Mbar_source")
    x0 = np.array([pr.start for pr in profiles], dtype=float)[index]
    rf[:, stepper.F_GEO + 5] += np.array([pr.z_datum for pr in profiles], dtype=float)[index]  # front elevation in the profile's datum
    out = rheology_summary(rh, x0, rf, ri, Mbar if source is not None else None, source, np.broadcast_to(p_all.V, x0.shape), tables)
    out["handed_off"] = ri[:, stepper.I_HANDOFF] == 1
    finished = {}  # the members the engine finished: their results
    if out["handed_off"].any():
        from .solver import integrate

        for i in np.flatnonzero(out["handed_off"]):
            params, planes = check_member(member_values(cols, i))
            sc = Scenario(parametric_kind()(**planes) if path is None else Given(profiles[index[i]]), params,
                          () if zone_sets is None else zone_sets[index[i]])
            res = finished[i] = integrate(rh, sc, {"Mbar": float(Mbar[i]), "Mbar_source": source if source is None or np.ndim(source) == 0 else source[i]})
            for k in out:
                if k in res.summary:
                    out[k][i] = res.summary[k]
            if passages is not None:
                rec[2][0][i][:], rec[2][1][i][:] = passages_of(res.t, res.x, res.v, passages[i])
    if passages is not None:
        out["passages"] = rec[2]
    if along is not None:
        out["along"] = _along(along, len(profiles), index, tables, p_all, rf, out, finished)
    return out


def _along(along, n_paths, index, tables, p_all, rf, out, finished):
    """The along-path balance of each member (:func:`run_columns`' ``along``): from its zone
    table (:func:`runout.balance.along_from_table`), or, for a member the engine finished
    (``finished``: member -> its result), from its time series (:func:`runout.balance.modelled_along`)."""
    from . import stepper
    from .balance import along_from_table, modelled_along
    from .entrainment import N_ZROWS

    edges = list(along)
    if len(edges) != n_paths:
        raise ValueError(f"along: {len(edges)} sets of bins for {n_paths} paths")
    n = index.size
    V0, l = (np.broadcast_to(np.asarray(a, dtype=float), (n,)) for a in (p_all.V, p_all.l))
    res = [None] * n
    for i in range(n):
        e = edges[index[i]]
        if e is None:
            continue
        if i in finished:
            res[i] = modelled_along(finished[i], e)
            continue
        Z = np.zeros((N_ZROWS, 0)) if tables is None else tables[0][tables[1][i]]
        res[i] = along_from_table(Z, V0[i], rf[i, stepper.F_XMAX], rf[i, stepper.F_X], V0[i] * np.exp(rf[i, stepper.F_LNV]), l[i],
                                  bool(out["stopped"][i]), e)
    return res


def passages_of(t, x, v, px):
    """First passage time and greatest passage speed at given centroid positions, from a time series.

    Linear between samples, as the stepper records them (:func:`runout.stepper.integrate`).

    Parameters
    ----------
    t : ndarray
        Times [s].
    x : ndarray
        Centroid positions [m].
    v : ndarray
        Speeds [m/s].
    px : array_like
        Centroid positions [m] to record at.

    Returns
    -------
    times : ndarray
        First passage time at each position [s] (NaN: never passed).
    speeds : ndarray
        Greatest passage speed at each position [m/s] (0: never passed).
    """
    px = np.asarray(px, dtype=float)
    times, speeds = np.full(px.size, np.nan), np.zeros(px.size)
    for a in range(len(t) - 1):
        xa, xb = x[a], x[a + 1]
        if xa == xb:
            continue
        k = np.flatnonzero((px > min(xa, xb)) & (px <= max(xa, xb)))
        th = (px[k] - xa) / (xb - xa)
        first = k[np.isnan(times[k])]
        times[first] = t[a] + ((px[first] - xa) / (xb - xa)) * (t[a + 1] - t[a])
        speeds[k] = np.maximum(speeds[k], np.abs(v[a] + th * (v[a + 1] - v[a])))
    return times, speeds


def _zone_sets(entrainment, n_paths):
    """The zones of each path (``entrainment``: one tuple of :class:`runout.entrainment.Zone`
    for all, or a list of them, one per path), or ``None`` where no path has any."""
    if not entrainment:
        return None
    sets = [tuple(z) for z in entrainment] if isinstance(entrainment, list) else [tuple(entrainment)] * n_paths
    if len(sets) != n_paths:
        raise ValueError(f"entrainment: {len(sets)} zone sets for {n_paths} paths")
    return sets if any(sets) else None


def _zone_tables(zone_sets, profiles, index, p_all, P):
    """The zone tables of the members (:func:`runout.entrainment.member_table`): one per
    distinct path, volume and width, and for each member the index of its own, as
    ``(tables, which)``; a member that cannot have its zones is named."""
    from .entrainment import N_ZROWS, member_table
    from .params import MemberParameterError

    n = index.size
    V = np.broadcast_to(np.asarray(p_all.V, dtype=float), (n,))
    width = np.broadcast_to(np.asarray(p_all.Omega, dtype=float) / np.asarray(p_all.l, dtype=float), (n,))
    dilated = P[:, rheology.C_dilated] > 0.0
    E_s = P[:, rheology.C_E_s]  # NaN: not set
    law = P[:, [rheology.C_D_s, rheology.C_theta_dep, rheology.C_H, rheology.C_d_w]]  # the deposition law (member_table)
    law[law[:, 0] <= 0.0, 1:] = 0.0  # without deposition its other columns change nothing
    keys = np.column_stack([index.astype(float), V, width, dilated.astype(float), np.nan_to_num(E_s, nan=-1.0), law])
    uniq, first, which = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    tables = []
    for (k, v, w, d, e, *dep), i in zip(uniq, first):
        try:
            t = member_table(zone_sets[int(k)], profiles[int(k)], v, w, bool(d), None if e < 0.0 else e, tuple(dep))
        except ValueError as err:
            raise MemberParameterError(int(i), str(err)) from None
        tables.append(t if t is not None else np.zeros((N_ZROWS, 0)))
    return tables, which.reshape(-1)


def rheology_summary(rh, x0, rf, ri, Mbar, Mbar_source, V0=None, tables=None) -> dict:
    """Summary columns from the stepper's outputs (:func:`runout.stepper.integrate`).

    Parameters
    ----------
    rh : runout.rheology.Rheology
        The rheology.
    x0 : ndarray
        Start positions of the centroids [m].
    rf : ndarray
        The stepper's float record per member.
    ri : ndarray
        Its integer record per member.
    Mbar : ndarray or None
        The Voellmy coefficient [kg/m], None where not used.
    Mbar_source : str or ndarray or None
        Its origin.
    V0 : ndarray, optional
        Initial volumes [m^3] (the final ones from ``ln(V / V0)``, :data:`runout.stepper.F_LNV`).
    tables : tuple, optional
        ``(zone tables, which)`` of the members (:func:`runout.stepper.integrate`): the volume
        deposited along the path follows from each member's table and the furthest position
        it reached (:func:`runout.entrainment.exchanged_along`); None: nothing deposited.

    Returns
    -------
    dict of str to ndarray
        The summary columns (:func:`runout.outcome.summary_columns`).
    """
    from . import outcome, stepper

    n = rf.shape[0]
    extra = {key: rf[:, stepper.F_TRACK] for key in rh.maxima}  # at most one (runout.rheology.register)
    eroded, deposited = np.zeros(n), np.zeros(n)
    if tables is not None and V0 is not None:
        from .entrainment import exchanged_along

        for u, Z in enumerate(tables[0]):
            sel = np.flatnonzero(tables[1] == u)
            ero, dep = exchanged_along(Z, rf[sel, stepper.F_XMAX])
            eroded[sel], deposited[sel] = np.asarray(V0, dtype=float)[sel] * ero, np.asarray(V0, dtype=float)[sel] * dep
    return outcome.summary_columns(
        rh, x0, rf[:, stepper.F_X], rf[:, stepper.F_T], rf[:, stepper.F_VMAX], extra, ri[:, stepper.I_CODE], ri[:, stepper.I_REV],
        rf[:, stepper.F_RESID], rf[:, stepper.F_GEO:].T, ri[:, stepper.I_PHASE],
        np.full(n, None, dtype=object) if Mbar is None else Mbar.astype(object), Mbar_source, detached=rf[:, stepper.F_DETACHED] > 0.5,
        x_range=(rf[:, stepper.F_XMIN], rf[:, stepper.F_XMAX]), volumes=None if V0 is None else (V0, V0 * np.exp(rf[:, stepper.F_LNV]), deposited, eroded),
    )
